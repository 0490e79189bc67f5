//! `objsearch generate`: procedural floor plans as ROS maps with their
//! objects and a preview (see `crate::maps::generate`).

use super::common::{progress_bar, Force};
use crate::maps::generate::{self, GenConfig};
use anyhow::bail;
use std::path::PathBuf;

/// Most maps one `generate` writes.
pub const MAX_COUNT: u64 = 10_000;

#[derive(clap::Args)]
pub struct GenerateArgs {
    /// Seed of the first map; map i has seed SEED + i (and is `--world
    /// generated:<SEED + i>`).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Maps to write (1 to 10000).
    #[arg(long, default_value_t = 1)]
    count: u64,
    /// Output directory (existing maps in it are refused without --force).
    #[arg(long, default_value = "out/generated")]
    out: PathBuf,
    /// Smallest side, cells (at least 15).
    #[arg(long, default_value_t = GenConfig::default().min_side)]
    min_side: usize,
    /// Largest side, cells (at most 200).
    #[arg(long, default_value_t = GenConfig::default().max_side)]
    max_side: usize,
    #[command(flatten)]
    force: Force,
}

pub fn run(a: GenerateArgs) -> anyhow::Result<()> {
    if !(1..=MAX_COUNT).contains(&a.count) {
        bail!("--count {}: must be 1 to {MAX_COUNT}", a.count);
    }
    if a.seed.checked_add(a.count - 1).is_none() {
        bail!(
            "--seed {} with --count {}: the last map's seed is over {}",
            a.seed,
            a.count,
            u64::MAX
        );
    }
    let cfg = GenConfig {
        min_side: a.min_side,
        max_side: a.max_side,
        ..GenConfig::default()
    };
    if a.min_side < 15 || a.min_side > 200 {
        bail!("--min-side {}: must be 15 to 200", a.min_side);
    }
    if a.max_side < a.min_side || a.max_side > 200 {
        bail!(
            "--max-side {}: must be --min-side ({}) to 200",
            a.max_side,
            a.min_side
        );
    }
    let names: Vec<String> = (0..a.count)
        .flat_map(|i| generate::file_names(a.seed + i))
        .collect();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    // About 200 x 200 cells' PGM and a 6-pixel-per-cell PNG per map, at most.
    let need = a.count.saturating_mul(2 << 20);
    let mut outputs = a.force.outputs();
    outputs.folder("--out", &a.out, &names, need)?;
    let bar = progress_bar(
        a.count,
        "{elapsed_precise} [{bar:40}] {pos}/{len} maps, ETA {eta}",
    )?;
    for i in 0..a.count {
        let floor = generate::generate(a.seed + i, &cfg)?;
        let written = generate::write(&floor, &a.out)?;
        let world = generate::floor_world(&floor)?;
        bar.inc(1);
        bar.suspend(|| {
            println!(
                "{}: {} x {} cells, {} rooms, {} free cells, {} objects; preview {}",
                written.yaml.display(),
                floor.width,
                floor.height,
                floor.rooms.len(),
                world.grid.reachable_count(),
                world.objects.len(),
                written.png.display()
            )
        });
    }
    bar.finish_and_clear();
    Ok(())
}
