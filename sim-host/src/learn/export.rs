//! Export into a weights store: calibrate a float network, quantise it to
//! int8 ([`crate::learn::quant`]) and write `<dir>/<name>.bin`. An extension
//! trait of [`WeightsStore`], which lives in the `net` layer and knows
//! nothing of calibration episodes.

use crate::episode::EpisodeConfig;
use crate::learn::quant::{calibrate_and_quantize, QuantError, EXPORT_SEED};
use crate::net::qnet::FloatNet;
use crate::net::store::{StoreError, WeightsStore};
use crate::world::World;
use objsearch_core::nn::Variant;
use std::path::PathBuf;

/// What [`Export::export`] wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Exported {
    /// The int8 file.
    pub path: PathBuf,
    /// Its size in bytes.
    pub bytes: usize,
    /// Decision states the activation scales were calibrated on.
    pub calibration_states: usize,
}

/// Quantise-and-write into a store.
pub trait Export {
    /// Calibrate `net` on `episodes` greedy episodes of `world`'s training
    /// targets (seeds derived from `training_seed`) and quantise: the int8
    /// file's bytes and the calibration states, for a caller that writes
    /// them itself (through its claimed outputs, `crate::io::output`).
    fn quantized(
        &self,
        world: &World,
        variant: Variant,
        net: &FloatNet,
        episodes: usize,
        training_seed: u64,
        base: &EpisodeConfig,
    ) -> Result<(Vec<u8>, usize), QuantError>;

    /// Calibrate `net` on `episodes` greedy episodes of `world`'s training
    /// targets (seeds derived from `training_seed`), quantise, and write
    /// `<dir>/<name>.bin`.
    fn export(
        &self,
        world: &World,
        variant: Variant,
        net: &FloatNet,
        episodes: usize,
        training_seed: u64,
        base: &EpisodeConfig,
    ) -> Result<Exported, QuantError>;
}

impl Export for WeightsStore {
    fn quantized(
        &self,
        world: &World,
        variant: Variant,
        net: &FloatNet,
        episodes: usize,
        training_seed: u64,
        base: &EpisodeConfig,
    ) -> Result<(Vec<u8>, usize), QuantError> {
        if net.channels != variant.channels() {
            return Err(StoreError::Variant {
                path: self.float_path(world, variant),
                found: net.channels,
                variant,
            }
            .into());
        }
        calibrate_and_quantize(world, net, episodes, training_seed ^ EXPORT_SEED, base)
    }

    fn export(
        &self,
        world: &World,
        variant: Variant,
        net: &FloatNet,
        episodes: usize,
        training_seed: u64,
        base: &EpisodeConfig,
    ) -> Result<Exported, QuantError> {
        let (bytes, calibration_states) =
            self.quantized(world, variant, net, episodes, training_seed, base)?;
        let path = self.write_int8(world, variant, &bytes)?;
        Ok(Exported {
            path,
            bytes: bytes.len(),
            calibration_states,
        })
    }
}
