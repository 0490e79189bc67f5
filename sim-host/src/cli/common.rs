//! Argument groups and value types shared by the subcommands: a thin layer
//! that parses into the library's typed set-up ([`SetupOptions`],
//! [`crate::eval::setup`], [`crate::eval::methods`]).

pub use crate::episode::setup::{
    expand_world, general_calibration_worlds, load_world, target_of, SetupOptions,
};
use crate::episode::EpisodeConfig;
pub use crate::eval::methods::MethodName as MethodArg;
pub use crate::eval::setup::{EpisodeSetup, MAX_INDEX};
use crate::net::store::WeightsStore;
use crate::world::World;
use anyhow::bail;
use objsearch_core::nn::Variant;
use std::path::PathBuf;

/// Greedy episodes whose decisions calibrate int8 activation scales.
pub const CALIBRATION_EPISODES: usize = 200;

/// Where `train` and `export` write weights by default: outside the committed
/// `weights/`, so that no run overwrites the shipped networks unless asked
/// (`--out weights --force`).
pub const OUT_WEIGHTS: &str = "out/weights";

/// Refuse to overwrite existing weights files unless `force`, before any work.
pub fn check_overwrite(paths: &[PathBuf], force: bool) -> anyhow::Result<()> {
    for p in paths {
        crate::io::files::check_writable_file(p)?;
        if !force && p.exists() {
            bail!(
                "{} exists; pass --force to overwrite it (or choose another --out)",
                p.display()
            );
        }
    }
    Ok(())
}

/// `--force`, taken by every subcommand that writes files.
#[derive(clap::Args, Clone, Copy, Debug, Default)]
pub struct Force {
    /// Replace existing output files (without it an existing output is
    /// refused before any work).
    #[arg(long)]
    pub force: bool,
}

impl Force {
    /// The command's outputs, to be claimed before the work.
    pub fn outputs(self) -> crate::io::output::Outputs {
        crate::io::output::Outputs::new(self.force)
    }
}

/// Options every simulating subcommand takes.
#[derive(clap::Args, Clone)]
pub struct Common {
    /// Search configuration (TOML: `[search]` with `cluster`, `border`,
    /// `motion`, ... and `[episode]`; see `objsearch config --print`).
    /// Default: `$OBJSEARCH_CONFIG`, else the paper's values
    /// (`config/search.toml`).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Calibration file with the softmax temperature. Default:
    /// `$OBJSEARCH_CALIBRATION`, else the committed config/calibration.json
    /// (built in).
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Target class (COCO name); default: the world's held-out eval target.
    #[arg(long)]
    pub target: Option<String>,
    /// Seed for objects on ROS maps.
    #[arg(long, default_value_t = 0)]
    pub object_seed: u64,
    /// Search-grid cell size for ROS maps, metres (the map is resampled to
    /// it; 0.45 or 0.60 fit larger buildings in the capacity). The built-in
    /// worlds are drawn at 0.30 m.
    #[arg(long, default_value = "0.30")]
    pub resolution: f64,
}

/// `--weights DIR`, read by the subcommands that run BBDPS.
#[derive(clap::Args, Clone)]
pub struct WeightsArg {
    /// Where BBDPS weights live: `<dir>/<world>.bin` (int8) for `bbdps`,
    /// `<dir>/<world>-geodesic5.bin` for `bbdps-geodesic5`,
    /// `<dir>/<world>.float.json` for `bbdps-float`, `<dir>/general.bin`
    /// for `bbdps-general`. Default: `$OBJSEARCH_WEIGHTS`, else the
    /// committed weights/ (built in, `<built-in>/weights`).
    #[arg(long)]
    pub weights: Option<PathBuf>,
}

impl WeightsArg {
    /// Refuse `--weights` when none of `methods` runs a network.
    pub fn check_used(&self, methods: &[MethodArg]) -> anyhow::Result<()> {
        if self.weights.is_some() && methods.iter().all(|m| m.network().is_none()) {
            bail!("--weights: no method asked runs a network (it does nothing without a bbdps method)");
        }
        Ok(())
    }

