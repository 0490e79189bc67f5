//! Typed set-up of what the front ends run (the CLI parses into these, the
//! Python package builds them from keyword arguments): one protocol episode
//! ([`EpisodeSetup`]), or a whole evaluation ([`EvalOptions`] ->
//! [`EvalPlan`] -> [`EvalPlan::run`]), and the per-episode rows of its CSV
//! as values ([`episode_rows`]).

use super::methods::MethodName;
use super::{episode_seed, evaluate, start_poses, BrainSpec, EvalResult, EvalSpec, MethodSpec};
use crate::brain::boards::Board;
use crate::brain::Faults;
use crate::episode::setup::SetupOptions;
use crate::episode::EpisodeConfig;
use crate::io::files;
use crate::io::output::OutFolder;
use crate::net::qnet::HostNet;
use crate::net::store::WeightsStore;
use crate::world::World;
use anyhow::{bail, Context};
use objsearch_core::policy::Method;
use objsearch_core::Pose;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The files an evaluation writes into its output folder.
pub const EVAL_FILES: [&str; 2] = ["results.json", "episodes.csv"];

/// QEMU's log, in the output folder of `--brain qemu`.
pub const QEMU_LOG: &str = "qemu.log";

/// Most episodes per world of one evaluation (each draws a start pose and
/// keeps a result row).
pub const MAX_EPISODES: usize = 100_000;

/// Most episodes of one evaluation over all its worlds and methods (each
/// keeps a result row in memory until the files are written).
pub const MAX_RUN_EPISODES: usize = 2_000_000;

/// Largest episode index of the eval protocol accepted: the start poses of
/// the episodes before it are drawn too, so the index is bounded like an
/// episode count.
pub const MAX_INDEX: usize = 100_000;

/// Everything to start one protocol episode.
pub struct EpisodeSetup {
    /// The world.
    pub world: World,
    /// Its target.
    pub target: u8,
    /// The policy.
    pub method: Method,
    /// Episode `index`'s start pose.
    pub start: Pose,
    /// Its searcher and sensor seed.
    pub seed: u64,
    /// The configuration, with the method's network.
    pub cfg: EpisodeConfig,
}

impl EpisodeSetup {
    /// Episode `index` of the eval protocol of `seed` for one world and
    /// method, its network from `store`.
    pub fn new(
        opts: &SetupOptions,
        world: &str,
        method: MethodName,
        index: usize,
        seed: u64,
        store: &WeightsStore,
    ) -> anyhow::Result<Self> {
        if index >= MAX_INDEX {
            bail!("--index {index}: must be below {MAX_INDEX} (episodes of the eval protocol)");
        }
        let mut cfg = opts.episode_config()?;
        let worlds = [opts.world(world)?];
        let spec = method.spec(&worlds, store)?;
        cfg.net = spec.nets.first().cloned().unwrap_or(HostNet::None);
        cfg.bbums = spec.bbums;
        let [(world, target)] = worlds;
        let starts = start_poses(&world, target, index + 1, seed, &cfg)
            .with_context(|| format!("--index {index}"))?;
        Ok(Self {
            start: starts[index],
            seed: episode_seed(seed, 0, index),
            world,
            target,
            method: spec.method,
            cfg,
        })
    }
}

/// Who decides, as the front ends name it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum BrainKind {
    /// The core in-process.
    #[default]
    #[value(name = "native")]
    Native,
    /// The firmware app in-process over a simulated serial link.
    #[value(name = "firmware")]
    Firmware,
    /// The firmware ELF in qemu-system-arm (the board's machine).
    #[value(name = "qemu")]
    Qemu,
}

