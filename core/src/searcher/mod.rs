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
//!
//! **Decisions handed out** (`decision`). With a policy that
//! [`Policy::defers`], step 7 does not call the policy: [`Searcher::act`]
//! returns [`Step::Decide`], [`Searcher::decision`] shows the policy's
//! context and [`Searcher::choose`] answers it, so a goal can be chosen
//! outside the core (a training environment, Python, a planner) with the
//! same searcher, planner and protocol.
//!
//! The modules: `config` ([`SearchConfig`], [`BorderConfig`]),
//! `navigate` (the action half: follow-ups at a reached goal, the planning
//! loop, path following), `look_around`, `border` (border viewpoints) and
//! `decision` (the policy call and the hand-off).

use crate::belief::{Belief, BeliefError};
use crate::map::cluster::{ClusterError, ClusterId, Clusters};
use crate::map::grid::{CellId, Grid, GridError};
use crate::map::planner::{DistanceField, Planner, UNREACHED};
use crate::map::pose::Pose;
use crate::motion::Primitive;
use crate::perception::classes::ClassMap;
use crate::perception::observation::{check_pose, update, Detection, DropCounts, UpdateError};
use crate::policy::Policy;
use crate::util::rng::Rng;

mod border;
mod config;
mod decision;
mod look_around;
mod navigate;

pub use config::{BorderConfig, SearchConfig};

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
    /// Only with a policy that [`Policy::defers`]: the searcher needs a goal
    /// and hands the decision out. Read it with [`Searcher::decision`] and
    /// answer with [`Searcher::choose`], which returns the step; no frame
    /// is observed in between.
    Decide,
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
    /// A decision is pending ([`Step::Decide`]): answer it with
    /// [`Searcher::choose`] before the next frame.
    Deciding,
    /// [`Searcher::choose`] without a pending decision.
    NoDecision,
    /// [`Searcher::choose`] named a cluster that is not admissible and
    /// reachable; the decision is still pending.
    NotSelectable,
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
            SearchError::Deciding => f.write_str("a decision is pending: choose a goal first"),
            SearchError::NoDecision => f.write_str("no decision is pending"),
            SearchError::NotSelectable => {
                f.write_str("the chosen cluster is not admissible and reachable")
            }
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
    /// What the robot is doing between decisions.
    mode: Mode,
    /// Blocked moves toward the current goal.
    goal_blocked: u8,
    /// Re-centre on the current cell before following the path (after a
    /// blocked move).
    recentre: bool,
    last_pose: Option<Pose>,
    last_primitive: Option<Primitive>,
    horizon: u32,
    counters: Counters,
    /// Where the episode is in the observe / act / choose cycle.
    phase: Phase,
}

/// What the robot is doing between decisions: one state instead of flags.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Mode {
    /// No goal: the next action asks the policy (or hands the decision out).
    Idle,
    /// Going to `goal`. `follow` is `Some(left)` while the goal is a border
    /// viewpoint, with `left` viewpoints still allowed after it.
    Travel { goal: Goal, follow: Option<u8> },
    /// Turning in place at a reached goal: `left` more turns allowed, in
    /// direction `turn`; then a border viewpoint of `border`'s cluster is
    /// due, with that many viewpoints allowed.
    LookAround {
        left: u8,
        turn: Primitive,
        border: Option<(ClusterId, u8)>,
    },
}

