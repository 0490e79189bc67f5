//! The onboard search loop (Sec. III-C d, IV-A): a state machine that owns the
//! belief, the clusters, the planner and a seeded RNG, and turns one
//! observation per step into the next primitive.
//!
//! Each [`Searcher::step`]:
//! 1. checks the pose (a bad pose is an error and changes nothing);
//! 2. accumulates travelled distance, and notes a blocked move (a
//!    `move_forward` after which the robot moved less than 1 cm);
//! 3. fuses the frame into the belief ([`crate::perception::observation::update`]);
//! 4. returns [`Step::Found`] if a fused detection's calibrated target
//!    confidence is ≥ τ (Sec. IV-A, default 0.8);
//! 5. returns [`Step::GaveUp`] once the horizon `T = ⌊0.75 |F|⌋` primitives
//!    have been issued;
//! 6. marks a centroid visited when the robot stands on its cell, refining the
//!    clusters when all are visited;
//! 7. asks the policy for a new goal if it has none (reached or unreachable),
//!    and steers along the planned path.
//!
//! **Blocked moves.** The grid is coarse, so a real or simulated robot can be
//! stopped by a wall corner the grid path cleared. After a blocked move the
//! robot first re-centres on its current cell, then resumes the path. After
//! [`SearchConfig::max_blocked`] blocked moves toward one goal, the goal is
//! marked visited (unreachable) and a new one is chosen.
//!
//! **Border viewpoints** (beyond the paper, [`BorderConfig`]). A centroid is
//! the member nearest its cluster's mean, chosen for where it is, not for
//! what it sees: a cluster's face in a pocket (a corridor between two
//! shelves, a room behind a block) can be out of sight from it, and the
//! paper's robot marks the cluster visited on arrival all the same. Here,
//! once the robot has reached a goal and looked around, it can go on to a
//! viewpoint of that cluster's largest never-observed border face (ties:
//! nearest by path), up to [`BorderConfig::goals`] times per reached goal,
//! before the policy is asked again; [`BorderConfig`]'s gates (`min_level`,
//! `min_face`, `min_unseen_pct`, `near`, `pending`) say where they are worth their actions.
//! These viewpoints are not decisions:
//! the policy still chooses every cluster, and the cluster stays visited.
//! Off by default (`goals = 0`): it fixes the pocket maps and costs SR on
//! others (see [`BorderConfig::goals`]).

use crate::belief::{Belief, BeliefError};
use crate::map::cluster::{ClusterConfig, ClusterError, ClusterId, Clusters};
use crate::map::grid::{CellId, Grid, GridError, NEIGHBOURS8};
use crate::map::planner::{DistanceField, Planner, PlannerConfig, UNREACHED};
use crate::map::pose::Pose;
use crate::motion::{steer, MotionConfig, Primitive};
use crate::perception::classes::ClassMap;
use crate::perception::observation::{
    check_pose, update, Detection, DropCounts, PerceptionConfig, UpdateError,
};
use crate::perception::visibility::{for_each_visible, line_of_sight};
use crate::policy::{Choice, Context, Policy};
use crate::util::rng::Rng;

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
/// a never-observed face (module docs, "Border viewpoints"). Beyond the
/// paper.
#[derive(Clone, Copy, PartialEq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct BorderConfig {
    /// Viewpoints visited after one reached policy goal before the policy
    /// is asked again; 0 turns border viewpoints off. Default 0 (off): 3
    /// lifts PCSS on aws_bookstore and tb3_house at object seed 0 from 0.00
    /// to about 0.9 and 0.5 (800 episodes, seeds 2024 and 7), but loses
    /// about 20 points on nav2_depot and 10 on aws_bookstore at object
    /// seed 1 (README, "Real buildings"; `results/pocket/`).
    pub goals: u8,
    /// Nearest a viewpoint may be to the cell it looks at, metres. Default
    /// 0.9 m: closer, an object 0.4–1.2 m high can be above or below the
    /// image (576 px rows, 90° HFOV, camera at 0.88 m sees ±0.51 m at 0.9 m).
    pub min_range: f32,
    /// Farthest a viewpoint may be from the cell it looks at, metres.
    /// Default 2.1 m: well inside the 3 m within which the detector's
    /// evidence can reach τ (README, "Real buildings").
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
        target: 62, // tv
        look_around: true,
        border: BorderConfig::DEFAULT,
    };
}

