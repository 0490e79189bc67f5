//! The weights store: a directory of trained BBDPS networks, two files per
//! world and variant, named by the one rule [`WeightsName`] (shared with the
//! firmware's build script and `scripts/train-all.sh`):
//!
//! - `<dir>/<name>.bin`: the int8 network in the weights-file format the
//!   firmware embeds (what `bbdps` and `bbdps-geodesic5` run);
//! - `<dir>/<name>.float.json`: the float reference it was quantised from
//!   (what the `-float` methods run, and what `objsearch export` re-quantises).
//!
//! `<name>` is the world's weights name (`World::weights_name`: `office`,
//! or `map-<stem>` for a ROS map) for the paper's 4-channel network and
//! `<world>-<variant>` otherwise (`office-geodesic5`). Loading checks that a
//! file holds the variant its name says and that it was trained for the
//! world and map at hand (the world name and map digest the file records,
//! `objsearch_core::nn::format::TrainedFor`), so a renamed or copied file,
//! or a map edited since training, is refused with words, never run. Quantise-and-write is
//! `WeightsStore::export`, implemented in `quant.rs` beside the
//! quantiser (the store itself only names, reads and writes files).
//!
//! **The built-in store.** The committed `weights/` are compiled into the
//! library ([`EMBEDDED`]): [`WeightsStore::embedded`] (its directory is the
//! name [`EMBEDDED_DIR`]) reads them from memory, so the CLI and the Python
//! package run the same networks from any working directory. It is
//! read-only; any other directory is a store on disk.

use crate::io::files::{self, FileError};
use crate::net::qnet::{int8_from_bytes, FloatNet, HostNet, OwnedInt8};
use crate::world::World;
use objsearch_core::nn::format::{Mismatch, TrainedFor, WeightsError};
use objsearch_core::nn::{Int8Net, Variant, WeightsName};
use std::borrow::Cow;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Extension of int8 files.
pub const INT8_EXT: &str = "bin";
/// Extension of float reference files.
pub const FLOAT_EXT: &str = "float.json";

/// The general network's weights name (`TrainedFor::world`, recorded with
/// no map digest): trained on generated floor plans, meant for any map;
/// files `<dir>/general[-<variant>].bin` and `.float.json`.
pub const GENERAL: &str = "general";

/// What a general network records as trained for.
pub const GENERAL_TRAINED_FOR: TrainedFor<'static> = TrainedFor {
    world: GENERAL,
    map_digest: None,
};

/// The committed store directory in the repository (what [`EMBEDDED`]
/// holds, and where `objsearch train --out weights --force` would write).
pub const DEFAULT_DIR: &str = "weights";

/// The name of the built-in store's directory: no folder on disk, the
/// committed `weights/` compiled in ([`EMBEDDED`]). Its files display as
/// `<built-in>/weights/office.bin`.
pub const EMBEDDED_DIR: &str = "<built-in>/weights";

/// Variable naming a weights directory on disk to use instead of the
/// built-in store (the CLI's `--weights` overrides it).
pub const WEIGHTS_VAR: &str = "OBJSEARCH_WEIGHTS";

macro_rules! committed {
    ($name:literal) => {
        (
            $name,
            include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/../weights/", $name)).as_slice(),
        )
    };
}

/// The committed weights, compiled in: (file name in `weights/`, bytes).
pub const EMBEDDED: [(&str, &[u8]); 10] = [
    committed!("office.bin"),
    committed!("office.float.json"),
    committed!("apartment.bin"),
    committed!("apartment.float.json"),
    committed!("office-geodesic5.bin"),
    committed!("office-geodesic5.float.json"),
    committed!("apartment-geodesic5.bin"),
    committed!("apartment-geodesic5.float.json"),
    committed!("general.bin"),
    committed!("general.float.json"),
];

