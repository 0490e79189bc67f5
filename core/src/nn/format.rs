//! The int8 weights file: a versioned, postcard-encoded record with a CRC,
//! parsed zero-copy from `&[u8]` and fully validated before use.
//!
//! Layout: `postcard(WeightsRecord) ‖ crc32(postcard bytes)` (CRC-32/IEEE,
//! little-endian). The record holds the magic `OSQN`, the format version, the
//! variant (input channels), what the network was trained for
//! ([`TrainedFor`]: a world name and, for a per-map network, the map's
//! digest), every layer's shape, its int8 weights, int32 biases,
//! requantisation multipliers and shifts, and the scales. Multi-byte numbers
//! inside the byte slices are little-endian.
//!
//! [`parse`] checks, in order: length, CRC, postcard structure, magic,
//! version, variant, world name, then every layer's shape and slice lengths
//! against the fixed architecture ([`crate::nn::shapes`]) and every
//! multiplier, shift and scale for range. Whether the network fits the map
//! it is about to run on is the loader's question ([`TrainedFor::check`]). Any failure is a typed [`WeightsError`]; a file that
//! fails is never half-used, because nothing is returned but the error.

use crate::nn::arch::{shapes, Variant, LAYERS};
use crate::util::crc::crc32;
use serde::{Deserialize, Serialize};

/// File magic.
pub const MAGIC: [u8; 4] = *b"OSQN";
/// Format version this build reads and writes. Version 2 added
/// [`TrainedFor`]; version 1 files are refused with
/// [`WeightsError::UnsupportedVersion`].
pub const VERSION: u16 = 2;

/// Largest |bias| a layer may have: 2^30. The quantiser's biases are
/// orders of magnitude smaller; a file with larger ones is refused, so that
/// no input makes an accumulator overflow.
pub const MAX_BIAS: u32 = 1 << 30;

/// Longest world name a weights file may record, in bytes.
pub const MAX_WORLD_NAME: usize = 48;

/// What a network was trained for: recorded in the file so that a network
/// is never run, silently, on a world or map it was not trained on (a
/// geodesic5 file renamed `office.bin`, the apartment's net copied over the
/// office's, a ROS map edited since training).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct TrainedFor<'a> {
    /// The world's weights name: a built-in world (`office`), `map-<stem>`
    /// for a ROS map, `general` for a network trained on many maps. 1 to
    /// [`MAX_WORLD_NAME`] bytes of ASCII letters, digits, `.`, `_` and `-`.
    pub world: &'a str,
    /// [`crate::map::grid::GridRef::digest`] of the one map the network was
    /// trained on; `None` for a network meant for any map.
    pub map_digest: Option<u32>,
}

/// Why a network does not fit the map it was asked to run on.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Mismatch {
    /// Trained for another world (the names differ).
    World,
    /// Trained for this world name but on a map with another digest.
    MapDigest {
        /// The digest in the file.
        trained: u32,
        /// The digest of the map at hand.
        map: u32,
    },
}

impl core::fmt::Display for Mismatch {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Mismatch::World => f.write_str("trained for another world"),
            Mismatch::MapDigest { trained, map } => write!(
                f,
                "trained on a map with digest {trained:08x}, this map's is {map:08x} \
                 (the map changed since training, or it is another map of that name)"
            ),
        }
    }
}

impl core::error::Error for Mismatch {}

impl TrainedFor<'_> {
    /// Whether `world` (a weights name) and a map of digest `digest` are
    /// what the network was trained for. A network with no map digest
    /// fits any map of its world name.
    pub fn check(&self, world: &str, digest: u32) -> Result<(), Mismatch> {
        if self.world != world {
            return Err(Mismatch::World);
        }
        match self.map_digest {
            Some(trained) if trained != digest => Err(Mismatch::MapDigest {
                trained,
                map: digest,
            }),
            _ => Ok(()),
        }
    }
}

/// Whether `name` is a valid [`TrainedFor::world`].
pub fn valid_world_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= MAX_WORLD_NAME
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'-'))
}

