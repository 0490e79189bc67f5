//! The decision-level environment of BBDPS training (Sec. III-C d), in the
//! shape of a gym environment: [`SearchEnv::reset`] starts an episode and
//! returns the first decision's state, [`SearchEnv::step`] takes a goal,
//! runs primitives until the searcher needs the next goal or the episode
//! ends, and returns the next state and the reward
//! `r_t = −0.01 · n_prim + 1_succ`.
//!
//! - **State** `s_t`: the tensor `T_t` (the network's input planes, as bytes)
//!   and the admissible, reachable centroids `U(s_t)`: the goals `step`
//!   accepts, in cluster order.
//! - **Decision points** are the searcher's own: whenever it has no goal
//!   (reached, its cluster visited on the way, blocked or unreachable, a new
//!   cluster level) it asks BBDPS, and the environment hands that question
//!   to the caller. A search with nothing selectable is not a decision.
//! - **Termination**: the searcher's `Found` (success if within the success
//!   radius, Sec. IV-A) or `GaveUp` at the horizon `0.75 |F|`.
//!
//! The searcher hands each decision out (the core's `Step::Decide`,
//! answered by `Searcher::choose`), so the episode simply pauses between two
//! calls: `step` answers the pending decision and runs the episode to the
//! next one. An episode is a function of its start and its goals.

use crate::brain::{Decision, Native};
use crate::episode::{Episode, EpisodeConfig, EpisodeResult, Outcome};
use crate::world::World;
use objsearch_core::policy::{Choice, Method};
use objsearch_core::searcher::Step;
use objsearch_core::util::rng::Rng;
use objsearch_core::util::streams;
use objsearch_core::Pose;
use std::sync::Arc;

/// Why the environment could not reset or step.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvError {
    /// The world has no training targets to draw from.
    #[error("{world}: no training targets")]
    NoTargets {
        /// World name.
        world: String,
    },
    /// The world has no reachable cell to start from.
    #[error("{world}: no reachable start cell")]
    NoStart {
        /// World name.
        world: String,
    },
    /// `step` without a pending decision (before `reset`, or after the end).
    #[error("step needs a decision: call reset first, and not after the episode ended")]
    NoDecision,
    /// The goal is not one of the state's admissible centroids.
    #[error("goal cell {goal} is not one of the state's admissible centroids {admissible:?}")]
    Inadmissible {
        /// The goal asked for.
        goal: u16,
        /// The admissible centroid cells.
        admissible: Vec<u16>,
    },
    /// The episode ended in an error (the searcher refused a frame or a
    /// goal).
    #[error("the episode ended in an error: {0}")]
    Stopped(String),
}

/// The environment's parameters.
#[derive(Clone)]
pub struct EnvConfig {
    /// The episode (sensor, searcher, success radius). Its `net` only names
    /// weights for remote brains and is unused here; its ε is set to 0, as
    /// exploration is the caller's.
    pub episode: EpisodeConfig,
    /// Input planes of the state (the network's variant: 4 or 5).
    pub channels: usize,
    /// Reward per primitive, negated. Paper: 0.01.
    pub step_cost: f32,
    /// Reward of a successful end. Paper: 1.
    pub success_reward: f32,
}

impl Default for EnvConfig {
    fn default() -> Self {
        Self {
            episode: EpisodeConfig::default(),
            channels: 4,
            step_cost: 0.01,
            success_reward: 1.0,
        }
    }
}

/// A decision state.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    /// `T_t`: `channels` planes of `width × height` bytes (`x · 255`),
    /// channel-major, as the Q-network reads them.
    pub tensor: Vec<u8>,
    /// Cells of the admissible, reachable centroids, in cluster order; never
    /// empty.
    pub admissible: Vec<u16>,
}

/// What a step returns.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvStep {
    /// The next decision's state; `None` when the episode ended.
    pub state: Option<State>,
    /// `r_t`: −`step_cost` per primitive since the decision, plus
    /// `success_reward` if the episode ended in success.
    pub reward: f32,
}

impl EnvStep {
    /// Whether the episode ended (the transition is terminal).
    pub fn done(&self) -> bool {
        self.state.is_none()
    }
}

/// Where and for what an episode starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Start {
    /// COCO id of the target class.
    pub target: u8,
    /// Start pose.
    pub pose: Pose,
    /// The searcher's and the sensor's seed.
    pub seed: u64,
}

impl Start {
    /// For `target`: a uniformly drawn reachable cell's centre, a uniform
    /// heading and an episode seed, drawn from `rng` in that order.
    pub fn random(world: &World, target: u8, rng: &mut Rng) -> Result<Self, EnvError> {
        let cells: Vec<usize> = (0..world.grid.len())
            .filter(|&c| world.grid.is_reachable(c))
            .collect();
        if cells.is_empty() {
            return Err(EnvError::NoStart {
                world: world.name.clone(),
            });
        }
        let (x, y) = world
            .grid
            .center(cells[rng.below(cells.len() as u32) as usize]);
        let yaw = (rng.unit() * 2.0 - 1.0) * std::f32::consts::PI;
        let seed = ((rng.next_u32() as u64) << 32) | rng.next_u32() as u64;
        Ok(Self {
            target,
            pose: Pose { x, y, yaw },
            seed,
        })
    }

