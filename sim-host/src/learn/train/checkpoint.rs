//! The training checkpoint ([`Checkpoint`], JSON, host only): weights,
//! target weights, Adam state, counters and curve, and the checks that
//! refuse a damaged one with the field named.

use super::{Adam, TrainConfig, TrainError};
use crate::io::files;
use crate::net::qnet::{FloatNet, NetError};
use serde::{Deserialize, Serialize};
use std::path::Path;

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
