//! DQN training of BBDPS on the host (Sec. III-C c-d, IV-C), in the shape of
//! CleanRL's `dqn.py`: [`train`] is one loop that collects episodes in the
//! decision-level environment ([`crate::episode::env::SearchEnv`]), stores their
//! transitions in the replay buffer ([`crate::learn::buffer::ReplayBuffer`]),
//! samples batches, takes gradient steps and syncs the target network.
//!
//! - **Network**: `objsearch_core::nn`'s architecture, float weights in
//!   [`FloatNet`]; burn (`=0.22.1`, `flex` + `autodiff`) computes forward and
//!   backward passes of the batch; Adam runs on the plain weight vectors.
//! - **Episodes** ([`crate::episode::env::Start::draw`]): one of the world's three
//!   training targets (uniformly), never the held-out eval target (Sec.
//!   IV-C); a random reachable start cell and heading; horizon `0.75 |F|`.
//! - **Transitions** are decisions: `(T_t, g_t, r_t, T_{t+1})` with
//!   `r_t = n_prim · (−0.01) + 1_succ` (Sec. III-C d); the last decision of an
//!   episode is terminal.
//! - **Acting** ([`act`]): ε-greedy over the admissible centroids, the
//!   greedy choice exactly as BBDPS makes it (largest Q, first on ties).
//! - **Loss**: Huber (δ = 1) on Double-DQN targets
//!   `y = r + γ Q_target(s', argmax_{a' ∈ U(s')} Q(s', a'))`, where `U(s')`
//!   are the admissible centroids of the next decision.
//! - **Defaults** are the paper's: γ = 0.99, lr = 1e-3, batch 64, replay
//!   50 000, target update every 2 000 steps, 5 000 episodes, ε
//!   annealed linearly from 1.0 to 0.05. A "step" of the paper's decision
//!   process (Sec. III-C) is one decision, so `target_update` counts
//!   **decisions** (transitions collected), not gradient steps: the target
//!   is synced as often per episode whatever `train_every` is
//!   ([`syncs_due`]). Ours: ε reaches 0.05 at 60% of the
//!   episodes; one training step per `train_every` new transitions; episodes
//!   are collected `collect` at a time in parallel with frozen weights, each
//!   on its own seed, so a run is deterministic for its seed whatever the
//!   thread count.
//! - **Checkpoints** (JSON, host only: weights, target weights, Adam state,
//!   counters, curve) every `checkpoint_every` episodes; `--resume` continues
//!   from one with an empty replay buffer (it is not saved: 50 000 states are
//!   hundreds of MiB).

use crate::episode::env::{EnvConfig, EnvError, SearchEnv, Start, State};
use crate::episode::{EpisodeConfig, EpisodeResult};
use crate::io::files::{self, FileError};
use crate::learn::buffer::Transition;
use crate::net::qnet::{FloatNet, NetError};
use crate::world::World;
use objsearch_core::nn::Variant;
use objsearch_core::util::rng::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;
// The training loop proper (feature `train`: burn).
#[cfg(feature = "train")]
use crate::episode::Outcome;
#[cfg(feature = "train")]
use crate::learn::buffer::ReplayBuffer;
#[cfg(feature = "train")]
use crate::net::qnet::{burn_forward, burn_input, burn_params};
#[cfg(feature = "train")]
use burn::tensor::{Device, Tensor, TensorData};
#[cfg(feature = "train")]
use objsearch_core::nn::canvas;
#[cfg(feature = "train")]
use std::collections::VecDeque;
#[cfg(feature = "train")]
use std::ops::Range;

/// Seed streams: per-episode seeds, exploration, batch sampling, and the
/// starts of calibration episodes.
const EPISODE_STREAM: u64 = 0x5eed_0000;
#[cfg(feature = "train")]
const EXPLORE_STREAM: u64 = 0xe9_5100;
#[cfg(feature = "train")]
const SAMPLE_STREAM: u64 = 0x7a1e;
/// RNG stream of each episode's world in a multi-world run.
#[cfg(feature = "train")]
const WORLD_STREAM: u64 = 0x3041_0000;
const CALIBRATION_STREAM: u64 = 0xca1_0000;

