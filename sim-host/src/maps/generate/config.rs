//! The generator's parameters and errors.

use crate::io::files::FileError;
use crate::io::png::PngError;
use crate::maps::error::MapError;

/// Smallest room side, cells (1.2 m at 0.30 m).
pub const MIN_ROOM: usize = 4;
/// Attempts per seed before giving up (a plan is redrawn when its objects
/// do not fit).
pub const ATTEMPTS: u64 = 16;

/// Generator parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GenConfig {
    /// Smallest side, cells. Default 15.
    pub min_side: usize,
    /// Largest side, cells. Default 128.
    pub max_side: usize,
    /// Cell size, metres. Default 0.30 (the paper's grid).
    pub resolution: f64,
}

impl Default for GenConfig {
    fn default() -> Self {
        Self {
            min_side: 15,
            max_side: 128,
            resolution: 0.30,
        }
    }
}

/// Why a plan could not be made or written.
#[derive(Debug, thiserror::Error)]
pub enum GenError {
    /// The configuration is impossible.
    #[error("generator: {0}")]
    Config(String),
    /// No attempt placed every target.
    #[error("seed {seed}: no plan of {ATTEMPTS} attempts could place every target")]
    Attempts {
        /// The seed.
        seed: u64,
    },
    /// The plan did not load as a map.
    #[error(transparent)]
    Map(#[from] MapError),
    /// Writing failed.
    #[error(transparent)]
    File(#[from] FileError),
    /// The preview could not be written.
    #[error(transparent)]
    Png(#[from] PngError),
}
