//! The search's parameters ([`SearchConfig`]) and the border viewpoints
//! ([`BorderConfig`]): the paper's values as defaults where it gives them.

use crate::map::cluster::ClusterConfig;
use crate::map::planner::PlannerConfig;
use crate::motion::MotionConfig;
use crate::perception::observation::PerceptionConfig;

/// Search parameters; defaults are the paper's where it gives them.
#[derive(Clone, Copy, PartialEq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct SearchConfig {
    /// Perception and evidence.
    pub perception: PerceptionConfig,
    /// Primitive step sizes.
    pub motion: MotionConfig,
    /// Clustering.
    pub cluster: ClusterConfig,
    /// Robot footprint.
    pub planner: PlannerConfig,
    /// Termination threshold τ on the calibrated target confidence. Default 0.8.
    pub tau: f32,
    /// Horizon as a multiple of `|F|`. Default 0.75 (Sec. V).
    pub horizon_factor: f32,
    /// ε for goal selection. Default 0 (evaluation).
    pub epsilon: f32,
    /// Blocked moves toward one goal before it is abandoned. Default 3.
    pub max_blocked: u8,
    /// COCO id of the target class κ.
    pub target: u8,
    /// Look around at a reached goal (beyond the paper, which only looks
    /// along the path): turn in place while a turn brings never-observed
    /// candidate cells into view, at most a full circle. Goal policies only
    /// (RWS has no goals). Default on; see [`Searcher`]'s "Look-around".
    pub look_around: bool,
    /// Border viewpoints after a reached goal (goal policies only); see the
    /// module's "Border viewpoints".
    pub border: BorderConfig,
}

/// Border viewpoints: where the robot looks after reaching a goal, so that
/// a cluster whose centroid cannot see all of its border is not left with
/// a never-observed face ([`super`]'s "Border viewpoints"). Beyond the
/// paper.
#[derive(Clone, Copy, PartialEq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct BorderConfig {
    /// Viewpoints visited after one reached policy goal before the policy
    /// is asked again; 0 turns border viewpoints off. Default 0 (off): 3
    /// lifts PCSS on aws_bookstore and tb3_house at object seed 0 from 0.00
    /// to about 0.9 and 0.5 (800 episodes, seeds 2024 and 7), but loses
    /// about 20 points on nav2_depot and 10 on aws_bookstore at object
    /// seed 1 (`docs/results/border-viewpoints.md`; `results/pocket/`).
    pub goals: u8,
    /// Nearest a viewpoint may be to the cell it looks at, metres. Default
    /// 0.9 m: closer, an object 0.4–1.2 m high can be above or below the
    /// image (576 px rows, 90° HFOV, camera at 0.88 m sees ±0.51 m at 0.9 m).
    pub min_range: f32,
    /// Farthest a viewpoint may be from the cell it looks at, metres.
    /// Default 2.1 m: well inside the 3 m within which the detector's
    /// evidence can reach τ (`docs/results/real-maps.md`).
    pub max_range: f32,
    /// Gate: border viewpoints only from this cluster refinement level on
    /// ([`Clusters::level`]); 0 allows them from the start. Level 0's
    /// centroids see most of a room-like map, and a viewpoint there costs
    /// actions the sweep would have spent finding the target (the built-in
    /// apartment); from level 1 on the coarse sweep has already failed,
    /// which is what a target in a pocket face does. Default 0: with
    /// `goals` 3, level 1 keeps the apartment's actions within 2–6% of
    /// border-off, but lifts PCSS at aws_bookstore / tb3_house (object
    /// seed 0) only to 0.72 / 0.14 and costs BBUMS 2–4 points in the
    /// office (`results/pocket/gate.md`).
    pub min_level: u8,
    /// Gate: only never-observed border candidates whose face (the
    /// never-observed candidates in the `(2 FACE_RADIUS + 1)²` = 25-cell
    /// square around them, itself included) has at least this many cells
    /// are looked at. A corridor between shelves leaves a large face;
    /// the back of a chair or a ragged map edge a small one, not worth a
    /// trip. 0 and 1 look at every face. Default 0: 12 keeps the
    /// apartment and halves PCSS's actions in the office, but the pocket
    /// faces of aws_bookstore and tb3_house are mostly 8–11 cells, so it
    /// fixes neither (`results/pocket/gate.md`).
    pub min_face: u8,
    /// Gate: border viewpoints for a cluster only when at least this
    /// percentage of its border candidates (counted once per adjacent
    /// member the robot can reach, as the viewpoint search scans them) is
    /// never observed: a cluster its centroid saw almost whole is left,
    /// one with a hidden side is looked into. 0 is no gate. Default 0: 30
    /// still costs the apartment about 45% more actions and loses most of
    /// the pocket gains (`results/pocket/gate.md`).
    pub min_unseen_pct: u8,
    /// Gate: only never-observed border candidates within this distance
    /// of the robot's cell (metres, straight line) are looked at; infinite
    /// is no gate. Within the camera's range (5 m) a never-observed cell
    /// after the look-around is hidden (a pocket, the point of border
    /// viewpoints); farther, it is merely far, and a later goal or path
    /// usually sees it without a trip of its own (the apartment's large
    /// level-0 clusters). Default infinite: measured, the apartment's
    /// costly faces are near too (3 m still costs it about 50% more
    /// actions; `results/pocket/gate.md`).
    pub near: f32,
    /// Gate: skip a never-observed border candidate that the centroid of
    /// a cluster not yet visited at this level sees (within the camera's
    /// range, clear line of sight from its centre): the sweep's own look-
    /// around there will observe it, so a viewpoint now only spends
    /// actions. What is left are the faces no pending centroid sees, the
    /// pockets border viewpoints are for. Default off: measured, it does
    /// not spare the apartment (`results/pocket/gate.md`).
    pub pending: bool,
}

