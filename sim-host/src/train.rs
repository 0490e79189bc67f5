//! DQN training of BBDPS on the host (Sec. III-C c-d, IV-C).
//!
//! - **Network**: `objsearch_core::nn`'s architecture, float weights in
//!   [`FloatNet`]; burn (`=0.22.1`, `flex` + `autodiff`) computes forward and
//!   backward passes of the batch; Adam runs on the plain weight vectors.
//! - **Targets**: per episode, one of the world's three training targets
//!   (uniformly), never the held-out eval target (Sec. IV-C).
//! - **Episodes**: random reachable start cell and heading on the training
//!   seed's own stream; horizon `0.75 |F|`.
//! - **Transitions** are decisions: `(T_t, g_t, r_t, T_{t+1})` with
//!   `r_t = n_prim · (−0.01) + 1_succ` (Sec. III-C d); the last decision of an
//!   episode is terminal.
//! - **Loss**: Huber (δ = 1) on Double-DQN targets
//!   `y = r + γ Q_target(s', argmax_{a' ∈ U(s')} Q(s', a'))`, where `U(s')`
//!   are the admissible centroids of the next decision.
//! - **Defaults** are the paper's: γ = 0.99, lr = 1e-3, batch 64, replay
//!   50 000, target update every 2 000 training steps, 5 000 episodes, ε
//!   annealed linearly from 1.0 to 0.05. Ours: ε reaches 0.05 at 60% of the
//!   episodes; one training step per `train_every` new transitions; episodes
//!   are collected `collect` at a time in parallel with frozen weights, so a
//!   run is deterministic for its seed whatever the thread count.
//! - **Checkpoints** (JSON, host only: weights, target weights, Adam state,
//!   counters, curve) every `checkpoint_every` episodes; `--resume` continues
//!   from one with an empty replay buffer (it is not saved: 50 000 states are
//!   hundreds of MiB).

use crate::episode::{EpisodeConfig, Outcome};
use crate::qnet::{burn_forward, burn_input, burn_params, FloatNet, HostNet};
use crate::world::World;
use objsearch_core::nn::{canvas, Variant};
use objsearch_core::policy::{AnyPolicy, Method};
use objsearch_core::util::rng::Rng;
use objsearch_core::Pose;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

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
    /// Training steps between target-network copies. Paper: 2000.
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
    pub fn validate(&self) -> Result<(), String> {
        if Variant::from_channels(self.channels).is_none() {
            return Err(format!("channels must be 4 or 5, not {}", self.channels));
        }
        if self.episodes == 0 {
            return Err("episodes must be at least 1".into());
        }
        if self.batch == 0 || self.batch > self.buffer {
            return Err(format!(
                "batch ({}) must be between 1 and the buffer size ({})",
                self.batch, self.buffer
            ));
        }
        if self.warmup < self.batch {
            return Err(format!(
                "warmup ({}) must be at least the batch ({})",
                self.warmup, self.batch
            ));
        }
        if self.warmup > self.buffer {
            return Err(format!(
                "warmup ({}) cannot exceed the buffer ({})",
                self.warmup, self.buffer
            ));
        }
        if !(self.gamma > 0.0 && self.gamma <= 1.0) {
            return Err(format!("gamma must be in (0, 1], not {}", self.gamma));
        }
        if !(self.lr > 0.0 && self.lr.is_finite()) {
            return Err(format!("lr must be positive, not {}", self.lr));
        }
        if !(0.0..=1.0).contains(&self.eps_start) || !(0.0..=1.0).contains(&self.eps_end) {
            return Err("eps_start and eps_end must be in [0, 1]".into());
        }
        if self.train_every == 0
            || self.collect == 0
            || self.target_update == 0
            || self.checkpoint_every == 0
        {
            return Err(
                "train_every, collect, target_update and checkpoint_every must be at least 1"
                    .into(),
            );
        }
        Ok(())
    }

    /// ε for episode `e`.
    pub fn epsilon(&self, e: usize) -> f32 {
        let t = (e as f32 / (self.eps_fraction * self.episodes as f32).max(1.0)).min(1.0);
        self.eps_start + (self.eps_end - self.eps_start) * t
    }
}

/// A next state and its admissible centroid cells.
pub type NextState = (Vec<u8>, Vec<u16>);

