//! Argument groups and value types shared by the subcommands, and the steps
//! they share: loading worlds and the calibration, choosing a method's
//! networks from the weights store.

use crate::episode::EpisodeConfig;
use crate::eval::{episode_seed, start_poses, MethodSpec};
use crate::maps::generate::{self, GenConfig};
use crate::maps::rosmap::{self, MapOptions};
use crate::net::qnet::HostNet;
use crate::net::store::{WeightsStore, DEFAULT_DIR};
use crate::world::calibrate::Calibration;
use crate::world::World;
use crate::TRACKED;
use anyhow::bail;
use objsearch_core::map::grid::DEFAULT_RESOLUTION;
use objsearch_core::nn::Variant;
use objsearch_core::perception::classes::coco_id;
use objsearch_core::policy::{BbumsWeights, Method};
use objsearch_core::Pose;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Default calibration file, written by `objsearch calibrate`.
pub const CALIBRATION: &str = "config/calibration.json";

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

/// Largest `--index` accepted: the start poses of the episodes before it are
/// drawn too, so the index is bounded like an episode count.
pub const MAX_INDEX: usize = 100_000;

/// Options every simulating subcommand takes.
#[derive(clap::Args, Clone)]
pub struct Common {
    /// Calibration file with the softmax temperature.
    #[arg(long, default_value = CALIBRATION)]
    pub calibration: PathBuf,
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
    /// Most clusters at any refinement level (`ClusterConfig::max_clusters`;
    /// the host holds up to 254).
    #[arg(long, default_value_t = objsearch_core::map::cluster::MAX_CLUSTERS as u16,
          value_parser = clap::value_parser!(u16).range(1..=crate::CLUSTERS as i64))]
    pub clusters: u16,
    /// How a refinement builds the next cluster level: `rebuild` (k-means
    /// over all free cells again, the paper's) or `split` (each cluster in
    /// two, linear in the free cells).
    #[arg(long, default_value = "rebuild", value_parser = ["rebuild", "split"])]
    pub refine: String,
    /// Build each next cluster level ahead of need, `STEP,DECISION` work
    /// units per call, and optionally `,RESET` units once after level 0
    /// (`ClusterConfig::ahead`; the firmware's boards use
    /// `objsearch_firmware::capacity::AHEAD`); the levels are the same, and
    /// `eval` reports the refinements whose level was not ready in time.
    #[arg(long, value_parser = parse_ahead)]
    pub ahead: Option<objsearch_core::map::cluster::AheadBudget>,
    /// Border viewpoints after each reached goal (`BorderConfig::goals`;
    /// 0, the default, is off; 3 is the setting `results/pocket/` measured).
    #[arg(long, default_value_t = objsearch_core::searcher::BorderConfig::DEFAULT.goals)]
    pub border_goals: u8,
    /// Gate: border viewpoints only from this cluster level on
    /// (`BorderConfig::min_level`; 0 is from the start).
    #[arg(long, default_value_t = objsearch_core::searcher::BorderConfig::DEFAULT.min_level)]
    pub border_min_level: u8,
    /// Gate: only border faces with at least this many of their 25 cells
    /// never observed are looked at (`BorderConfig::min_face`; 0 is all).
    #[arg(long, default_value_t = objsearch_core::searcher::BorderConfig::DEFAULT.min_face,
          value_parser = clap::value_parser!(u8).range(0..=25))]
    pub border_min_face: u8,
    /// Gate: border viewpoints for a cluster only when at least this
    /// percentage of its border candidates is never observed
    /// (`BorderConfig::min_unseen_pct`; 0 is no gate).
    #[arg(long, default_value_t = objsearch_core::searcher::BorderConfig::DEFAULT.min_unseen_pct,
          value_parser = clap::value_parser!(u8).range(0..=100))]
    pub border_min_unseen: u8,
    /// Gate: only never-observed border cells within this many metres of
    /// the robot are looked at (`BorderConfig::near`; default: no gate).
    #[arg(long)]
    pub border_near: Option<f32>,
    /// Gate: skip border cells that a not-yet-visited centroid sees
    /// (`BorderConfig::pending`).
    #[arg(long)]
    pub border_pending: bool,
}

