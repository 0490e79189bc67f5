//! Played episodes: the seed of each training episode, BBDPS's ε-greedy
//! choice over the admissible centroids ([`act`], Sec. III-C d), one
//! episode's transitions ([`rollout`]), and the activation maxima of the
//! decision states int8 calibration runs on ([`decision_ranges`]).

use crate::episode::env::{EnvConfig, EnvError, SearchEnv, Start, State};
use crate::episode::{EpisodeConfig, EpisodeResult};
use crate::learn::buffer::Transition;
use crate::net::qnet::{ActivationMax, FloatNet};
use crate::world::World;
use objsearch_core::util::rng::Rng;
use objsearch_core::util::streams;
use rayon::prelude::*;
use std::sync::Arc;

/// The seed of training episode `e` of a run seeded `seed`.
pub fn episode_seed(seed: u64, e: usize) -> u64 {
    let mut r = Rng::with_stream(seed, streams::TRAINING_EPISODE + e as u64);
    ((r.next_u32() as u64) << 32) | r.next_u32() as u64
}

/// The goal for `state` under `net`, ε-greedily: with probability ε a
/// uniform admissible centroid (drawn from `rng`), else the one with the
/// largest Q, the first on ties, NaN never winning (BBDPS's greedy choice).
pub fn act(
    net: &FloatNet,
    state: &State,
    width: usize,
    height: usize,
    epsilon: f32,
    rng: &mut Rng,
) -> u16 {
    let u = &state.admissible;
    if epsilon > 0.0 && rng.unit() < epsilon {
        return u[rng.below(u.len() as u32) as usize];
    }
    let q = net.forward(&state.tensor, width, height, None);
    let mut best = (u[0], q[u[0] as usize]);
    for &c in &u[1..] {
        let s = q[c as usize];
        if s > best.1 || (best.1.is_nan() && !s.is_nan()) {
            best = (c, s);
        }
    }
    best.0
}

/// One played episode.
#[derive(Clone, Debug)]
pub struct Rollout {
    /// Its transitions, in order; the last is terminal.
    pub transitions: Vec<Transition>,
    /// How it ended.
    pub result: EpisodeResult,
    /// The sum of its rewards.
    pub ret: f32,
}

/// Play the episode `env` was reset to (its first state `first`) to the
/// end with `net` at ε, exploring from `rng`.
pub fn rollout(
    env: &mut SearchEnv,
    first: Option<State>,
    net: &FloatNet,
    epsilon: f32,
    rng: &mut Rng,
) -> Result<Rollout, EnvError> {
    let (w, h) = (env.world().grid.width(), env.world().grid.height());
    let mut transitions: Vec<Transition> = Vec::new();
    let mut state = first.map(Arc::new);
    while let Some(s) = state {
        let goal = act(net, &s, w as usize, h as usize, epsilon, rng);
        let step = env.step(goal)?;
        let next = step.state.map(Arc::new);
        transitions.push(Transition {
            state: s,
            action: goal,
            reward: step.reward,
            next: next.clone(),
        });
        state = next;
    }
    let result = env.result().cloned().ok_or(EnvError::NoDecision)?;
    let ret = transitions.iter().map(|t| t.reward).sum();
    Ok(Rollout {
        transitions,
        result,
        ret,
    })
}

/// The largest activations of `net` over the decision states of int8
/// calibration, and the number of states: greedy (ε = 0) episodes on the
/// training targets in turn, from random starts on their own seed stream.
/// Each episode's states are folded into its maxima as soon as it ends, so
/// memory stays one episode per thread however many `episodes` (the maxima
/// are exact, so the result does not depend on the order).
pub fn decision_ranges(
    world: &World,
    net: &FloatNet,
    episodes: usize,
    seed: u64,
    base: &EpisodeConfig,
) -> Result<(ActivationMax, usize), EnvError> {
    let env = EnvConfig {
        episode: base.clone(),
        channels: net.channels,
        ..EnvConfig::default()
    };
    let world = Arc::new(world.clone());
    let targets = &world.training_targets;
    if targets.is_empty() {
        return Err(EnvError::NoTargets {
            world: world.name.clone(),
        });
    }
    let (w, h) = (world.grid.width() as usize, world.grid.height() as usize);
    let zero = || (ActivationMax::zeros(net.channels), 0usize);
    (0..episodes)
        .into_par_iter()
        .map(|e| {
            let mut r = Rng::with_stream(seed, streams::EXPORT_CALIBRATION + e as u64);
            let start = Start::random(&world, targets[e % targets.len()], &mut r)?;
            let mut env = SearchEnv::new(world.clone(), env.clone());
            let first = env.reset_to(start)?;
            let run = rollout(&mut env, first, net, 0.0, &mut r)?;
            let mut m = ActivationMax::zeros(net.channels);
            for t in &run.transitions {
                net.forward(&t.state.tensor, w, h, Some(&mut m));
            }
            Ok((m, run.transitions.len()))
        })
        .try_reduce(zero, |(mut a, n), (b, k)| {
            a.merge(&b);
            Ok((a, n + k))
        })
}