impl Default for SearchConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// What the robot should do next.
#[derive(Clone, Copy, PartialEq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Step {
    /// Execute this primitive, then call `step` with the next observation.
    Act(Primitive),
    /// The target was detected with confidence ≥ τ at this cell.
    Found {
        /// Candidate cell of the detection.
        cell: CellId,
        /// Calibrated confidence of the target class.
        confidence: f32,
    },
    /// The horizon was reached.
    GaveUp,
}

/// Why the searcher could not start or step.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SearchError {
    /// The grid is unusable.
    Grid(GridError),
    /// The belief does not fit.
    Belief(BeliefError),
    /// Clusters could not be built.
    Cluster(ClusterError),
    /// The frame was refused; nothing changed.
    Update(UpdateError),
    /// The target class is not one of the tracked classes.
    TargetNotTracked,
    /// A configuration value is out of range.
    BadConfig,
    /// The episode has ended; call `reset`.
    Finished,
    /// `reset` has not succeeded yet.
    NotReady,
}

impl core::fmt::Display for SearchError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SearchError::Grid(e) => write!(f, "grid: {e}"),
            SearchError::Belief(e) => write!(f, "belief: {e}"),
            SearchError::Cluster(e) => write!(f, "clusters: {e}"),
            SearchError::Update(e) => write!(f, "frame refused: {e}"),
            SearchError::TargetNotTracked => f.write_str("the target class is not tracked"),
            SearchError::BadConfig => f.write_str("a search setting is out of range"),
            SearchError::Finished => f.write_str("the episode has ended; reset first"),
            SearchError::NotReady => f.write_str("not ready: reset (or observe) first"),
        }
    }
}

impl core::error::Error for SearchError {}

/// Counters for one episode.
#[derive(Clone, Copy, PartialEq, Debug, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Counters {
    /// Primitives issued.
    pub primitives: u32,
    /// Goal decisions made (policy calls that returned a goal).
    pub decisions: u32,
    /// Distance travelled, metres, from successive observed poses.
    pub distance: f32,
    /// Detections dropped, by reason.
    pub dropped: DropCounts,
    /// Detections fused.
    pub fused: u32,
    /// `move_forward`s that did not move the robot.
    pub blocked: u32,
    /// Goals abandoned as unreachable or blocked.
    pub abandoned: u32,
}

impl Counters {
    /// All zero (a new episode).
    pub const ZERO: Self = Counters {
        primitives: 0,
        decisions: 0,
        distance: 0.0,
        dropped: DropCounts::ZERO,
        fused: 0,
        blocked: 0,
        abandoned: 0,
    };
}

/// The current goal: a cluster and its centroid cell.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Goal {
    /// The cluster chosen by the policy.
    pub cluster: ClusterId,
    /// Its centroid, where the robot is going.
    pub cell: CellId,
}

/// The search state machine for `K` tracked classes on an `N`-cell grid
/// (`W = words_for(N)`), with `C` candidate cells and `M` clusters.
#[derive(Clone)]
pub struct Searcher<
    P,
    const K: usize,
    const N: usize,
    const W: usize,
    const C: usize,
    const M: usize,
> {
    grid: Grid<N, W>,
    belief: Belief<K, W, C>,
    clusters: Clusters<N, M>,
    planner: Planner<N, W>,
    /// The one distance field, in two roles in turn: the field from the
    /// robot's cell while a decision is made (centroid distances, the
    /// policies' inputs); then, once the goal is chosen, the field from the
    /// goal, which is the path the robot follows until the next decision.
    /// The roles never overlap, so one `4 N`-byte field serves both.
    field: DistanceField<N>,
    /// Path distance from the robot to each cluster's centroid.
    centroid_distance: [u32; M],
    policy: P,
    rng: Rng,
    cfg: SearchConfig,
    classes: ClassMap<K>,
    target_index: usize,
    goal: Option<Goal>,
    goal_blocked: u8,
    recentre: bool,
    /// Look-around turns left at the reached goal, and their direction.
    scan: Option<(u8, Primitive)>,
    /// A border viewpoint is due (after the look-around) for this reached
    /// cluster, with this many viewpoints still allowed.
    border: Option<(ClusterId, u8)>,
    /// While the goal is a border viewpoint: the viewpoints still allowed
    /// after it.
    follow: Option<u8>,
    last_pose: Option<Pose>,
    last_primitive: Option<Primitive>,
    horizon: u32,
    counters: Counters,
    ready: bool,
    finished: bool,
    /// The robot's cell after an `observe` that asks for `act`.
    observed: Option<usize>,
}