/// Why a weights file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// The file could not be read, parsed or written.
    #[error(transparent)]
    File(#[from] FileError),
    /// The int8 file's bytes were refused by the core's parser.
    #[error("{}: refused: {error}", path.display())]
    Refused {
        /// The file.
        path: PathBuf,
        /// The parser's reason.
        error: WeightsError,
    },
    /// The float file parsed but does not have the architecture's shapes.
    #[error("{}: {reason}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong (layer, size).
        reason: String,
    },
    /// The file holds another variant than its name says.
    #[error(
        "{}: field `channels`: {found} input channels, but {} needs {}",
        path.display(), variant.name(), variant.channels()
    )]
    Variant {
        /// The file.
        path: PathBuf,
        /// Input channels in the file.
        found: usize,
        /// The variant asked for.
        variant: Variant,
    },
    /// The file was trained for another world or map.
    #[error("{}: {}", path.display(), mismatch_words(*.mismatch, trained, world))]
    Mismatch {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        mismatch: Mismatch,
        /// The world name the file records.
        trained: String,
        /// The world it was asked to run on.
        world: String,
    },
    /// A write to the built-in store, which is read-only.
    #[error(
        "{}: the built-in weights are read-only; write to a folder on disk (--out DIR)",
        path.display()
    )]
    ReadOnly {
        /// The file.
        path: PathBuf,
    },
    /// A float file that records no world (written before the weights
    /// format recorded one).
    #[error(
        "{}: field `trained_for` missing: the file does not say which world it was trained \
         for; re-train, or add it with the world's name and map digest (`objsearch weights`)",
        path.display()
    )]
    Untagged {
        /// The file.
        path: PathBuf,
    },
}

fn mismatch_words(m: Mismatch, trained: &str, world: &str) -> String {
    match m {
        Mismatch::World => {
            format!("field `trained_for.world`: trained for {trained:?}, not for {world:?}")
        }
        Mismatch::MapDigest { .. } => format!("field `trained_for.map_digest`: {m}"),
    }
}

/// A directory of weights files (see the module docs for the layout).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct WeightsStore {
    /// The directory.
    pub dir: PathBuf,
}

impl Default for WeightsStore {
    /// The built-in store.
    fn default() -> Self {
        Self::embedded()
    }
}

