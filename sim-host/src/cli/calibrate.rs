//! `objsearch calibrate`: fit the softmax temperature on simulated
//! validation detections and write the calibration file.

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
    /// Where to write the result (the committed file is config/calibration.json,
    /// compiled into the binary: pass it to other commands with --calibration
    /// until they are rebuilt).
    #[arg(long, default_value = "config/calibration.json")]
    out: PathBuf,
}

pub fn run(a: CalibrateArgs) -> anyhow::Result<()> {
    crate::io::files::check_writable_file(&a.out)?;
    let worlds = vec![office(), apartment()];
    let c = calibrate(&worlds, &SensorConfig::default(), a.samples, a.seed)?;
    println!(
        "fitted T = {:.4} on {} detections (seed {})\nECE (15 bins): {:.4} at T = 1 -> {:.4} at T = {:.4}\nNLL: {:.4} -> {:.4}",
        c.temperature, c.samples, a.seed, c.ece_before, c.ece_after, c.temperature, c.nll_before, c.nll_after
    );
    c.save(&a.out)?;
    println!("wrote {}", a.out.display());
    Ok(())
}
