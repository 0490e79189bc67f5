//! `objsearch config --print`: the search configuration in effect, as the
//! TOML file that sets it (every key, defaults included), with where it and
//! the calibrated temperature come from as comments.

use crate::episode::setup::{Effective, SetupOptions};
use anyhow::bail;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct ConfigArgs {
    /// Print the effective configuration as TOML on stdout.
    #[arg(long)]
    print: bool,
    /// Search configuration file (default: `$OBJSEARCH_CONFIG`, else the
    /// paper's values).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Calibration file (default: `$OBJSEARCH_CALIBRATION`, else the
    /// committed one, built in); shown as a comment.
    #[arg(long)]
    calibration: Option<PathBuf>,
}

/// The effective configuration as commented TOML.
pub fn effective_toml(e: &Effective) -> String {
    let source = match &e.file_path {
        Some(p) => format!("{} over the defaults", p.display()),
        None => "the defaults (no --config, no $OBJSEARCH_CONFIG)".to_string(),
    };
    format!(
        "# objsearch search configuration in effect: {source}.\n\
         # Every key is optional; an absent key takes the value shown for the defaults.\n\
         # Softmax temperature T = {}, from {}\n\
         # (set with --calibration or $OBJSEARCH_CALIBRATION, not here).\n\n{}",
        e.calibration.temperature,
        e.calibration_path.display(),
        e.file.to_toml()
    )
}

pub fn run(a: ConfigArgs) -> anyhow::Result<()> {
    if !a.print {
        bail!("nothing to do: `objsearch config --print [--config FILE]` prints the effective configuration");
    }
    let opts = SetupOptions {
        config: a.config,
        calibration: a.calibration,
        ..SetupOptions::default()
    };
    print!("{}", effective_toml(&opts.effective()?));
    Ok(())
}
