//! What every front end (the CLI, the Python package) sets up before
//! episodes run: worlds by name with their targets, and the episode
//! configuration from the search configuration file ([`super::config`]) and
//! the calibration. Each input is found from an explicit option, else its
//! variable, else the built-in default, never from the working directory:
//!
//! | input | option | variable | default |
//! | --- | --- | --- | --- |
//! | search configuration | `config` | `OBJSEARCH_CONFIG` | the paper's values |
//! | calibration | `calibration` | `OBJSEARCH_CALIBRATION` | the committed `config/calibration.json`, built in |
//! | weights | `--weights` | `OBJSEARCH_WEIGHTS` | the committed `weights/`, built in ([`crate::net::store`]) |

use super::config::{ConfigError, ConfigFile};
use super::EpisodeConfig;
use crate::maps::generate::{self, GenConfig};
use crate::maps::rosmap::{self, MapOptions};
use crate::world::calibrate::{CalibrateError, Calibration};
use crate::world::World;
use crate::TRACKED;
use anyhow::bail;
use objsearch_core::map::grid::DEFAULT_RESOLUTION;
use objsearch_core::perception::classes::coco_id;
use std::path::{Path, PathBuf};

/// The grid resolution of ROS maps unless asked otherwise, metres (the
/// built-in worlds' and generated maps').
pub const RESOLUTION: f64 = 0.30;

/// How to set up worlds and episodes: the options every simulating
/// command shares.
#[derive(Clone, Debug, PartialEq)]
pub struct SetupOptions {
    /// Search configuration file (`None`: `$OBJSEARCH_CONFIG`, else the
    /// defaults).
    pub config: Option<PathBuf>,
    /// Calibration file (`None`: `$OBJSEARCH_CALIBRATION`, else the
    /// built-in one).
    pub calibration: Option<PathBuf>,
    /// Target class (COCO name); `None`: each world's held-out eval target.
    pub target: Option<String>,
    /// Seed for objects on ROS maps.
    pub object_seed: u64,
    /// Search-grid cell size for ROS maps, metres.
    pub resolution: f64,
}

impl Default for SetupOptions {
    fn default() -> Self {
        Self {
            config: None,
            calibration: None,
            target: None,
            object_seed: 0,
            resolution: RESOLUTION,
        }
    }
}

/// The effective settings: the configuration file and the calibration, each
/// with where it came from.
#[derive(Clone, Debug)]
pub struct Effective {
    /// The search configuration.
    pub file: ConfigFile,
    /// Its file (`None`: the defaults).
    pub file_path: Option<PathBuf>,
    /// The calibration.
    pub calibration: Calibration,
    /// Its file (or the built-in name).
    pub calibration_path: PathBuf,
}

/// Why the settings could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The search configuration file.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The calibration file.
    #[error(transparent)]
    Calibration(#[from] CalibrateError),
}

impl SetupOptions {
    /// How ROS maps become worlds.
    pub fn map_options(&self) -> MapOptions {
        MapOptions {
            object_seed: self.object_seed,
            resolution: self.resolution,
        }
    }

    /// The configuration file and calibration in effect.
    pub fn effective(&self) -> Result<Effective, SetupError> {
        let (file, file_path) = ConfigFile::from_option(self.config.as_deref())?;
        let (calibration, calibration_path) =
            Calibration::from_option(self.calibration.as_deref())?;
        Ok(Effective {
            file,
            file_path,
            calibration,
            calibration_path,
        })
    }

    /// The episode configuration: the defaults, the configuration file's
    /// values, and the calibrated temperature.
    pub fn episode_config(&self) -> Result<EpisodeConfig, SetupError> {
        Ok(self.effective()?.episode_config())
    }

    /// The named worlds (default: office and apartment; a directory stands
    /// for its maps), each with its target.
    pub fn worlds(&self, names: &[String]) -> anyhow::Result<Vec<(World, u8)>> {
        let defaults = ["office".to_string(), "apartment".to_string()];
        let names = if names.is_empty() {
            &defaults[..]
        } else {
            names
        };
        let mut expanded = Vec::new();
        for n in names {
            expanded.extend(expand_world(n)?);
            if expanded.len() > MAX_WORLDS {
                bail!("--world: more than {MAX_WORLDS} maps in one run (a folder counts each map in it)");
            }
        }
        expanded.iter().map(|n| self.world(n)).collect()
    }

    /// One world by name, with its target.
    pub fn world(&self, spec: &str) -> anyhow::Result<(World, u8)> {
        let w = load_world(spec, &self.map_options())?;
        let t = target_of(&w, &self.target)?;
        Ok((w, t))
    }
}

impl Effective {
    /// The episode configuration these settings make.
    pub fn episode_config(&self) -> EpisodeConfig {
        let mut cfg = EpisodeConfig::default();
        self.file.apply(&mut cfg);
        cfg.search.perception.temperature = self.calibration.temperature;
        cfg
    }
}

/// Most worlds one run loads (each is held in memory for the whole run).
pub const MAX_WORLDS: usize = 64;