/// A training configuration that cannot run, naming the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// `channels` is not a network variant.
    #[error("channels must be 4 or 5, not {0}")]
    Channels(usize),
    /// `episodes` is 0.
    #[error("episodes must be at least 1")]
    Episodes,
    /// `batch` is 0 or larger than `buffer`.
    #[error("batch ({batch}) must be between 1 and the buffer size ({buffer})")]
    Batch {
        /// Batch size.
        batch: usize,
        /// Replay capacity.
        buffer: usize,
    },
    /// `warmup` is below `batch`.
    #[error("warmup ({warmup}) must be at least the batch ({batch})")]
    WarmupBelowBatch {
        /// Warm-up transitions.
        warmup: usize,
        /// Batch size.
        batch: usize,
    },
    /// `warmup` exceeds `buffer`.
    #[error("warmup ({warmup}) cannot exceed the buffer ({buffer})")]
    WarmupAboveBuffer {
        /// Warm-up transitions.
        warmup: usize,
        /// Replay capacity.
        buffer: usize,
    },
    /// `gamma` is outside (0, 1].
    #[error("gamma must be in (0, 1], not {0}")]
    Gamma(f32),
    /// `lr` is not a positive number.
    #[error("lr must be positive, not {0}")]
    Lr(f32),
    /// `eps_start` or `eps_end` is outside [0, 1].
    #[error("eps_start ({start}) and eps_end ({end}) must be in [0, 1]")]
    Epsilon {
        /// Initial ε.
        start: f32,
        /// Final ε.
        end: f32,
    },
    /// A count that must be positive is 0 (the field's name).
    #[error("{0} must be at least 1")]
    Zero(&'static str),
}

/// A checkpoint that does not fit the architecture, naming the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CheckpointError {
    /// A number that must be finite is not (a value beyond `f32`'s range
    /// reads as infinity, and would save as `null`: the file could not be
    /// resumed again).
    #[error("field `{field}`: not a finite number")]
    NonFinite {
        /// Where (`curve[i]`, `wall_s`, `adam.m[i]`, `config.lr`, ...).
        field: String,
    },
    /// The online or target network has the wrong shapes or a non-finite
    /// weight.
    #[error("{field} network: {source}")]
    Net {
        /// `online` or `target`.
        field: &'static str,
        /// What is wrong with it.
        source: NetError,
    },
    /// A network's channels differ from `config.channels`.
    #[error("{field} network has {found} channels, config.channels is {expected}")]
    Channels {
        /// `online` or `target`.
        field: &'static str,
        /// The network's channels.
        found: usize,
        /// The configuration's.
        expected: usize,
    },
    /// The Adam state has the wrong number of arrays.
    #[error("adam.{field}: {found} arrays, expected {expected} (one per weight and bias array)")]
    AdamArrays {
        /// `m` or `v`.
        field: &'static str,
        /// Arrays found.
        found: usize,
        /// Twice the layers.
        expected: usize,
    },
    /// An Adam array has the wrong length.
    #[error("adam.{field}[{index}]: {found} values, expected {expected}")]
    AdamSize {
        /// `m` or `v`.
        field: &'static str,
        /// Array index (weights of layer `i` at `i`, biases at `LAYERS + i`).
        index: usize,
        /// Its length.
        found: usize,
        /// The parameter array's.
        expected: usize,
    },
}

