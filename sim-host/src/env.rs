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
//! The searcher asks for its goal from inside its step, so the episode runs
//! on a thread of its own that pauses at every question: `step` hands the
//! goal over and waits for the next question or the end. Exactly one side
//! runs at a time, so an episode is a function of its start and its goals.

use crate::brain::Native;
use crate::episode::{Episode, EpisodeConfig, EpisodeResult, Outcome};
use crate::world::World;
use objsearch_core::nn::InputRows;
use objsearch_core::policy::{Method, QNetwork};
use objsearch_core::util::rng::Rng;
use objsearch_core::Pose;
use std::cell::Cell;
use std::rc::Rc;
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::Arc;
use std::thread::JoinHandle;

/// Seed stream of [`Start::draw`].
const START_STREAM: u64 = 0x5ea7;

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
    /// The episode thread could not be started.
    #[error("starting the episode thread: {0}")]
    Spawn(String),
    /// The episode thread ended without a result.
    #[error("the episode thread ended without a result")]
    Stopped,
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
        let mut rng = Rng::with_stream(seed, START_STREAM);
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

/// A running episode: its thread and the two ends of the hand-over.
struct Run {
    goals: Sender<u16>,
    events: Receiver<Event>,
    thread: JoinHandle<()>,
    /// The pending decision: its admissible goals and primitives so far.
    pending: Option<(Vec<u16>, u32)>,
}

/// What the episode thread reports.
enum Event {
    /// The searcher needs a goal; `primitives` executed so far.
    Decide { state: State, primitives: u32 },
    /// The episode ended.
    End(EpisodeResult),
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
        self.stop();
        self.result = None;
        let (goals, goal_rx) = channel();
        let (event_tx, events) = channel();
        let (world, mut cfg) = (self.world.clone(), self.cfg.episode.clone());
        cfg.search.epsilon = 0.0;
        let channels = self.cfg.channels;
        let thread = std::thread::Builder::new()
            .name("search-env".into())
            .stack_size(crate::THREAD_STACK)
            .spawn(move || play(&world, &cfg, start, channels, event_tx, goal_rx))
            .map_err(|e| EnvError::Spawn(e.to_string()))?;
        self.run = Some(Run {
            goals,
            events,
            thread,
            pending: None,
        });
        Ok(self.next(0)?.state)
    }

    /// Go to `goal` (one of the pending state's admissible cells): run
    /// primitives until the next decision or the end.
    pub fn step(&mut self, goal: u16) -> Result<EnvStep, EnvError> {
        let run = self.run.as_mut().ok_or(EnvError::NoDecision)?;
        let (admissible, primitives) = run.pending.take().ok_or(EnvError::NoDecision)?;
        if !admissible.contains(&goal) {
            run.pending = Some((admissible.clone(), primitives));
            return Err(EnvError::Inadmissible { goal, admissible });
        }
        // The thread waits for this goal; if it has gone, `next` says why.
        let _ = run.goals.send(goal);
        self.next(primitives)
    }

    /// The last episode's result, once it ended.
    pub fn result(&self) -> Option<&EpisodeResult> {
        self.result.as_ref()
    }

    /// Wait for the thread's next event; `since` primitives had been
    /// executed at the previous decision.
    fn next(&mut self, since: u32) -> Result<EnvStep, EnvError> {
        let cost = self.cfg.step_cost;
        let run = self.run.as_mut().ok_or(EnvError::Stopped)?;
        match run.events.recv() {
            Ok(Event::Decide { state, primitives }) => {
                run.pending = Some((state.admissible.clone(), primitives));
                Ok(EnvStep {
                    state: Some(state),
                    reward: -cost * primitives.saturating_sub(since) as f32,
                })
            }
            Ok(Event::End(result)) => {
                let bonus = if result.outcome == Outcome::Success {
                    self.cfg.success_reward
                } else {
                    0.0
                };
                let reward = -cost * result.primitives.saturating_sub(since) as f32 + bonus;
                self.result = Some(result);
                self.stop();
                Ok(EnvStep {
                    state: None,
                    reward,
                })
            }
            // The thread ended without a result: `stop` passes a panic on.
            Err(_) => {
                self.stop();
                Err(EnvError::Stopped)
            }
        }
    }

    /// End the running episode, if any, and wait for its thread. A panic on
    /// that thread resumes here.
    fn stop(&mut self) {
        if let Some(run) = self.run.take() {
            drop(run.goals);
            drop(run.events);
            if let Err(panic) = run.thread.join() {
                std::panic::resume_unwind(panic);
            }
        }
    }
}

impl Drop for SearchEnv {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            self.stop();
        }
    }
}

/// The episode thread: BBDPS on the core in-process, its network replaced
/// by the hand-over ([`AskCaller`]); reports the result at the end.
fn play(
    world: &World,
    cfg: &EpisodeConfig,
    start: Start,
    channels: usize,
    events: Sender<Event>,
    goals: Receiver<u16>,
) {
    let ask = AskCaller {
        channels,
        link: Rc::new(Link {
            events: events.clone(),
            goals,
            primitives: Cell::new(0),
            gone: Cell::new(false),
        }),
    };
    let link = ask.link.clone();
    let brain = Native::new(world, Method::Bbdps, ask);
    let (t, p, s) = (start.target, start.pose, start.seed);
    let mut ep = Episode::with_brain(world, Method::Bbdps, t, p, s, cfg, brain);
    while !ep.is_done() && !link.gone.get() {
        ep.advance();
        link.primitives.set(ep.primitives());
    }
    if !link.gone.get() {
        // The receiver may have gone meanwhile; then nobody wants the result.
        let _ = events.send(Event::End(ep.result()));
    }
}

/// The episode thread's end of the hand-over.
struct Link {
    events: Sender<Event>,
    goals: Receiver<u16>,
    /// Primitives executed so far (set by the thread after every frame).
    primitives: Cell<u32>,
    /// The environment stopped listening: end the episode.
    gone: Cell<bool>,
}

/// The environment left (reset or dropped) while the searcher waited.
#[derive(Debug)]
struct Gone;

/// BBDPS's "network" inside the environment: it sends the state to the
/// caller, waits for the goal and answers a Q-map whose only maximum over
/// the admissible centroids is that goal (BBDPS's ε is 0, so it takes it).
#[derive(Clone)]
struct AskCaller {
    channels: usize,
    link: Rc<Link>,
}

impl QNetwork for AskCaller {
    type Error = Gone;

    fn channels(&self) -> usize {
        self.channels
    }

    fn q_cells(
        &mut self,
        input: &dyn InputRows,
        width: u16,
        height: u16,
        cells: &[u16],
        q: &mut [f32],
    ) -> Result<(), Gone> {
        if cells.is_empty() || self.link.gone.get() {
            return Ok(());
        }
        let state = State {
            tensor: crate::qnet::planes(input, width as usize, height as usize, self.channels),
            admissible: cells.to_vec(),
        };
        let primitives = self.link.primitives.get();
        let answer = self
            .link
            .events
            .send(Event::Decide { state, primitives })
            .ok()
            .and_then(|()| self.link.goals.recv().ok());
        let Some(goal) = answer else {
            self.link.gone.set(true);
            return Err(Gone);
        };
        for (v, &c) in q.iter_mut().zip(cells) {
            *v = if c == goal { 1.0 } else { 0.0 };
        }
        Ok(())
    }
}