/// One decision-level transition.
#[derive(Clone, Debug)]
pub struct Transition {
    /// `T_t` bytes.
    pub state: Vec<u8>,
    /// Chosen goal cell.
    pub action: u16,
    /// `r_t`.
    pub reward: f32,
    /// `T_{t+1}` and its admissible centroid cells; `None` if terminal.
    pub next: Option<NextState>,
}

/// Run one training episode with the float network and ε; returns its
/// transitions, outcome and return.
pub fn training_episode(
    world: &World,
    net: &Arc<FloatNet>,
    target: u8,
    start: Pose,
    seed: u64,
    epsilon: f32,
    base: &EpisodeConfig,
) -> (Vec<Transition>, Outcome, f32) {
    let mut cfg = base.clone();
    cfg.search.epsilon = epsilon;
    cfg.net = HostNet::Float(net.clone());
    let mut ep = crate::episode::Episode::new(world, Method::Bbdps, target, start, seed, &cfg);
    let n = world.grid.len();
    let ch = net.channels;
    let mut out: Vec<Transition> = Vec::new();
    let mut last_prims = 0u32;
    let mut decisions = 0u32;
    while !ep.is_done() {
        if ep.advance().is_none() {
            break;
        }
        let c = *ep.searcher.counters();
        if c.decisions > decisions {
            decisions = c.decisions;
            let AnyPolicy::Bbdps(b) = ep.searcher.policy() else {
                break;
            };
            let state = b.tensor().as_flattened()[..ch * n].to_vec();
            let admissible: Vec<u16> = ep
                .searcher
                .clusters()
                .admissible()
                .filter_map(|m| ep.searcher.clusters().centroid(m).map(|c| c as u16))
                .collect();
            // Primitives since the previous decision, excluding this step's.
            let prims = c.primitives.saturating_sub(1);
            if let Some(prev) = out.last_mut() {
                prev.reward = -0.01 * (prims - last_prims) as f32;
                prev.next = Some((state.clone(), admissible));
            }
            last_prims = prims;
            let action = ep.searcher.goal().map_or(0, |g| g.cell.0);
            out.push(Transition {
                state,
                action,
                reward: 0.0,
                next: None,
            });
        }
    }
    let r = ep.result();
    if let Some(last) = out.last_mut() {
        last.reward =
            -0.01 * (r.primitives - last_prims) as f32 + if r.success() { 1.0 } else { 0.0 };
        last.next = None;
    }
    let ret = out.iter().map(|t| t.reward).sum();
    (out, r.outcome, ret)
}

/// A random start (a reachable cell's centre, uniform heading) and an
/// episode seed, drawn from `r` in that order.
fn random_start(world: &World, cells: &[usize], r: &mut Rng) -> (Pose, u64) {
    let (x, y) = world
        .grid
        .center(cells[r.below(cells.len() as u32) as usize]);
    let yaw = (r.unit() * 2.0 - 1.0) * std::f32::consts::PI;
    let seed = ((r.next_u32() as u64) << 32) | r.next_u32() as u64;
    (Pose { x, y, yaw }, seed)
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
    /// Online network.
    pub online: FloatNet,
    /// Target network.
    pub target: FloatNet,
    /// Optimiser.
    pub adam: Adam,
    /// Per collected batch: (episode, ε, mean return, success rate, mean loss).
    pub curve: Vec<(usize, f32, f32, f32, f32)>,
    /// Wall time so far, seconds.
    pub wall_s: f64,
}