/// `STEP,DECISION[,RESET]` work units for `--ahead`.
fn parse_ahead(s: &str) -> Result<objsearch_core::map::cluster::AheadBudget, String> {
    let parts: Vec<&str> = s.split(',').collect();
    let n = |x: &str| {
        x.trim()
            .parse::<u32>()
            .map_err(|e| format!("--ahead {s:?}: {x:?} is not a work-unit count ({e})"))
    };
    match parts[..] {
        [a, b] | [a, b, _] => Ok(objsearch_core::map::cluster::AheadBudget {
            per_step: n(a)?,
            per_decision: n(b)?,
            at_reset: parts.get(2).map(|c| n(c)).transpose()?.unwrap_or(0),
        }),
        _ => Err(format!(
            "--ahead {s:?}: expected STEP,DECISION or STEP,DECISION,RESET (integers)"
        )),
    }
}

impl Common {
    /// How ROS maps become worlds.
    pub fn map_options(&self) -> MapOptions {
        MapOptions {
            object_seed: self.object_seed,
            resolution: self.resolution,
        }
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
    #[arg(long, default_value = DEFAULT_DIR)]
    pub weights: PathBuf,
    #[command(flatten)]
    pub common: Common,
}

/// A method as the CLI spells it: a baseline, or BBDPS with the int8 or the
/// float network of a variant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodArg {
    /// Random Walk Search.
    #[value(name = "rws")]
    Rws,
    /// Progressive Cluster Sweep Search.
    #[value(name = "pcss")]
    Pcss,
    /// Bayesian Belief-Utility Maximisation Search, the stronger reading
    /// (min-max normalisation of `H̄`, `p̄`, `d̄`).
    #[value(name = "bbums")]
    Bbums,
    /// BBUMS with ratio normalisation (`H̄` as is, `p̄`, `d̄` over their max).
    #[value(name = "bbums-ratio")]
    BbumsRatio,
    /// BBDPS with `<weights>/<world>.bin` (int8).
    #[value(name = "bbdps")]
    Bbdps,
    /// BBDPS with `<weights>/<world>.float.json`.
    #[value(name = "bbdps-float")]
    BbdpsFloat,
    /// BBDPS with `<weights>/<world>-geodesic5.bin` (int8).
    #[value(name = "bbdps-geodesic5")]
    BbdpsGeodesic5,
    /// BBDPS with `<weights>/<world>-geodesic5.float.json`.
    #[value(name = "bbdps-geodesic5-float")]
    BbdpsGeodesic5Float,
    /// BBDPS with the general network `<weights>/general.bin` (int8),
    /// trained on generated floor plans only.
    #[value(name = "bbdps-general")]
    BbdpsGeneral,
    /// BBDPS with `<weights>/general.float.json`.
    #[value(name = "bbdps-general-float")]
    BbdpsGeneralFloat,
}

impl MethodArg {
    /// The baselines eval runs by default (BBDPS joins when weights exist).
    pub const BASELINES: [MethodArg; 3] = [MethodArg::Rws, MethodArg::Pcss, MethodArg::Bbums];