impl BorderConfig {
    /// Never-observed border candidates tried per viewpoint choice, nearest
    /// first (some are seen only from closer than `min_range`, e.g. the
    /// back of a one-cell niche).
    pub const TRIES: usize = 8;
    /// Half-width, in cells, of the square around a never-observed border
    /// candidate whose never-observed candidates count as its face: the
    /// candidate with the largest face is looked at first (a corridor's
    /// unseen walls before one hidden cell of a ragged map edge).
    pub const FACE_RADIUS: i32 = 2;
    /// How far off the cell centre, in cells along both axes, a viewpoint
    /// must also see its candidate from (four points near its corners):
    /// the robot has arrived when it enters the cell, anywhere in it, and a
    /// view that only the centre has is often lost.
    pub const VIEW_SPREAD: f32 = 0.45;

    /// The defaults (see the fields).
    pub const DEFAULT: Self = Self {
        goals: 0,
        min_range: 0.9,
        max_range: 2.1,
        min_level: 0,
        min_face: 0,
        min_unseen_pct: 0,
        near: f32::INFINITY,
        pending: false,
    };
}

impl Default for BorderConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl SearchConfig {
    /// The defaults: the paper's values where it gives them (see the
    /// fields). A `const`, so that firmware statics can be built at compile
    /// time.
    pub const DEFAULT: Self = Self {
        perception: PerceptionConfig::DEFAULT,
        motion: MotionConfig::DEFAULT,
        cluster: ClusterConfig::DEFAULT,
        planner: PlannerConfig::DEFAULT,
        tau: 0.8,
        horizon_factor: 0.75,
        epsilon: 0.0,
        max_blocked: 3,
        target: crate::perception::classes::coco::EVAL_TARGET,
        look_around: true,
        border: BorderConfig::DEFAULT,
    };
}

impl SearchConfig {
    /// Whether every value is in range (what [`super::Searcher::reset`]
    /// refuses with `BadConfig` otherwise): τ in (0, 1], a positive finite
    /// horizon factor, border ranges `0 ≤ min ≤ max` finite and `near ≥ 0`,
    /// ε in [0, 1], and valid motion steps.
    pub fn is_valid(&self) -> bool {
        let b = &self.border;
        (self.tau.is_finite() && self.tau > 0.0 && self.tau <= 1.0)
            && (self.horizon_factor.is_finite() && self.horizon_factor > 0.0)
            && (b.min_range.is_finite()
                && b.min_range >= 0.0
                && b.max_range.is_finite()
                && b.max_range >= b.min_range
                && b.near >= 0.0)
            && (self.epsilon.is_finite() && (0.0..=1.0).contains(&self.epsilon))
            && self.motion.is_valid()
    }
}

impl Default for SearchConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}