/// One gradient step on a batch; returns the mean loss.
pub fn train_step(
    online: &mut FloatNet,
    target: &FloatNet,
    adam: &mut Adam,
    batch: &[&Transition],
    width: usize,
    height: usize,
    cfg: &TrainConfig,
) -> f32 {
    let device = burn::tensor::Device::default();
    let ch = online.channels;
    let (we, he) = canvas(width, height);
    let bsz = batch.len();
    // Targets from the next states, without gradients.
    let mut y = vec![0.0f32; bsz];
    let nexts: Vec<(usize, &NextState)> = batch
        .iter()
        .enumerate()
        .filter_map(|(i, t)| t.next.as_ref().map(|n| (i, n)))
        .collect();
    if !nexts.is_empty() {
        let states: Vec<&[u8]> = nexts.iter().map(|(_, n)| n.0.as_slice()).collect();
        let x = burn_input(&states, ch, width, height, &device);
        let qo: Vec<f32> = burn_forward(&burn_params(online, &device, false), x.clone())
            .into_data()
            .try_to_vec::<f32>()
            .unwrap_or_default();
        let qt: Vec<f32> = burn_forward(&burn_params(target, &device, false), x)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap_or_default();
        for (k, (i, n)) in nexts.iter().enumerate() {
            let base = k * we * he;
            let cell = |c: u16| {
                let (r, cc) = (c as usize / width, c as usize % width);
                base + r * we + cc
            };
            let best =
                n.1.iter()
                    .copied()
                    .max_by(|&a, &b| qo[cell(a)].total_cmp(&qo[cell(b)]));
            let boot = best.map_or(0.0, |a| qt[cell(a)]);
            y[*i] = boot * cfg.gamma;
        }
    }
    for (i, t) in batch.iter().enumerate() {
        y[i] += t.reward;
    }
    // Online forward with gradients; pick Q(s, a) with a one-hot mask.
    let params = burn_params(online, &device, true);
    let states: Vec<&[u8]> = batch.iter().map(|t| t.state.as_slice()).collect();
    let x = burn_input(&states, ch, width, height, &device);
    let q = burn_forward(&params, x).reshape([bsz, we * he]);
    let mut mask = vec![0.0f32; bsz * we * he];
    for (i, t) in batch.iter().enumerate() {
        let (r, c) = (t.action as usize / width, t.action as usize % width);
        mask[i * we * he + r * we + c] = 1.0;
    }
    let mask = burn::tensor::Tensor::<2>::from_data(
        burn::tensor::TensorData::new(mask, [bsz, we * he]),
        &device,
    );
    let qa = (q * mask).sum_dim(1).reshape([bsz]);
    let yt = burn::tensor::Tensor::<1>::from_data(burn::tensor::TensorData::new(y, [bsz]), &device);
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
    let grads = loss.backward();
    let mut g: Vec<Vec<f32>> = Vec::new();
    for (w, _) in &params {
        g.push(
            w.grad(&grads)
                .map(|t| t.into_data().try_to_vec::<f32>().unwrap_or_default())
                .unwrap_or_default(),
        );
    }
    for (_, b) in &params {
        g.push(
            b.grad(&grads)
                .map(|t| t.into_data().try_to_vec::<f32>().unwrap_or_default())
                .unwrap_or_default(),
        );
    }
    // Clip the global gradient norm at 10 for stability.
    let norm: f32 = g.iter().flatten().map(|x| x * x).sum::<f32>().sqrt();
    if norm.is_finite() && norm > 10.0 {
        let s = 10.0 / norm;
        g.iter_mut().flatten().for_each(|x| *x *= s);
    }
    if norm.is_finite()
        && g.iter()
            .zip(online.w.iter().chain(online.b.iter()))
            .all(|(a, b)| a.len() == b.len())
    {
        adam.step(online, &g, cfg.lr);
    }
    loss_v
}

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
}