/// The brain to run, refusing options that do nothing for it (`--board`,
/// `--link-faults` with the native brain, `--elf` but with QEMU,
/// `--link-faults` with QEMU), checking the fault rate, and putting QEMU's
/// log in `out`.
pub fn brain_spec(
    brain: BrainKind,
    board: Option<Board>,
    elf: Option<PathBuf>,
    faults: Option<f32>,
    out: &Path,
) -> anyhow::Result<BrainSpec> {
    let only = |option: &str, brains: &str| -> anyhow::Result<BrainSpec> {
        bail!(
            "{option}: only with --brain {brains} (it does nothing with --brain {})",
            brain.name()
        )
    };
    match brain {
        BrainKind::Native if board.is_some() => return only("--board", "firmware or qemu"),
        BrainKind::Native | BrainKind::Qemu if faults.is_some() => {
            return only("--link-faults", "firmware")
        }
        BrainKind::Native | BrainKind::Firmware if elf.is_some() => return only("--elf", "qemu"),
        _ => {}
    }
    let board = board.unwrap_or_default();
    Ok(match brain {
        BrainKind::Native => BrainSpec::Native,
        BrainKind::Firmware => {
            let rate = faults.unwrap_or(0.0);
            let faults =
                Faults::symmetric(rate, 1).with_context(|| format!("--link-faults {rate}"))?;
            BrainSpec::Firmware {
                board,
                faults: (faults.flip > 0.0).then_some(faults),
            }
        }
        BrainKind::Qemu => BrainSpec::Qemu {
            board,
            elf: elf.unwrap_or_else(|| board.default_elf()),
            log: out.join(QEMU_LOG),
        },
    })
}

impl BrainKind {
    /// The name the front ends spell.
    pub fn name(self) -> &'static str {
        match self {
            BrainKind::Native => "native",
            BrainKind::Firmware => "firmware",
            BrainKind::Qemu => "qemu",
        }
    }

    /// The files it adds to the output folder.
    pub fn files(self) -> &'static [&'static str] {
        match self {
            BrainKind::Qemu => &[QEMU_LOG],
            _ => &[],
        }
    }
}

/// What an evaluation runs, as typed options.
#[derive(Clone, Debug)]
pub struct EvalOptions {
    /// Worlds by name (empty: office and apartment).
    pub worlds: Vec<String>,
    /// Methods in table order (empty with `defaults`: the default ones).
    pub methods: Vec<MethodName>,
    /// With no `methods`, run the default ones.
    pub defaults: bool,
    /// Episodes per world.
    pub episodes: usize,
    /// The eval seed.
    pub seed: u64,
    /// Weights directory (`None`: `$OBJSEARCH_WEIGHTS`, else built in).
    pub weights: Option<PathBuf>,
    /// Who decides.
    pub brain: BrainKind,
    /// The firmware's board (`None`: the default board; given with the
    /// native brain, refused).
    pub board: Option<Board>,
    /// Firmware ELF for QEMU (default: the board's release ELF).
    pub elf: Option<PathBuf>,
    /// Byte fault rate on the simulated link (`None`: none; only with the
    /// firmware brain).
    pub link_faults: Option<f32>,
    /// Where QEMU's log goes (`<out>/qemu.log`).
    pub out: PathBuf,
    /// Worlds, calibration and configuration.
    pub setup: SetupOptions,
}

impl Default for EvalOptions {
    /// The CLI's defaults.
    fn default() -> Self {
        Self {
            worlds: Vec::new(),
            methods: Vec::new(),
            defaults: true,
            episodes: 100,
            seed: 2024,
            weights: None,
            brain: BrainKind::Native,
            board: None,
            elf: None,
            link_faults: None,
            out: PathBuf::from("out/eval"),
            setup: SetupOptions::default(),
        }
    }
}

/// What an evaluation runs: the worlds with their targets, the methods with
/// their networks, and the protocol's settings. Front ends may add methods
/// of their own to `methods` before [`EvalPlan::run`].
pub struct EvalPlan {
    /// Worlds, each with its target.
    pub worlds: Vec<(World, u8)>,
    /// Methods, in table order.
    pub methods: Vec<MethodSpec>,
    /// Episodes per world.
    pub episodes: usize,
    /// The eval seed.
    pub seed: u64,
    /// The episode configuration (calibrated temperature, search file).
    pub cfg: EpisodeConfig,
    /// Who decides.
    pub brain: BrainSpec,
}

