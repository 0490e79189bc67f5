//! DQN training of BBDPS on the host (Sec. III-C c-d, IV-C), in the shape of
//! CleanRL's `dqn.py`: [`train`] (feature `train`) is one loop that collects
//! episodes in the decision-level environment
//! ([`crate::episode::env::SearchEnv`]), stores their transitions in the
//! replay buffer ([`crate::learn::buffer::ReplayBuffer`]), samples batches,
//! takes gradient steps and syncs the target network.
//!
//! - **Network**: `objsearch_core::nn`'s architecture, float weights in
//!   [`crate::net::qnet::FloatNet`]; burn (`=0.22.1`, `flex` + `autodiff`)
//!   computes forward and backward passes of the batch; Adam runs on the
//!   plain weight vectors.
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
//!
//! The parts: the configuration (`config`), the played episodes and
//! calibration states (`rollout`), the optimiser state (`adam`), the
//! checkpoint (`checkpoint`), all without burn; and the burn training loop
//! (`dqn`, feature `train`).

mod adam;
mod checkpoint;
mod config;
// The training loop proper (feature `train`: burn).
#[cfg(feature = "train")]
mod dqn;
mod rollout;

pub use adam::Adam;
pub use checkpoint::{Checkpoint, CheckpointError};
pub use config::{
    syncs_due, ConfigError, TrainConfig, BATCH_BYTES, MAX_BATCH, MAX_BUFFER, MAX_COLLECT,
    MAX_EPISODES, MAX_PERIOD, REPLAY_BYTES,
};
#[cfg(feature = "train")]
pub use dqn::{episode_world, train, train_on, train_step, Progress};
pub use rollout::{act, decision_ranges, episode_seed, rollout, Rollout};

use crate::episode::env::EnvError;
use crate::io::files::FileError;
use std::path::PathBuf;

/// Why training stopped.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// The configuration cannot run.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// No world to train on.
    #[error("no world to train on")]
    NoWorlds,
    /// The checkpoint to resume is malformed or another run's (read from
    /// this file, if from one).
    #[error("{}: {error}", .path.as_ref().map_or("the resumed checkpoint".into(), |p| p.display().to_string()))]
    Checkpoint {
        /// The checkpoint file (`None` when not from a file).
        path: Option<PathBuf>,
        /// What is wrong (in the message, not a source: a `{:#}` chain
        /// shows it once).
        error: CheckpointError,
    },
    /// The checkpoint file could not be read or parsed.
    #[error(transparent)]
    File(#[from] FileError),
    /// The environment failed.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// The caller's `save` failed.
    #[error("saving the checkpoint after episode {episode}: {error}")]
    Save {
        /// Episodes done.
        episode: usize,
        /// Why (in the message, not a source).
        error: Box<dyn std::error::Error + Send + Sync>,
    },
}
