//! The evaluation protocol (Sec. IV-A, V) and its metrics.
//!
//! - **Start poses**: `n` distinct reachable cells drawn from the seed, each
//!   with a uniform heading, identical for every method. Cells from which the
//!   target is visible (a viewpoint, any heading) are excluded, so no episode
//!   is solved at step 0.
//! - **Seeds**: episode `i` of world `w` uses the same searcher/sensor seed
//!   for every method, derived from the eval seed, `w` and `i`.
//! - **Metrics**: success rate; actions and distance as mean ± standard error
//!   over the joint-success episodes (solved by every compared method) and
//!   over each method's own successes; SPL (Habitat: `S · l / max(p, l)`, `l`
//!   the geodesic distance from the start to the nearest viewpoint of the
//!   target); false declarations; decisions per episode; wall time.
//! - Episodes run in parallel (rayon); each result is stored at its own index,
//!   so results do not depend on the thread count.

pub mod methods;
pub mod plots;
pub mod setup;

use crate::brain::boards::{check_fits, Board, CapacityError};
use crate::brain::{Brain, BrainError, Faults, InProcess, LinkBrain, Qemu};
use crate::episode::{run_episode, run_episode_on, EpisodeConfig, EpisodeResult, Outcome};
use crate::world::sensor::viewpoints;
use crate::world::World;
use objsearch_core::policy::{BbumsWeights, Method};
use objsearch_core::util::rng::Rng;
use objsearch_core::util::streams;
use objsearch_core::wire::Stats;
use objsearch_core::Pose;
use rayon::prelude::*;
use serde::Serialize;
use std::path::PathBuf;

/// Why an evaluation could not run or stopped.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The target class has zero or several objects in the world.
    #[error("{world}: no unique object of the target class")]
    NoTarget {
        /// World name.
        world: String,
    },
    /// Fewer start cells than episodes.
    #[error("{world}: only {cells} start cells out of the target's view, {asked} episodes asked")]
    TooFewStarts {
        /// World name.
        world: String,
        /// Reachable cells out of the target's view.
        cells: usize,
        /// Episodes asked for.
        asked: usize,
    },
    /// A remote brain failed outside an episode (QEMU did not start, or the
    /// in-process firmware refused its embedded weights).
    #[error(transparent)]
    Brain(#[from] BrainError),
    /// A world does not fit the firmware's board (checked before any
    /// episode runs).
    #[error(transparent)]
    TooLarge(#[from] CapacityError),
    /// A remote brain failed during an episode.
    #[error("{world} {method} episode {episode}: {reason}")]
    Remote {
        /// World name.
        world: String,
        /// Method name.
        method: String,
        /// Episode index.
        episode: usize,
        /// What failed.
        reason: String,
    },
}

/// `n` distinct start poses for `world` and `target`, from `seed`.
pub fn start_poses(
    world: &World,
    target: u8,
    n: usize,
    seed: u64,
    cfg: &EpisodeConfig,
) -> Result<Vec<Pose>, EvalError> {
    let t = world.target(target).ok_or_else(|| EvalError::NoTarget {
        world: world.name.clone(),
    })?;
    let views = viewpoints(world, t.cell, &cfg.sensor.camera);
    let mut cells: Vec<usize> = (0..world.grid.len())
        .filter(|&c| world.grid.is_reachable(c) && !views.contains(&c))
        .collect();
    if cells.len() < n {
        return Err(EvalError::TooFewStarts {
            world: world.name.clone(),
            cells: cells.len(),
            asked: n,
        });
    }
    let mut rng = Rng::with_stream(seed, streams::EVAL_STARTS);
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let j = i + rng.below((cells.len() - i) as u32) as usize;
        cells.swap(i, j);
        let (x, y) = world.grid.center(cells[i]);
        let yaw = (rng.unit() * 2.0 - 1.0) * std::f32::consts::PI;
        out.push(Pose { x, y, yaw });
    }
    Ok(out)
}

/// The per-episode seed: shared by all methods.
pub fn episode_seed(seed: u64, world_index: usize, episode: usize) -> u64 {
    let mut r = Rng::with_stream(seed ^ ((world_index as u64) << 32), episode as u64);
    ((r.next_u32() as u64) << 32) | r.next_u32() as u64
}

