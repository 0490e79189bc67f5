//! Policies outside the harness (a Python callable through the Python
//! package, a planner): they choose the goals of an episode in BBDPS's place
//! through the core's decision hand-off (`Step::Decide`, answered by
//! `Searcher::choose`), seeing the state the DQN would see (Sec. III-C d).

use std::sync::Arc;

/// An external policy for one method of an evaluation: who decides, the
/// planes of the state it sees, and (set per episode by the evaluation)
/// which episode it is asked about.
#[derive(Clone)]
pub struct External {
    /// The policy.
    pub policy: Arc<dyn ExternalPolicy>,
    /// Input planes of its state (4 or 5, the network variants').
    pub channels: usize,
    /// The episode being run.
    pub key: EpisodeKey,
}

impl External {
    /// `policy` seeing `channels` planes (the key is set per episode).
    pub fn new(policy: Arc<dyn ExternalPolicy>, channels: usize) -> Self {
        Self {
            policy,
            channels,
            key: EpisodeKey::default(),
        }
    }
}

impl std::fmt::Debug for External {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("External")
            .field("channels", &self.channels)
            .field("key", &self.key)
            .finish_non_exhaustive()
    }
}

/// Which evaluation episode an external policy is asked about: episodes of
/// one evaluation run in parallel, so a policy with a state of its own (a
/// belief, a search tree) keeps one per key.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct EpisodeKey {
    /// World index in the evaluation.
    pub world: usize,
    /// Episode index (the protocol's start).
    pub episode: usize,
}

/// One frame as an external policy observes it: what the core's perception
/// makes of the simulated detections (Sec. III-A), not a second projection.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ExternalFrame {
    /// The robot's pose `(x, y, yaw)`, metres and radians.
    pub pose: (f32, f32, f32),
    /// Candidate cells in view, with the camera's distance to each, metres
    /// (`perception::visibility`, the cells background evidence goes to).
    pub visible: Vec<(u16, f32)>,
    /// Detections: the candidate cell each is snapped to
    /// (`perception::observation::locate`) and its calibrated probability of
    /// the target class (temperature-scaled softmax).
    pub detections: Vec<(u16, f32)>,
}

/// A goal chooser outside the harness, in BBDPS's place: it sees the state
/// the DQN sees (`T_t` and the admissible centroids, Sec. III-C d) and
/// returns one of the admissible cells. The searcher then goes there (the core's decision hand-off,
/// `objsearch_core::policy::Deferred`), so an external policy runs the same searcher, planner and protocol as every
/// other method. It is called from the evaluation's worker threads.
pub trait ExternalPolicy: Send + Sync {
    /// The goal for a state of `episode`: `tensor` holds `channels` planes of
    /// `width × height` bytes (`x · 255`, channel-major), `admissible` the
    /// candidate goal cells (row-major indices, `y · width + x`). `None` is
    /// a failure (the searcher falls back to the nearest centroid; the policy
    /// records why).
    fn choose(
        &self,
        episode: EpisodeKey,
        tensor: &[u8],
        width: usize,
        height: usize,
        channels: usize,
        admissible: &[u16],
    ) -> Option<u16>;

    /// Whether [`ExternalPolicy::observe`] wants every frame (building one
    /// costs a visibility pass).
    fn wants_frames(&self) -> bool {
        false
    }

    /// Every frame of `episode`, before the searcher's step (policies with a
    /// belief of their own update it here).
    fn observe(&self, _episode: EpisodeKey, _frame: &ExternalFrame) {}

    /// `episode` ended.
    fn finish(&self, _episode: EpisodeKey) {}
}
