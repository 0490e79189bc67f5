//! `objsearch calibrate`: fit the softmax temperature on simulated
//! validation detections and write the calibration file.

use super::common::Force;
use crate::world::calibrate::calibrate;
use crate::world::sensor::SensorConfig;
use crate::world::{apartment, office};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct CalibrateArgs {
    /// Labelled detections to collect (50 to 1000000).
    #[arg(long, default_value_t = 4000)]
    samples: usize,
    /// Seed of the validation set.
    #[arg(long, default_value_t = 77)]
    seed: u64,
    /// Where to write the result (default out/calibration.json). The
    /// committed file, config/calibration.json, is compiled into the binary:
    /// to replace it pass `--out config/calibration.json --force`, and pass
    /// it to other commands with --calibration until they are rebuilt.
    #[arg(long, default_value = "out/calibration.json")]
    out: PathBuf,
    #[command(flatten)]
    force: Force,
}

pub fn run(a: CalibrateArgs) -> anyhow::Result<()> {
    let mut outputs = a.force.outputs();
    let out = outputs.file("--out", &a.out, 4096)?;
    let worlds = vec![office(), apartment()];
    let c = calibrate(&worlds, &SensorConfig::default(), a.samples, a.seed)?;
    println!(
        "fitted T = {:.4} on {} detections (seed {})\nECE (15 bins): {:.4} at T = 1 -> {:.4} at T = {:.4}\nNLL: {:.4} -> {:.4}",
        c.temperature, c.samples, a.seed, c.ece_before, c.ece_after, c.temperature, c.nll_before, c.nll_after
    );
    out.write(c.to_json()?.as_bytes())?;
    println!("wrote {}", a.out.display());
    Ok(())
}
