//! The training configuration ([`TrainConfig`], the paper's defaults), its
//! checks, and its schedules: ε per episode and the target-network syncs
//! on the decision clock ([`syncs_due`]) (Sec. IV-C).
//!
//! Every field has a range ([`TrainConfig::validate`]): the counts have
//! upper bounds so that neither a typo on the command line nor a damaged
//! checkpoint can start an endless run or an allocation beyond memory, and
//! [`TrainConfig::check_memory`] bounds the replay buffer and the batch by
//! the bytes they take on the largest map trained on.

use objsearch_core::nn::{shapes, Variant};
use serde::{Deserialize, Serialize};

/// Most `episodes` (200 times the paper's 5000).
pub const MAX_EPISODES: usize = 1_000_000;
/// Most transitions in the replay `buffer` (20 times the paper's 50 000);
/// [`REPLAY_BYTES`] bounds it further on large maps.
pub const MAX_BUFFER: usize = 1_000_000;
/// Largest `batch` (16 times the paper's 64); [`BATCH_BYTES`] bounds it
/// further on large maps.
pub const MAX_BATCH: usize = 1024;
/// Most episodes collected in parallel (`collect`): each holds its states
/// until the batch ends.
pub const MAX_COLLECT: usize = 256;
/// Largest `train_every`, `target_update` and `checkpoint_every`: beyond it
/// a run would never train, sync or save.
pub const MAX_PERIOD: usize = 10_000_000;
/// Bytes the replay buffer may hold: 1 GiB.
pub const REPLAY_BYTES: u64 = 1 << 30;
/// Bytes one gradient step's batch may take (activations, saved values and
/// gradients of the online pass, and the two passes on the next states):
/// 1 GiB.
pub const BATCH_BYTES: u64 = 1 << 30;
/// Bytes of a stored state beyond its tensor: the admissible centroids and
/// the allocations' headers.
const STATE_OVERHEAD: u64 = 256;
/// Bytes per activation value of a batch sample (the value, what the
/// backward pass keeps, its gradient, and the next-state passes): measured
/// 8.7 on `generated:3` (109 x 123 cells; peak 215 MB at batch 16, 547 MB
/// at batch 48).
const BYTES_PER_ACTIVATION: u64 = 9;

/// A training configuration that cannot run: the field, its value and the
/// range it must be in (which may name another field, `1..=buffer (500)`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("field `{field}`: {value} is out of range {range}")]
pub struct ConfigError {
    /// The field (`gamma`, `batch`, ...), as in the checkpoint's `config`.
    pub field: &'static str,
    /// Its value, as written.
    pub value: String,
    /// The values it may take.
    pub range: String,
}

impl ConfigError {
    /// `field` at `value`, which must be in `range`.
    pub fn new(
        field: &'static str,
        value: impl std::fmt::Display,
        range: impl Into<String>,
    ) -> Self {
        Self {
            field,
            value: value.to_string(),
            range: range.into(),
        }
    }

    /// The message for the command-line option of the same name
    /// (`--batch 0: out of range 1..=1024`): the fields the `train` command
    /// sets are its options with `_` spelled `-`.
    pub fn as_option(&self) -> String {
        // A range that names another field names its option too.
        let range = self.range.replace("buffer (", "--buffer (");
        format!(
            "--{} {}: out of range {range}",
            self.field.replace('_', "-"),
            self.value,
        )
    }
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
    /// Refuse a configuration that cannot run or is out of bounds, naming
    /// the first field at fault: every count in `1..=` its cap, `batch` at
    /// most `buffer`, `warmup` between them, `gamma` and `lr` in (0, 1], the
    /// ε fields in [0, 1] (a NaN is in no range).
    pub fn validate(&self) -> Result<(), ConfigError> {
        if Variant::from_channels(self.channels).is_none() {
            return Err(ConfigError::new("channels", self.channels, "{4, 5}"));
        }
        for (field, v, max) in [
            ("episodes", self.episodes, MAX_EPISODES),
            ("buffer", self.buffer, MAX_BUFFER),
            ("batch", self.batch, MAX_BATCH),
            ("collect", self.collect, MAX_COLLECT),
            ("train_every", self.train_every, MAX_PERIOD),
            ("target_update", self.target_update, MAX_PERIOD),
            ("checkpoint_every", self.checkpoint_every, MAX_PERIOD),
        ] {
            if !(1..=max).contains(&v) {
                return Err(ConfigError::new(field, v, format!("1..={max}")));
            }
        }
        let (batch, buffer, warmup) = (self.batch, self.buffer, self.warmup);
        if batch > buffer {
            let range = format!("1..=buffer ({buffer})");
            return Err(ConfigError::new("batch", batch, range));
        }
        if !(batch..=buffer).contains(&warmup) {
            let range = format!("batch..=buffer ({batch}..={buffer})");
            return Err(ConfigError::new("warmup", warmup, range));
        }
        for (field, v, open) in [("gamma", self.gamma, true), ("lr", self.lr, true)]
            .into_iter()
            .chain([
                ("eps_start", self.eps_start, false),
                ("eps_end", self.eps_end, false),
                ("eps_fraction", self.eps_fraction, false),
            ])
        {
            let ok = if open { v > 0.0 } else { v >= 0.0 } && v <= 1.0;
            if !ok {
                let range = if open { "(0, 1]" } else { "[0, 1]" };
                return Err(ConfigError::new(field, v, range));
            }
        }
        Ok(())
    }