/// One layer in the file.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LayerRecord<'a> {
    /// Input channels.
    pub cin: u16,
    /// Output channels.
    pub cout: u16,
    /// Kernel size.
    pub k: u8,
    /// Dilation.
    pub dilation: u8,
    /// int8 weights as bytes, `[cout][cin][k][k]`.
    #[serde(borrow)]
    pub weights: &'a [u8],
    /// int32 biases, little-endian, one per output channel.
    #[serde(borrow)]
    pub bias: &'a [u8],
    /// int32 requantisation multipliers, little-endian, per output channel.
    #[serde(borrow)]
    pub multiplier: &'a [u8],
    /// Requantisation right shifts, per output channel.
    #[serde(borrow)]
    pub shift: &'a [u8],
}

/// The whole file.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WeightsRecord<'a> {
    /// [`MAGIC`].
    pub magic: [u8; 4],
    /// [`VERSION`].
    pub version: u16,
    /// Input channels (the variant).
    pub channels: u8,
    /// What the network was trained for.
    #[serde(borrow)]
    pub trained_for: TrainedFor<'a>,
    /// Input scale (1/255: the input bytes).
    pub input_scale: f32,
    /// Output activation scale of each layer (layer 7: the Q scale).
    pub scales: [f32; LAYERS],
    /// The layers.
    #[serde(borrow)]
    pub layers: [LayerRecord<'a>; LAYERS],
}

/// Why a weights file was refused.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum WeightsError {
    /// Shorter than a CRC.
    TooShort,
    /// The CRC does not match: corrupted or truncated.
    BadCrc,
    /// The body is not a valid record.
    Malformed,
    /// Not an objsearch weights file.
    BadMagic,
    /// A format version this build does not read.
    UnsupportedVersion(u16),
    /// An input channel count with no variant.
    BadVariant(u8),
    /// The recorded world name is empty, too long or has characters
    /// outside `[A-Za-z0-9._-]`.
    BadWorldName,
    /// Layer `n`'s shape differs from the architecture.
    LayerShape(u8),
    /// Layer `n`'s weight, bias, multiplier or shift slice has the wrong length.
    LayerLength(u8),
    /// Layer `n` has a multiplier outside `[2^30, 2^31)` or a shift above 62.
    BadRequant(u8),
    /// Layer `n` has a bias beyond ±[`MAX_BIAS`] (an accumulator could
    /// overflow).
    BadBias(u8),
    /// A scale is not finite and positive.
    BadScale,
}

impl core::fmt::Display for WeightsError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            WeightsError::TooShort => write!(f, "too short to be a weights file"),
            WeightsError::BadCrc => write!(f, "CRC mismatch: the file is corrupted or truncated"),
            WeightsError::Malformed => write!(f, "not a valid weights record"),
            WeightsError::BadMagic => write!(f, "not an objsearch weights file (bad magic)"),
            WeightsError::UnsupportedVersion(v) => {
                write!(f, "format version {v}, this build reads version {VERSION}")
            }
            WeightsError::BadVariant(c) => write!(f, "{c} input channels: no such network variant"),
            WeightsError::BadWorldName => write!(
                f,
                "field `trained_for.world`: not 1 to {MAX_WORLD_NAME} characters of [A-Za-z0-9._-]"
            ),
            WeightsError::LayerShape(l) => {
                write!(f, "layer {l} does not have the architecture's shape")
            }
            WeightsError::LayerLength(l) => write!(f, "layer {l} has a slice of the wrong length"),
            WeightsError::BadRequant(l) => write!(
                f,
                "layer {l} has an out-of-range requantisation multiplier or shift"
            ),
            WeightsError::BadBias(l) => write!(
                f,
                "layer {l} has a bias beyond ±2^30 (its accumulators could overflow)"
            ),
            WeightsError::BadScale => write!(f, "a scale is not finite and positive"),
        }
    }
}

impl core::error::Error for WeightsError {}

/// Read little-endian `i32` number `i` of a byte slice (0 if out of range).
#[inline]
pub fn le_i32(bytes: &[u8], i: usize) -> i32 {
    match bytes.get(4 * i..4 * i + 4) {
        Some(b) => i32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        None => 0,
    }
}