/// Why training stopped.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// The configuration cannot run.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The checkpoint to resume is for another world or network variant.
    #[error("checkpoint is for world {world} with {channels} channels, not {expected} with {expected_channels}")]
    Mismatch {
        /// The checkpoint's world.
        world: String,
        /// The checkpoint's channels.
        channels: usize,
        /// The world being trained.
        expected: String,
        /// The configured channels.
        expected_channels: usize,
    },
    /// The checkpoint to resume is malformed (read from this file).
    #[error("{}: {source}", .path.display())]
    Checkpoint {
        /// The checkpoint file (`checkpoint` when not from a file).
        path: PathBuf,
        /// What is wrong.
        source: CheckpointError,
    },
    /// The checkpoint file could not be read or parsed.
    #[error(transparent)]
    File(#[from] FileError),
    /// The environment failed.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// The caller's `save` failed.
    #[error("saving the checkpoint after episode {episode}: {source}")]
    Save {
        /// Episodes done.
        episode: usize,
        /// Why.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// Training parameters.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct TrainConfig {
    /// Network variant (input channels).
    pub channels: usize,
    /// Episodes. Paper: 5000.
    pub episodes: usize,
    /// Discount per decision. Paper: 0.99.
    pub gamma: f32,
    /// Adam learning rate. Paper: 1e-3.
    pub lr: f32,
    /// Batch size. Paper: 64.
    pub batch: usize,
    /// Replay capacity. Paper: 50 000.
    pub buffer: usize,
    /// Decisions (transitions collected) between target-network copies.
    /// Paper: 2000 "steps" of its decision process. Counting gradient steps
    /// instead would tie the schedule to `train_every` (at 24 transitions
    /// per step a 5 000-episode run made 1 142 steps and never synced).
    pub target_update: usize,
    /// Initial ε. Paper: 1.0.
    pub eps_start: f32,
    /// Final ε. Paper: 0.05.
    pub eps_end: f32,
    /// Fraction of episodes over which ε anneals.
    pub eps_fraction: f32,
    /// New transitions per training step.
    pub train_every: usize,
    /// Transitions in the buffer before training starts.
    pub warmup: usize,
    /// Episodes collected in parallel between training phases.
    pub collect: usize,
    /// Episodes between checkpoints.
    pub checkpoint_every: usize,
    /// Seed.
    pub seed: u64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            channels: 4,
            episodes: 5000,
            gamma: 0.99,
            lr: 1e-3,
            batch: 64,
            buffer: 50_000,
            target_update: 2000,
            eps_start: 1.0,
            eps_end: 0.05,
            eps_fraction: 0.6,
            train_every: 8,
            warmup: 1000,
            collect: 4,
            checkpoint_every: 250,
            seed: 1,
        }
    }
}

impl TrainConfig {
    /// Refuse impossible configurations.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if Variant::from_channels(self.channels).is_none() {
            return Err(ConfigError::Channels(self.channels));
        }
        if self.episodes == 0 {
            return Err(ConfigError::Episodes);
        }
        let (batch, buffer, warmup) = (self.batch, self.buffer, self.warmup);
        if batch == 0 || batch > buffer {
            return Err(ConfigError::Batch { batch, buffer });
        }
        if warmup < batch {
            return Err(ConfigError::WarmupBelowBatch { warmup, batch });
        }
        if warmup > buffer {
            return Err(ConfigError::WarmupAboveBuffer { warmup, buffer });
        }
        if !(self.gamma > 0.0 && self.gamma <= 1.0) {
            return Err(ConfigError::Gamma(self.gamma));
        }
        if !(self.lr > 0.0 && self.lr.is_finite()) {
            return Err(ConfigError::Lr(self.lr));
        }
        if !(0.0..=1.0).contains(&self.eps_start) || !(0.0..=1.0).contains(&self.eps_end) {
            return Err(ConfigError::Epsilon {
                start: self.eps_start,
                end: self.eps_end,
            });
        }
        for (name, v) in [
            ("train_every", self.train_every),
            ("collect", self.collect),
            ("target_update", self.target_update),
            ("checkpoint_every", self.checkpoint_every),
        ] {
            if v == 0 {
                return Err(ConfigError::Zero(name));
            }
        }
        Ok(())
    }

    /// ε for episode `e`.
    pub fn epsilon(&self, e: usize) -> f32 {
        let t = (e as f32 / (self.eps_fraction * self.episodes as f32).max(1.0)).min(1.0);
        self.eps_start + (self.eps_end - self.eps_start) * t
    }
}

/// How many multiples of `every` the decision clock passed going from
/// `before` to `after` transitions: the target network is synced after a
/// collected batch when this is positive (once, even if a long batch passed
/// two multiples). Depends on the transitions only, never on `train_every`.
pub fn syncs_due(before: u64, after: u64, every: u64) -> u64 {
    if every == 0 {
        return 0;
    }
    after / every - before.min(after) / every
}

/// The seed of training episode `e` of a run seeded `seed`.
pub fn episode_seed(seed: u64, e: usize) -> u64 {
    let mut r = Rng::with_stream(seed, EPISODE_STREAM + e as u64);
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

/// Adam state over the flat parameter list.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Adam {
    /// First moments, per layer (w then b).
    pub m: Vec<Vec<f32>>,
    /// Second moments.
    pub v: Vec<Vec<f32>>,
    /// Steps taken.
    pub t: u64,
}