    /// Refuse a replay buffer or a batch that would take more than
    /// [`REPLAY_BYTES`] or [`BATCH_BYTES`] on a map of `cells` cells (the
    /// largest trained on), naming the field and the most that fits.
    pub fn check_memory(&self, cells: usize) -> Result<(), ConfigError> {
        let cells = cells.max(1) as u64;
        let state = self.channels as u64 * cells + STATE_OVERHEAD;
        let most = (REPLAY_BYTES / state).max(1);
        if self.buffer as u64 > most {
            let range = format!(
                "1..={most} on a map of {cells} cells ({state} bytes a state, {} MiB at most)",
                REPLAY_BYTES >> 20
            );
            return Err(ConfigError::new("buffer", self.buffer, range));
        }
        let per_cell = self.channels as u64
            + shapes(self.channels)
                .iter()
                .map(|s| s.cout as u64)
                .sum::<u64>();
        let sample = per_cell * cells * BYTES_PER_ACTIVATION;
        let most = (BATCH_BYTES / sample).max(1);
        if self.batch as u64 > most {
            let range = format!(
                "1..={most} on a map of {cells} cells ({sample} bytes a sample, {} MiB at most)",
                BATCH_BYTES >> 20
            );
            return Err(ConfigError::new("batch", self.batch, range));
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The message of `cfg`'s first fault.
    fn fault(cfg: TrainConfig) -> String {
        cfg.validate().expect_err("refused").to_string()
    }

    #[test]
    fn every_field_out_of_range_is_refused_by_name() {
        assert_eq!(TrainConfig::default().validate(), Ok(()));
        let d = TrainConfig::default;
        let cases = [
            (
                TrainConfig { gamma: 0.0, ..d() },
                "field `gamma`: 0 is out of range (0, 1]",
            ),
            (
                TrainConfig {
                    eps_fraction: -1.0,
                    ..d()
                },
                "field `eps_fraction`: -1 is out of range [0, 1]",
            ),
            (
                TrainConfig {
                    eps_start: f32::NAN,
                    ..d()
                },
                "field `eps_start`: NaN is out of range [0, 1]",
            ),
            (
                TrainConfig {
                    lr: f32::INFINITY,
                    ..d()
                },
                "field `lr`: inf is out of range (0, 1]",
            ),
            (
                TrainConfig { episodes: 0, ..d() },
                "field `episodes`: 0 is out of range 1..=1000000",
            ),
            (
                TrainConfig {
                    episodes: MAX_EPISODES + 1,
                    ..d()
                },
                "field `episodes`: 1000001 is out of range 1..=1000000",
            ),
            (
                TrainConfig { channels: 3, ..d() },
                "field `channels`: 3 is out of range {4, 5}",
            ),
            (
                TrainConfig {
                    batch: 64,
                    buffer: 10,
                    warmup: 10,
                    ..d()
                },
                "field `batch`: 64 is out of range 1..=buffer (10)",
            ),
            (
                TrainConfig { warmup: 8, ..d() },
                "field `warmup`: 8 is out of range batch..=buffer (64..=50000)",
            ),
            (
                TrainConfig {
                    checkpoint_every: 0,
                    ..d()
                },
                "field `checkpoint_every`: 0 is out of range 1..=10000000",
            ),
        ];
        for (cfg, words) in cases {
            assert_eq!(fault(cfg), words);
        }
    }

    #[test]
    fn a_field_names_its_command_line_option() {
        let e = TrainConfig {
            train_every: 0,
            ..TrainConfig::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.as_option(), "--train-every 0: out of range 1..=10000000");
    }

    #[test]
    fn replay_and_batch_memory_are_bounded_by_the_map() {
        let d = TrainConfig::default();
        // The paper's defaults fit the built-in worlds and the general
        // network's generated maps (sides up to 64, plus the margin).
        for cells in [33 * 20, 46 * 46, 66 * 66] {
            assert_eq!(d.check_memory(cells), Ok(()), "{cells} cells");
        }
        // A 200 x 200 map: 50 000 states of 160 256 bytes are 8 GB.
        let e = d.check_memory(200 * 200).unwrap_err();
        assert_eq!(e.field, "buffer");
        assert!(
            e.range.starts_with("1..=6700 on a map of 40000 cells"),
            "{e}"
        );
        let small = TrainConfig {
            buffer: 6700,
            warmup: 1000,
            batch: 1024,
            ..d.clone()
        };
        let e = small.check_memory(200 * 200).unwrap_err();
        assert_eq!(e.field, "batch");
        let most: u64 = e.range[4..].split(' ').next().unwrap().parse().unwrap();
        let fits = TrainConfig {
            batch: most as usize,
            ..small
        };
        assert_eq!(fits.check_memory(200 * 200), Ok(()));
    }
}
