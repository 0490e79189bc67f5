//! `objsearch export`: re-quantise a float network of the weights store into
//! the int8 file next to it, with the calibration `train` ends with.

use super::common::{
    check_overwrite, episode_config, general_calibration_worlds, load_world, Common, VariantArg,
    WeightsArg, CALIBRATION_EPISODES, OUT_WEIGHTS,
};
use crate::learn::export::Export;
use crate::learn::quant::calibrate_general;
use crate::net::store::WeightsStore;
use anyhow::bail;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct ExportArgs {
    #[arg(long, default_value = "office")]
    world: String,
    #[arg(long, value_enum, default_value_t = VariantArg::Paper4)]
    variant: VariantArg,
    /// The training seed (the calibration episodes derive from it).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Greedy episodes whose decision states calibrate the activation scales
    /// (at least 1).
    #[arg(long, default_value_t = CALIBRATION_EPISODES)]
    calibration_episodes: usize,
    /// Where the float network is read from.
    #[command(flatten)]
    weights: WeightsArg,
    /// Where the int8 `.bin` is written: by default out/weights, never the
    /// committed weights/ unless named here (with --force if it exists).
    #[arg(long, default_value = OUT_WEIGHTS)]
    out: PathBuf,
    /// Overwrite an existing `.bin`.
    #[arg(long)]
    force: bool,
    /// Re-quantise the general network (`general.float.json`), calibrated on
    /// generated maps, instead of --world's.
    #[arg(long)]
    general: bool,
    /// With --general: the first training map's seed (calibration uses
    /// eight training maps from it).
    #[arg(long, default_value_t = 1000)]
    map_seed: u64,
    /// With --general: the training maps' largest side.
    #[arg(long, default_value_t = 64)]
    max_side: usize,
    #[command(flatten)]
    common: Common,
}

pub fn run(a: ExportArgs) -> anyhow::Result<()> {
    if a.calibration_episodes == 0 {
        bail!("--calibration-episodes 0: must be at least 1 (no states, no activation scales)");
    }
    let base = episode_config(&a.common)?;
    if a.general {
        let v = a.variant.core();
        let out = WeightsStore::new(&a.out);
        check_overwrite(
            &[out.general_int8_path(v), out.general_float_path(v)],
            a.force,
        )?;
        let net = a.weights.store().load_general_float(v)?;
        let maps = general_calibration_worlds(a.map_seed, a.max_side)?;
        let per_map = a.calibration_episodes.div_ceil(maps.len());
        let (bytes, states) = calibrate_general(&maps, &net, per_map, a.seed, &base)?;
        let (bin, _) = out.write_general(v, &net, &bytes)?;
        println!(
            "wrote {} ({} bytes, {states} calibration states)",
            bin.display(),
            bytes.len()
        );
        return Ok(());
    }
    let w = load_world(&a.world, &a.common.map_options())?;
    let v = a.variant.per_world("export")?;
    let out = WeightsStore::new(a.out);
    check_overwrite(&[out.int8_path(&w, v)], a.force)?;
    let net = a.weights.store().load_float(&w, v)?;
    let bin = out.export(&w, v, &net, a.calibration_episodes, a.seed, &base)?;
    println!(
        "wrote {} ({} bytes, {} calibration states)",
        bin.path.display(),
        bin.bytes,
        bin.calibration_states
    );
    Ok(())
}
