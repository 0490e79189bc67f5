//! `objsearch export`: re-quantise a float network of the weights store into
//! the int8 file next to it, with the calibration `train` ends with.

use super::common::{episode_config, load_world, Common, VariantArg, CALIBRATION_EPISODES};
use objsearch_sim::store::{WeightsStore, DEFAULT_DIR};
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
    /// Greedy episodes whose decision states calibrate the activation scales.
    #[arg(long, default_value_t = CALIBRATION_EPISODES)]
    calibration_episodes: usize,
    #[arg(long, default_value = DEFAULT_DIR)]
    weights: PathBuf,
    #[command(flatten)]
    common: Common,
}

pub fn run(a: ExportArgs) -> anyhow::Result<()> {
    let base = episode_config(&a.common.calibration)?;
    let w = load_world(&a.world, a.common.object_seed)?;
    let v = a.variant.core();
    let store = WeightsStore::new(a.weights);
    let net = store.load_float(&w.name, v)?;
    let bin = store.export(&w, v, &net, a.calibration_episodes, a.seed, &base)?;
    println!(
        "wrote {} ({} bytes, {} calibration states)",
        bin.path.display(),
        bin.bytes,
        bin.calibration_states
    );
    Ok(())
}