    /// The store it names.
    pub fn store(&self) -> WeightsStore {
        WeightsStore::from_option(self.weights.as_deref())
    }
}

impl Common {
    /// The library's set-up options.
    pub fn options(&self) -> SetupOptions {
        SetupOptions {
            config: self.config.clone(),
            calibration: self.calibration.clone(),
            target: self.target.clone(),
            object_seed: self.object_seed,
            resolution: self.resolution,
        }
    }

    /// How ROS maps become worlds.
    pub fn map_options(&self) -> crate::maps::rosmap::MapOptions {
        self.options().map_options()
    }
}

/// Which episode of the eval protocol to run.
#[derive(clap::Args, Clone)]
pub struct EpisodeArgs {
    #[arg(long, default_value = "office")]
    pub world: String,
    /// The method (BBDPS variants read their network from --weights).
    #[arg(long, value_enum, default_value_t = MethodArg::Bbums)]
    pub method: MethodArg,
    /// Episode index in the eval protocol (start pose and seed), below 100000.
    #[arg(long, default_value_t = 0)]
    pub index: usize,
    #[arg(long, default_value_t = 2024)]
    pub seed: u64,
    #[command(flatten)]
    pub weights: WeightsArg,
    #[command(flatten)]
    pub common: Common,
}

impl EpisodeArgs {
    /// The episode these arguments name.
    pub fn setup(&self) -> anyhow::Result<EpisodeSetup> {
        self.weights.check_used(&[self.method])?;
        EpisodeSetup::new(
            &self.common.options(),
            &self.world,
            self.method,
            self.index,
            self.seed,
            &self.weights.store(),
        )
    }
}

/// The network variant: the paper's four input channels, or five with the
/// geodesic distance.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum VariantArg {
    /// The paper's 4-channel input.
    #[value(name = "paper4")]
    Paper4,
    /// Four channels plus the geodesic distance to the robot.
    #[value(name = "geodesic5")]
    Geodesic5,
    /// The general network (paper4 inputs, `general.bin`), for quant-check.
    #[value(name = "general")]
    General,
}

impl VariantArg {
    /// The core's variant (the general network reads the paper's four).
    pub fn core(self) -> Variant {
        match self {
            VariantArg::Paper4 | VariantArg::General => Variant::Paper,
            VariantArg::Geodesic5 => Variant::Geodesic,
        }
    }

    /// Refuse `general` where a per-world variant is meant.
    pub fn per_world(self, command: &str) -> anyhow::Result<Variant> {
        if self == VariantArg::General {
            bail!("{command} --variant general: the general network is trained with `objsearch train --general`");
        }
        Ok(self.core())
    }
}

/// The named worlds (default: office and apartment), each with its target.
pub fn load_worlds(names: &[String], common: &Common) -> anyhow::Result<Vec<(World, u8)>> {
    common.options().worlds(names)
}

/// The episode configuration: the defaults, `--config`'s values and the
/// calibrated temperature.
pub fn episode_config(common: &Common) -> anyhow::Result<EpisodeConfig> {
    Ok(common.options().episode_config()?)
}

/// A progress bar over `len` items with `template` (indicatif syntax).
pub fn progress_bar(len: u64, template: &str) -> anyhow::Result<indicatif::ProgressBar> {
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(indicatif::ProgressStyle::with_template(template)?);
    Ok(bar)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::ValueEnum;

    #[test]
    fn variant_names_are_the_core_names() {
        for v in VariantArg::value_variants() {
            let value = v.to_possible_value().expect("every variant is listed");
            if *v == VariantArg::General {
                // The general network reads the paper's four channels.
                assert_eq!(value.get_name(), "general");
                assert_eq!(v.core(), Variant::Paper);
                assert!(v.per_world("train").is_err());
            } else {
                assert_eq!(value.get_name(), v.core().name());
                assert_eq!(v.per_world("train").unwrap(), v.core());
            }
        }
    }
}
