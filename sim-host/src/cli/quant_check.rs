//! `objsearch quant-check`: the float and int8 networks compared on sampled
//! decision states and in the eval protocol; a table on stdout and a JSON
//! report.

use super::common::{episode_config, load_worlds, progress_bar, Common, VariantArg, WeightsArg};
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
    /// Episodes per world for sampling states (380: the office has 388 start cells
    /// out of the target's view).
    #[arg(long, default_value_t = 380)]
    sample_episodes: usize,
    /// Eval episodes per world for the SR comparison.
    #[arg(long, default_value_t = 100)]
    episodes: usize,
    #[arg(long, default_value_t = 2024)]
    seed: u64,
    #[command(flatten)]
    weights: WeightsArg,
    #[arg(long, default_value = "out/quant-check.json")]
    out: PathBuf,
    #[command(flatten)]
    common: Common,
}

pub fn run(a: QuantCheckArgs) -> anyhow::Result<()> {
    if a.sample_episodes == 0 {
        bail!("--sample-episodes 0: must be at least 1 (no states, nothing to compare)");
    }
    if a.episodes == 0 {
        bail!("--episodes 0: must be at least 1 (no eval episodes, no SR to compare)");
    }
    files::check_writable_file(&a.out)?;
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
    files::create_parent(&a.out)?;
    files::write_atomic(&a.out, files::to_json_pretty(&a.out, &report)?)?;
    eprintln!("wrote {}", a.out.display());
    Ok(())
}
