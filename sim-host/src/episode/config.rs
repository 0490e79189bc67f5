//! The search configuration as a TOML file: the searcher's parameters
//! (`objsearch_core::searcher::SearchConfig` with its cluster, border,
//! motion, planner and perception parts) and the episode's success radius.
//!
//! Every key is optional and defaults to the paper's value (the core's
//! `DEFAULT`s, [`ConfigFile::default`]); an unknown key is refused naming
//! the key and the file, and every value is checked before a run, naming
//! the field ([`ConfigFile::validate`]). `config/search.toml` in the
//! repository is the defaults written out; `objsearch config --print`
//! shows the effective file. Not in it: the softmax temperature (the
//! calibration file's, `--calibration`), the target class (per world,
//! `--target`), the camera and the simulated detector (the simulator's).

use super::EpisodeConfig;
use crate::io::files::{self, FileError};
use objsearch_core::map::cluster::{AheadBudget, Refinement};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Variable naming a search configuration file (the CLI's `--config`
/// overrides it).
pub const CONFIG_VAR: &str = "OBJSEARCH_CONFIG";

/// Largest configuration file read.
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;

/// Why a configuration file was refused.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error(transparent)]
    File(#[from] FileError),
    /// Not TOML, an unknown key, or a value of the wrong type.
    #[error("{}:{message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's words (line, column, key).
        message: String,
    },
    /// A value out of range.
    #[error("{}: field `{field}`: {reason}", path.display())]
    Invalid {
        /// The file (or `<defaults>`).
        path: PathBuf,
        /// The field, dotted (`search.border.max_range`).
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
}

/// The whole file: `[search]` (with its sub-tables) and `[episode]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConfigFile {
    /// The searcher's parameters.
    pub search: SearchFile,
    /// The episode's own parameters.
    pub episode: EpisodeFile,
}

/// `[search]`: `SearchConfig`'s scalars and its parts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SearchFile {
    /// Termination threshold τ on the calibrated target confidence, in (0, 1].
    pub tau: f32,
    /// Horizon as a multiple of `|F|` (positive).
    pub horizon_factor: f32,
    /// ε for goal selection, in [0, 1].
    pub epsilon: f32,
    /// Blocked moves toward one goal before it is abandoned.
    pub max_blocked: u8,
    /// Look around at a reached goal.
    pub look_around: bool,
    /// `[search.perception]`.
    pub perception: PerceptionFile,
    /// `[search.motion]`.
    pub motion: MotionFile,
    /// `[search.planner]`.
    pub planner: PlannerFile,
    /// `[search.cluster]`.
    pub cluster: ClusterFile,
    /// `[search.border]`.
    pub border: BorderFile,
}

/// `[search.perception]`: evidence parameters (the temperature is the
/// calibration file's).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PerceptionFile {
    /// Cells (Chebyshev) a detection in free space may be moved.
    pub snap_radius: u8,
    /// Background evidence η.
    pub eta: f32,
    /// Background evidence λ.
    pub lambda: f32,
}

/// `[search.motion]`: primitive step sizes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotionFile {
    /// `move_forward`, metres.
    pub forward_step: f32,
    /// `turn_left` / `turn_right`, radians.
    pub turn_step: f32,
}

/// `[search.planner]`: the robot's footprint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerFile {
    /// Robot radius, metres.
    pub robot_radius: f32,
}

/// How a refinement builds the next cluster level.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RefineFile {
    /// k-means over all free cells again (the paper's).
    Rebuild,
    /// Each cluster in two.
    Split,
}

/// `[search.cluster]`: `ClusterConfig`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClusterFile {
    /// Clusters at level 0.
    pub k0: u16,
    /// k-means iterations per level.
    pub max_iterations: u8,
    /// Most clusters at any level (1 to 254, the host's capacity).
    pub max_clusters: u16,
    /// `"rebuild"` or `"split"`.
    pub refinement: RefineFile,
    /// Build each next level ahead of need (absent: off).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ahead: Option<AheadFile>,
}

/// `[search.cluster.ahead]`: `AheadBudget`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AheadFile {
    /// Work units per step.
    pub per_step: u32,
    /// Work units per decision.
    pub per_decision: u32,
    /// Work units once after level 0.
    #[serde(default)]
    pub at_reset: u32,
}