impl WeightsStore {
    /// The store in `dir` ([`EMBEDDED_DIR`] names the built-in one).
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into() }
    }

    /// The built-in store: the committed `weights/`, compiled in.
    pub fn embedded() -> Self {
        Self::new(EMBEDDED_DIR)
    }

    /// `dir` if given, else `$OBJSEARCH_WEIGHTS` if set and not empty, else
    /// the built-in store.
    pub fn from_option(dir: Option<&Path>) -> Self {
        match dir {
            Some(d) => Self::new(d),
            None => match std::env::var_os(WEIGHTS_VAR).filter(|v| !v.is_empty()) {
                Some(d) => Self::new(PathBuf::from(d)),
                None => Self::embedded(),
            },
        }
    }

    /// Whether this is the built-in store.
    pub fn is_embedded(&self) -> bool {
        self.dir == Path::new(EMBEDDED_DIR)
    }

    /// The built-in bytes of `path` (a file of the built-in store).
    fn embedded_bytes(&self, path: &Path) -> Option<&'static [u8]> {
        if !self.is_embedded() || path.parent() != Some(self.dir.as_path()) {
            return None;
        }
        let name = path.file_name()?.to_str()?;
        EMBEDDED.iter().find(|(n, _)| *n == name).map(|(_, b)| *b)
    }

    /// Whether the store holds `path` (one of its paths, e.g. from
    /// [`Self::int8_path`]).
    pub fn exists(&self, path: &Path) -> bool {
        if self.is_embedded() {
            self.embedded_bytes(path).is_some()
        } else {
            files::present(path)
        }
    }

    /// The bytes of `path`: built in, or read from disk.
    pub fn read(&self, path: &Path) -> Result<Cow<'static, [u8]>, FileError> {
        if self.is_embedded() {
            return self
                .embedded_bytes(path)
                .map(Cow::Borrowed)
                .ok_or_else(|| FileError::io(path, std::io::ErrorKind::NotFound.into()));
        }
        Ok(Cow::Owned(files::read(path)?))
    }

    fn writable(&self, path: &Path) -> Result<(), StoreError> {
        if self.is_embedded() {
            return Err(StoreError::ReadOnly {
                path: path.to_path_buf(),
            });
        }
        Ok(())
    }

    /// The file stem for weights name `world` and `variant` ([`WeightsName`]).
    pub fn stem(world: &str, variant: Variant) -> String {
        WeightsName { world, variant }.to_string()
    }

    fn path(&self, world: &World, variant: Variant, ext: &str) -> PathBuf {
        self.dir.join(format!(
            "{}.{ext}",
            Self::stem(&world.weights_name, variant)
        ))
    }

    /// `<dir>/<name>.bin`.
    pub fn int8_path(&self, world: &World, variant: Variant) -> PathBuf {
        self.path(world, variant, INT8_EXT)
    }

    /// `<dir>/<name>.float.json`.
    pub fn float_path(&self, world: &World, variant: Variant) -> PathBuf {
        self.path(world, variant, FLOAT_EXT)
    }

    /// Whether the int8 file exists.
    pub fn has_int8(&self, world: &World, variant: Variant) -> bool {
        self.exists(&self.int8_path(world, variant))
    }

    /// Read and check the int8 network for `world` as the host runs it:
    /// built-in bytes are borrowed, bytes from disk are owned by the network
    /// (freed with it).
    pub fn int8_net(&self, world: &World, variant: Variant) -> Result<HostNet, StoreError> {
        self.read_int8(&self.int8_path(world, variant), variant, |p, t| {
            check_fit(p, t, world)
        })
    }

    /// Read and check the int8 network for `world` as a `'static` borrow:
    /// built-in bytes as they are, bytes from disk kept for the process (one
    /// copy per distinct file content, [`int8_from_bytes`]). Prefer
    /// [`Self::int8_net`].
    pub fn load_int8(
        &self,
        world: &World,
        variant: Variant,
    ) -> Result<Int8Net<'static>, StoreError> {
        static_int8(
            self.int8_net(world, variant)?,
            &self.int8_path(world, variant),
        )
    }

    /// Read and check the float reference network for `world`.
    pub fn load_float(&self, world: &World, variant: Variant) -> Result<FloatNet, StoreError> {
        self.read_float(&self.float_path(world, variant), variant, |p, t| {
            check_fit(p, t, world)
        })
    }

    /// Write int8 bytes to `<dir>/<name>.bin` (creating the directory);
    /// returns the path. The bytes must parse and fit `world`.
    pub fn write_int8(
        &self,
        world: &World,
        variant: Variant,
        bytes: &[u8],
    ) -> Result<PathBuf, StoreError> {
        let path = self.int8_path(world, variant);
        self.writable(&path)?;
        let net = Int8Net::from_bytes(bytes).map_err(|error| StoreError::Refused {
            path: path.clone(),
            error,
        })?;
        check_variant(&path, net.variant().channels(), variant)?;
        check_fit(&path, net.trained_for(), world)?;
        files::create_dir_all(&self.dir)?;
        files::write_atomic(&path, bytes)?;
        Ok(path)
    }

    /// Write the float network to `<dir>/<name>.float.json` (creating the
    /// directory); returns the path. A network that records no world is
    /// recorded as trained on `world` (its weights name and map digest); one
    /// that records another world is refused.
    pub fn write_float(
        &self,
        world: &World,
        variant: Variant,
        net: &FloatNet,
    ) -> Result<PathBuf, StoreError> {
        let path = self.float_path(world, variant);
        self.writable(&path)?;
        check_variant(&path, net.channels, variant)?;
        let mut net = net.clone();
        let t = net
            .trained_for
            .get_or_insert_with(|| world.trained_for().into());
        check_fit(&path, t.as_core(), world)?;
        files::create_dir_all(&self.dir)?;
        files::write_atomic(&path, files::to_json(&path, &net)?)?;
        Ok(path)
    }
}

