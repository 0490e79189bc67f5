//! The DQN training loop with burn (feature `train`): collect episodes in
//! parallel with frozen weights, store their transitions in the replay
//! buffers, take gradient steps ([`train_step`]), sync the target network
//! on the decision clock, report and checkpoint (Sec. III-C d, IV-C).

mod step;

pub use step::train_step;

use crate::episode::env::{EnvConfig, EnvError, SearchEnv};
use crate::episode::{EpisodeConfig, Outcome};
use crate::learn::buffer::ReplayBuffer;
use crate::learn::train::{
    episode_seed, rollout, syncs_due, Checkpoint, ConfigError, Rollout, TrainConfig, TrainError,
};
use crate::net::qnet::FloatNet;
use crate::world::World;
use objsearch_core::nn::Variant;
use objsearch_core::util::rng::Rng;
use objsearch_core::util::streams;
use rayon::prelude::*;
use std::collections::VecDeque;
use std::ops::Range;
use std::sync::Arc;
use std::time::Instant;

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

/// Returns and successes of the last 100 episodes.
#[derive(Default)]
struct Recent(VecDeque<(f32, bool)>);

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

/// The checkpoint to continue: `resume` if it fits `world` and `cfg`, else
/// a fresh network (seeded by `cfg.seed`) and optimiser.
fn initial(
    name: &str,
    trained_for: objsearch_core::nn::format::TrainedFor<'_>,
    cfg: &TrainConfig,
    resume: Option<Checkpoint>,
) -> Result<Checkpoint, TrainError> {
    if let Some(c) = resume {
        c.fits(name, trained_for, cfg)
            .map_err(|error| TrainError::Checkpoint { path: None, error })?;
        return Ok(c);
    }
    let variant = Variant::from_channels(cfg.channels)
        .ok_or_else(|| ConfigError::new("channels", cfg.channels, "{4, 5}"))?;
    Ok(Checkpoint::start_from(
        &FloatNet::new(variant, cfg.seed),
        name,
        trained_for,
        cfg,
    ))
}

/// The world of training episode `e` among `n` (0 for one world).
pub fn episode_world(seed: u64, e: usize, n: usize) -> usize {
    if n <= 1 {
        return 0;
    }
    Rng::with_stream(seed, streams::TRAINING_WORLD + e as u64).below(n as u32) as usize
}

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
                &mut Rng::with_stream(seed, streams::EXPLORE),
            )?;
            Ok((wi, r))
        })
        .collect()
}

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
    let mut run = Run::new(worlds, name, trained_for, cfg, base, resume)?;
    while run.ck.episode < cfg.episodes {
        let (eps, before) = run.collect_batch()?;
        let losses = run.learn();
        run.sync_target(before);
        run.report(eps, &losses, progress);
        if run.ck.episode % cfg.checkpoint_every < cfg.collect || run.ck.episode == cfg.episodes {
            save(&run.ck).map_err(|e| TrainError::Save {
                episode: run.ck.episode,
                error: e.into(),
            })?;
        }
    }
    Ok(run.ck)
}

/// A training run between collected batches: the checkpoint it builds,
/// one replay buffer per world, the batch sampler, the recent episodes, and
/// the new transitions not yet paid for with a training step.
struct Run<'a> {
    worlds: &'a [Arc<World>],
    cfg: &'a TrainConfig,
    env: EnvConfig,
    ck: Checkpoint,
    replay: Vec<ReplayBuffer>,
    sampler: Rng,
    recent: Recent,
    /// New transitions not yet paid for with a training step.
    credit: usize,
    /// When this process started training, and the checkpoint's wall time
    /// then.
    t0: Instant,
    wall0: f64,
}