/// `[search.border]`: `BorderConfig`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BorderFile {
    /// Viewpoints after each reached goal (0: off).
    pub goals: u8,
    /// Nearest a viewpoint may be to its cell, metres.
    pub min_range: f32,
    /// Farthest a viewpoint may be from its cell, metres.
    pub max_range: f32,
    /// Only from this cluster level on.
    pub min_level: u8,
    /// Only faces with at least this many never-observed cells (0 to 25).
    pub min_face: u8,
    /// Only when at least this percentage of the border is never observed.
    pub min_unseen_pct: u8,
    /// Only cells within this many metres of the robot (`inf`: no gate).
    pub near: f32,
    /// Skip cells a not-yet-visited centroid sees.
    pub pending: bool,
}

/// `[episode]`: the episode's own parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EpisodeFile {
    /// Success radius, metres.
    pub success_radius: f32,
}

macro_rules! default_part {
    ($($t:ty => $($path:ident).+;)*) => {$(
        impl Default for $t {
            fn default() -> Self {
                ConfigFile::default().$($path).+
            }
        }
    )*};
}

default_part! {
    SearchFile => search;
    PerceptionFile => search.perception;
    MotionFile => search.motion;
    PlannerFile => search.planner;
    ClusterFile => search.cluster;
    BorderFile => search.border;
    EpisodeFile => episode;
}

impl Default for ConfigFile {
    /// The defaults: [`EpisodeConfig::default`]'s values (the paper's).
    fn default() -> Self {
        Self::of(&EpisodeConfig::default())
    }
}

impl ConfigFile {
    /// The file that describes `cfg`.
    pub fn of(cfg: &EpisodeConfig) -> Self {
        let s = &cfg.search;
        let (c, b) = (&s.cluster, &s.border);
        Self {
            search: SearchFile {
                tau: s.tau,
                horizon_factor: s.horizon_factor,
                epsilon: s.epsilon,
                max_blocked: s.max_blocked,
                look_around: s.look_around,
                perception: PerceptionFile {
                    snap_radius: s.perception.snap_radius,
                    eta: s.perception.evidence.eta,
                    lambda: s.perception.evidence.lambda,
                },
                motion: MotionFile {
                    forward_step: s.motion.forward_step,
                    turn_step: s.motion.turn_step,
                },
                planner: PlannerFile {
                    robot_radius: s.planner.robot_radius,
                },
                cluster: ClusterFile {
                    k0: c.k0,
                    max_iterations: c.max_iterations,
                    max_clusters: c.max_clusters,
                    refinement: match c.refinement {
                        Refinement::Rebuild => RefineFile::Rebuild,
                        Refinement::Split => RefineFile::Split,
                    },
                    ahead: c.ahead.map(|a| AheadFile {
                        per_step: a.per_step,
                        per_decision: a.per_decision,
                        at_reset: a.at_reset,
                    }),
                },
                border: BorderFile {
                    goals: b.goals,
                    min_range: b.min_range,
                    max_range: b.max_range,
                    min_level: b.min_level,
                    min_face: b.min_face,
                    min_unseen_pct: b.min_unseen_pct,
                    near: b.near,
                    pending: b.pending,
                },
            },
            episode: EpisodeFile {
                success_radius: cfg.success_radius,
            },
        }
    }

    /// Set `cfg`'s fields that the file describes (the rest is kept).
    pub fn apply(&self, cfg: &mut EpisodeConfig) {
        let (f, s) = (&self.search, &mut cfg.search);
        s.tau = f.tau;
        s.horizon_factor = f.horizon_factor;
        s.epsilon = f.epsilon;
        s.max_blocked = f.max_blocked;
        s.look_around = f.look_around;
        s.perception.snap_radius = f.perception.snap_radius;
        s.perception.evidence.eta = f.perception.eta;
        s.perception.evidence.lambda = f.perception.lambda;
        s.motion.forward_step = f.motion.forward_step;
        s.motion.turn_step = f.motion.turn_step;
        s.planner.robot_radius = f.planner.robot_radius;
        let c = &f.cluster;
        s.cluster.k0 = c.k0;
        s.cluster.max_iterations = c.max_iterations;
        s.cluster.max_clusters = c.max_clusters;
        s.cluster.refinement = match c.refinement {
            RefineFile::Rebuild => Refinement::Rebuild,
            RefineFile::Split => Refinement::Split,
        };
        s.cluster.ahead = c.ahead.map(|a| AheadBudget {
            per_step: a.per_step,
            per_decision: a.per_decision,
            at_reset: a.at_reset,
        });
        let b = &f.border;
        s.border.goals = b.goals;
        s.border.min_range = b.min_range;
        s.border.max_range = b.max_range;
        s.border.min_level = b.min_level;
        s.border.min_face = b.min_face;
        s.border.min_unseen_pct = b.min_unseen_pct;
        s.border.near = b.near;
        s.border.pending = b.pending;
        cfg.success_radius = self.episode.success_radius;
    }

