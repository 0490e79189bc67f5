//! Primitive-level stepping: the caller drives the robot one motion
//! primitive at a time (Sec. IV-A's `move_forward`, `turn_left`,
//! `turn_right`) while the core keeps the belief, exactly as in an episode.
//!
//! Each frame the simulated camera observes, the core's searcher fuses the
//! detections into its Dirichlet belief (Sec. III-A/B) and ends the episode
//! with `Found` (confidence ≥ τ; a success within the success radius) or
//! `GaveUp` at the horizon `0.75 |F|` primitives. Between frames the caller
//! picks the primitive; the searcher's own choice (PCSS's, Sec. IV-B) is
//! offered as a suggestion. The episode is [`crate::episode::Episode`]
//! itself, on a thread of its own that pauses at every frame (the hand-over
//! of [`crate::env`]), so collisions, success and the result are the
//! protocol's.
//!
//! The reward is the decision level's, per primitive: `−step_cost` per
//! primitive, `+success_reward` at a successful end.

use crate::brain::{Brain, BrainError, Native, Setup};
use crate::env::{EnvConfig, EnvError, Start};
use crate::episode::{Episode, EpisodeResult, Outcome};
use crate::qnet::HostNet;
use crate::world::World;
use objsearch_core::motion::Primitive;
use objsearch_core::perception::observation::Detection;
use objsearch_core::policy::tensor::TensorRows;
use objsearch_core::policy::Method;
use objsearch_core::searcher::{Counters, Goal, Step};
use objsearch_core::Pose;
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::Arc;
use std::thread::JoinHandle;

/// What the robot sees between two primitives.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// `T_t` (4 planes of `width × height` bytes, channel-major), after this
    /// frame's fusion.
    pub tensor: Vec<u8>,
    /// The robot's pose.
    pub pose: Pose,
    /// Detections in this frame.
    pub detections: usize,
    /// The primitive the searcher would take (PCSS's path following).
    pub suggested: Primitive,
}

/// What a step returns.
#[derive(Clone, Debug, PartialEq)]
pub struct DriveStep {
    /// The next frame; `None` when the episode ended.
    pub frame: Option<Frame>,
    /// `−step_cost` for the primitive, plus `success_reward` on success.
    pub reward: f32,
}

/// The primitive-level environment on one world.
pub struct DriveEnv {
    world: Arc<World>,
    cfg: EnvConfig,
    run: Option<Run>,
    result: Option<EpisodeResult>,
}

struct Run {
    primitives: Sender<Primitive>,
    events: Receiver<Event>,
    thread: JoinHandle<()>,
    waiting: bool,
}

enum Event {
    Frame(Frame),
    End(EpisodeResult),
}

impl DriveEnv {
    /// An environment on `world`; nothing runs until [`DriveEnv::reset_to`].
    /// `cfg.channels` is ignored: frames carry the paper's four planes.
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

    /// Start an episode at `start` (ending any running one): the first
    /// frame, or `None` if the episode ended at once (target declared at the
    /// start).
    pub fn reset_to(&mut self, start: Start) -> Result<Option<Frame>, EnvError> {
        self.stop();
        self.result = None;
        let (primitives, rx) = channel();
        let (tx, events) = channel();
        let (world, cfg) = (self.world.clone(), self.cfg.episode.clone());
        let thread = std::thread::Builder::new()
            .name("drive-env".into())
            .stack_size(crate::THREAD_STACK)
            .spawn(move || {
                let brain = Driven {
                    native: Native::new(&world, Method::Pcss, HostNet::None),
                    events: tx.clone(),
                    primitives: rx,
                };
                let mut ep = Episode::with_brain(
                    &world,
                    Method::Pcss,
                    start.target,
                    start.pose,
                    start.seed,
                    &cfg,
                    brain,
                );
                ep.run(None);
                let _ = tx.send(Event::End(ep.result()));
            })
            .map_err(|e| EnvError::Spawn(e.to_string()))?;
        self.run = Some(Run {
            primitives,
            events,
            thread,
            waiting: false,
        });
        Ok(self.next()?.frame)
    }

    /// Execute `p`, then observe: the next frame, or the end.
    pub fn step(&mut self, p: Primitive) -> Result<DriveStep, EnvError> {
        let run = self.run.as_mut().ok_or(EnvError::NoDecision)?;
        if !run.waiting {
            return Err(EnvError::NoDecision);
        }
        run.waiting = false;
        let _ = run.primitives.send(p);
        let mut s = self.next()?;
        s.reward -= self.cfg.step_cost;
        Ok(s)
    }

    /// The last episode's result, once it ended.
    pub fn result(&self) -> Option<&EpisodeResult> {
        self.result.as_ref()
    }

    fn next(&mut self) -> Result<DriveStep, EnvError> {
        let run = self.run.as_mut().ok_or(EnvError::Stopped)?;
        match run.events.recv() {
            Ok(Event::Frame(frame)) => {
                run.waiting = true;
                Ok(DriveStep {
                    frame: Some(frame),
                    reward: 0.0,
                })
            }
            Ok(Event::End(result)) => {
                let reward = if result.outcome == Outcome::Success {
                    self.cfg.success_reward
                } else {
                    0.0
                };
                self.result = Some(result);
                self.stop();
                Ok(DriveStep {
                    frame: None,
                    reward,
                })
            }
            Err(_) => {
                self.stop();
                Err(EnvError::Stopped)
            }
        }
    }

    /// End the running episode, if any, and wait for its thread.
    fn stop(&mut self) {
        if let Some(run) = self.run.take() {
            drop(run.primitives);
            drop(run.events);
            if let Err(panic) = run.thread.join() {
                std::panic::resume_unwind(panic);
            }
        }
    }
}

impl Drop for DriveEnv {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            self.stop();
        }
    }
}

/// The episode's brain: the core's searcher fuses each frame and suggests a
/// primitive; the caller's primitive is the one executed. A caller that
/// left ends the episode (the brain reports an error nobody reads).
struct Driven {
    native: Native,
    events: Sender<Event>,
    primitives: Receiver<Primitive>,
}

impl Brain for Driven {
    fn start(&mut self, setup: &Setup<'_>) -> Result<(), BrainError> {
        self.native.start(setup)
    }

    fn step(&mut self, pose: Pose, detections: &[Detection]) -> Result<Step, BrainError> {
        let s = &mut self.native.searcher;
        if let Some(end) = s.observe(pose, detections).map_err(BrainError::Search)? {
            return Ok(end);
        }
        let Step::Act(suggested) = s.act(pose).map_err(BrainError::Search)? else {
            return Err(BrainError::Driven("act did not give a primitive"));
        };
        let cell = s.grid().cell_at(pose.x, pose.y).unwrap_or(0);
        let rows = TensorRows::new(
            s.grid().view(),
            s.belief().view(),
            s.field().view(),
            s.target_index(),
            objsearch_core::map::grid::CellId(cell as u16),
            4,
        )
        .map_err(|_| BrainError::Driven("the frame's tensor"))?;
        let (w, h) = (s.grid().width() as usize, s.grid().height() as usize);
        let frame = Frame {
            tensor: crate::qnet::planes(&rows, w, h, 4),
            pose,
            detections: detections.len(),
            suggested,
        };
        let gone = || BrainError::Driven("the caller left");
        self.events.send(Event::Frame(frame)).map_err(|_| gone())?;
        let p = self.primitives.recv().map_err(|_| gone())?;
        Ok(Step::Act(p))
    }

    fn counters(&self) -> Option<Counters> {
        self.native.counters()
    }

    fn goal(&self) -> Option<Goal> {
        self.native.goal()
    }
}