/// Train on `world`. `resume` continues a checkpoint; `save` is called with a
/// checkpoint every `checkpoint_every` episodes and at the end; `progress`
/// after each collected batch.
pub fn train(
    world: &World,
    cfg: &TrainConfig,
    base: &EpisodeConfig,
    resume: Option<Checkpoint>,
    save: &mut dyn FnMut(&Checkpoint) -> Result<(), String>,
    progress: &mut dyn FnMut(&Progress),
) -> Result<Checkpoint, String> {
    cfg.validate()?;
    let variant = Variant::from_channels(cfg.channels).ok_or("bad channels")?;
    let t0 = std::time::Instant::now();
    let mut ck = match resume {
        Some(c) => {
            if c.world != world.name || c.config.channels != cfg.channels {
                return Err(format!(
                    "checkpoint is for world {} with {} channels",
                    c.world, c.config.channels
                ));
            }
            c
        }
        None => {
            let online = FloatNet::new(variant, cfg.seed);
            Checkpoint {
                world: world.name.clone(),
                config: cfg.clone(),
                episode: 0,
                steps: 0,
                target: online.clone(),
                adam: Adam::new(&online),
                online,
                curve: Vec::new(),
                wall_s: 0.0,
            }
        }
    };
    let wall0 = ck.wall_s;
    let cells: Vec<usize> = (0..world.grid.len())
        .filter(|&c| world.grid.is_reachable(c))
        .collect();
    let (w, h) = (world.grid.width() as usize, world.grid.height() as usize);
    let mut replay: Vec<Transition> = Vec::new();
    let mut head = 0usize;
    let mut recent: std::collections::VecDeque<(f32, bool)> = std::collections::VecDeque::new();
    let mut credit = 0usize;
    let mut rng = Rng::with_stream(cfg.seed, 0x7a1e ^ ck.episode as u64);
    while ck.episode < cfg.episodes {
        let e0 = ck.episode;
        let e1 = (e0 + cfg.collect).min(cfg.episodes);
        let eps = cfg.epsilon(e0);
        let net = Arc::new(ck.online.clone());
        let runs: Vec<_> = (e0..e1)
            .into_par_iter()
            .map(|e| {
                let mut r = Rng::with_stream(cfg.seed, 0x5eed_0000 + e as u64);
                let target =
                    world.training_targets[r.below(world.training_targets.len() as u32) as usize];
                let (start, seed) = random_start(world, &cells, &mut r);
                training_episode(world, &net, target, start, seed, eps, base)
            })
            .collect();
        let mut new = 0;
        for (ts, outcome, ret) in runs {
            recent.push_back((ret, outcome == Outcome::Success));
            if recent.len() > 100 {
                recent.pop_front();
            }
            for t in ts {
                new += 1;
                if replay.len() < cfg.buffer {
                    replay.push(t);
                } else {
                    replay[head] = t;
                    head = (head + 1) % cfg.buffer;
                }
            }
        }
        ck.episode = e1;
        credit += new;
        let mut losses = Vec::new();
        if replay.len() >= cfg.warmup {
            while credit >= cfg.train_every {
                credit -= cfg.train_every;
                let batch: Vec<&Transition> = (0..cfg.batch)
                    .map(|_| &replay[rng.below(replay.len() as u32) as usize])
                    .collect();
                losses.push(train_step(
                    &mut ck.online,
                    &ck.target,
                    &mut ck.adam,
                    &batch,
                    w,
                    h,
                    cfg,
                ));
                ck.steps += 1;
                if ck.steps % cfg.target_update as u64 == 0 {
                    ck.target = ck.online.clone();
                }
            }
        } else {
            credit = 0;
        }
        let mr = recent.iter().map(|x| x.0).sum::<f32>() / recent.len().max(1) as f32;
        let sr = recent.iter().filter(|x| x.1).count() as f32 / recent.len().max(1) as f32;
        let ml = if losses.is_empty() {
            f32::NAN
        } else {
            losses.iter().sum::<f32>() / losses.len() as f32
        };
        ck.curve.push((e1, eps, mr, sr, ml));
        ck.wall_s = wall0 + t0.elapsed().as_secs_f64();
        progress(&Progress {
            episode: e1,
            epsilon: eps,
            mean_return: mr,
            success_rate: sr,
            steps: ck.steps,
        });
        if e1 % cfg.checkpoint_every < cfg.collect || e1 == cfg.episodes {
            save(&ck)?;
        }
    }
    Ok(ck)
}

/// Decision states for int8 calibration: greedy (ε = 0) episodes on the
/// training targets from random starts (their own seed stream).
pub fn calibration_states(
    world: &World,
    net: &Arc<FloatNet>,
    episodes: usize,
    seed: u64,
    base: &EpisodeConfig,
) -> Vec<Vec<u8>> {
    let cells: Vec<usize> = (0..world.grid.len())
        .filter(|&c| world.grid.is_reachable(c))
        .collect();
    (0..episodes)
        .into_par_iter()
        .flat_map_iter(|e| {
            let mut r = Rng::with_stream(seed, 0xca1_0000 + e as u64);
            let target = world.training_targets[e % world.training_targets.len()];
            let (start, seed) = random_start(world, &cells, &mut r);
            training_episode(world, net, target, start, seed, 0.0, base)
                .0
                .into_iter()
                .map(|t| t.state)
        })
        .collect()
}