    /// Parse TOML text (errors name `path`), then [`Self::validate`].
    pub fn parse(path: &Path, text: &str) -> Result<Self, ConfigError> {
        let file: ConfigFile = toml::from_str(text).map_err(|e| {
            // `line:column: reason`, once (not the parser's framed excerpt).
            let at = e.span().map(|s| {
                let before = &text[..s.start.min(text.len())];
                let line = before.matches('\n').count() + 1;
                let line_start = before.rfind('\n').map_or(0, |i| i + 1);
                let col = before.len() - line_start + 1;
                // `key = value` on that line: name the key (the message
                // about a value's type does not).
                let key = text[line_start..]
                    .lines()
                    .next()
                    .and_then(|l| l.split_once('='))
                    .map(|(k, _)| k.trim())
                    .filter(|k| !k.is_empty() && !k.starts_with('['))
                    .filter(|k| !e.message().contains(&format!("`{k}`")))
                    .map_or(String::new(), |k| {
                        format!("field `{}`: ", crate::io::echo(k))
                    });
                format!("{line}:{col}: {key}")
            });
            ConfigError::Parse {
                path: path.to_path_buf(),
                message: format!(
                    "{}{}",
                    at.unwrap_or_else(|| " ".into()),
                    e.message().trim_end()
                ),
            }
        })?;
        file.validate(path)?;
        Ok(file)
    }

    /// Read and check the file at `path`.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = files::read_text_capped(path, MAX_CONFIG_BYTES)?;
        Self::parse(path, &text)
    }

    /// `path` if given, else `$OBJSEARCH_CONFIG` if set and not empty, else
    /// the defaults; with the file it came from (`None`: the defaults).
    pub fn from_option(path: Option<&Path>) -> Result<(Self, Option<PathBuf>), ConfigError> {
        let path = match path {
            Some(p) => p.to_path_buf(),
            None => match std::env::var_os(CONFIG_VAR).filter(|v| !v.is_empty()) {
                Some(p) => PathBuf::from(p),
                None => return Ok((Self::default(), None)),
            },
        };
        Ok((Self::load(&path)?, Some(path)))
    }

    /// The file as TOML text (every key, defaults included).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("the configuration is plain TOML")
    }

    /// Refuse values out of range, naming the field (what the core's
    /// `SearchConfig::is_valid` and cluster set-up would refuse at the
    /// first episode, and the host's limits).
    pub fn validate(&self, path: &Path) -> Result<(), ConfigError> {
        let bad = |field: &'static str, reason: String| ConfigError::Invalid {
            path: path.to_path_buf(),
            field,
            reason,
        };
        for (field, value, ok, want) in self.checks() {
            if !ok {
                return Err(bad(field, format!("{want}, found {value}")));
            }
        }
        let mut cfg = EpisodeConfig::default();
        self.apply(&mut cfg);
        if !cfg.search.is_valid() {
            return Err(bad("search", "refused by the searcher".into()));
        }
        Ok(())
    }

    /// (field, value, in range, the range in words), in file order.
    fn checks(&self) -> Vec<Check> {
        let mut v = self.search_checks();
        v.extend(self.part_checks());
        v
    }

    /// `[search]`, `[search.perception]`, `[search.motion]`, `[search.planner]`.
    fn search_checks(&self) -> Vec<Check> {
        let s = &self.search;
        let (p, m) = (&s.perception, &s.motion);
        let r = s.planner.robot_radius;
        vec![
            check(
                "search.tau",
                s.tau,
                positive(s.tau) && s.tau <= 1.0,
                "must be in (0, 1]",
            ),
            check(
                "search.horizon_factor",
                s.horizon_factor,
                positive(s.horizon_factor),
                POSITIVE,
            ),
            check(
                "search.epsilon",
                s.epsilon,
                (0.0..=1.0).contains(&s.epsilon),
                "must be in [0, 1]",
            ),
            check("search.perception.eta", p.eta, positive(p.eta), POSITIVE),
            check(
                "search.perception.lambda",
                p.lambda,
                positive(p.lambda),
                POSITIVE,
            ),
            check(
                "search.motion.forward_step",
                m.forward_step,
                positive(m.forward_step),
                POSITIVE,
            ),
            check(
                "search.motion.turn_step",
                m.turn_step,
                positive(m.turn_step),
                POSITIVE,
            ),
            check("search.planner.robot_radius", r, at_least_0(r), AT_LEAST_0),
        ]
    }

    /// `[search.cluster]`, `[search.border]`, `[episode]`.
    fn part_checks(&self) -> Vec<Check> {
        let (c, b) = (&self.search.cluster, &self.search.border);
        let radius = self.episode.success_radius;
        let max_range_ok = b.max_range.is_finite() && b.max_range >= b.min_range;
        let clusters_ok = (1..=crate::CLUSTERS as u16).contains(&c.max_clusters);
        vec![
            check("search.cluster.k0", c.k0, c.k0 >= 1, "must be at least 1"),
            check(
                "search.cluster.max_iterations",
                c.max_iterations,
                c.max_iterations >= 1,
                "must be at least 1",
            ),
            check(
                "search.cluster.max_clusters",
                c.max_clusters,
                clusters_ok,
                "must be in [1, 254] (the host holds up to 254)",
            ),
            check(
                "search.border.min_range",
                b.min_range,
                at_least_0(b.min_range),
                AT_LEAST_0,
            ),
            check(
                "search.border.max_range",
                b.max_range,
                max_range_ok,
                "must be finite and at least min_range",
            ),
            check(
                "search.border.min_face",
                b.min_face,
                b.min_face <= 25,
                "must be in [0, 25] (cells of a face)",
            ),
            check(
                "search.border.min_unseen_pct",
                b.min_unseen_pct,
                b.min_unseen_pct <= 100,
                "must be in [0, 100] (percent)",
            ),
            check(
                "search.border.near",
                b.near,
                b.near >= 0.0,
                "must be at least 0 (metres; inf is no gate)",
            ),
            check("episode.success_radius", radius, positive(radius), POSITIVE),
        ]
    }
}

