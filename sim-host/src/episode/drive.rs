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
//! itself, split at every frame between its two halves
//! ([`Episode::think`], then [`Episode::apply`] with the caller's
//! primitive), so collisions, success and the result are the protocol's.
//!
//! The reward is the decision level's, per primitive: `−step_cost` per
//! primitive, `+success_reward` at a successful end.

use crate::brain::Native;
use crate::episode::env::{EnvConfig, EnvError, Start};
use crate::episode::{Episode, EpisodeResult, Outcome};
use crate::net::qnet::HostNet;
use crate::world::World;
use objsearch_core::map::grid::CellId;
use objsearch_core::motion::Primitive;
use objsearch_core::policy::tensor::TensorRows;
use objsearch_core::policy::Method;
use objsearch_core::searcher::Step;
use objsearch_core::Pose;
use std::sync::Arc;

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

/// A running episode, and whether it waits for the caller's primitive.
struct Run {
    ep: Episode<'static, Native>,
    waiting: bool,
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
        self.result = None;
        let brain = Native::new(&self.world, Method::Pcss, HostNet::None);
        let ep = Episode::with_brain(
            self.world.clone(),
            Method::Pcss,
            start.target,
            start.pose,
            start.seed,
            &self.cfg.episode,
            brain,
        );
        self.run = Some(Run { ep, waiting: false });
        Ok(self.next()?.frame)
    }

    /// Execute `p`, then observe: the next frame, or the end.
    pub fn step(&mut self, p: Primitive) -> Result<DriveStep, EnvError> {
        let run = self.run.as_mut().ok_or(EnvError::NoDecision)?;
        if !run.waiting {
            return Err(EnvError::NoDecision);
        }
        run.waiting = false;
        run.ep.apply(Step::Act(p));
        let mut s = self.next()?;
        s.reward -= self.cfg.step_cost;
        Ok(s)
    }

    /// The last episode's result, once it ended.
    pub fn result(&self) -> Option<&EpisodeResult> {
        self.result.as_ref()
    }

    /// Observe a frame: the searcher fuses it and suggests a primitive (the
    /// frame handed to the caller), or the episode ends.
    fn next(&mut self) -> Result<DriveStep, EnvError> {
        let run = self.run.as_mut().ok_or(EnvError::NoDecision)?;
        match run.ep.think() {
            Some(Step::Act(suggested)) => {
                let frame = frame(&run.ep, suggested)?;
                run.waiting = true;
                return Ok(DriveStep {
                    frame: Some(frame),
                    reward: 0.0,
                });
            }
            Some(end) => {
                run.ep.apply(end);
            }
            None => {}
        }
        let run = self.run.take().ok_or(EnvError::NoDecision)?;
        let result = run.ep.result();
        let reward = if result.outcome == Outcome::Success {
            self.cfg.success_reward
        } else {
            0.0
        };
        self.result = Some(result);
        Ok(DriveStep {
            frame: None,
            reward,
        })
    }
}

/// The frame the caller sees after the searcher fused it: `T_t`'s four
/// planes, the pose, the detections and the searcher's own primitive.
fn frame(ep: &Episode<'_, Native>, suggested: Primitive) -> Result<Frame, EnvError> {
    let s = &ep.brain.searcher;
    let pose = ep.pose;
    let cell = s.grid().cell_at(pose.x, pose.y).unwrap_or(0);
    let rows = TensorRows::new(
        s.grid().view(),
        s.belief().view(),
        s.field().view(),
        s.target_index(),
        CellId(cell as u16),
        4,
    )
    .map_err(|e| EnvError::Stopped(format!("the frame's tensor: {e:?}")))?;
    let (w, h) = (s.grid().width() as usize, s.grid().height() as usize);
    Ok(Frame {
        tensor: crate::net::qnet::planes(&rows, w, h, 4),
        pose,
        detections: ep.last_frame.len(),
        suggested,
    })
}