    /// The name in tables and CSV (the CLI spelling).
    pub fn name(self) -> &'static str {
        match self {
            MethodArg::Rws => "rws",
            MethodArg::Pcss => "pcss",
            MethodArg::Bbums => "bbums",
            MethodArg::BbumsRatio => "bbums-ratio",
            MethodArg::Bbdps => "bbdps",
            MethodArg::BbdpsFloat => "bbdps-float",
            MethodArg::BbdpsGeodesic5 => "bbdps-geodesic5",
            MethodArg::BbdpsGeodesic5Float => "bbdps-geodesic5-float",
            MethodArg::BbdpsGeneral => "bbdps-general",
            MethodArg::BbdpsGeneralFloat => "bbdps-general-float",
        }
    }

    /// For BBDPS: the network variant and whether it is the float one.
    pub fn network(self) -> Option<(Variant, bool)> {
        match self {
            MethodArg::Rws | MethodArg::Pcss | MethodArg::Bbums | MethodArg::BbumsRatio => None,
            MethodArg::Bbdps => Some((Variant::Paper, false)),
            MethodArg::BbdpsFloat => Some((Variant::Paper, true)),
            MethodArg::BbdpsGeodesic5 => Some((Variant::Geodesic, false)),
            MethodArg::BbdpsGeodesic5Float => Some((Variant::Geodesic, true)),
            MethodArg::BbdpsGeneral => Some((Variant::Paper, false)),
            MethodArg::BbdpsGeneralFloat => Some((Variant::Paper, true)),
        }
    }

    /// Whether this is the general network's method.
    fn general(self) -> bool {
        matches!(self, MethodArg::BbdpsGeneral | MethodArg::BbdpsGeneralFloat)
    }

    /// The core's policy.
    pub fn method(self) -> Method {
        match self {
            MethodArg::Rws => Method::Rws,
            MethodArg::Pcss => Method::Pcss,
            MethodArg::Bbums | MethodArg::BbumsRatio => Method::Bbums,
            _ => Method::Bbdps,
        }
    }

    /// The method with, for BBDPS, each world's network from `store`.
    pub fn spec(self, worlds: &[(World, u8)], store: &WeightsStore) -> anyhow::Result<MethodSpec> {
        if self == MethodArg::BbumsRatio {
            return Ok(MethodSpec::bbums(self.name(), BbumsWeights::RATIO));
        }
        let Some((variant, float)) = self.network() else {
            return Ok(MethodSpec::plain(self.method()));
        };
        let mut nets = Vec::new();
        for (w, _) in worlds {
            let path = if float {
                store.float_path(w, variant)
            } else {
                store.int8_path(w, variant)
            };
            // `bbdps` takes the world's own network when there is one, else
            // the general network; `bbdps-general` always the general one.
            let general_path = if float {
                store.general_float_path(variant)
            } else {
                store.general_int8_path(variant)
            };
            let general = self.general() || (!path.exists() && general_path.exists());
            if general {
                if !general_path.exists() {
                    bail!(
                        "{}: no general network: train it with `scripts/train-general.sh`, or pick another --weights or --method",
                        general_path.display()
                    );
                }
                if !self.general() {
                    eprintln!(
                        "{} on {}: no {}; using the general network {}",
                        self.name(),
                        w.name,
                        path.display(),
                        general_path.display()
                    );
                }
                nets.push(if float {
                    HostNet::Float(Arc::new(store.load_general_float(variant)?))
                } else {
                    HostNet::Int8(Arc::new(store.load_general_int8(variant)?))
                });
                continue;
            }
            if !path.exists() {
                bail!(
                    "{}: no {} network for world {} (weights name {:?}): train one with \
                     `objsearch train --world {}`, or pick another --weights or --method",
                    path.display(),
                    self.name(),
                    w.name,
                    w.weights_name,
                    w.name
                );
            }
            if self == MethodArg::Bbdps {
                eprintln!("{} on {}: {}", self.name(), w.name, path.display());
            }
            nets.push(if float {
                HostNet::Float(Arc::new(store.load_float(w, variant)?))
            } else {
                HostNet::Int8(Arc::new(store.load_int8(w, variant)?))
            });
        }
        Ok(MethodSpec {
            name: self.name().to_string(),
            method: Method::Bbdps,
            bbums: BbumsWeights::DEFAULT,
            nets,
            external: None,
        })
    }
}