/// One value check: (field, value, in range, the range in words).
type Check = (&'static str, String, bool, &'static str);

const POSITIVE: &str = "must be positive";
const AT_LEAST_0: &str = "must be at least 0";

fn check(field: &'static str, value: impl ToString, ok: bool, want: &'static str) -> Check {
    (field, value.to_string(), ok, want)
}

fn positive(x: f32) -> bool {
    x.is_finite() && x > 0.0
}

fn at_least_0(x: f32) -> bool {
    x.is_finite() && x >= 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<ConfigFile, ConfigError> {
        ConfigFile::parse(Path::new("t.toml"), text)
    }

    #[test]
    fn the_defaults_are_the_episode_defaults_and_round_trip() {
        let d = ConfigFile::default();
        let mut cfg = EpisodeConfig::default();
        d.apply(&mut cfg);
        assert_eq!(cfg.search, EpisodeConfig::default().search);
        assert_eq!(parse(&d.to_toml()).unwrap(), d);
        assert_eq!(parse("").unwrap(), d);
        // The committed example is the defaults.
        let committed = include_str!(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../config/search.toml"
        ));
        assert_eq!(parse(committed).unwrap(), d);
    }

    #[test]
    fn keys_override_and_unknown_keys_and_bad_values_are_refused() {
        let f = parse("[search.border]\ngoals = 3\nnear = 3.0\n[search.cluster]\nrefinement = \"split\"\nahead = { per_step = 600, per_decision = 20000 }\n").unwrap();
        let mut cfg = EpisodeConfig::default();
        f.apply(&mut cfg);
        assert_eq!(cfg.search.border.goals, 3);
        assert_eq!(cfg.search.border.near, 3.0);
        assert_eq!(cfg.search.cluster.refinement, Refinement::Split);
        assert_eq!(cfg.search.cluster.ahead.map(|a| a.at_reset), Some(0));
        assert_eq!(cfg.search.tau, 0.8);
        let e = parse("[search.border]\ngoal = 3\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("t.toml:2:1: ") && e.contains("unknown field `goal`"),
            "{e}"
        );
        let e = parse("tau = 0.5\n").unwrap_err().to_string();
        assert!(e.contains("unknown field `tau`"), "{e}");
        let e = parse("[search]\ntau = 1.5\n").unwrap_err().to_string();
        assert_eq!(
            e,
            "t.toml: field `search.tau`: must be in (0, 1], found 1.5"
        );
        let e = parse("[search.border]\nmax_range = 0.5\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("field `search.border.max_range`"), "{e}");
        let e = parse("[search.cluster]\nmax_clusters = 300\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("field `search.cluster.max_clusters`"), "{e}");
        let e = parse("[search.cluster]\nrefinement = \"halve\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.toml") && e.contains("halve"), "{e}");
    }
}
