//! The training configuration ([`TrainConfig`], the paper's defaults), its
//! checks, and its schedules: ε per episode and the target-network syncs
//! on the decision clock ([`syncs_due`]) (Sec. IV-C).

use objsearch_core::nn::Variant;
use serde::{Deserialize, Serialize};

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