impl WeightsStore {
    /// `<dir>/general[-<variant>].bin`.
    pub fn general_int8_path(&self, variant: Variant) -> PathBuf {
        self.dir
            .join(format!("{}.{INT8_EXT}", Self::stem(GENERAL, variant)))
    }

    /// `<dir>/general[-<variant>].float.json`.
    pub fn general_float_path(&self, variant: Variant) -> PathBuf {
        self.dir
            .join(format!("{}.{FLOAT_EXT}", Self::stem(GENERAL, variant)))
    }

    /// Read and check the general int8 network (it must record
    /// [`GENERAL_TRAINED_FOR`]) as the host runs it (see [`Self::int8_net`]).
    pub fn general_int8_net(&self, variant: Variant) -> Result<HostNet, StoreError> {
        self.read_int8(&self.general_int8_path(variant), variant, check_general)
    }

    /// The general int8 network as a `'static` borrow (see
    /// [`Self::load_int8`]).
    pub fn load_general_int8(&self, variant: Variant) -> Result<Int8Net<'static>, StoreError> {
        static_int8(
            self.general_int8_net(variant)?,
            &self.general_int8_path(variant),
        )
    }

    /// Read and check the general float network.
    pub fn load_general_float(&self, variant: Variant) -> Result<FloatNet, StoreError> {
        self.read_float(&self.general_float_path(variant), variant, check_general)
    }

    /// Write the general network: int8 `bytes` and the float reference
    /// (both must record [`GENERAL_TRAINED_FOR`]); returns both paths.
    pub fn write_general(
        &self,
        variant: Variant,
        net: &FloatNet,
        bytes: &[u8],
    ) -> Result<(PathBuf, PathBuf), StoreError> {
        let bin = self.general_int8_path(variant);
        self.writable(&bin)?;
        let parsed = Int8Net::from_bytes(bytes).map_err(|error| StoreError::Refused {
            path: bin.clone(),
            error,
        })?;
        check_variant(&bin, parsed.variant().channels(), variant)?;
        check_general(&bin, parsed.trained_for())?;
        let fl = self.general_float_path(variant);
        check_variant(&fl, net.channels, variant)?;
        let Some(t) = &net.trained_for else {
            return Err(StoreError::Untagged { path: fl });
        };
        check_general(&fl, t.as_core())?;
        files::create_dir_all(&self.dir)?;
        files::write_atomic(&bin, bytes)?;
        files::write_atomic(&fl, files::to_json(&fl, net)?)?;
        Ok((bin, fl))
    }
}