/// Mean and standard error (sample std / √n; 0 for n < 2).
pub fn mean_se(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    if xs.is_empty() {
        return (0.0, 0.0);
    }
    let mean = xs.iter().sum::<f64>() / n;
    if xs.len() < 2 {
        return (mean, 0.0);
    }
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// Means over a method's own successes.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct OwnStats {
    /// Mean primitives.
    pub actions_mean: f64,
    /// Mean distance, metres.
    pub distance_mean: f64,
}

/// Mean ± SE over the joint-success episodes.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct JointStats {
    /// Joint-success episodes.
    pub episodes: usize,
    /// Mean primitives.
    pub actions_mean: f64,
    /// SE of primitives.
    pub actions_se: f64,
    /// Mean distance, metres.
    pub distance_mean: f64,
    /// SE of distance.
    pub distance_se: f64,
}

/// One method on one world.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct MethodResult {
    /// Method name.
    pub method: String,
    /// Episodes run.
    pub episodes: usize,
    /// Successes.
    pub successes: usize,
    /// Success rate.
    pub sr: f64,
    /// `Found` on the wrong cell.
    pub false_declarations: usize,
    /// Mean SPL.
    pub spl: f64,
    /// Mean decisions per episode.
    pub decisions_mean: f64,
    /// Over own successes.
    pub own: OwnStats,
    /// Over joint successes.
    pub joint: JointStats,
    /// Summed episode wall time, seconds.
    pub wall_time_s: f64,
}

/// One world.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct WorldResult {
    /// World name.
    pub name: String,
    /// `|F|`.
    pub free_cells: usize,
    /// Horizon `T` in primitives.
    pub horizon: u32,
    /// Target class name.
    pub target: String,
    /// Per method.
    pub methods: Vec<MethodResult>,
}

/// The whole evaluation.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct EvalResult {
    /// Eval seed.
    pub seed: u64,
    /// Softmax temperature used.
    pub temperature: f32,
    /// Per world.
    pub worlds: Vec<WorldResult>,
    /// Every episode: (world, method index, episode index, result).
    #[serde(skip)]
    pub episodes: Vec<(usize, usize, usize, EpisodeResult)>,
    /// The firmware's measurements, when it decided.
    pub mcu: Option<McuReport>,
}

/// What the firmware measured over an eval run (`--brain qemu|firmware`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct McuReport {
    /// The firmware's counters (instruction counts are zero in-process).
    pub stats: Stats,
    /// Frames the host resent.
    pub resends: u64,
}

/// Who decides.
#[derive(Clone, Debug, Default)]
pub enum BrainSpec {
    /// The core in-process (parallel episodes).
    #[default]
    Native,
    /// A board's firmware application linked in-process, behind a
    /// simulated link with optional byte faults (episodes in sequence).
    Firmware {
        /// The board (its capacities).
        board: Board,
        /// Byte faults on the link.
        faults: Option<Faults>,
    },
    /// A board's firmware ELF in QEMU (episodes in sequence).
    Qemu {
        /// The board (its QEMU machine and serial port).
        board: Board,
        /// The ELF.
        elf: PathBuf,
        /// Where QEMU's output (defmt over semihosting) goes.
        log: PathBuf,
    },
}

/// A method as evaluated: a name for the tables, the core policy, and for
/// BBDPS the network to use on each world (index-aligned with the worlds).
#[derive(Clone)]
pub struct MethodSpec {
    /// Table name (`rws`, …, `bbdps`, `bbdps-geodesic5`).
    pub name: String,
    /// The policy.
    pub method: Method,
    /// Per world, the BBDPS network (ignored by other methods).
    pub nets: Vec<crate::net::qnet::HostNet>,
    /// BBUMS's weights and reading (ignored by other methods).
    pub bbums: BbumsWeights,
    /// A policy outside the harness choosing BBDPS's goals (Python
    /// methods), on the native brain only.
    pub external: Option<crate::episode::external::External>,
}

impl MethodSpec {
    /// A baseline (no network).
    pub fn plain(method: Method) -> Self {
        Self {
            name: method.name().to_string(),
            method,
            nets: Vec::new(),
            bbums: BbumsWeights::DEFAULT,
            external: None,
        }
    }

    /// BBUMS with `weights`, named `name` in tables.
    pub fn bbums(name: &str, weights: BbumsWeights) -> Self {
        Self {
            name: name.to_string(),
            bbums: weights,
            ..Self::plain(Method::Bbums)
        }
    }
}