/// Where an episode is in the observe / act / choose cycle.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Phase {
    /// [`Searcher::reset`] has not succeeded.
    Unready,
    /// Ready for a frame ([`Searcher::observe`]).
    Running,
    /// A frame was observed at `cell`: [`Searcher::act`] is next.
    Observed { cell: usize },
    /// A decision is handed out ([`Step::Decide`]) at `pose` on `cell`;
    /// `tries` is what is left of the action's bounded planning loop.
    Deciding { pose: Pose, cell: usize, tries: u16 },
    /// The episode ended (`Found` or `GaveUp`).
    Finished,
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
            mode: Mode::Idle,
            goal_blocked: 0,
            recentre: false,
            last_pose: None,
            last_primitive: None,
            horizon: 0,
            counters: Counters::ZERO,
            phase: Phase::Unready,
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
        self.phase = Phase::Unready;
        if !cfg.is_valid() {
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
        self.mode = Mode::Idle;
        self.goal_blocked = 0;
        self.recentre = false;
        self.last_pose = None;
        self.last_primitive = None;
        let h = cfg.horizon_factor * self.grid.reachable_count() as f32;
        self.horizon = if h >= u32::MAX as f32 {
            u32::MAX
        } else {
            h as u32
        };
        self.counters = Counters::default();
        self.phase = Phase::Running;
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
        match self.phase {
            Phase::Unready => return Err(SearchError::NotReady),
            Phase::Finished => return Err(SearchError::Finished),
            Phase::Deciding { .. } => return Err(SearchError::Deciding),
            Phase::Running | Phase::Observed { .. } => {}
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
                self.phase = Phase::Finished;
                return Ok(Some(Step::Found {
                    cell: CellId(best.cell),
                    confidence: best.target_confidence,
                }));
            }
        }
        if self.counters.primitives >= self.horizon {
            self.phase = Phase::Finished;
            return Ok(Some(Step::GaveUp));
        }
        // Build the next cluster level a little further (Sec. III-C b's
        // refinement, spread over the steps; `ClusterConfig::ahead`).
        if let Some(ahead) = self.cfg.cluster.ahead {
            self.clusters.work_ahead(self.grid.view(), ahead.per_step);
        }
        self.phase = Phase::Observed { cell };
        Ok(None)
    }

    /// The decision half of a step (Sec. III-C d): mark visited centroids,
    /// choose a new goal when needed (the policy call, the DQN for BBDPS),
    /// and steer along the planned path. Must follow an `observe` that
    /// returned `None`, with the same pose; otherwise `NotReady`. With a
    /// policy that [`Policy::defers`], it may return [`Step::Decide`].
    pub fn act(&mut self, pose: Pose) -> Result<Step, SearchError> {
        let cell = match self.phase {
            Phase::Finished => return Err(SearchError::Finished),
            Phase::Deciding { .. } => return Err(SearchError::Deciding),
            Phase::Observed { cell } if self.last_pose == Some(pose) => cell,
            _ => return Err(SearchError::NotReady),
        };
        self.phase = Phase::Running;
        let next = self.next_primitive(&pose, cell)?;
        Ok(self.issue(next))
    }

    /// Account a primitive the searcher issues, or pass a hand-out on.
    fn issue(&mut self, next: Option<Primitive>) -> Step {
        match next {
            Some(p) => {
                self.counters.primitives += 1;
                self.last_primitive = Some(p);
                Step::Act(p)
            }
            None => Step::Decide,
        }
    }

    /// Normalised entropy above which a candidate cell counts as never
    /// observed (the prior is 1; one miss at 5 m brings it to about 0.9).
    const UNSEEN_ENTROPY: f32 = 0.99;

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
        self.phase = Phase::Unready;
        self.grid.renew(width, height, resolution, origin)?;
        Ok(&mut self.grid)
    }

    /// Replace the grid (a new map). The searcher is not ready until the
    /// next successful [`Searcher::reset`].
    pub fn set_grid(&mut self, grid: Grid<N, W>) {
        self.grid = grid;
        self.phase = Phase::Unready;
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
        match self.mode {
            Mode::Travel { goal, .. } => Some(goal),
            _ => None,
        }
    }
    /// The planner (traversable set and allowed moves).
    pub fn planner(&self) -> &Planner<N, W> {
        &self.planner
    }
    /// The distance field: from the current goal while one is followed
    /// (the path), from the robot's cell after a decision without a goal
    /// and while a decision is handed out.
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
        self.phase == Phase::Finished
    }
}