impl WeightsStore {
    /// Read an int8 file, check its variant, then what it was trained for
    /// with `fit` (a world's name and digest, or the general network).
    fn read_int8(
        &self,
        path: &Path,
        variant: Variant,
        fit: impl Fn(&Path, TrainedFor<'_>) -> Result<(), StoreError>,
    ) -> Result<HostNet, StoreError> {
        let refused = |error| StoreError::Refused {
            path: path.to_path_buf(),
            error,
        };
        let net = match self.read(path)? {
            Cow::Borrowed(b) => HostNet::Int8(Arc::new(Int8Net::from_bytes(b).map_err(refused)?)),
            Cow::Owned(v) => HostNet::Int8Owned(Arc::new(OwnedInt8::new(v).map_err(refused)?)),
        };
        let (channels, trained_for) = match &net {
            HostNet::Int8(n) => (n.variant().channels(), n.trained_for()),
            HostNet::Int8Owned(n) => (n.net().variant().channels(), n.net().trained_for()),
            _ => unreachable!("an int8 network"),
        };
        check_variant(path, channels, variant)?;
        fit(path, trained_for)?;
        Ok(net)
    }

    /// Read a float reference file, check its shapes, variant and
    /// magnitudes, then what it was trained for with `fit`.
    fn read_float(
        &self,
        path: &Path,
        variant: Variant,
        fit: impl Fn(&Path, TrainedFor<'_>) -> Result<(), StoreError>,
    ) -> Result<FloatNet, StoreError> {
        let net: FloatNet = if self.is_embedded() {
            files::parse_json(path, &self.read(path)?)?
        } else {
            files::read_json(path)?
        };
        net.check().map_err(|e| StoreError::Invalid {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        check_variant(path, net.channels, variant)?;
        check_magnitude(path, &net)?;
        let Some(t) = &net.trained_for else {
            return Err(StoreError::Untagged {
                path: path.to_path_buf(),
            });
        };
        fit(path, t.as_core())?;
        Ok(net)
    }
}

/// A checked int8 network as a `'static` borrow: built-in bytes as they are,
/// owned ones kept for the process by [`int8_from_bytes`].
fn static_int8(net: HostNet, path: &Path) -> Result<Int8Net<'static>, StoreError> {
    match net {
        HostNet::Int8(n) => Ok(*n),
        HostNet::Int8Owned(n) => {
            int8_from_bytes(n.bytes().to_vec()).map_err(|error| StoreError::Refused {
                path: path.to_path_buf(),
                error,
            })
        }
        _ => unreachable!("an int8 network"),
    }
}

/// A general network records [`GENERAL`] and no map digest.
fn check_general(path: &Path, t: TrainedFor<'_>) -> Result<(), StoreError> {
    if t.world == GENERAL && t.map_digest.is_none() {
        return Ok(());
    }
    Err(StoreError::Invalid {
        path: path.to_path_buf(),
        reason: format!(
            "field `trained_for`: trained for {:?} (map digest {:?}), not the general network ({GENERAL:?}, no digest)",
            t.world, t.map_digest
        ),
    })
}

fn check_fit(path: &Path, t: TrainedFor<'_>, world: &World) -> Result<(), StoreError> {
    t.check(&world.weights_name, world.grid.digest())
        .map_err(|mismatch| StoreError::Mismatch {
            path: path.to_path_buf(),
            mismatch,
            trained: t.world.to_string(),
            world: world.weights_name.clone(),
        })
}

/// Largest |weight| or |bias| a float network may hold: trained networks stay
/// within a few units; values far beyond (weights scaled by 1e30, say) would
/// saturate every int8 scale and are refused as corrupt.
pub const MAX_FLOAT_WEIGHT: f32 = 1000.0;

fn check_magnitude(path: &Path, net: &FloatNet) -> Result<(), StoreError> {
    for (layer, (w, b)) in net.w.iter().zip(&net.b).enumerate() {
        for (array, xs) in [("w", w), ("b", b)] {
            if let Some((i, x)) = xs
                .iter()
                .enumerate()
                .find(|(_, x)| x.abs() > MAX_FLOAT_WEIGHT)
            {
                return Err(StoreError::Invalid {
                    path: path.to_path_buf(),
                    reason: format!(
                        "layer {layer} field `{array}` [{i}]: {x:e} is beyond ±{MAX_FLOAT_WEIGHT}"
                    ),
                });
            }
        }
    }
    Ok(())
}

fn check_variant(path: &Path, found: usize, variant: Variant) -> Result<(), StoreError> {
    if found == variant.channels() {
        Ok(())
    } else {
        Err(StoreError::Variant {
            path: path.to_path_buf(),
            found,
            variant,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::quant::quantize;
    use crate::world::{apartment, office};

    fn temp_store(tag: &str) -> WeightsStore {
        WeightsStore::new(
            std::env::temp_dir().join(format!("objsearch-store-{tag}-{}", std::process::id())),
        )
    }

    fn int8_bytes(net: &FloatNet, world: &World) -> Vec<u8> {
        quantize(
            net,
            &crate::net::qnet::ActivationMax::uniform(net.channels, 1.0),
            world.trained_for(),
        )
        .unwrap()
    }

    #[test]
    fn the_general_network_round_trips_and_a_per_world_one_is_refused_as_it() {
        let store = temp_store("general");
        let mut net = FloatNet::new(Variant::Paper, 3);
        net.trained_for = Some(GENERAL_TRAINED_FOR.into());
        let ranges = crate::net::qnet::ActivationMax::uniform(net.channels, 1.0);
        let bytes = quantize(&net, &ranges, GENERAL_TRAINED_FOR).unwrap();
        let (bin, fl) = store.write_general(Variant::Paper, &net, &bytes).unwrap();
        assert!(bin.ends_with("general.bin") && fl.ends_with("general.float.json"));
        assert_eq!(
            store
                .load_general_int8(Variant::Paper)
                .unwrap()
                .trained_for(),
            GENERAL_TRAINED_FOR
        );
        assert_eq!(store.load_general_float(Variant::Paper).unwrap(), net);
        // The office's network is not the general one, under either name.
        let o = office();
        let office_bytes = int8_bytes(&net, &o);
        let e = store
            .write_general(Variant::Paper, &net, &office_bytes)
            .unwrap_err();
        assert!(e.to_string().contains("field `trained_for`"), "{e}");
        std::fs::write(store.general_int8_path(Variant::Paper), &office_bytes).unwrap();
        let e = store.load_general_int8(Variant::Paper).unwrap_err();
        assert!(e.to_string().contains("not the general network"), "{e}");
        let _ = std::fs::remove_dir_all(&store.dir);
    }

    #[test]
    fn the_built_in_store_is_the_committed_weights_and_read_only() {
        let s = WeightsStore::embedded();
        assert_eq!(WeightsStore::default(), s);
        let disk = WeightsStore::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../weights"));
        for (name, bytes) in EMBEDDED {
            let on_disk = std::fs::read(disk.dir.join(name)).unwrap();
            assert_eq!(on_disk, bytes, "{name}");
            assert!(s.exists(&s.dir.join(name)), "{name}");
        }
        assert!(!s.exists(&s.dir.join("nowhere.bin")));
        assert!(!s.exists(Path::new("weights/office.bin")));
        for w in [office(), apartment()] {
            for v in [Variant::Paper, Variant::Geodesic] {
                let (a, b) = (s.int8_net(&w, v).unwrap(), disk.int8_net(&w, v).unwrap());
                // Built-in bytes are borrowed, bytes from disk owned.
                assert!(matches!(a, HostNet::Int8(_)) && matches!(b, HostNet::Int8Owned(_)));
                assert_eq!(
                    s.load_float(&w, v).unwrap(),
                    disk.load_float(&w, v).unwrap()
                );
                assert_eq!(
                    s.load_int8(&w, v).unwrap().crc(),
                    disk.load_int8(&w, v).unwrap().crc()
                );
            }
        }
        assert!(s.load_general_int8(Variant::Paper).is_ok());
        let net = s.load_float(&office(), Variant::Paper).unwrap();
        let e = s.write_float(&office(), Variant::Paper, &net).unwrap_err();
        assert!(matches!(e, StoreError::ReadOnly { .. }), "{e}");
        assert!(
            e.to_string()
                .contains("<built-in>/weights/office.float.json"),
            "{e}"
        );
        let e = s.load_int8(&office(), Variant::Paper);
        assert!(e.is_ok());
    }

    #[test]
    fn names_follow_the_core_rule() {
        let s = WeightsStore::new("w");
        assert_eq!(
            s.int8_path(&office(), Variant::Paper),
            Path::new("w/office.bin")
        );
        assert_eq!(
            s.float_path(&apartment(), Variant::Geodesic),
            Path::new("w/apartment-geodesic5.float.json")
        );
    }

    #[test]
    fn float_round_trip_and_variant_check() {
        let s = temp_store("float");
        let w = office();
        let net = FloatNet::new(Variant::Paper, 3);
        let p = s.write_float(&w, Variant::Paper, &net).unwrap();
        assert_eq!(p, s.float_path(&w, Variant::Paper));
        let back = s.load_float(&w, Variant::Paper).unwrap();
        assert_eq!(back.w, net.w);
        assert_eq!(back.trained_for, Some(w.trained_for().into()));
        // A 4-channel net is refused under a geodesic5 name, on write and on read.
        let e = s.write_float(&w, Variant::Geodesic, &net).unwrap_err();
        assert!(matches!(e, StoreError::Variant { found: 4, .. }), "{e}");
        std::fs::copy(&p, s.float_path(&w, Variant::Geodesic)).unwrap();
        let e = s.load_float(&w, Variant::Geodesic).unwrap_err();
        assert!(e.to_string().contains("field `channels`"), "{e}");
        // A float file that records no world is refused by name.
        std::fs::write(&p, serde_json::to_string(&net).unwrap()).unwrap();
        let e = s.load_float(&w, Variant::Paper).unwrap_err();
        assert!(matches!(e, StoreError::Untagged { .. }), "{e}");
        std::fs::remove_dir_all(&s.dir).ok();
    }

    #[test]
    fn another_worlds_or_maps_network_is_refused() {
        let s = temp_store("mismatch");
        let (off, apt) = (office(), apartment());
        let net = FloatNet::new(Variant::Paper, 4);
        // The apartment's files copied over the office's.
        s.write_float(&apt, Variant::Paper, &net).unwrap();
        s.write_int8(&apt, Variant::Paper, &int8_bytes(&net, &apt))
            .unwrap();
        for ext in [INT8_EXT, FLOAT_EXT] {
            std::fs::copy(
                s.path(&apt, Variant::Paper, ext),
                s.path(&off, Variant::Paper, ext),
            )
            .unwrap();
        }
        let e = s.load_int8(&off, Variant::Paper).unwrap_err();
        assert!(
            e.to_string().contains(
                "field `trained_for.world`: trained for \"apartment\", not for \"office\""
            ),
            "{e}"
        );
        let e = s.load_float(&off, Variant::Paper).unwrap_err();
        assert!(
            matches!(
                e,
                StoreError::Mismatch {
                    mismatch: Mismatch::World,
                    ..
                }
            ),
            "{e}"
        );
        // Writing refuses too: no file lands under a name it does not fit.
        let e = s
            .write_int8(&off, Variant::Paper, &int8_bytes(&net, &apt))
            .unwrap_err();
        assert!(matches!(e, StoreError::Mismatch { .. }), "{e}");
        // Same name, edited map: the digest differs.
        let mut edited = apt.clone();
        let free = (0..edited.grid.len())
            .find(|&i| edited.grid.is_free(i))
            .unwrap();
        edited
            .grid
            .set_index(free, objsearch_core::CellState::Occupied);
        let e = s.load_int8(&edited, Variant::Paper).unwrap_err();
        assert!(
            e.to_string().contains("field `trained_for.map_digest`"),
            "{e}"
        );
        assert!(s.load_int8(&apt, Variant::Paper).is_ok());
        std::fs::remove_dir_all(&s.dir).ok();
    }

    #[test]
    fn missing_and_corrupt_files_name_the_file() {
        let s = temp_store("bad");
        let w = office();
        let e = s.load_int8(&w, Variant::Paper).unwrap_err();
        let bin = s.int8_path(&w, Variant::Paper);
        assert!(
            e.to_string().starts_with(&format!("{}: ", bin.display())),
            "{e}"
        );
        let e = s
            .write_int8(&w, Variant::Paper, b"not weights at all")
            .unwrap_err();
        assert!(matches!(e, StoreError::Refused { .. }), "{e}");
        assert!(!bin.exists());
        std::fs::create_dir_all(&s.dir).unwrap();
        std::fs::write(&bin, b"not weights at all").unwrap();
        let e = s.load_int8(&w, Variant::Paper).unwrap_err();
        assert!(matches!(e, StoreError::Refused { .. }), "{e}");
        assert!(e.to_string().contains("refused"), "{e}");
        std::fs::remove_dir_all(&s.dir).ok();
    }
}
