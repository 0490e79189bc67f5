//! The int8 weights file: a versioned, postcard-encoded record with a CRC,
//! parsed zero-copy from `&[u8]` and fully validated before use.
//!
//! Layout: `postcard(WeightsRecord) ‖ crc32(postcard bytes)` (CRC-32/IEEE,
//! little-endian). The record holds the magic `OSQN`, the format version, the
//! variant (input channels), every layer's shape, its int8 weights, int32
//! biases, requantisation multipliers and shifts, and the scales. Multi-byte
//! numbers inside the byte slices are little-endian.
//!
//! [`parse`] checks, in order: length, CRC, postcard structure, magic,
//! version, variant, then every layer's shape and slice lengths against the
//! fixed architecture ([`crate::nn::shapes`]) and every multiplier, shift
//! and scale for range. Any failure is a typed [`WeightsError`]; a file that
//! fails is never half-used, because nothing is returned but the error.

use crate::nn::arch::{shapes, Variant, LAYERS};
use crate::util::crc::crc32;
use serde::{Deserialize, Serialize};

/// File magic.
pub const MAGIC: [u8; 4] = *b"OSQN";
/// Format version this build reads and writes.
pub const VERSION: u16 = 1;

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
    /// Layer `n`'s shape differs from the architecture.
    LayerShape(u8),
    /// Layer `n`'s weight, bias, multiplier or shift slice has the wrong length.
    LayerLength(u8),
    /// Layer `n` has a multiplier outside `[2^30, 2^31)` or a shift above 62.
    BadRequant(u8),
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
            WeightsError::LayerShape(l) => {
                write!(f, "layer {l} does not have the architecture's shape")
            }
            WeightsError::LayerLength(l) => write!(f, "layer {l} has a slice of the wrong length"),
            WeightsError::BadRequant(l) => write!(
                f,
                "layer {l} has an out-of-range requantisation multiplier or shift"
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
}