// Used by the training loop only.
#[cfg_attr(not(feature = "train"), allow(dead_code))]
impl Adam {
    fn new(net: &FloatNet) -> Self {
        let shapes: Vec<usize> = net.w.iter().chain(net.b.iter()).map(|x| x.len()).collect();
        Self {
            m: shapes.iter().map(|&n| vec![0.0; n]).collect(),
            v: shapes.iter().map(|&n| vec![0.0; n]).collect(),
            t: 0,
        }
    }

    fn step(&mut self, net: &mut FloatNet, grads: &[Vec<f32>], lr: f32) {
        let (b1, b2, eps) = (0.9f32, 0.999f32, 1e-8f32);
        self.t += 1;
        let c1 = 1.0 - b1.powi(self.t as i32);
        let c2 = 1.0 - b2.powi(self.t as i32);
        let layers = net.w.len();
        for (k, g) in grads.iter().enumerate() {
            let p = if k < layers {
                &mut net.w[k]
            } else {
                &mut net.b[k - layers]
            };
            let (m, v) = (&mut self.m[k], &mut self.v[k]);
            for i in 0..p.len() {
                let gi = g[i];
                m[i] = b1 * m[i] + (1.0 - b1) * gi;
                v[i] = b2 * v[i] + (1.0 - b2) * gi * gi;
                p[i] -= lr * (m[i] / c1) / ((v[i] / c2).sqrt() + eps);
            }
        }
    }
}

/// Everything needed to resume.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Checkpoint {
    /// World name.
    pub world: String,
    /// Configuration.
    pub config: TrainConfig,
    /// Episodes done.
    pub episode: usize,
    /// Training steps done.
    pub steps: u64,
    /// Transitions collected so far (the target-sync clock); 0 in
    /// checkpoints written before it existed.
    #[serde(default)]
    pub transitions: u64,
    /// Target-network syncs so far.
    #[serde(default)]
    pub syncs: u64,
    /// Online network.
    pub online: FloatNet,
    /// Target network.
    pub target: FloatNet,
    /// Optimiser.
    pub adam: Adam,
    /// Per collected batch: (episode, ε, mean return, success rate, mean
    /// loss; `None` before training starts, `null` in JSON).
    pub curve: Vec<(usize, f32, f32, f32, Option<f32>)>,
    /// Wall time so far, seconds.
    pub wall_s: f64,
}

impl Checkpoint {
    /// Check every shape against the architecture and the configuration, so
    /// that a damaged checkpoint is refused with the field named instead of
    /// panicking in training.
    pub fn check(&self) -> Result<(), CheckpointError> {
        self.check_finite()?;
        for (field, net) in [("online", &self.online), ("target", &self.target)] {
            net.check()
                .map_err(|source| CheckpointError::Net { field, source })?;
            if net.channels != self.config.channels {
                return Err(CheckpointError::Channels {
                    field,
                    found: net.channels,
                    expected: self.config.channels,
                });
            }
        }
        let sizes: Vec<usize> = self
            .online
            .w
            .iter()
            .chain(&self.online.b)
            .map(Vec::len)
            .collect();
        for (field, arrays) in [("m", &self.adam.m), ("v", &self.adam.v)] {
            if arrays.len() != sizes.len() {
                return Err(CheckpointError::AdamArrays {
                    field,
                    found: arrays.len(),
                    expected: sizes.len(),
                });
            }
            for (index, (a, &expected)) in arrays.iter().zip(&sizes).enumerate() {
                if a.len() != expected {
                    return Err(CheckpointError::AdamSize {
                        field,
                        index,
                        found: a.len(),
                        expected,
                    });
                }
            }
        }
        Ok(())
    }

    /// Every number of the record outside the networks is finite (the
    /// networks' weights are checked by `FloatNet::check`).
    fn check_finite(&self) -> Result<(), CheckpointError> {
        let bad = |field: String| Err(CheckpointError::NonFinite { field });
        let c = &self.config;
        for (name, x) in [
            ("config.gamma", c.gamma),
            ("config.lr", c.lr),
            ("config.eps_start", c.eps_start),
            ("config.eps_end", c.eps_end),
            ("config.eps_fraction", c.eps_fraction),
        ] {
            if !x.is_finite() {
                return bad(name.to_string());
            }
        }
        if !self.wall_s.is_finite() {
            return bad("wall_s".into());
        }
        for (i, &(_, a, b, c, d)) in self.curve.iter().enumerate() {
            if ![a, b, c, d.unwrap_or(0.0)].iter().all(|x| x.is_finite()) {
                return bad(format!("curve[{i}]"));
            }
        }
        for (name, arrays) in [("adam.m", &self.adam.m), ("adam.v", &self.adam.v)] {
            if let Some(i) = arrays.iter().position(|a| a.iter().any(|x| !x.is_finite())) {
                return bad(format!("{name}[{i}]"));
            }
        }
        Ok(())
    }