/// What to evaluate.
pub struct EvalSpec<'a> {
    /// Worlds, each with the target to search for.
    pub worlds: &'a [(World, u8)],
    /// Methods.
    pub methods: &'a [MethodSpec],
    /// Episodes per world.
    pub episodes: usize,
    /// Seed.
    pub seed: u64,
    /// Episode configuration.
    pub cfg: EpisodeConfig,
    /// Who decides.
    pub brain: BrainSpec,
}

impl BrainSpec {
    /// The firmware's board, for a remote brain.
    pub fn board(&self) -> Option<Board> {
        match self {
            BrainSpec::Native => None,
            BrainSpec::Firmware { board, .. } | BrainSpec::Qemu { board, .. } => Some(*board),
        }
    }
}

/// Whether every world fits the spec's board, with each method's network
/// (for BBDPS, the DQN's scratch): the first that does not, in words ("map
/// willow-full has 36036 cells; board f405 holds 4096"). Always fine for
/// the native brain.
pub fn check_capacity(spec: &EvalSpec) -> Result<(), CapacityError> {
    let Some(board) = spec.brain.board() else {
        return Ok(());
    };
    let holder = format!("board {board}");
    for (wi, (w, _)) in spec.worlds.iter().enumerate() {
        for m in spec.methods {
            let channels = match (m.method, m.nets.get(wi)) {
                (Method::Bbdps, Some(net)) if !matches!(net, crate::net::qnet::HostNet::None) => {
                    Some(objsearch_core::policy::QNetwork::channels(net))
                }
                _ => None,
            };
            check_fits(&board.capacity(), &holder, w, channels)?;
        }
    }
    Ok(())
}

/// Run the protocol. `progress` is called once per finished episode. On a
/// firmware brain every world must fit the board ([`check_capacity`]), or
/// nothing runs.
pub fn evaluate(spec: &EvalSpec, progress: &(dyn Fn() + Sync)) -> Result<EvalResult, EvalError> {
    check_capacity(spec)?;
    let mut starts = Vec::new();
    for (w, t) in spec.worlds {
        starts.push(start_poses(w, *t, spec.episodes, spec.seed, &spec.cfg)?);
    }
    let mut tasks = Vec::new();
    for wi in 0..spec.worlds.len() {
        for mi in 0..spec.methods.len() {
            for e in 0..spec.episodes {
                tasks.push((wi, mi, e));
            }
        }
    }
    let (results, mcu) = run_tasks(spec, &tasks, &starts, progress)?;
    let episodes: Vec<_> = tasks
        .iter()
        .zip(results)
        .map(|(&(w, m, e), r)| (w, m, e, r))
        .collect();
    let worlds = (0..spec.worlds.len())
        .map(|wi| world_result(spec, wi, &episodes))
        .collect();
    Ok(EvalResult {
        seed: spec.seed,
        temperature: spec.cfg.search.perception.temperature,
        worlds,
        episodes,
        mcu,
    })
}

/// Every task's episode, on the spec's brain (in parallel for the native
/// one), and the firmware's measurements for a remote brain.
fn run_tasks(
    spec: &EvalSpec,
    tasks: &[Task],
    starts: &[Vec<Pose>],
    progress: &(dyn Fn() + Sync),
) -> Result<(Vec<EpisodeResult>, Option<McuReport>), EvalError> {
    let cfg_of = |wi: usize, mi: usize| {
        let mut cfg = spec.cfg.clone();
        cfg.net = spec.methods[mi]
            .nets
            .get(wi)
            .cloned()
            .unwrap_or(crate::net::qnet::HostNet::None);
        cfg.bbums = spec.methods[mi].bbums;
        cfg.external = spec.methods[mi].external.clone();
        cfg
    };
    match &spec.brain {
        BrainSpec::Native => {
            let rs = tasks
                .par_iter()
                .map(|&(wi, mi, e)| {
                    let (w, t) = &spec.worlds[wi];
                    let mut cfg = cfg_of(wi, mi);
                    if let Some(x) = &mut cfg.external {
                        x.key = crate::episode::external::EpisodeKey {
                            world: wi,
                            episode: e,
                        };
                    }
                    let r = run_episode(
                        w,
                        spec.methods[mi].method,
                        *t,
                        starts[wi][e],
                        episode_seed(spec.seed, wi, e),
                        &cfg,
                        None,
                    );
                    progress();
                    r
                })
                .collect();
            Ok((rs, None))
        }
        BrainSpec::Firmware { board, faults } => {
            let mut b = LinkBrain::for_board(InProcess::on(*board, *faults)?, *board);
            b.chunked = faults.is_some();
            let rs = remote_episodes(spec, tasks, starts, &cfg_of, &mut b, progress)?;
            let mcu = McuReport {
                stats: b.link.stats(),
                resends: b.resends,
            };
            Ok((rs, Some(mcu)))
        }
        BrainSpec::Qemu { board, elf, log } => {
            let mut b = LinkBrain::for_board(Qemu::start(*board, elf, log, QEMU_TIMEOUT)?, *board);
            let rs = remote_episodes(spec, tasks, starts, &cfg_of, &mut b, progress)?;
            let mcu = McuReport {
                stats: b.stats()?,
                resends: b.resends,
            };
            Ok((rs, Some(mcu)))
        }
    }
}