impl EvalOptions {
    /// The plan: worlds, calibration, configuration, weights and methods
    /// loaded and checked.
    pub fn plan(self) -> anyhow::Result<EvalPlan> {
        if !(1..=MAX_EPISODES).contains(&self.episodes) {
            bail!("--episodes {}: must be 1 to {MAX_EPISODES}", self.episodes);
        }
        let cfg = self.setup.episode_config()?;
        let brain = brain_spec(
            self.brain,
            self.board,
            self.elf,
            self.link_faults,
            &self.out,
        )?;
        let worlds = self.setup.worlds(&self.worlds)?;
        let store = WeightsStore::from_option(self.weights.as_deref());
        let asked = if self.defaults {
            MethodName::or_defaults(self.methods, &worlds, &store)
        } else {
            self.methods
        };
        if !matches!(brain, BrainSpec::Native) {
            if let Some(m) = asked.iter().find(|m| m.is_float()) {
                bail!(
                    "--method {}: float networks do not run on the MCU (--brain {} runs the int8 engine); use {}",
                    m.name(),
                    self.brain.name(),
                    m.int8().name()
                );
            }
        }
        if self.weights.is_some() && asked.iter().all(|m| m.network().is_none()) {
            bail!("--weights: no method asked runs a network (it does nothing without a bbdps method)");
        }
        let total = worlds.len() * asked.len().max(1) * self.episodes;
        if total > MAX_RUN_EPISODES {
            bail!(
                "--episodes {}: with {} worlds and {} methods that is {total} episodes, over the \
                 {MAX_RUN_EPISODES} one run keeps results of",
                self.episodes,
                worlds.len(),
                asked.len()
            );
        }
        let methods = asked
            .into_iter()
            .map(|m| m.spec(&worlds, &store))
            .collect::<anyhow::Result<Vec<_>>>()?;
        Ok(EvalPlan {
            worlds,
            methods,
            episodes: self.episodes,
            seed: self.seed,
            cfg,
            brain,
        })
    }
}

impl EvalPlan {
    /// The spec [`evaluate`] runs.
    pub fn spec(&self) -> EvalSpec<'_> {
        EvalSpec {
            worlds: &self.worlds,
            methods: &self.methods,
            episodes: self.episodes,
            seed: self.seed,
            cfg: self.cfg.clone(),
            brain: self.brain.clone(),
        }
    }

    /// Run it on worker threads of its own ([`crate::on_pool`], `threads`
    /// of them or rayon's default); `progress` is called once per finished
    /// episode. The result does not depend on the thread count.
    pub fn run(
        &self,
        threads: Option<usize>,
        progress: &(dyn Fn() + Sync),
    ) -> anyhow::Result<EvalResult> {
        Ok(crate::on_pool(threads, || {
            evaluate(&self.spec(), progress)
        })??)
    }

    /// The files of result `r` in `out` (claimed with [`EVAL_FILES`]):
    /// `results.json`, `episodes.csv` and `extra` (charts drawn into the
    /// same folder), written as one step: all old files or all new ones.
    pub fn write(
        &self,
        r: &EvalResult,
        out: &OutFolder,
        extra: &[(&str, &[u8])],
    ) -> anyhow::Result<()> {
        let json = files::to_json_pretty(&out.dir().join(EVAL_FILES[0]), r)?;
        let csv = super::episodes_csv(r, &self.worlds, &self.methods);
        let mut all = vec![
            (EVAL_FILES[0], json.as_bytes()),
            (EVAL_FILES[1], csv.as_bytes()),
        ];
        all.extend_from_slice(extra);
        out.write_all(&all)?;
        Ok(())
    }

    /// The rows of `episodes.csv` of result `r` of this plan.
    pub fn rows(&self, r: &EvalResult) -> Vec<EpisodeRow> {
        episode_rows(r, &self.worlds, &self.methods)
    }
}

