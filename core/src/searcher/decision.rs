//! Decisions (Sec. III-C d): the robot's distance field and the centroid
//! distances a policy reads, the policy call, and the hand-off of a
//! decision to the caller when the policy [`Policy::defers`].
//!
//! **The hand-off.** A training environment, a Python policy or a planner
//! outside the core chooses the goal itself: with a deferring policy
//! ([`crate::policy::Deferred`]), [`Searcher::act`] returns
//! [`Step::Decide`] where it would call the policy, [`Searcher::decision`]
//! shows what the policy would have seen (the same [`Context`], and so the
//! same tensor `T_t` for a network), and [`Searcher::choose`] takes the
//! answer and returns the step. A search with nothing selectable is not
//! handed out (it refines, as with any policy). No thread, no callback:
//! the searcher pauses between two calls.
//!
//! ```
//! use objsearch_core::motion::apply;
//! use objsearch_core::policy::{Choice, Deferred};
//! use objsearch_core::presets::{ApartmentGrid, TRACKED};
//! use objsearch_core::{CellState, ClassMap, Pose, SearchConfig, Step};
//! use objsearch_core::map::cluster::ClusterId;
//!
//! let mut grid = ApartmentGrid::new(12, 8, 0.30, (0.0, 0.0))?;
//! for c in 0..12 {
//!     grid.set(c, 0, CellState::Occupied)?;
//!     grid.set(c, 7, CellState::Occupied)?;
//! }
//! for r in 0..8 {
//!     grid.set(0, r, CellState::Occupied)?;
//!     grid.set(11, r, CellState::Occupied)?;
//! }
//! type S = objsearch_core::presets::ApartmentSearcher<Deferred>;
//! let mut s = S::new(grid, ClassMap::new(TRACKED)?, Deferred);
//! let mut pose = Pose { x: 1.5, y: 1.2, yaw: 0.0 };
//! s.reset(SearchConfig { target: 63, ..Default::default() }, 7, Some(pose))?;
//! let mut handed = 0;
//! for _ in 0..30 {
//!     let mut step = s.step(pose, &[])?;
//!     while step == Step::Decide {
//!         // Your planner's turn: here, the farthest selectable centroid.
//!         let ctx = s.decision().expect("pending");
//!         let far = ctx
//!             .selectable_clusters()
//!             .max_by_key(|&m| ctx.centroid_distance[m])
//!             .expect("a decision is handed out only with a choice");
//!         handed += 1;
//!         step = s.choose(Choice::Goal(ClusterId(far as u16)))?;
//!     }
//!     match step {
//!         Step::Act(p) => pose = apply(&pose, p, &s.config().motion),
//!         _ => break,
//!     }
//! }
//! assert!(handed >= 1 && s.counters().decisions == handed);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use super::{Phase, SearchError, Searcher, Step};
use crate::map::grid::CellId;
use crate::map::planner::UNREACHED;
use crate::map::pose::Pose;
use crate::policy::{Choice, Context, Policy};

/// The policy's view of the searcher at `pose` on `cell` (a macro, so that
/// the borrows stay per field beside `&mut self.policy`).
macro_rules! context {
    ($s:expr, $pose:expr, $cell:expr) => {
        Context {
            grid: $s.grid.view(),
            belief: $s.belief.view(),
            clusters: $s.clusters.view(),
            centroid_distance: &$s.centroid_distance,
            robot_field: $s.field.view(),
            pose: $pose,
            robot_cell: CellId($cell as u16),
            target: $s.target_index,
            epsilon: $s.cfg.epsilon,
        }
    };
}

impl<P, const K: usize, const N: usize, const W: usize, const C: usize, const M: usize>
    Searcher<P, K, N, W, C, M>
where
    P: Policy<K>,
{
    /// Prepare a decision at `cell` (the robot's field, out to the farthest
    /// admissible centroid unless the policy reads all of it, and the
    /// centroid distances) and ask the policy; `None` if the policy defers
    /// and something is selectable (the decision is handed out).
    pub(super) fn decide(&mut self, pose: &Pose, cell: usize) -> Option<Choice> {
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
        let ctx = context!(self, *pose, cell);
        if self.policy.defers() {
            let any = ctx.selectable_clusters().next().is_some();
            return (!any).then_some(Choice::Nothing);
        }
        Some(self.policy.choose(&ctx, &mut self.rng))
    }

    /// The decision handed out by [`Step::Decide`]: what the policy would
    /// see (its selectable clusters are the admissible, reachable ones, in
    /// [`Context::selectable_clusters`]). `None` when no decision is pending.
    pub fn decision(&self) -> Option<Context<'_, K>> {
        match self.phase {
            Phase::Deciding { pose, cell, .. } => Some(context!(self, pose, cell)),
            _ => None,
        }
    }

    /// Answer the pending decision ([`Step::Decide`]) and go on with the
    /// action it interrupted: the step it returns is what [`Searcher::act`]
    /// would have returned with this choice from the policy (it may be
    /// [`Step::Decide`] again, if the chosen goal cannot be followed). A
    /// [`Choice::Goal`] must be selectable, else `NotSelectable` and the
    /// decision stays pending; [`Choice::Nothing`] marks every cluster
    /// visited, as a policy's would.
    pub fn choose(&mut self, choice: Choice) -> Result<Step, SearchError> {
        let Phase::Deciding { pose, cell, tries } = self.phase else {
            return Err(SearchError::NoDecision);
        };
        if let Choice::Goal(m) = choice {
            if !context!(self, pose, cell).selectable(m.index()) {
                return Err(SearchError::NotSelectable);
            }
        }
        self.phase = Phase::Running;
        let tries = usize::from(tries);
        let next = match self.apply(choice, cell) {
            super::navigate::Applied::Act(p) => Some(p),
            // The interrupted round goes on to the goal's path.
            super::navigate::Applied::Goal => self.plan(&pose, cell, tries + 1, true)?,
            super::navigate::Applied::Again => self.plan(&pose, cell, tries, true)?,
        };
        Ok(self.issue(next))
    }
}