/// One world's metrics from the finished episodes.
fn world_result(
    spec: &EvalSpec,
    wi: usize,
    episodes: &[(usize, usize, usize, EpisodeResult)],
) -> WorldResult {
    let (w, t) = &spec.worlds[wi];
    let of = |mi: usize| -> Vec<&EpisodeResult> {
        episodes
            .iter()
            .filter(|(w2, m2, _, _)| *w2 == wi && *m2 == mi)
            .map(|x| &x.3)
            .collect()
    };
    let joint: Vec<usize> = (0..spec.episodes)
        .filter(|&e| (0..spec.methods.len()).all(|mi| of(mi)[e].success()))
        .collect();
    let methods = spec
        .methods
        .iter()
        .enumerate()
        .map(|(mi, m)| method_result(&m.name, &of(mi), &joint))
        .collect();
    let free = w.grid.reachable_count();
    WorldResult {
        name: w.name.clone(),
        free_cells: free,
        horizon: (spec.cfg.search.horizon_factor * free as f32) as u32,
        target: objsearch_core::COCO_CLASSES[*t as usize].to_string(),
        methods,
    }
}

/// One method's metrics on one world: `rs` its episodes in order, `joint`
/// the indices of the episodes every method solved.
fn method_result(name: &str, rs: &[&EpisodeResult], joint: &[usize]) -> MethodResult {
    let own: Vec<&&EpisodeResult> = rs.iter().filter(|r| r.success()).collect();
    let n = rs.len().max(1) as f64;
    let ja: Vec<f64> = joint.iter().map(|&e| rs[e].primitives as f64).collect();
    let jd: Vec<f64> = joint.iter().map(|&e| rs[e].distance as f64).collect();
    let (am, ase) = mean_se(&ja);
    let (dm, dse) = mean_se(&jd);
    MethodResult {
        method: name.to_string(),
        episodes: rs.len(),
        successes: own.len(),
        sr: own.len() as f64 / n,
        false_declarations: rs
            .iter()
            .filter(|r| r.outcome == Outcome::FalseDeclaration)
            .count(),
        spl: rs.iter().map(|r| r.spl as f64).sum::<f64>() / n,
        decisions_mean: rs.iter().map(|r| r.decisions as f64).sum::<f64>() / n,
        own: OwnStats {
            actions_mean: mean_se(&own.iter().map(|r| r.primitives as f64).collect::<Vec<_>>()).0,
            distance_mean: mean_se(&own.iter().map(|r| r.distance as f64).collect::<Vec<_>>()).0,
        },
        joint: JointStats {
            episodes: joint.len(),
            actions_mean: am,
            actions_se: ase,
            distance_mean: dm,
            distance_se: dse,
        },
        wall_time_s: rs.iter().map(|r| r.wall).sum(),
    }
}

/// The longest the host waits for one reply from QEMU (a decision is a few
/// million instructions; QEMU runs several million a second).
pub const QEMU_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(60);

type Task = (usize, usize, usize);