/// Parse and validate a weights file.
pub fn parse(bytes: &[u8]) -> Result<WeightsRecord<'_>, WeightsError> {
    if bytes.len() < 4 {
        return Err(WeightsError::TooShort);
    }
    let (body, tail) = bytes.split_at(bytes.len() - 4);
    let want = u32::from_le_bytes([tail[0], tail[1], tail[2], tail[3]]);
    if crc32(body) != want {
        return Err(WeightsError::BadCrc);
    }
    // Magic and version first, so that a file of another version is named
    // as such rather than as malformed (its record may have other fields).
    let (head, _): (([u8; 4], u16), &[u8]) =
        postcard::take_from_bytes(body).map_err(|_| WeightsError::Malformed)?;
    if head.0 != MAGIC {
        return Err(WeightsError::BadMagic);
    }
    if head.1 != VERSION {
        return Err(WeightsError::UnsupportedVersion(head.1));
    }
    let (rec, rest): (WeightsRecord<'_>, &[u8]) =
        postcard::take_from_bytes(body).map_err(|_| WeightsError::Malformed)?;
    if !rest.is_empty() {
        return Err(WeightsError::Malformed);
    }
    validate(&rec)?;
    Ok(rec)
}

/// Check a record against the architecture (see [`parse`]).
pub fn validate(rec: &WeightsRecord<'_>) -> Result<Variant, WeightsError> {
    if rec.magic != MAGIC {
        return Err(WeightsError::BadMagic);
    }
    if rec.version != VERSION {
        return Err(WeightsError::UnsupportedVersion(rec.version));
    }
    let variant = Variant::from_channels(rec.channels as usize)
        .ok_or(WeightsError::BadVariant(rec.channels))?;
    if !valid_world_name(rec.trained_for.world) {
        return Err(WeightsError::BadWorldName);
    }
    if !(rec.input_scale.is_finite() && rec.input_scale > 0.0)
        || rec.scales.iter().any(|s| !(s.is_finite() && *s > 0.0))
    {
        return Err(WeightsError::BadScale);
    }
    for (i, (l, s)) in rec
        .layers
        .iter()
        .zip(shapes(variant.channels()))
        .enumerate()
    {
        let n = i as u8;
        if l.cin as usize != s.cin
            || l.cout as usize != s.cout
            || l.k as usize != s.k
            || l.dilation as usize != s.dilation
        {
            return Err(WeightsError::LayerShape(n));
        }
        if l.weights.len() != s.weights()
            || l.bias.len() != 4 * s.cout
            || l.multiplier.len() != 4 * s.cout
            || l.shift.len() != s.cout
        {
            return Err(WeightsError::LayerLength(n));
        }
        // With |bias| ≤ 2^30, an accumulator (bias + at most 108 products of
        // two int8s, < 2^21 in all) stays far inside i32.
        for o in 0..s.cout {
            if le_i32(l.bias, o).unsigned_abs() > MAX_BIAS {
                return Err(WeightsError::BadBias(n));
            }
        }
        // The last layer's accumulators are the output: no requantisation.
        if i + 1 < LAYERS {
            for o in 0..s.cout {
                let m = le_i32(l.multiplier, o);
                if m < (1 << 30) || l.shift[o] > 62 {
                    return Err(WeightsError::BadRequant(n));
                }
            }
        }
    }
    Ok(variant)
}

/// Encode a record into `out` (body ‖ CRC). Returns the bytes written, or
/// `None` if `out` is too small.
pub fn encode<'o>(rec: &WeightsRecord<'_>, out: &'o mut [u8]) -> Option<&'o [u8]> {
    let n = postcard::to_slice(rec, out).ok()?.len();
    if out.len() < n + 4 {
        return None;
    }
    let crc = crc32(&out[..n]);
    out[n..n + 4].copy_from_slice(&crc.to_le_bytes());
    Some(&out[..n + 4])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc_of_known_string() {
        // The standard CRC-32 check value.
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    }

    #[test]
    fn world_names_and_the_fit_check() {
        for ok in ["office", "map-willow_garage.v2", "general"] {
            assert!(valid_world_name(ok), "{ok}");
        }
        let long = [b'a'; MAX_WORLD_NAME + 1];
        let long = core::str::from_utf8(&long).unwrap();
        for bad in ["", "a/b", "caf\u{e9}", "with space", long] {
            assert!(!valid_world_name(bad), "{bad:?}");
        }
        let t = TrainedFor {
            world: "map-lab",
            map_digest: Some(7),
        };
        assert_eq!(t.check("map-lab", 7), Ok(()));
        assert_eq!(t.check("office", 7), Err(Mismatch::World));
        assert_eq!(
            t.check("map-lab", 8),
            Err(Mismatch::MapDigest { trained: 7, map: 8 })
        );
        let any = TrainedFor {
            world: "general",
            map_digest: None,
        };
        assert_eq!(any.check("general", 12345), Ok(()));
    }
}