    /// A training episode (Sec. IV-C) from `seed`'s own stream: one of the
    /// world's training targets uniformly (never the held-out eval target),
    /// then [`Start::random`].
    pub fn draw(world: &World, seed: u64) -> Result<Self, EnvError> {
        let targets = &world.training_targets;
        if targets.is_empty() {
            return Err(EnvError::NoTargets {
                world: world.name.clone(),
            });
        }
        let mut rng = Rng::with_stream(seed, streams::TRAINING_START);
        let target = targets[rng.below(targets.len() as u32) as usize];
        Self::random(world, target, &mut rng)
    }
}

/// The decision-level environment on one world.
pub struct SearchEnv {
    world: Arc<World>,
    cfg: EnvConfig,
    run: Option<Run>,
    result: Option<EpisodeResult>,
}

/// A running episode and its pending decision (with the primitives executed
/// when it was handed out).
struct Run {
    ep: Episode<'static, Native>,
    pending: Option<(Decision, u32)>,
}

impl SearchEnv {
    /// An environment on `world`; no episode runs until [`SearchEnv::reset`].
    pub fn new(world: Arc<World>, cfg: EnvConfig) -> Self {
        Self {
            world,
            cfg,
            run: None,
            result: None,
        }
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Start a training episode drawn from `seed` ([`Start::draw`]). Returns
    /// the first decision's state, or `None` if the episode ended before its
    /// first decision.
    pub fn reset(&mut self, seed: u64) -> Result<Option<State>, EnvError> {
        let start = Start::draw(&self.world, seed)?;
        self.reset_to(start)
    }

    /// Start an episode at `start` (ending any running one).
    pub fn reset_to(&mut self, start: Start) -> Result<Option<State>, EnvError> {
        self.result = None;
        let mut cfg = self.cfg.episode.clone();
        cfg.search.epsilon = 0.0;
        let brain = Native::deferred(&self.world);
        let ep = Episode::with_brain(
            self.world.clone(),
            Method::Bbdps,
            start.target,
            start.pose,
            start.seed,
            &cfg,
            brain,
        );
        self.run = Some(Run { ep, pending: None });
        Ok(self.next(0)?.state)
    }

    /// Go to `goal` (one of the pending state's admissible cells): run
    /// primitives until the next decision or the end.
    pub fn step(&mut self, goal: u16) -> Result<EnvStep, EnvError> {
        let run = self.run.as_mut().ok_or(EnvError::NoDecision)?;
        let (decision, primitives) = run.pending.take().ok_or(EnvError::NoDecision)?;
        let Some(m) = decision.cluster_of(goal) else {
            let admissible = decision.cells.clone();
            run.pending = Some((decision, primitives));
            return Err(EnvError::Inadmissible { goal, admissible });
        };
        if let Err(e) = run.ep.choose(Choice::Goal(m)) {
            self.run = None;
            return Err(EnvError::Stopped(e.to_string()));
        }
        self.next(primitives)
    }

    /// The last episode's result, once it ended.
    pub fn result(&self) -> Option<&EpisodeResult> {
        self.result.as_ref()
    }

    /// Run the episode to its next decision or its end; `since` primitives
    /// had been executed at the previous decision.
    fn next(&mut self, since: u32) -> Result<EnvStep, EnvError> {
        let (cost, channels) = (self.cfg.step_cost, self.cfg.channels);
        let run = self.run.as_mut().ok_or(EnvError::NoDecision)?;
        while !run.ep.is_done() {
            if run.ep.advance() != Some(Step::Decide) {
                continue;
            }
            let decision = run.ep.decision(channels).ok_or_else(|| {
                EnvError::Stopped(format!("no {channels}-plane state for the decision"))
            })?;
            let primitives = run.ep.primitives();
            let state = State {
                tensor: decision.tensor.clone(),
                admissible: decision.cells.clone(),
            };
            run.pending = Some((decision, primitives));
            return Ok(EnvStep {
                state: Some(state),
                reward: -cost * primitives.saturating_sub(since) as f32,
            });
        }
        let run = self.run.take().ok_or(EnvError::NoDecision)?;
        // An episode that ended in an error (`Outcome::Error`) ends the
        // transition as a failure, like any other end.
        let result = run.ep.result();
        let bonus = if result.outcome == Outcome::Success {
            self.cfg.success_reward
        } else {
            0.0
        };
        let reward = -cost * result.primitives.saturating_sub(since) as f32 + bonus;
        self.result = Some(result);
        Ok(EnvStep {
            state: None,
            reward,
        })
    }
}
