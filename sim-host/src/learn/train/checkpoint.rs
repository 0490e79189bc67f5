//! The training checkpoint ([`Checkpoint`], JSON, host only): weights,
//! target weights, Adam state, counters and curve, and the checks that
//! refuse a damaged one, or one another run wrote, with the field named:
//! [`Checkpoint::check`] on its own (every configuration field in range,
//! every shape the architecture's), [`Checkpoint::fits`] against the run
//! that resumes it (world, variant, what the network was trained for, the
//! episodes left).

use super::{Adam, ConfigError, TrainConfig, TrainError};
use crate::io::files;
use crate::net::qnet::{FloatNet, NetError, TrainedForBuf};
use objsearch_core::nn::format::TrainedFor;
use objsearch_core::nn::Variant;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A checkpoint that does not fit the architecture, its own configuration
/// or the run resuming it, naming the field (once: the file is named by
/// [`TrainError::Checkpoint`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CheckpointError {
    /// A configuration field is out of range.
    #[error("field `config.{}`: {} is out of range {}", .0.field, .0.value, .0.range)]
    Config(ConfigError),
    /// More episodes done than its configuration's, or than the resuming
    /// run's (which would train nothing).
    #[error("field `episode`: {episode} is more than {bound}")]
    Episode {
        /// Episodes done.
        episode: usize,
        /// The bound, in words (`config.episodes (8)`, `--episodes (8)`).
        bound: String,
    },
    /// Written for another world than the run trains.
    #[error("field `world`: {found:?}, this run trains {expected:?}")]
    World {
        /// The checkpoint's world.
        found: String,
        /// The run's.
        expected: String,
    },
    /// Written for another network variant than the run trains.
    #[error("field `config.channels`: {found}, this run trains {} ({expected} channels)", variant_name(*.expected))]
    Variant {
        /// The checkpoint's channels.
        found: usize,
        /// The run's.
        expected: usize,
    },
    /// A network records another world or map than the run trains.
    #[error("field `{field}.trained_for`: {}, this run trains {}", describe(.found.as_ref()), describe(Some(.expected)))]
    TrainedFor {
        /// `online` or `target`.
        field: &'static str,
        /// What the network records (`None`: nothing).
        found: Option<TrainedForBuf>,
        /// What the run records.
        expected: TrainedForBuf,
    },
    /// A number that must be finite is not (a value beyond `f32`'s range
    /// reads as infinity, and would save as `null`: the file could not be
    /// resumed again).
    #[error("field `{field}`: not a finite number (or a negative time)")]
    NonFinite {
        /// Where (`curve[i]`, `wall_s`, `adam.m[i]`, `config.lr`, ...).
        field: String,
    },
    /// The online or target network has the wrong shapes or a non-finite
    /// weight.
    #[error("{field} network: {error}")]
    Net {
        /// `online` or `target`.
        field: &'static str,
        /// What is wrong with it (in the message, not a source).
        error: NetError,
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
        self.config.validate().map_err(CheckpointError::Config)?;
        if self.episode > self.config.episodes {
            return Err(CheckpointError::Episode {
                episode: self.episode,
                bound: format!("config.episodes ({})", self.config.episodes),
            });
        }
        for (field, net) in [("online", &self.online), ("target", &self.target)] {
            net.check()
                .map_err(|error| CheckpointError::Net { field, error })?;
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
        if !(self.wall_s.is_finite() && self.wall_s >= 0.0) {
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

    /// Whether a run training `name` (its network recording `trained_for`)
    /// with `cfg` can resume this checkpoint: [`Checkpoint::check`], the
    /// same world and variant, both networks trained for what the run
    /// trains, and no more episodes done than the run's (a run past its end
    /// would train nothing and still write weights).
    pub fn fits(
        &self,
        name: &str,
        trained_for: TrainedFor<'_>,
        cfg: &TrainConfig,
    ) -> Result<(), CheckpointError> {
        self.check()?;
        if self.world != name {
            return Err(CheckpointError::World {
                found: crate::io::echo(&self.world),
                expected: name.to_string(),
            });
        }
        if self.config.channels != cfg.channels {
            return Err(CheckpointError::Variant {
                found: self.config.channels,
                expected: cfg.channels,
            });
        }
        for (field, net) in [("online", &self.online), ("target", &self.target)] {
            if net.trained_for.as_ref().map(TrainedForBuf::as_core) != Some(trained_for) {
                return Err(CheckpointError::TrainedFor {
                    field,
                    found: net.trained_for.clone(),
                    expected: trained_for.into(),
                });
            }
        }
        if self.episode > cfg.episodes {
            return Err(CheckpointError::Episode {
                episode: self.episode,
                bound: format!("this run's episodes ({}, --episodes)", cfg.episodes),
            });
        }
        Ok(())
    }

    /// Read a checkpoint JSON file (as `train --resume` does) and
    /// [`Checkpoint::check`] it; errors name the file.
    pub fn read(path: &Path) -> Result<Self, TrainError> {
        let c: Checkpoint = files::read_json(path)?;
        c.check().map_err(|error| TrainError::Checkpoint {
            path: Some(path.to_path_buf()),
            error,
        })?;
        Ok(c)
    }

    /// Read the checkpoint file `path` for a run training `name` with
    /// `cfg` ([`Checkpoint::fits`]); errors name the file once and the
    /// field once.
    pub fn resume(
        path: &Path,
        name: &str,
        trained_for: TrainedFor<'_>,
        cfg: &TrainConfig,
    ) -> Result<Self, TrainError> {
        let c: Checkpoint = files::read_json(path)?;
        c.fits(name, trained_for, cfg)
            .map_err(|error| TrainError::Checkpoint {
                path: Some(path.to_path_buf()),
                error,
            })?;
        Ok(c)
    }
}

/// A variant's name by its channels, for messages.
fn variant_name(channels: usize) -> &'static str {
    Variant::from_channels(channels).map_or("no variant", Variant::name)
}

/// What a network was trained for, in words: `"office" (map digest
/// 0123abcd)`, `"general" (any map)`, or `nothing recorded`.
fn describe(t: Option<&TrainedForBuf>) -> String {
    match t {
        None => "nothing recorded".to_string(),
        Some(t) => match t.map_digest {
            Some(d) => format!("{:?} (map digest {d:08x})", t.world),
            None => format!("{:?} (any map)", t.world),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::office;

    fn cfg() -> TrainConfig {
        TrainConfig {
            episodes: 8,
            ..TrainConfig::default()
        }
    }

    /// A fresh checkpoint of the office, as a run of `cfg()` starts.
    fn fresh() -> Checkpoint {
        let w = office();
        let net = FloatNet::new(Variant::Paper, 1);
        Checkpoint::start_from(&net, &w.name, w.trained_for(), &cfg())
    }

    /// `ck` written to its own file.
    fn file(name: &str, ck: &Checkpoint) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("objsearch-ck-{}-{name}", std::process::id()));
        files::create_dir_all(&dir).unwrap();
        let path = dir.join("ck.json");
        files::write(&path, serde_json::to_string(ck).unwrap()).unwrap();
        path
    }

    #[test]
    fn configuration_fields_out_of_range_are_refused_by_name() {
        assert_eq!(fresh().check(), Ok(()));
        let mut ck = fresh();
        ck.config.gamma = 0.0;
        assert_eq!(
            ck.check().unwrap_err().to_string(),
            "field `config.gamma`: 0 is out of range (0, 1]"
        );
        let mut ck = fresh();
        ck.config.eps_fraction = -1.0;
        assert!(ck
            .check()
            .unwrap_err()
            .to_string()
            .starts_with("field `config.eps_fraction`: -1 "));
        let mut ck = fresh();
        ck.episode = 999_999;
        assert_eq!(
            ck.check().unwrap_err().to_string(),
            "field `episode`: 999999 is more than config.episodes (8)"
        );
    }

    #[test]
    fn a_checkpoint_of_another_run_does_not_fit() {
        let w = office();
        let ck = fresh();
        assert_eq!(ck.fits(&w.name, w.trained_for(), &cfg()), Ok(()));
        let e = ck.fits("apartment", w.trained_for(), &cfg()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "field `world`: \"office\", this run trains \"apartment\""
        );
        let five = TrainConfig {
            channels: 5,
            ..cfg()
        };
        let e = ck.fits(&w.name, w.trained_for(), &five).unwrap_err();
        assert_eq!(
            e.to_string(),
            "field `config.channels`: 4, this run trains geodesic5 (5 channels)"
        );
        // The same name on another map (its digest differs).
        let other = TrainedFor {
            world: &w.weights_name,
            map_digest: Some(w.grid.digest() ^ 1),
        };
        let e = ck.fits(&w.name, other, &cfg()).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("field `online.trained_for`: \"office\" (map digest"),
            "{e}"
        );
        // More episodes done than the run's: it would train nothing.
        let mut done = ck.clone();
        done.config.episodes = 100;
        done.episode = 20;
        let e = done.fits(&w.name, w.trained_for(), &cfg()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "field `episode`: 20 is more than this run's episodes (8, --episodes)"
        );
    }

    #[test]
    fn a_refused_file_is_named_once_and_its_field_once() {
        let w = office();
        let mut ck = fresh();
        ck.config.gamma = 0.0;
        let path = file("g0", &ck);
        let e = Checkpoint::resume(&path, &w.name, w.trained_for(), &cfg()).unwrap_err();
        let msg = format!("{:#}", anyhow::Error::from(e));
        let shown = path.display().to_string();
        assert_eq!(msg.matches(&shown).count(), 1, "{msg}");
        assert_eq!(msg.matches("gamma").count(), 1, "{msg}");
        assert_eq!(
            msg,
            format!("{shown}: field `config.gamma`: 0 is out of range (0, 1]")
        );
        // A field missing from the JSON: the file once.
        let path = file("missing", &fresh());
        files::write(&path, "{\"world\": \"office\"}").unwrap();
        let e = Checkpoint::resume(&path, &w.name, w.trained_for(), &cfg()).unwrap_err();
        let msg = format!("{:#}", anyhow::Error::from(e));
        assert_eq!(
            msg.matches(&shown.replace("g0", "missing")).count(),
            1,
            "{msg}"
        );
        assert!(msg.contains("missing field `config`"), "{msg}");
    }
}