impl<P, const K: usize, const N: usize, const W: usize, const C: usize, const M: usize>
    Searcher<P, K, N, W, C, M>
where
    P: Policy<K>,
{
    /// A searcher for `grid`, tracking `classes`, deciding with `policy`.
    /// It is not ready until [`Searcher::reset`] succeeds.
    pub const fn new(grid: Grid<N, W>, classes: ClassMap<K>, policy: P) -> Self {
        Self {
            grid,
            belief: Belief::new(),
            clusters: Clusters::new(),
            planner: Planner::new(),
            field: DistanceField::new(),
            centroid_distance: [UNREACHED; M],
            policy,
            rng: Rng::new(0),
            cfg: SearchConfig::DEFAULT,
            classes,
            target_index: 0,
            goal: None,
            goal_blocked: 0,
            recentre: false,
            scan: None,
            border: None,
            follow: None,
            last_pose: None,
            last_primitive: None,
            horizon: 0,
            counters: Counters::ZERO,
            ready: false,
            finished: false,
            observed: None,
        }
    }

    /// Start an episode: derive `F` (the component of `start` if given, else
    /// the largest), reset the belief to the prior, build level-0 clusters,
    /// seed the RNG and zero the counters.
    pub fn reset(
        &mut self,
        cfg: SearchConfig,
        seed: u64,
        start: Option<Pose>,
    ) -> Result<(), SearchError> {
        self.ready = false;
        if !(cfg.tau.is_finite() && cfg.tau > 0.0 && cfg.tau <= 1.0)
            || !(cfg.horizon_factor.is_finite() && cfg.horizon_factor > 0.0)
            || !(cfg.border.min_range.is_finite()
                && cfg.border.min_range >= 0.0
                && cfg.border.max_range.is_finite()
                && cfg.border.max_range >= cfg.border.min_range
                && cfg.border.near >= 0.0)
            || !(cfg.epsilon.is_finite() && (0.0..=1.0).contains(&cfg.epsilon))
            || !cfg.motion.is_valid()
        {
            return Err(SearchError::BadConfig);
        }
        let target_index = self
            .classes
            .tracked_index(cfg.target)
            .ok_or(SearchError::TargetNotTracked)?;
        let start_cell = match start {
            Some(p) => Some(check_pose(self.grid.view(), &p).map_err(SearchError::Update)?),
            None => None,
        };
        self.grid
            .derive_in(start_cell, self.planner.scratch_u16())
            .map_err(SearchError::Grid)?;
        self.belief
            .reset(self.grid.view())
            .map_err(SearchError::Belief)?;
        self.clusters
            .build(self.grid.view(), cfg.cluster, 0)
            .map_err(SearchError::Cluster)?;
        self.planner.prepare(
            self.grid.view(),
            cfg.planner.inflation(self.grid.resolution()),
        );
        self.field.clear();
        self.cfg = cfg;
        self.target_index = target_index;
        self.rng = Rng::new(seed);
        self.goal = None;
        self.goal_blocked = 0;
        self.recentre = false;
        self.scan = None;
        self.border = None;
        self.follow = None;
        self.last_pose = None;
        self.last_primitive = None;
        let h = cfg.horizon_factor * self.grid.reachable_count() as f32;
        self.horizon = if h >= u32::MAX as f32 {
            u32::MAX
        } else {
            h as u32
        };
        self.counters = Counters::default();
        self.ready = true;
        self.finished = false;
        self.observed = None;
        Ok(())
    }

    /// One step: [`Searcher::observe`], then [`Searcher::act`] unless the
    /// episode ended.
    pub fn step(&mut self, pose: Pose, detections: &[Detection]) -> Result<Step, SearchError> {
        match self.observe(pose, detections)? {
            Some(end) => Ok(end),
            None => self.act(pose),
        }
    }

    /// The perception half of a step (Sec. III-A/B): check the pose, fuse the
    /// frame into the belief, account distance and blocked moves, and end the
    /// episode with `Found` (confidence ≥ τ) or `GaveUp` (horizon reached).
    /// `None` means the robot must act: call [`Searcher::act`] with the same
    /// pose. Split from `act` so that an MCU can time the two halves.
    pub fn observe(
        &mut self,
        pose: Pose,
        detections: &[Detection],
    ) -> Result<Option<Step>, SearchError> {
        if !self.ready {
            return Err(SearchError::NotReady);
        }
        if self.finished {
            return Err(SearchError::Finished);
        }
        let cell = check_pose(self.grid.view(), &pose).map_err(SearchError::Update)?;
        let report = update(
            self.belief.view_mut(),
            self.grid.view(),
            &self.cfg.perception,
            &self.classes,
            &pose,
            detections,
            Some(self.cfg.target),
        )
        .map_err(SearchError::Update)?;
        if let Some(last) = self.last_pose {
            let (dx, dy) = (pose.x - last.x, pose.y - last.y);
            let moved = libm::sqrtf(dx * dx + dy * dy);
            self.counters.distance += moved;
            if self.last_primitive == Some(Primitive::MoveForward) && moved < 0.01 {
                self.counters.blocked += 1;
                self.goal_blocked = self.goal_blocked.saturating_add(1);
                self.recentre = true;
            }
        }
        self.last_pose = Some(pose);
        self.counters.dropped.merge(&report.dropped);
        self.counters.fused += report.fused().len() as u32;
        if let Some(best) = report.best_target() {
            if best.target_confidence >= self.cfg.tau {
                self.finished = true;
                return Ok(Some(Step::Found {
                    cell: CellId(best.cell),
                    confidence: best.target_confidence,
                }));
            }
        }
        if self.counters.primitives >= self.horizon {
            self.finished = true;
            return Ok(Some(Step::GaveUp));
        }
        // Build the next cluster level a little further (Sec. III-C b's
        // refinement, spread over the steps; `ClusterConfig::ahead`).
        if let Some(ahead) = self.cfg.cluster.ahead {
            self.clusters.work_ahead(self.grid.view(), ahead.per_step);
        }
        self.observed = Some(cell);
        Ok(None)
    }

    /// The decision half of a step (Sec. III-C d): mark visited centroids,
    /// choose a new goal when needed (the policy call, the DQN for BBDPS),
    /// and steer along the planned path. Must follow an `observe` that
    /// returned `None`, with the same pose; otherwise `NotReady`.
    pub fn act(&mut self, pose: Pose) -> Result<Step, SearchError> {
        if self.finished {
            return Err(SearchError::Finished);
        }
        let (true, Some(cell), true) = (self.ready, self.observed, self.last_pose == Some(pose))
        else {
            return Err(SearchError::NotReady);
        };
        self.observed = None;
        let p = self.next_primitive(&pose, cell)?;
        self.counters.primitives += 1;
        self.last_primitive = Some(p);
        Ok(Step::Act(p))
    }

    fn next_primitive(&mut self, pose: &Pose, cell: usize) -> Result<Primitive, SearchError> {
        let reached_goal = self.goal.filter(|g| g.cell.index() == cell);
        let reached = reached_goal.is_some();
        if reached && self.cfg.look_around && self.policy.uses_goals() {
            self.scan = self.scan_start(pose);
        }
        if self.clusters.visit_cell(cell) {
            if let Some(goal) = self.goal {
                // A border viewpoint's cluster is visited already.
                if self.follow.is_none() && !self.clusters.is_admissible(goal.cluster.index()) {
                    self.goal = None;
                }
            }
        }
        if let Some(goal) = reached_goal {
            let left = self.follow.unwrap_or(self.cfg.border.goals);
            let gate = self.clusters.level() >= self.cfg.border.min_level;
            self.border =
                (left > 0 && gate && self.policy.uses_goals()).then_some((goal.cluster, left));
            self.goal = None;
            self.follow = None;
        }
        if let Some((left, turn)) = self.scan {
            self.scan = if left > 1 {
                Some((left - 1, turn))
            } else {
                None
            };
            if self.unseen_ahead(pose, turn) {
                return Ok(turn);
            }
            self.scan = None;
        }
        if let Some((m, left)) = self.border.take() {
            if self.goal.is_none() {
                if let Some(v) = self.border_viewpoint(m.index(), cell) {
                    self.goal = Some(Goal {
                        cluster: m,
                        cell: CellId(v as u16),
                    });
                    self.follow = Some(left - 1);
                    self.goal_blocked = 0;
                    self.planner
                        .compute_to(self.grid.view(), v, self.field.view_mut(), Some(cell));
                }
            }
        }
        if self.goal.is_some() && self.goal_blocked >= self.cfg.max_blocked {
            self.abandon_goal();
        }
        // Bounded: each failed attempt marks one cluster visited; refinement
        // happens at most once per level and the last level resets once.
        let mut worked_ahead = false;
        for _ in 0..(2 * M + 4) {
            if self.goal.is_none() {
                // Once per call, before a decision: more of the next level.
                if let (Some(ahead), false) = (self.cfg.cluster.ahead, worked_ahead) {
                    self.clusters
                        .work_ahead(self.grid.view(), ahead.per_decision);
                    worked_ahead = true;
                }
                if self.clusters.admissible_count() == 0 {
                    self.clusters
                        .refine_if_exhausted(self.grid.view())
                        .map_err(SearchError::Cluster)?;
                }
                // A fresh level may put a centroid under the robot.
                if self.clusters.visit_cell(cell) {
                    continue;
                }
                match self.decide(pose, cell) {
                    Choice::Primitive(p) => return Ok(p),
                    Choice::Goal(m) => {
                        let Some(g) = self.clusters.centroid(m.index()) else {
                            self.clusters.mark_visited(m.index());
                            continue;
                        };
                        self.counters.decisions += 1;
                        self.goal = Some(Goal {
                            cluster: m,
                            cell: CellId(g as u16),
                        });
                        self.goal_blocked = 0;
                        self.planner.compute_to(
                            self.grid.view(),
                            g,
                            self.field.view_mut(),
                            Some(cell),
                        );
                    }
                    Choice::Nothing => {
                        // Nothing reachable is admissible: mark all visited so
                        // the next round refines (or resets the last level).
                        for m in 0..self.clusters.len() {
                            self.clusters.mark_visited(m);
                        }
                        continue;
                    }
                }
            }
            let Some(Goal { cell: g, .. }) = self.goal else {
                continue;
            };
            let g = g.index();
            if self.recentre {
                let c = self.grid.center(cell);
                let (dx, dy) = (c.0 - pose.x, c.1 - pose.y);
                if dx * dx + dy * dy > 0.05 * 0.05 {
                    return Ok(steer(pose, c, &self.cfg.motion));
                }
                self.recentre = false;
            }
            // The goal's field is computed out to the robot only; a robot
            // pushed beyond it (or a new goal) extends it from here.
            if self.field.source() != Some(g) || !self.field.view().covers(cell) {
                self.planner
                    .compute_to(self.grid.view(), g, self.field.view_mut(), Some(cell));
            }
            match self.planner.next_step(self.field.view(), cell) {
                Some(next) => return Ok(steer(pose, self.grid.center(next), &self.cfg.motion)),
                None => self.abandon_goal(),
            }
        }
        // Unreachable in practice: every cluster was tried. Turn in place.
        Ok(Primitive::TurnLeft)
    }

    /// Normalised entropy above which a candidate cell counts as never
    /// observed (the prior is 1; one miss at 5 m brings it to about 0.9).
    const UNSEEN_ENTROPY: f32 = 0.99;

    /// Never-observed candidate cells the camera would see from `pose`.
    fn unseen_in_view(&self, pose: &Pose) -> usize {
        let belief = self.belief.view();
        let mut n = 0;
        for_each_visible(
            self.grid.view(),
            &self.cfg.perception.camera,
            pose,
            |c, _| {
                if belief.entropy(c) > Self::UNSEEN_ENTROPY {
                    n += 1;
                }
            },
        );
        n
    }

    /// Start a look-around at a reached goal: the turn direction with more
    /// never-observed cells a quarter turn away, and turns for a full circle
    /// (the field of view covers the last quarter). `None` if nothing around
    /// is unseen.
    fn scan_start(&self, pose: &Pose) -> Option<(u8, Primitive)> {
        let quarter = core::f32::consts::FRAC_PI_2;
        let at = |dyaw: f32| {
            self.unseen_in_view(&Pose {
                yaw: pose.yaw + dyaw,
                ..*pose
            })
        };
        let (left, right, back) = (at(quarter), at(-quarter), at(2.0 * quarter));
        if left + right + back == 0 {
            return None;
        }
        let turn = if left >= right {
            Primitive::TurnLeft
        } else {
            Primitive::TurnRight
        };
        let step = self.cfg.motion.turn_step;
        let turns = if step > 0.0 {
            libm::ceilf(3.0 * quarter / step).clamp(1.0, 24.0) as u8
        } else {
            0
        };
        (turns > 0).then_some((turns, turn))
    }

    /// Whether turning `turn`-wise from `pose` still brings never-observed
    /// cells into view (a quarter, a half or three quarters round).
    fn unseen_ahead(&self, pose: &Pose, turn: Primitive) -> bool {
        let sign = if turn == Primitive::TurnLeft {
            1.0
        } else {
            -1.0
        };
        let quarter = core::f32::consts::FRAC_PI_2;
        (1..=3).any(|q| {
            let p = Pose {
                yaw: pose.yaw + sign * q as f32 * quarter,
                ..*pose
            };
            self.unseen_in_view(&p) > 0
        })
    }

    /// A viewpoint of one of cluster `m`'s never-observed border
    /// candidates (candidate cells 8-adjacent to a member, normalised
    /// entropy above [`Self::UNSEEN_ENTROPY`]). The [`BorderConfig::TRIES`]
    /// such candidates with the most never-observed candidates within
    /// [`BorderConfig::FACE_RADIUS`] (their face) are tried largest face
    /// first, then by the shortest path from the robot's `cell` to a member
    /// next to them; the first with a viewpoint wins. A viewpoint of candidate `u` is a reachable cell,
    /// not the robot's, within [`BorderConfig::min_range`] to
    /// [`BorderConfig::max_range`] of `u`, that sees `u` from its centre
    /// and from four points near its corners ([`BorderConfig::VIEW_SPREAD`];
    /// the robot counts as arrived anywhere in the cell), with the shortest
    /// path (lowest index on ties). `None` if the border is all observed or
    /// none of those candidates has a viewpoint, and (the gates) if fewer
    /// than [`BorderConfig::min_unseen_pct`] percent of the border
    /// candidates are never observed; candidates whose face is smaller than
    /// [`BorderConfig::min_face`] or farther than [`BorderConfig::near`]
    /// are not tried. One Dijkstra from the robot
    /// and one pass over `F` (25 cells read per unseen border candidate):
    /// about the cost of a decision.
    fn border_viewpoint(&mut self, m: usize, cell: usize) -> Option<usize> {
        let grid = self.grid.view();
        self.planner.compute(grid, cell, self.field.view_mut());
        let field = self.field.view();
        let belief = self.belief.view();
        // The best unseen candidates, ascending by (fewer unseen around,
        // distance, cell): the largest never-observed faces first.
        const NONE: (u32, u32, usize) = (u32::MAX, UNREACHED, usize::MAX);
        let mut near = [NONE; BorderConfig::TRIES];
        let w = BorderConfig::FACE_RADIUS;
        let min_face = u32::from(self.cfg.border.min_face);
        let (rc, rr) = grid.coords(cell);
        // Squared `BorderConfig::near` in cells (infinite stays infinite).
        let reach = self.cfg.border.near / grid.resolution();
        let reach2 = reach * reach;
        // Border candidates (once per adjacent member) and how many of them
        // are never observed, for `BorderConfig::min_unseen_pct`.
        let (mut total, mut unseen) = (0u32, 0u32);
        for f in grid.reachable().iter() {
            if self.clusters.label(f) as usize != m {
                continue;
            }
            let d = field.distance(f);
            if d == UNREACHED {
                continue;
            }
            let (c, r) = grid.coords(f);
            for (dc, dr) in NEIGHBOURS8 {
                let Some(j) = grid.index(c + dc, r + dr) else {
                    continue;
                };
                if !grid.is_candidate(j) {
                    continue;
                }
                total += 1;
                if belief.entropy(j) <= Self::UNSEEN_ENTROPY {
                    continue;
                }
                unseen += 1;
                let (jc, jr) = (c + dc, r + dr);
                let mut face = 0u32;
                for fr in jr - w..=jr + w {
                    for fc in jc - w..=jc + w {
                        if let Some(u) = grid.index(fc, fr) {
                            if grid.is_candidate(u) && belief.entropy(u) > Self::UNSEEN_ENTROPY {
                                face += 1;
                            }
                        }
                    }
                }
                let (ec, er) = ((jc - rc) as f32, (jr - rr) as f32);
                if face < min_face || ec * ec + er * er > reach2 {
                    continue;
                }
                let key = (u32::MAX - face, d, j);
                // Keep `j` once, at its best key.
                let at = near.iter().position(|&(_, _, u)| u == j);
                if at.is_some_and(|a| near[a] <= key) {
                    continue;
                }
                let last = at.unwrap_or(BorderConfig::TRIES - 1);
                if near[last] <= key {
                    continue;
                }
                near[last] = key;
                let mut k = last;
                while k > 0 && near[k - 1] > near[k] {
                    near.swap(k - 1, k);
                    k -= 1;
                }
            }
        }
        if u64::from(unseen) * 100 < u64::from(total) * u64::from(self.cfg.border.min_unseen_pct) {
            return None;
        }
        near.iter()
            .take_while(|&&k| k != NONE)
            .filter(|&&(_, _, u)| !(self.cfg.border.pending && self.pending_sees(u)))
            .find_map(|&(_, _, u)| self.viewpoint_of(u, cell))
    }

    /// Whether the centroid of a cluster not yet visited at this level is
    /// within the camera's range of candidate `u` with a clear line of
    /// sight to it ([`BorderConfig::pending`]). At most `M` line-of-sight
    /// walks of at most the camera's range.
    fn pending_sees(&self, u: usize) -> bool {
        let grid = self.grid.view();
        let range = self.cfg.perception.camera.max_range / grid.resolution();
        let (tc, tr) = grid.coords(u);
        self.clusters.admissible().any(|m| {
            let Some(c) = self.clusters.centroid(m) else {
                return false;
            };
            let (cc, cr) = grid.coords(c);
            let (dc, dr) = ((cc - tc) as f32, (cr - tr) as f32);
            dc * dc + dr * dr <= range * range
                && line_of_sight(grid, cc as f32 + 0.5, cr as f32 + 0.5, tc, tr)
        })
    }

    /// The viewpoint of candidate `unseen` for [`Self::border_viewpoint`],
    /// from the distance field of the robot's `cell`.
    fn viewpoint_of(&self, unseen: usize, cell: usize) -> Option<usize> {
        let grid = self.grid.view();
        let field = self.field.view();
        let res = grid.resolution();
        let (lo, hi) = (
            self.cfg.border.min_range / res,
            self.cfg.border.max_range / res,
        );
        let (tc, tr) = grid.coords(unseen);
        let k = libm::ceilf(hi) as i32;
        let o = BorderConfig::VIEW_SPREAD;
        let mut view: Option<(u32, usize)> = None;
        for r in tr - k..=tr + k {
            for c in tc - k..=tc + k {
                let Some(v) = grid.index(c, r) else { continue };
                if v == cell || !grid.is_reachable(v) {
                    continue;
                }
                let d = field.distance(v);
                if d == UNREACHED || view.is_some_and(|(b, _)| d >= b) {
                    continue;
                }
                let (dc, dr) = ((c - tc) as f32, (r - tr) as f32);
                let e = libm::sqrtf(dc * dc + dr * dr);
                if e < lo || e > hi {
                    continue;
                }
                let (x, y) = (c as f32 + 0.5, r as f32 + 0.5);
                let sees = [(0.0, 0.0), (o, o), (-o, o), (o, -o), (-o, -o)]
                    .iter()
                    .all(|&(ox, oy)| line_of_sight(grid, x + ox, y + oy, tc, tr));
                if sees {
                    view = Some((d, v));
                }
            }
        }
        view.map(|(_, v)| v)
    }

    fn abandon_goal(&mut self) {
        self.follow = None;
        if let Some(goal) = self.goal.take() {
            self.clusters.mark_visited(goal.cluster.index());
            self.counters.abandoned += 1;
        }
        self.goal_blocked = 0;
    }

    fn decide(&mut self, pose: &Pose, cell: usize) -> Choice {
        self.centroid_distance = [UNREACHED; M];
        if !self.policy.uses_goals() {
            self.field.clear();
        } else if self.policy.reads_robot_field() {
            self.planner
                .compute(self.grid.view(), cell, self.field.view_mut());
        } else {
            // Out to the farthest admissible centroid only.
            let mut targets = [0u16; M];
            let mut n = 0;
            for m in self.clusters.admissible() {
                if let (Some(c), Some(t)) = (self.clusters.centroid(m), targets.get_mut(n)) {
                    *t = c as u16;
                    n += 1;
                }
            }
            self.planner.compute_to_all(
                self.grid.view(),
                cell,
                self.field.view_mut(),
                &mut targets[..n],
            );
        }
        if self.policy.uses_goals() {
            for m in 0..self.clusters.len().min(M) {
                if let Some(c) = self
                    .clusters
                    .centroid(m)
                    .filter(|&c| self.field.view().covers(c))
                {
                    self.centroid_distance[m] = self.field.distance(c);
                }
            }
        }
        let ctx = Context {
            grid: self.grid.view(),
            belief: self.belief.view(),
            clusters: self.clusters.view(),
            centroid_distance: &self.centroid_distance,
            robot_field: self.field.view(),
            pose: *pose,
            robot_cell: CellId(cell as u16),
            target: self.target_index,
            epsilon: self.cfg.epsilon,
        };
        self.policy.choose(&ctx, &mut self.rng)
    }

    /// Start a new map in place ([`Grid::renew`]) and lend the grid to
    /// fill its cells: no `Grid` temporary (a board's stack may not hold
    /// one). The searcher is not ready until the next successful
    /// [`Searcher::reset`], which derives `F` from what was filled in.
    pub fn load_grid(
        &mut self,
        width: u16,
        height: u16,
        resolution: f32,
        origin: (f32, f32),
    ) -> Result<&mut Grid<N, W>, crate::map::grid::GridError> {
        self.ready = false;
        self.finished = false;
        self.observed = None;
        self.grid.renew(width, height, resolution, origin)?;
        Ok(&mut self.grid)
    }

    /// Replace the grid (a new map). The searcher is not ready until the
    /// next successful [`Searcher::reset`].
    pub fn set_grid(&mut self, grid: Grid<N, W>) {
        self.grid = grid;
        self.ready = false;
        self.finished = false;
        self.observed = None;
    }

    /// Episode counters.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }
    /// The horizon `T` in primitives.
    pub fn horizon(&self) -> u32 {
        self.horizon
    }
    /// The grid (with `F` and candidates derived).
    pub fn grid(&self) -> &Grid<N, W> {
        &self.grid
    }
    /// The belief map.
    pub fn belief(&self) -> &Belief<K, W, C> {
        &self.belief
    }
    /// The clusters.
    pub fn clusters(&self) -> &Clusters<N, M> {
        &self.clusters
    }
    /// The current goal.
    pub fn goal(&self) -> Option<Goal> {
        self.goal
    }
    /// The planner (traversable set and allowed moves).
    pub fn planner(&self) -> &Planner<N, W> {
        &self.planner
    }
    /// The distance field: from the current goal while one is followed
    /// (the path), from the robot's cell after a decision without a goal.
    pub fn field(&self) -> &DistanceField<N> {
        &self.field
    }
    /// The policy.
    pub fn policy(&self) -> &P {
        &self.policy
    }
    /// The policy, mutably.
    pub fn policy_mut(&mut self) -> &mut P {
        &mut self.policy
    }
    /// The active configuration.
    pub fn config(&self) -> &SearchConfig {
        &self.cfg
    }
    /// Tracked index of the target class.
    pub fn target_index(&self) -> usize {
        self.target_index
    }
    /// Whether the episode has ended.
    pub fn is_finished(&self) -> bool {
        self.finished
    }
}
