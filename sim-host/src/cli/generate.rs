//! `objsearch generate`: procedural floor plans as ROS maps with their
//! objects and a preview (see `crate::maps::generate`).

use super::common::progress_bar;
use crate::maps::generate::{self, GenConfig};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct GenerateArgs {
    /// Seed of the first map; map i has seed SEED + i (and is `--world
    /// generated:<SEED + i>`).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Maps to write.
    #[arg(long, default_value_t = 1)]
    count: u64,
    /// Output directory.
    #[arg(long, default_value = "out/generated")]
    out: PathBuf,
    /// Smallest side, cells (at least 15).
    #[arg(long, default_value_t = GenConfig::default().min_side)]
    min_side: usize,
    /// Largest side, cells (at most 200).
    #[arg(long, default_value_t = GenConfig::default().max_side)]
    max_side: usize,
}

pub fn run(a: GenerateArgs) -> anyhow::Result<()> {
    let cfg = GenConfig {
        min_side: a.min_side,
        max_side: a.max_side,
        ..GenConfig::default()
    };
    let bar = progress_bar(
        a.count,
        "{elapsed_precise} [{bar:40}] {pos}/{len} maps, ETA {eta}",
    )?;
    for i in 0..a.count {
        let seed = a
            .seed
            .checked_add(i)
            .ok_or_else(|| anyhow::anyhow!("--seed + --count overflows"))?;
        let floor = generate::generate(seed, &cfg)?;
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
