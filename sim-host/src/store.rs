//! The weights store: a directory of trained BBDPS networks, two files per
//! world and variant, named by the one rule [`WeightsName`] (shared with the
//! firmware's build script and `scripts/train-all.sh`):
//!
//! - `<dir>/<name>.bin`: the int8 network in the weights-file format the
//!   firmware embeds (what `bbdps` and `bbdps-geodesic5` run);
//! - `<dir>/<name>.float.json`: the float reference it was quantised from
//!   (what the `-float` methods run, and what `objsearch export` re-quantises).
//!
//! `<name>` is the world for the paper's 4-channel network (`office`) and
//! `<world>-<variant>` otherwise (`office-geodesic5`). Loading checks that a
//! file holds the variant its name says. Quantise-and-write is
//! `WeightsStore::export`, implemented in `quant.rs` beside the
//! quantiser (the store itself only names, reads and writes files).

use crate::files::{self, FileError};
use crate::qnet::{int8_from_bytes, FloatNet};
use objsearch_core::nn::format::WeightsError;
use objsearch_core::nn::{Int8Net, Variant, WeightsName};
use std::path::{Path, PathBuf};

/// Extension of int8 files.
pub const INT8_EXT: &str = "bin";
/// Extension of float reference files.
pub const FLOAT_EXT: &str = "float.json";

/// The default store directory (the committed weights).
pub const DEFAULT_DIR: &str = "weights";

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
}

/// A directory of weights files (see the module docs for the layout).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct WeightsStore {
    /// The directory.
    pub dir: PathBuf,
}

impl Default for WeightsStore {
    fn default() -> Self {
        Self::new(DEFAULT_DIR)
    }
}

impl WeightsStore {
    /// The store in `dir`.
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into() }
    }

    /// The file stem for `world` and `variant` ([`WeightsName`]).
    pub fn stem(world: &str, variant: Variant) -> String {
        WeightsName { world, variant }.to_string()
    }

    fn path(&self, world: &str, variant: Variant, ext: &str) -> PathBuf {
        self.dir
            .join(format!("{}.{ext}", Self::stem(world, variant)))
    }

    /// `<dir>/<name>.bin`.
    pub fn int8_path(&self, world: &str, variant: Variant) -> PathBuf {
        self.path(world, variant, INT8_EXT)
    }

    /// `<dir>/<name>.float.json`.
    pub fn float_path(&self, world: &str, variant: Variant) -> PathBuf {
        self.path(world, variant, FLOAT_EXT)
    }

    /// Whether the int8 file exists.
    pub fn has_int8(&self, world: &str, variant: Variant) -> bool {
        self.int8_path(world, variant).exists()
    }

    /// Read and check the int8 network (the bytes live for the process, as
    /// [`int8_from_bytes`] explains).
    pub fn load_int8(&self, world: &str, variant: Variant) -> Result<Int8Net<'static>, StoreError> {
        let path = self.int8_path(world, variant);
        let bytes = files::read(&path)?;
        let net = int8_from_bytes(bytes).map_err(|error| StoreError::Refused {
            path: path.clone(),
            error,
        })?;
        check_variant(&path, net.variant().channels(), variant)?;
        Ok(net)
    }

    /// Read and check the float reference network.
    pub fn load_float(&self, world: &str, variant: Variant) -> Result<FloatNet, StoreError> {
        let path = self.float_path(world, variant);
        let net: FloatNet = files::read_json(&path)?;
        net.check().map_err(|e| StoreError::Invalid {
            path: path.clone(),
            reason: e.to_string(),
        })?;
        check_variant(&path, net.channels, variant)?;
        check_magnitude(&path, &net)?;
        Ok(net)
    }

    /// Write int8 bytes to `<dir>/<name>.bin` (creating the directory);
    /// returns the path.
    pub fn write_int8(
        &self,
        world: &str,
        variant: Variant,
        bytes: &[u8],
    ) -> Result<PathBuf, StoreError> {
        files::create_dir_all(&self.dir)?;
        let path = self.int8_path(world, variant);
        files::write_atomic(&path, bytes)?;
        Ok(path)
    }

    /// Write the float network to `<dir>/<name>.float.json` (creating the
    /// directory); returns the path.
    pub fn write_float(
        &self,
        world: &str,
        variant: Variant,
        net: &FloatNet,
    ) -> Result<PathBuf, StoreError> {
        check_variant(&self.float_path(world, variant), net.channels, variant)?;
        files::create_dir_all(&self.dir)?;
        let path = self.float_path(world, variant);
        files::write_atomic(&path, files::to_json(&path, net)?)?;
        Ok(path)
    }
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

    fn temp_store(tag: &str) -> WeightsStore {
        WeightsStore::new(
            std::env::temp_dir().join(format!("objsearch-store-{tag}-{}", std::process::id())),
        )
    }

    #[test]
    fn names_follow_the_core_rule() {
        let s = WeightsStore::new("w");
        assert_eq!(
            s.int8_path("office", Variant::Paper),
            Path::new("w/office.bin")
        );
        assert_eq!(
            s.float_path("apartment", Variant::Geodesic),
            Path::new("w/apartment-geodesic5.float.json")
        );
    }

    #[test]
    fn float_round_trip_and_variant_check() {
        let s = temp_store("float");
        let net = FloatNet::new(Variant::Paper, 3);
        let p = s.write_float("office", Variant::Paper, &net).unwrap();
        assert_eq!(p, s.float_path("office", Variant::Paper));
        assert_eq!(s.load_float("office", Variant::Paper).unwrap(), net);
        // A 4-channel net is refused under a geodesic5 name, on write and on read.
        let e = s
            .write_float("office", Variant::Geodesic, &net)
            .unwrap_err();
        assert!(matches!(e, StoreError::Variant { found: 4, .. }), "{e}");
        std::fs::copy(&p, s.float_path("office", Variant::Geodesic)).unwrap();
        let e = s.load_float("office", Variant::Geodesic).unwrap_err();
        assert!(e.to_string().contains("field `channels`"), "{e}");
        std::fs::remove_dir_all(&s.dir).ok();
    }

    #[test]
    fn missing_and_corrupt_files_name_the_file() {
        let s = temp_store("bad");
        let e = s.load_int8("office", Variant::Paper).unwrap_err();
        let bin = s.int8_path("office", Variant::Paper);
        assert!(
            e.to_string().starts_with(&format!("{}: ", bin.display())),
            "{e}"
        );
        s.write_int8("office", Variant::Paper, b"not weights at all")
            .unwrap();
        let e = s.load_int8("office", Variant::Paper).unwrap_err();
        assert!(matches!(e, StoreError::Refused { .. }), "{e}");
        assert!(e.to_string().contains("refused"), "{e}");
        std::fs::remove_dir_all(&s.dir).ok();
    }
}