/// One row of `episodes.csv` as values (numbers rounded as the CSV writes
/// them, so that a row equals the CSV's row read back).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EpisodeRow {
    /// World name.
    pub world: String,
    /// Method name.
    pub method: String,
    /// Episode index.
    pub episode: usize,
    /// `Success`, `FalseDeclaration`, `GaveUp` or `Error`.
    pub outcome: String,
    /// Primitives executed.
    pub primitives: u32,
    /// Distance travelled, metres (3 decimals).
    pub distance_m: f64,
    /// Decisions.
    pub decisions: u32,
    /// The declared cell, if any.
    pub found_cell: Option<usize>,
    /// Geodesic distance to the nearest viewpoint, metres (3 decimals).
    pub shortest_m: f64,
    /// SPL (4 decimals).
    pub spl: f64,
    /// Dropped detections.
    pub dropped: u32,
}

/// `x` as the CSV prints it with `digits` decimals, read back.
fn as_printed(x: f32, digits: usize) -> f64 {
    format!("{x:.digits$}").parse().unwrap_or(f64::NAN)
}

/// The rows of [`super::episodes_csv`] as values.
pub fn episode_rows(
    r: &EvalResult,
    worlds: &[(World, u8)],
    methods: &[MethodSpec],
) -> Vec<EpisodeRow> {
    r.episodes
        .iter()
        .map(|(wi, m, e, ep)| EpisodeRow {
            world: worlds[*wi].0.name.clone(),
            method: methods[*m].name.clone(),
            episode: *e,
            outcome: format!("{:?}", ep.outcome),
            primitives: ep.primitives,
            distance_m: as_printed(ep.distance, 3),
            decisions: ep.decisions,
            found_cell: ep.found_cell,
            shortest_m: as_printed(ep.shortest, 3),
            spl: as_printed(ep.spl, 4),
            dropped: ep.dropped,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan() -> EvalPlan {
        EvalOptions {
            worlds: vec!["office".into()],
            methods: vec![MethodName::Pcss, MethodName::Bbdps],
            episodes: 4,
            seed: 3,
            ..EvalOptions::default()
        }
        .plan()
        .unwrap()
    }

    #[test]
    fn results_do_not_depend_on_the_thread_count_and_rows_are_the_csv() {
        let p = plan();
        let strip = |mut r: EvalResult| {
            r.episodes.iter_mut().for_each(|e| e.3.wall = 0.0);
            r.worlds
                .iter_mut()
                .flat_map(|w| w.methods.iter_mut())
                .for_each(|m| m.wall_time_s = 0.0);
            r
        };
        let one = strip(p.run(Some(1), &|| {}).unwrap());
        let three = strip(p.run(Some(3), &|| {}).unwrap());
        assert_eq!(one, three);
        let csv = super::super::episodes_csv(&one, &p.worlds, &p.methods);
        let rows = p.rows(&one);
        assert_eq!(rows.len() + 1, csv.lines().count());
        for (row, line) in rows.iter().zip(csv.lines().skip(1)) {
            let f: Vec<&str> = line.split(',').collect();
            assert_eq!(f[0], row.world);
            assert_eq!(f[3], row.outcome);
            assert_eq!(f[5].parse::<f64>().unwrap(), row.distance_m);
            assert_eq!(f[9].parse::<f64>().unwrap(), row.spl);
            assert_eq!(
                f[7],
                row.found_cell.map_or(String::new(), |c| c.to_string())
            );
        }
    }

    #[test]
    fn an_episode_setup_is_the_protocols_episode() {
        let opts = SetupOptions::default();
        let store = WeightsStore::embedded();
        let s = EpisodeSetup::new(&opts, "office", MethodName::Bbdps, 2, 3, &store).unwrap();
        assert!(matches!(s.cfg.net, HostNet::Int8(_)));
        assert_eq!(s.seed, episode_seed(3, 0, 2));
        let e = EpisodeSetup::new(&opts, "office", MethodName::Pcss, MAX_INDEX, 3, &store);
        assert!(e.err().unwrap().to_string().contains("must be below"));
    }
}