    /// A fresh run (episode 0, new optimiser) that starts from the weights
    /// of `net` instead of a random initialisation: fine-tuning, e.g. of the
    /// general network on one world. The network is recorded as trained for
    /// `trained_for`.
    pub fn start_from(
        net: &FloatNet,
        name: &str,
        trained_for: objsearch_core::nn::format::TrainedFor<'_>,
        cfg: &TrainConfig,
    ) -> Checkpoint {
        let mut online = net.clone();
        online.trained_for = Some(trained_for.into());
        Checkpoint {
            world: name.to_string(),
            config: cfg.clone(),
            episode: 0,
            steps: 0,
            transitions: 0,
            syncs: 0,
            target: online.clone(),
            adam: Adam::new(&online),
            online,
            curve: Vec::new(),
            wall_s: 0.0,
        }
    }

    /// Read a checkpoint JSON file (as `train --resume` does) and
    /// [`Checkpoint::check`] it; errors name the file.
    pub fn read(path: &Path) -> Result<Self, TrainError> {
        let c: Checkpoint = files::read_json(path)?;
        c.check().map_err(|source| TrainError::Checkpoint {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(c)
    }
}

#[cfg(feature = "train")]
/// Double-DQN targets `y = r + γ Q_target(s', argmax_{a' ∈ U(s')} Q(s', a'))`
/// of a batch (`y = r` for terminal transitions), without gradients.
fn targets(
    online: &FloatNet,
    target: &FloatNet,
    batch: &[&Transition],
    width: usize,
    height: usize,
    gamma: f32,
) -> Vec<f32> {
    let device = Device::default();
    let (we, he) = canvas(width, height);
    let mut y: Vec<f32> = batch.iter().map(|t| t.reward).collect();
    let nexts: Vec<(usize, &State)> = batch
        .iter()
        .enumerate()
        .filter_map(|(i, t)| t.next.as_deref().map(|n| (i, n)))
        .collect();
    if nexts.is_empty() {
        return y;
    }
    let states: Vec<&[u8]> = nexts.iter().map(|(_, n)| n.tensor.as_slice()).collect();
    let x = burn_input(&states, online.channels, width, height, &device);
    let q_of = |net: &FloatNet, x: Tensor<4>| -> Vec<f32> {
        burn_forward(&burn_params(net, &device, false), x)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap_or_default()
    };
    let (qo, qt) = (q_of(online, x.clone()), q_of(target, x));
    for (k, (i, n)) in nexts.iter().enumerate() {
        let at = |c: u16| k * we * he + (c as usize / width) * we + c as usize % width;
        let best = n
            .admissible
            .iter()
            .copied()
            .max_by(|&a, &b| qo[at(a)].total_cmp(&qo[at(b)]));
        // A short result (a failed forward pass) bootstraps from 0.
        let boot = best.and_then(|a| qt.get(at(a)).copied()).unwrap_or(0.0);
        y[*i] += gamma * boot;
    }
    y
}

#[cfg(feature = "train")]
/// A gradient's values (empty if there is none).
fn flat<const D: usize>(g: Option<Tensor<D>>) -> Vec<f32> {
    g.and_then(|t| t.into_data().try_to_vec::<f32>().ok())
        .unwrap_or_default()
}

#[cfg(feature = "train")]
/// Gradients of `loss` for `params`, per layer: weights first, then biases.
fn gradients(params: &[(Tensor<4>, Tensor<1>)], loss: Tensor<1>) -> Vec<Vec<f32>> {
    let grads = loss.backward();
    let mut g: Vec<Vec<f32>> = params.iter().map(|(w, _)| flat(w.grad(&grads))).collect();
    g.extend(params.iter().map(|(_, b)| flat(b.grad(&grads))));
    g
}

#[cfg(feature = "train")]
/// One gradient step on a batch: Huber loss (δ = 1) of `Q(s, a)` against the
/// Double-DQN targets, the global gradient norm clipped at 10, Adam. Returns
/// the mean loss.
pub fn train_step(
    online: &mut FloatNet,
    target: &FloatNet,
    adam: &mut Adam,
    batch: &[&Transition],
    width: usize,
    height: usize,
    cfg: &TrainConfig,
) -> f32 {
    let device = Device::default();
    let (we, he) = canvas(width, height);
    let bsz = batch.len();
    let y = targets(online, target, batch, width, height, cfg.gamma);
    // Online forward with gradients; pick Q(s, a) with a one-hot mask.
    let params = burn_params(online, &device, true);
    let states: Vec<&[u8]> = batch.iter().map(|t| t.state.tensor.as_slice()).collect();
    let x = burn_input(&states, online.channels, width, height, &device);
    let q = burn_forward(&params, x).reshape([bsz, we * he]);
    let mut mask = vec![0.0f32; bsz * we * he];
    for (i, t) in batch.iter().enumerate() {
        let (r, c) = (t.action as usize / width, t.action as usize % width);
        mask[i * we * he + r * we + c] = 1.0;
    }
    let mask = Tensor::<2>::from_data(TensorData::new(mask, [bsz, we * he]), &device);
    let qa = (q * mask).sum_dim(1).reshape([bsz]);
    let yt = Tensor::<1>::from_data(TensorData::new(y, [bsz]), &device);
    let d = (qa - yt).abs();
    let small = d.clone().clamp_max(1.0);
    let loss = (small.clone() * small.clone() * 0.5 + (d - small)).mean();
    let loss_v: f32 = loss
        .clone()
        .into_data()
        .try_to_vec::<f32>()
        .ok()
        .and_then(|v| v.first().copied())
        .unwrap_or(f32::NAN);
    let mut g = gradients(&params, loss);
    let norm: f32 = g.iter().flatten().map(|x| x * x).sum::<f32>().sqrt();
    if norm.is_finite() && norm > 10.0 {
        let s = 10.0 / norm;
        g.iter_mut().flatten().for_each(|x| *x *= s);
    }
    let shapes_match = g
        .iter()
        .zip(online.w.iter().chain(online.b.iter()))
        .all(|(a, b)| a.len() == b.len());
    if norm.is_finite() && shapes_match {
        adam.step(online, &g, cfg.lr);
    }
    loss_v
}

#[cfg(feature = "train")]
/// Progress report after each collected batch.
pub struct Progress {
    /// Episodes done.
    pub episode: usize,
    /// Current ε.
    pub epsilon: f32,
    /// Mean return over the last 100 episodes.
    pub mean_return: f32,
    /// Training success rate over the last 100 episodes.
    pub success_rate: f32,
    /// Training steps done.
    pub steps: u64,
    /// Target-network syncs done.
    pub syncs: u64,
}

#[cfg(feature = "train")]
/// Returns and successes of the last 100 episodes.
#[derive(Default)]
struct Recent(VecDeque<(f32, bool)>);

#[cfg(feature = "train")]
impl Recent {
    fn push(&mut self, r: &Rollout) {
        self.0
            .push_back((r.ret, r.result.outcome == Outcome::Success));
        if self.0.len() > 100 {
            self.0.pop_front();
        }
    }

    /// Mean return and success rate.
    fn means(&self) -> (f32, f32) {
        let n = self.0.len().max(1) as f32;
        let ret = self.0.iter().map(|x| x.0).sum::<f32>() / n;
        let sr = self.0.iter().filter(|x| x.1).count() as f32 / n;
        (ret, sr)
    }
}

#[cfg(feature = "train")]
/// The checkpoint to continue: `resume` if it fits `world` and `cfg`, else
/// a fresh network (seeded by `cfg.seed`) and optimiser.
fn initial(
    name: &str,
    trained_for: objsearch_core::nn::format::TrainedFor<'_>,
    cfg: &TrainConfig,
    resume: Option<Checkpoint>,
) -> Result<Checkpoint, TrainError> {
    if let Some(c) = resume {
        c.check().map_err(|source| TrainError::Checkpoint {
            path: PathBuf::from("checkpoint"),
            source,
        })?;
        if c.world != name || c.config.channels != cfg.channels {
            return Err(TrainError::Mismatch {
                world: c.world,
                channels: c.config.channels,
                expected: name.to_string(),
                expected_channels: cfg.channels,
            });
        }
        return Ok(c);
    }
    let variant =
        Variant::from_channels(cfg.channels).ok_or(ConfigError::Channels(cfg.channels))?;
    Ok(Checkpoint::start_from(
        &FloatNet::new(variant, cfg.seed),
        name,
        trained_for,
        cfg,
    ))
}

#[cfg(feature = "train")]
/// The world of training episode `e` among `n` (0 for one world).
pub fn episode_world(seed: u64, e: usize, n: usize) -> usize {
    if n <= 1 {
        return 0;
    }
    Rng::with_stream(seed, WORLD_STREAM + e as u64).below(n as u32) as usize
}

#[cfg(feature = "train")]
/// Play training episodes `episodes` in parallel, each in its own
/// environment on its own seed and world ([`episode_world`]), with the
/// frozen `net` at ε; in order, each with its world's index.
fn collect(
    worlds: &[Arc<World>],
    env: &EnvConfig,
    net: &FloatNet,
    seed: u64,
    episodes: Range<usize>,
    epsilon: f32,
) -> Result<Vec<(usize, Rollout)>, EnvError> {
    episodes
        .into_par_iter()
        .map(|e| {
            let wi = episode_world(seed, e, worlds.len());
            let seed = episode_seed(seed, e);
            let mut env = SearchEnv::new(worlds[wi].clone(), env.clone());
            let first = env.reset(seed)?;
            let r = rollout(
                &mut env,
                first,
                net,
                epsilon,
                &mut Rng::with_stream(seed, EXPLORE_STREAM),
            )?;
            Ok((wi, r))
        })
        .collect()
}

#[cfg(feature = "train")]
/// Train on `world`. `resume` continues a checkpoint; `save` is called with a
/// checkpoint every `checkpoint_every` episodes and at the end; `progress`
/// after each collected batch.
pub fn train<E>(
    world: &World,
    cfg: &TrainConfig,
    base: &EpisodeConfig,
    resume: Option<Checkpoint>,
    save: &mut dyn FnMut(&Checkpoint) -> Result<(), E>,
    progress: &mut dyn FnMut(&Progress),
) -> Result<Checkpoint, TrainError>
where
    E: Into<Box<dyn std::error::Error + Send + Sync>>,
{
    let worlds = [Arc::new(world.clone())];
    train_on(
        &worlds,
        &world.name,
        world.trained_for(),
        cfg,
        base,
        resume,
        save,
        progress,
    )
}

#[cfg(feature = "train")]
/// Train one network on several worlds (`name` in the checkpoint,
/// `trained_for` recorded in the network): each episode plays on a world
/// drawn from its seed ([`episode_world`]), with a training target drawn per
/// episode. Replay is kept per world (`buffer / n` each, at least one
/// batch), and each gradient step's batch comes from one world, drawn with
/// probability proportional to its stored transitions, so that a batch is
/// one grid size. With one world this is [`train`] exactly.
#[allow(clippy::too_many_arguments)]
pub fn train_on<E>(
    worlds: &[Arc<World>],
    name: &str,
    trained_for: objsearch_core::nn::format::TrainedFor<'_>,
    cfg: &TrainConfig,
    base: &EpisodeConfig,
    resume: Option<Checkpoint>,
    save: &mut dyn FnMut(&Checkpoint) -> Result<(), E>,
    progress: &mut dyn FnMut(&Progress),
) -> Result<Checkpoint, TrainError>
where
    E: Into<Box<dyn std::error::Error + Send + Sync>>,
{
    cfg.validate()?;
    if worlds.is_empty() {
        return Err(TrainError::Config(ConfigError::Zero("worlds")));
    }
    let mut ck = initial(name, trained_for, cfg, resume)?;
    let (t0, wall0) = (std::time::Instant::now(), ck.wall_s);
    let env = EnvConfig {
        episode: base.clone(),
        channels: cfg.channels,
        ..EnvConfig::default()
    };
    let per_world = (cfg.buffer / worlds.len()).max(cfg.batch);
    let mut replay: Vec<ReplayBuffer> = worlds
        .iter()
        .map(|_| ReplayBuffer::new(per_world))
        .collect();
    let mut sampler = Rng::with_stream(cfg.seed, SAMPLE_STREAM ^ ck.episode as u64);
    let mut recent = Recent::default();
    // New transitions not yet paid for with a training step.
    let mut credit = 0usize;
    while ck.episode < cfg.episodes {
        // Collect a few episodes with the online network, frozen.
        let episodes = ck.episode..(ck.episode + cfg.collect).min(cfg.episodes);
        let eps = cfg.epsilon(ck.episode);
        let rollouts = collect(worlds, &env, &ck.online, cfg.seed, episodes.clone(), eps)?;
        ck.episode = episodes.end;
        // Store their transitions.
        let before = ck.transitions;
        for (wi, r) in rollouts {
            recent.push(&r);
            credit += r.transitions.len();
            ck.transitions += r.transitions.len() as u64;
            r.transitions.into_iter().for_each(|t| replay[wi].push(t));
        }
        let stored: usize = replay.iter().map(ReplayBuffer::len).sum();
        if stored < cfg.warmup {
            credit = 0;
        }
        // Sample and update: one step per `train_every` new transitions.
        let mut losses = Vec::new();
        while credit >= cfg.train_every {
            credit -= cfg.train_every;
            let wi = if replay.len() == 1 {
                0
            } else {
                pick_world(&replay, stored, &mut sampler)
            };
            let (w, h) = (
                worlds[wi].grid.width() as usize,
                worlds[wi].grid.height() as usize,
            );
            let batch = replay[wi].sample(cfg.batch, &mut sampler);
            let (online, adam) = (&mut ck.online, &mut ck.adam);
            losses.push(train_step(online, &ck.target, adam, &batch, w, h, cfg));
            ck.steps += 1;
        }
        // Sync the target network once if the decision clock passed a
        // multiple of `target_update` (after this batch's gradient steps).
        if syncs_due(before, ck.transitions, cfg.target_update as u64) > 0 && ck.steps > 0 {
            ck.target = ck.online.clone();
            ck.syncs += 1;
        }
        // Report, and checkpoint now and then.
        let (mean_return, success_rate) = recent.means();
        let loss = match losses.len() {
            0 => None,
            n => Some(losses.iter().sum::<f32>() / n as f32),
        };
        ck.curve
            .push((ck.episode, eps, mean_return, success_rate, loss));
        ck.wall_s = wall0 + t0.elapsed().as_secs_f64();
        progress(&Progress {
            episode: ck.episode,
            epsilon: eps,
            mean_return,
            success_rate,
            steps: ck.steps,
            syncs: ck.syncs,
        });
        if ck.episode % cfg.checkpoint_every < cfg.collect || ck.episode == cfg.episodes {
            save(&ck).map_err(|e| TrainError::Save {
                episode: ck.episode,
                source: e.into(),
            })?;
        }
    }
    Ok(ck)
}

#[cfg(feature = "train")]
/// A world with probability proportional to its stored transitions
/// (`stored` in all), or the first non-empty one.
fn pick_world(replay: &[ReplayBuffer], stored: usize, rng: &mut Rng) -> usize {
    let mut r = rng.below(stored.max(1) as u32) as usize;
    for (i, b) in replay.iter().enumerate() {
        if r < b.len() {
            return i;
        }
        r -= b.len();
    }
    replay.iter().position(|b| !b.is_empty()).unwrap_or(0)
}

/// Decision states for int8 calibration: greedy (ε = 0) episodes on the
/// training targets in turn, from random starts on their own seed stream.
pub fn decision_states(
    world: &World,
    net: &FloatNet,
    episodes: usize,
    seed: u64,
    base: &EpisodeConfig,
) -> Result<Vec<Vec<u8>>, EnvError> {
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
    let runs: Vec<Rollout> = (0..episodes)
        .into_par_iter()
        .map(|e| {
            let mut r = Rng::with_stream(seed, CALIBRATION_STREAM + e as u64);
            let start = Start::random(&world, targets[e % targets.len()], &mut r)?;
            let mut env = SearchEnv::new(world.clone(), env.clone());
            let first = env.reset_to(start)?;
            rollout(&mut env, first, net, 0.0, &mut r)
        })
        .collect::<Result<_, _>>()?;
    Ok(runs
        .into_iter()
        .flat_map(|r| r.transitions)
        .map(|t| t.state.tensor.clone())
        .collect())
}