/// Calibration maps of the general network: the first eight of its
/// training maps (`generated:<map_seed>` on, sides up to `max_side`).
/// Calibrating on sixteen larger generated maps (sides to 128) instead was
/// measured and is worse (quant-check top-1 over seven maps 0.82 -> 0.76).
pub fn general_calibration_worlds(map_seed: u64, max_side: usize) -> anyhow::Result<Vec<World>> {
    let gen = GenConfig {
        max_side,
        ..GenConfig::default()
    };
    (map_seed..map_seed + 8)
        .map(|s| Ok(generate::world(s, &gen)?))
        .collect()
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

/// A built-in world by name, or a ROS map YAML.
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
            bail!("--world {spec}: the seed after `generated:` must be a whole number");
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
    bail!("unknown world {spec:?}: use office, apartment, generated:SEED, a ROS map .yaml or a directory of them")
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

/// The named worlds (default: office and apartment), each with its target.
pub fn load_worlds(names: &[String], common: &Common) -> anyhow::Result<Vec<(World, u8)>> {
    let defaults = ["office".to_string(), "apartment".to_string()];
    let names = if names.is_empty() {
        &defaults[..]
    } else {
        names
    };
    let mut expanded = Vec::new();
    for n in names {
        expanded.extend(expand_world(n)?);
    }
    let mut ws = Vec::new();
    for n in &expanded {
        let w = load_world(n, &common.map_options())?;
        let t = target_of(&w, &common.target)?;
        ws.push((w, t));
    }
    Ok(ws)
}

/// The `--target` class (default: the world's eval target), checked.
pub fn target_of(w: &World, name: &Option<String>) -> anyhow::Result<u8> {
    let Some(n) = name else {
        return Ok(w.eval_target);
    };
    let Some(id) = coco_id(n) else {
        bail!("--target: unknown COCO class {n:?}");
    };
    if !TRACKED.contains(&id) {
        bail!("--target: {n:?} is not a tracked class");
    }
    if w.target(id).is_none() {
        bail!("--target: {} has no single {n:?}", w.name);
    }
    Ok(id)
}

/// The default episode configuration with the calibrated temperature (T = 1
/// with a warning when there is no calibration file) and the options'
/// cluster cap.
pub fn episode_config(common: &Common) -> anyhow::Result<EpisodeConfig> {
    let calibration = &common.calibration;
    let mut cfg = EpisodeConfig::default();
    cfg.search.cluster.max_clusters = common.clusters;
    cfg.search.cluster.ahead = common.ahead;
    cfg.search.border.goals = common.border_goals;
    cfg.search.border.min_level = common.border_min_level;
    cfg.search.border.min_face = common.border_min_face;
    cfg.search.border.min_unseen_pct = common.border_min_unseen;
    cfg.search.border.pending = common.border_pending;
    if let Some(near) = common.border_near {
        cfg.search.border.near = near;
    }
    cfg.search.cluster.refinement = match common.refine.as_str() {
        "split" => objsearch_core::map::cluster::Refinement::Split,
        _ => objsearch_core::map::cluster::Refinement::Rebuild,
    };
    match Calibration::load(calibration)? {
        Some(c) => cfg.search.perception.temperature = c.temperature,
        None => eprintln!(
            "warning: {} not found; using T = 1 (run `objsearch calibrate`)",
            calibration.display()
        ),
    }
    Ok(cfg)
}

/// Everything to start one protocol episode.
pub struct EpisodeSetup {
    pub world: World,
    pub target: u8,
    pub method: Method,
    pub start: Pose,
    pub seed: u64,
    pub cfg: EpisodeConfig,
}

impl EpisodeSetup {
    /// Episode `index` of the eval protocol for one world and method.
    pub fn new(a: &EpisodeArgs) -> anyhow::Result<Self> {
        if a.index >= MAX_INDEX {
            bail!(
                "--index {}: must be below {MAX_INDEX} (episodes of the eval protocol)",
                a.index
            );
        }
        let mut cfg = episode_config(&a.common)?;
        let world = load_world(&a.world, &a.common.map_options())?;
        let target = target_of(&world, &a.common.target)?;
        let worlds = [(world, target)];
        let spec = a.method.spec(&worlds, &WeightsStore::new(&a.weights))?;
        cfg.net = spec.nets.first().cloned().unwrap_or(HostNet::None);
        cfg.bbums = spec.bbums;
        let [(world, target)] = worlds;
        let starts = start_poses(&world, target, a.index + 1, a.seed, &cfg)?;
        Ok(Self {
            start: starts[a.index],
            seed: episode_seed(a.seed, 0, a.index),
            world,
            target,
            method: spec.method,
            cfg,
        })
    }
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
    fn method_names_are_the_cli_spellings() {
        for m in MethodArg::value_variants() {
            let value = m.to_possible_value().expect("every method is listed");
            assert_eq!(value.get_name(), m.name());
            assert_eq!(m.network().is_some(), m.method() == Method::Bbdps, "{m:?}");
        }
        for m in MethodArg::BASELINES.into_iter().chain([MethodArg::Bbdps]) {
            assert_eq!(m.name(), m.method().name());
        }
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
}