/// A built-in world by name, `generated:SEED`, or a ROS map YAML.
pub fn load_world(spec: &str, opts: &MapOptions) -> anyhow::Result<World> {
    if let Some(w) = World::builtin(spec) {
        if opts.resolution as f32 != DEFAULT_RESOLUTION {
            bail!(
                "--resolution {}: the built-in world {spec} is drawn at {DEFAULT_RESOLUTION} m; \
                 --resolution applies to ROS maps",
                opts.resolution
            );
        }
        return Ok(w);
    }
    if let Some(seed) = spec.strip_prefix("generated:") {
        let Ok(seed) = seed.parse::<u64>() else {
            bail!(
                "--world {}: the seed after `generated:` must be a whole number",
                crate::io::echo(spec)
            );
        };
        if opts.resolution as f32 != DEFAULT_RESOLUTION {
            bail!(
                "--resolution {}: generated maps are drawn at {DEFAULT_RESOLUTION} m",
                opts.resolution
            );
        }
        return Ok(generate::world(seed, &GenConfig::default())?);
    }
    if spec.ends_with(".yaml") || spec.ends_with(".yml") {
        return Ok(rosmap::load_world_with(Path::new(spec), opts)?);
    }
    bail!(
        "--world {:?}: unknown world; use office, apartment, generated:SEED, a ROS map .yaml or a directory of them",
        crate::io::echo(spec)
    )
}

/// The worlds one `--world` names: a directory stands for every `.yaml` in
/// it (sorted by name), anything else for one world.
pub fn expand_world(spec: &str) -> anyhow::Result<Vec<String>> {
    let p = Path::new(spec);
    if !p.is_dir() {
        return Ok(vec![spec.to_string()]);
    }
    let mut out: Vec<String> = std::fs::read_dir(p)
        .map_err(|e| anyhow::anyhow!("{}: cannot list: {e}", p.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|f| f.extension().is_some_and(|x| x == "yaml" || x == "yml"))
        .map(|f| f.display().to_string())
        .collect();
    out.sort();
    if out.is_empty() {
        bail!("{}: a directory with no map .yaml in it", p.display());
    }
    Ok(out)
}

/// The `--target` class (default: the world's eval target), checked.
pub fn target_of(w: &World, name: &Option<String>) -> anyhow::Result<u8> {
    let Some(n) = name else {
        return Ok(w.eval_target);
    };
    let Some(id) = coco_id(n) else {
        bail!("--target {:?}: unknown COCO class", crate::io::echo(n));
    };
    if !TRACKED.contains(&id) {
        bail!("--target {n:?}: not a tracked class");
    }
    if w.target(id).is_none() {
        bail!("--target: {} has no single {n:?}", w.name);
    }
    Ok(id)
}

/// The general network's training maps by default (`scripts/train-general.sh`,
/// `objsearch export --general`): `generated:1000` on, sides up to 64.
pub const GENERAL_MAP_SEED: u64 = 1000;
/// See [`GENERAL_MAP_SEED`].
pub const GENERAL_MAX_SIDE: usize = 64;

/// How many generated maps calibrate the general network's int8 scales
/// ([`general_calibration_worlds`]).
pub const CALIBRATION_MAPS: u64 = 8;

/// Calibration maps of the general network: the first
/// [`CALIBRATION_MAPS`] of its training maps (`generated:<map_seed>` on,
/// sides up to `max_side`); refused, naming `--map-seed`, when their seeds
/// would pass `u64::MAX`. Calibrating on sixteen larger generated maps
/// (sides to 128) instead was measured and is worse (quant-check top-1 over
/// seven maps 0.82 -> 0.76).
pub fn general_calibration_worlds(map_seed: u64, max_side: usize) -> anyhow::Result<Vec<World>> {
    let last = CALIBRATION_MAPS - 1;
    if map_seed.checked_add(last).is_none() {
        bail!(
            "--map-seed {map_seed}: the {CALIBRATION_MAPS} calibration maps' seeds \
             {map_seed}..={map_seed}+{last} pass the largest seed {}; it may be at most {}",
            u64::MAX,
            u64::MAX - last
        );
    }
    let gen = GenConfig {
        max_side,
        ..GenConfig::default()
    };
    (0..CALIBRATION_MAPS)
        .map(|i| Ok(generate::world(map_seed + i, &gen)?))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn target_must_be_a_tracked_class_with_one_instance() {
        let w = crate::world::office();
        assert_eq!(target_of(&w, &None).unwrap(), w.eval_target);
        assert_eq!(target_of(&w, &Some("laptop".into())).unwrap(), 63);
        let e = target_of(&w, &Some("zebra".into())).unwrap_err();
        assert!(e.to_string().contains("not a tracked class"), "{e}");
        let e = target_of(&w, &Some("unicorn".into())).unwrap_err();
        assert!(e.to_string().contains("unknown COCO class"), "{e}");
    }

    #[test]
    fn the_defaults_are_the_built_in_calibration_and_the_paper_values() {
        let e = SetupOptions::default().effective().unwrap();
        assert_eq!(e.file, ConfigFile::default());
        assert_eq!(e.calibration, Calibration::embedded());
        let cfg = e.episode_config();
        assert_eq!(
            cfg.search.perception.temperature,
            Calibration::embedded().temperature
        );
        assert_eq!(cfg.search.cluster, EpisodeConfig::default().search.cluster);
    }
}