/// Episodes in sequence on one remote brain. A remote failure (the link or
/// the MCU refusing) stops the run with its reason.
fn remote_episodes(
    spec: &EvalSpec,
    tasks: &[Task],
    starts: &[Vec<Pose>],
    cfg_of: &dyn Fn(usize, usize) -> EpisodeConfig,
    brain: &mut dyn Brain,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<EpisodeResult>, EvalError> {
    let mut out = Vec::with_capacity(tasks.len());
    for &(wi, mi, e) in tasks {
        let (w, t) = &spec.worlds[wi];
        let m = &spec.methods[mi];
        let (r, err) = run_episode_on(
            w,
            m.method,
            *t,
            starts[wi][e],
            episode_seed(spec.seed, wi, e),
            &cfg_of(wi, mi),
            Some(Box::new(&mut *brain)),
            None,
        );
        if let Some(reason) = err {
            return Err(EvalError::Remote {
                world: w.name.clone(),
                method: m.name.clone(),
                episode: e,
                reason: reason.to_string(),
            });
        }
        out.push(r);
        progress();
    }
    Ok(out)
}

/// The firmware's measurements as markdown.
pub fn mcu_table(m: &McuReport) -> String {
    let s = &m.stats;
    let mean = |t: u64, n: u32| if n == 0 { 0 } else { t / n as u64 };
    format!(
        "Firmware measurements (instructions from SysTick under QEMU -icount shift=0; \
         zero for the in-process firmware, which has no clock)\n\n\
         | quantity | mean | max | count |\n|---|---|---|---|\n\
         | step (belief update with visibility) | {} | {} | {} |\n\
         | decision (goal selection, incl. DQN) | {} | {} | {} |\n\
         | DQN forward pass (BBDPS) | – | {} | – |\n\n\
         stack high-water mark {} B; frames dropped by the MCU {}, retried observations {}, host resends {}\n",
        mean(s.step_total, s.steps),
        s.step_max,
        s.steps,
        mean(s.decision_total, s.decisions),
        s.decision_max,
        s.decisions,
        s.dqn_max,
        s.stack_used,
        s.dropped_frames,
        s.retries,
        m.resends
    )
}

/// The paper's two tables (and our extra columns) as markdown.
pub fn tables(r: &EvalResult) -> String {
    let mut s = String::new();
    let methods: Vec<String> = r.worlds.first().map_or(vec![], |w| {
        w.methods.iter().map(|m| m.method.clone()).collect()
    });
    s.push_str("Success rate (Table I)\n\n| world | target |");
    for m in &methods {
        s.push_str(&format!(" {} |", m.to_uppercase()));
    }
    s.push_str("\n|---|---|");
    for _ in &methods {
        s.push_str("---|");
    }
    s.push('\n');
    for w in &r.worlds {
        s.push_str(&format!("| {} | {} |", w.name, w.target));
        for m in &w.methods {
            s.push_str(&format!(" {:.2} |", m.sr));
        }
        s.push('\n');
    }
    for w in &r.worlds {
        let joint = w.methods.first().map_or(0, |m| m.joint.episodes);
        s.push_str(&format!(
            "\nEfficiency over joint-success episodes (Table II), {}: {} joint of {} episodes, |F| = {}, T = {}\n\n",
            w.name,
            joint,
            w.methods.first().map_or(0, |m| m.episodes),
            w.free_cells,
            w.horizon
        ));
        s.push_str("| method | actions (joint) | distance m (joint) | actions (own) | distance m (own) | SPL | false decl. | decisions/ep | wall s |\n");
        s.push_str("|---|---|---|---|---|---|---|---|---|\n");
        for m in &w.methods {
            s.push_str(&format!(
                "| {} | {:.2} ± {:.2} | {:.2} ± {:.2} | {:.2} | {:.2} | {:.3} | {} | {:.1} | {:.2} |\n",
                m.method.to_uppercase(),
                m.joint.actions_mean,
                m.joint.actions_se,
                m.joint.distance_mean,
                m.joint.distance_se,
                m.own.actions_mean,
                m.own.distance_mean,
                m.spl,
                m.false_declarations,
                m.decisions_mean,
                m.wall_time_s
            ));
        }
    }
    s
}

/// Per-episode CSV.
pub fn episodes_csv(r: &EvalResult, worlds: &[(World, u8)], methods: &[MethodSpec]) -> String {
    let mut s = String::from("world,method,episode,outcome,primitives,distance_m,decisions,found_cell,shortest_m,spl,dropped\n");
    for (wi, m, e, ep) in &r.episodes {
        s.push_str(&format!(
            "{},{},{},{:?},{},{:.3},{},{},{:.3},{:.4},{}\n",
            worlds[*wi].0.name,
            methods[*m].name,
            e,
            ep.outcome,
            ep.primitives,
            ep.distance,
            ep.decisions,
            ep.found_cell.map_or(String::new(), |c| c.to_string()),
            ep.shortest,
            ep.spl,
            ep.dropped
        ));
    }
    s
}
