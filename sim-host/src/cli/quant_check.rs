//! `objsearch quant-check`: the float and int8 networks compared on sampled
//! decision states and in the eval protocol; a table on stdout and a JSON
//! report.

use super::common::{
    episode_config, load_worlds, progress_bar, Common, Force, VariantArg, WeightsArg,
};
use crate::eval::setup::MAX_EPISODES;
use crate::io::files;
use crate::learn::quant::quant_check;
use anyhow::bail;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct QuantCheckArgs {
    /// Worlds (default: office and apartment).
    #[arg(long = "world")]
    worlds: Vec<String>,
    /// Network variant.
    #[arg(long, value_enum, default_value_t = VariantArg::Paper4)]
    variant: VariantArg,
    /// Episodes per world for sampling states (1 to 2000; 380: the office has 388 start cells
    /// out of the target's view).
    #[arg(long, default_value_t = 380)]
    sample_episodes: usize,
    /// Eval episodes per world for the SR comparison (1 to 100000).
    #[arg(long, default_value_t = 100)]
    episodes: usize,
    #[arg(long, default_value_t = 2024)]
    seed: u64,
    #[command(flatten)]
    weights: WeightsArg,
    #[arg(long, default_value = "out/quant-check.json")]
    out: PathBuf,
    #[command(flatten)]
    force: Force,
    #[command(flatten)]
    common: Common,
}

/// Most episodes whose decision states are sampled (each state's input
/// tensor is kept until the comparison).
pub const MAX_SAMPLE_EPISODES: usize = 2_000;

pub fn run(a: QuantCheckArgs) -> anyhow::Result<()> {
    if !(1..=MAX_SAMPLE_EPISODES).contains(&a.sample_episodes) {
        bail!(
            "--sample-episodes {}: must be 1 to {MAX_SAMPLE_EPISODES} (every sampled state is kept)",
            a.sample_episodes
        );
    }
    if !(1..=MAX_EPISODES).contains(&a.episodes) {
        bail!("--episodes {}: must be 1 to {MAX_EPISODES}", a.episodes);
    }
    let mut outputs = a.force.outputs();
    let out = outputs.file("--out", &a.out, 1 << 16)?;
    let base = episode_config(&a.common)?;
    let v = a.variant.core();
    let ws = load_worlds(&a.worlds, &a.common)?;
    let bar = progress_bar(
        (ws.len() * 2 * a.episodes) as u64,
        "{elapsed_precise} [{bar:40}] {pos}/{len} eval episodes (float, int8), ETA {eta}",
    )?;
    let report = quant_check(
        &ws,
        v,
        a.variant == VariantArg::General,
        &a.weights.store().dir,
        a.sample_episodes,
        a.episodes,
        a.seed,
        &base,
        &|| bar.inc(1),
    )?;
    bar.finish_and_clear();
    println!("{}", report.table());
    out.write(files::to_json_pretty(&a.out, &report)?.as_bytes())?;
    eprintln!("wrote {}", a.out.display());
    Ok(())
}
