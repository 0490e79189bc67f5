//! `objsearch export`: re-quantise a float network of the weights store into
//! the int8 file next to it, with the calibration `train` ends with.
//!
//! Every option is checked before any work: `--calibration-episodes` is
//! bounded, the calibration maps' seeds must not pass `u64::MAX`, and an
//! option that would do nothing (`--map-seed` without `--general`,
//! `--world` with it) is an error. Also the option parsers `train` shares
//! ([`count`], [`unit_interval`]).

use super::common::{
    episode_config, general_calibration_worlds, load_world, Common, Force, VariantArg, WeightsArg,
    CALIBRATION_EPISODES, OUT_WEIGHTS,
};
use crate::episode::setup::{CALIBRATION_MAPS, GENERAL_MAP_SEED, GENERAL_MAX_SIDE, RESOLUTION};
use crate::io::files;
use crate::io::output::Outputs;
use crate::learn::export::Export;
use crate::learn::quant::{calibrate_general, MAX_CALIBRATION_EPISODES};
use crate::net::store::WeightsStore;
use anyhow::bail;
use clap::builder::RangedU64ValueParser;
use std::path::PathBuf;

/// A parser of counts `1..=max` for a numeric option: clap names the
/// option and the range when a value is outside it (`invalid value '0' for
/// '--episodes <EPISODES>': 0 is not in 1..=1000000`).
#[cfg(feature = "train")]
pub(crate) fn count(max: usize) -> RangedU64ValueParser<usize> {
    RangedU64ValueParser::new().range(1..=max as u64)
}

/// A parser of numbers in [0, 1] (NaN and infinities are in no range).
#[cfg(feature = "train")]
pub(crate) fn unit_interval(s: &str) -> Result<f32, String> {
    let x: f32 = s.parse().map_err(|e| format!("{e}"))?;
    if (0.0..=1.0).contains(&x) {
        Ok(x)
    } else {
        Err(format!("{s} is out of range [0, 1]"))
    }
}

/// Refuse `--target`, and with `generated` (the general network's maps)
/// `--resolution` and `--object-seed`, which would do nothing: calibration
/// and training run on each world's training targets, and generated maps
/// are drawn at 0.30 m with their own objects.
pub(crate) fn check_common(common: &Common, generated: bool) -> anyhow::Result<()> {
    if let Some(t) = &common.target {
        bail!("--target {t}: the networks use each world's training targets (never the held-out eval target); drop --target");
    }
    if generated && common.resolution != RESOLUTION {
        bail!(
            "--resolution {}: generated maps are drawn at {RESOLUTION} m; --resolution applies to ROS maps (--world)",
            common.resolution
        );
    }
    if generated && common.object_seed != 0 {
        bail!(
            "--object-seed {}: generated maps carry their own objects; --object-seed applies to ROS maps (--world)",
            common.object_seed
        );
    }
    Ok(())
}

#[derive(clap::Args)]
pub struct ExportArgs {
    /// World whose network is re-quantised (default office); not with
    /// --general.
    #[arg(long)]
    world: Option<String>,
    #[arg(long, value_enum, default_value_t = VariantArg::Paper4)]
    variant: VariantArg,
    /// The training seed (the calibration episodes derive from it).
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    seed: u64,
    /// Greedy episodes whose decision states calibrate the activation scales,
    /// 1 to 10000 (with --general: shared among the eight calibration maps).
    #[arg(long, default_value_t = CALIBRATION_EPISODES, allow_negative_numbers = true,
          value_parser = RangedU64ValueParser::<usize>::new().range(0..=MAX_CALIBRATION_EPISODES as u64))]
    calibration_episodes: usize,
    /// Where the float network is read from.
    #[command(flatten)]
    weights: WeightsArg,
    /// Where the int8 `.bin` is written: by default out/weights, never the
    /// committed weights/ unless named here (with --force if it exists).
    #[arg(long, default_value = OUT_WEIGHTS)]
    out: PathBuf,
    /// `--force`: replace an existing `.bin` (and, with --general, the
    /// float file written beside it).
    #[command(flatten)]
    force: Force,
    /// Re-quantise the general network (`general.float.json`), calibrated on
    /// generated maps, instead of --world's.
    #[arg(long)]
    general: bool,
    /// With --general: the first training map's seed (default 1000;
    /// calibration uses eight training maps from it, whose seeds must not
    /// pass 2^64 - 1).
    #[arg(long, allow_negative_numbers = true)]
    map_seed: Option<u64>,
    /// With --general: the training maps' largest side, 15 to 200 (default
    /// 64).
    #[arg(long, allow_negative_numbers = true, value_parser = clap::value_parser!(u16).range(15..=200))]
    max_side: Option<u16>,
    #[command(flatten)]
    common: Common,
}