impl<'a> Run<'a> {
    /// Check the configuration and start (or resume) a run on `worlds`.
    fn new(
        worlds: &'a [Arc<World>],
        name: &str,
        trained_for: objsearch_core::nn::format::TrainedFor<'_>,
        cfg: &'a TrainConfig,
        base: &EpisodeConfig,
        resume: Option<Checkpoint>,
    ) -> Result<Self, TrainError> {
        cfg.validate()?;
        if worlds.is_empty() {
            return Err(TrainError::NoWorlds);
        }
        let ck = initial(name, trained_for, cfg, resume)?;
        let (t0, wall0) = (Instant::now(), ck.wall_s);
        let env = EnvConfig {
            episode: base.clone(),
            channels: cfg.channels,
            ..EnvConfig::default()
        };
        let per_world = (cfg.buffer / worlds.len()).max(cfg.batch);
        let replay = worlds
            .iter()
            .map(|_| ReplayBuffer::new(per_world))
            .collect();
        let sampler = Rng::with_stream(cfg.seed, streams::REPLAY_SAMPLE + ck.episode as u64);
        Ok(Self {
            worlds,
            cfg,
            env,
            ck,
            replay,
            sampler,
            recent: Recent::default(),
            credit: 0,
            t0,
            wall0,
        })
    }

    /// Collect the next few episodes with the online network, frozen, and
    /// store their transitions; returns their ε and the transitions
    /// collected before them.
    fn collect_batch(&mut self) -> Result<(f32, u64), EnvError> {
        let (cfg, ck) = (self.cfg, &mut self.ck);
        let episodes = ck.episode..(ck.episode + cfg.collect).min(cfg.episodes);
        let eps = cfg.epsilon(ck.episode);
        let rollouts = collect(
            self.worlds,
            &self.env,
            &ck.online,
            cfg.seed,
            episodes.clone(),
            eps,
        )?;
        ck.episode = episodes.end;
        let before = ck.transitions;
        for (wi, r) in rollouts {
            self.recent.push(&r);
            self.credit += r.transitions.len();
            ck.transitions += r.transitions.len() as u64;
            r.transitions
                .into_iter()
                .for_each(|t| self.replay[wi].push(t));
        }
        if self.stored() < cfg.warmup {
            self.credit = 0;
        }
        Ok((eps, before))
    }

    /// Transitions in all replay buffers.
    fn stored(&self) -> usize {
        self.replay.iter().map(ReplayBuffer::len).sum()
    }

    /// Sample and update: one gradient step per `train_every` new
    /// transitions; their losses.
    fn learn(&mut self) -> Vec<f32> {
        let cfg = self.cfg;
        let stored = self.stored();
        let mut losses = Vec::new();
        while self.credit >= cfg.train_every {
            self.credit -= cfg.train_every;
            let wi = if self.replay.len() == 1 {
                0
            } else {
                pick_world(&self.replay, stored, &mut self.sampler)
            };
            let grid = &self.worlds[wi].grid;
            let (w, h) = (grid.width() as usize, grid.height() as usize);
            let batch = self.replay[wi].sample(cfg.batch, &mut self.sampler);
            let ck = &mut self.ck;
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
        }
        losses
    }

    /// Sync the target network once if the decision clock passed a
    /// multiple of `target_update` since `before` transitions (after this
    /// batch's gradient steps).
    fn sync_target(&mut self, before: u64) {
        let ck = &mut self.ck;
        if syncs_due(before, ck.transitions, self.cfg.target_update as u64) > 0 && ck.steps > 0 {
            ck.target = ck.online.clone();
            ck.syncs += 1;
        }
    }

    /// Add a point to the curve (at ε `eps`, with this batch's `losses`),
    /// update the wall time and report `progress`.
    fn report(&mut self, eps: f32, losses: &[f32], progress: &mut dyn FnMut(&Progress)) {
        let ck = &mut self.ck;
        let (mean_return, success_rate) = self.recent.means();
        let loss = match losses.len() {
            0 => None,
            n => Some(losses.iter().sum::<f32>() / n as f32),
        };
        ck.curve
            .push((ck.episode, eps, mean_return, success_rate, loss));
        ck.wall_s = self.wall0 + self.t0.elapsed().as_secs_f64();
        progress(&Progress {
            episode: ck.episode,
            epsilon: eps,
            mean_return,
            success_rate,
            steps: ck.steps,
            syncs: ck.syncs,
        });
    }
}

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