impl ExportArgs {
    /// Refuse options that would do nothing and calibration maps' seeds
    /// beyond `u64::MAX` (before any work).
    fn check(&self) -> anyhow::Result<()> {
        if self.calibration_episodes == 0 {
            bail!("--calibration-episodes 0: must be at least 1 (no states, no activation scales)");
        }
        check_common(&self.common, self.general)?;
        if !self.general {
            for (given, option) in [
                (self.map_seed.is_some(), "--map-seed"),
                (self.max_side.is_some(), "--max-side"),
            ] {
                if given {
                    bail!("{option}: only with --general (it sets the general network's calibration maps)");
                }
            }
            return Ok(());
        }
        if let Some(w) = &self.world {
            bail!("--world {w}: not with --general, which calibrates on generated maps (--map-seed, --max-side)");
        }
        let seed = self.map_seed.unwrap_or(GENERAL_MAP_SEED);
        if seed.checked_add(CALIBRATION_MAPS - 1).is_none() {
            bail!(
                "--map-seed {seed}: the {CALIBRATION_MAPS} calibration maps' seeds pass the largest seed {}; it may be at most {}",
                u64::MAX,
                u64::MAX - (CALIBRATION_MAPS - 1)
            );
        }
        Ok(())
    }
}

/// Bytes a weights file may take, for the free-space check of its claim.
pub(crate) const WEIGHTS_BYTES: u64 = 1 << 20;

/// Refuse the built-in store as an output (`<built-in>/weights` is no
/// folder on disk; claiming it would create one).
pub(crate) fn check_store_dir(option: &str, dir: &std::path::Path) -> anyhow::Result<()> {
    if dir == std::path::Path::new(crate::net::store::EMBEDDED_DIR) {
        bail!(
            "{option} {}: the built-in weights are read-only; write to a folder on disk",
            dir.display()
        );
    }
    Ok(())
}

/// Refuse existing weights files unless `force`, with the path first
/// (`weights/office.bin exists; pass --force ...`); the claims that follow
/// refuse the rest (not a folder, not writable, no space) naming `option`.
pub(crate) fn refuse_existing(
    paths: &[std::path::PathBuf],
    force: bool,
    option: &str,
) -> anyhow::Result<()> {
    if let Some(p) = paths.iter().find(|p| !force && p.exists()) {
        bail!(
            "{} exists; pass --force to overwrite it (or choose another {option})",
            p.display()
        );
    }
    Ok(())
}

pub fn run(a: ExportArgs) -> anyhow::Result<()> {
    a.check()?;
    check_store_dir("--out", &a.out)?;
    let base = episode_config(&a.common)?;
    let mut outputs = Outputs::new(a.force.force);
    if a.general {
        let v = a.variant.core();
        let out = WeightsStore::new(&a.out);
        refuse_existing(
            &[out.general_int8_path(v), out.general_float_path(v)],
            a.force.force,
            "--out",
        )?;
        let bin = outputs.file("--out", &out.general_int8_path(v), WEIGHTS_BYTES)?;
        let fl = outputs.file("--out", &out.general_float_path(v), WEIGHTS_BYTES)?;
        let net = a.weights.store().load_general_float(v)?;
        let seed = a.map_seed.unwrap_or(GENERAL_MAP_SEED);
        let side = a.max_side.map_or(GENERAL_MAX_SIDE, usize::from);
        let maps = general_calibration_worlds(seed, side)?;
        let per_map = a.calibration_episodes.div_ceil(maps.len());
        let (bytes, states) = calibrate_general(&maps, &net, per_map, a.seed, &base)?;
        bin.write(&bytes)?;
        fl.write(files::to_json(fl.path(), &net)?.as_bytes())?;
        println!(
            "wrote {} ({} bytes, {states} calibration states)",
            bin.path().display(),
            bytes.len()
        );
        return Ok(());
    }
    let w = load_world(
        a.world.as_deref().unwrap_or("office"),
        &a.common.map_options(),
    )?;
    let v = a.variant.per_world("export")?;
    let out = WeightsStore::new(a.out);
    refuse_existing(&[out.int8_path(&w, v)], a.force.force, "--out")?;
    let bin = outputs.file("--out", &out.int8_path(&w, v), WEIGHTS_BYTES)?;
    let net = a.weights.store().load_float(&w, v)?;
    let (bytes, states) = out.quantized(&w, v, &net, a.calibration_episodes, a.seed, &base)?;
    bin.write(&bytes)?;
    println!(
        "wrote {} ({} bytes, {states} calibration states)",
        bin.path().display(),
        bytes.len()
    );
    Ok(())
}
