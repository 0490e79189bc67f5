//! The action half of a step between decisions: follow-ups at a reached
//! goal (the look-around, a border viewpoint), then the bounded planning
//! loop that asks for a goal when there is none (refining the clusters
//! when every one is visited) and steers along the planned path.

use super::{Goal, Mode, Phase, SearchError, Searcher};
use crate::map::cluster::ClusterId;
use crate::map::grid::CellId;
use crate::map::pose::Pose;
use crate::motion::{steer, Primitive};
use crate::policy::{Choice, Policy};

/// What applying a policy's choice leaves the planning loop to do.
pub(super) enum Applied {
    /// Issue this primitive (RWS).
    Act(Primitive),
    /// A goal is set: follow its path.
    Goal,
    /// Nothing to follow (no centroid, nothing admissible): try again.
    Again,
}

impl<P, const K: usize, const N: usize, const W: usize, const C: usize, const M: usize>
    Searcher<P, K, N, W, C, M>
where
    P: Policy<K>,
{
    /// The next primitive from `cell`, or `None` when the decision is
    /// handed out ([`super::Step::Decide`]).
    pub(super) fn next_primitive(
        &mut self,
        pose: &Pose,
        cell: usize,
    ) -> Result<Option<Primitive>, SearchError> {
        let border = match self.follow_up(pose, cell) {
            Ok(turn) => return Ok(Some(turn)),
            Err(border) => border,
        };
        if let (Some((m, left)), Mode::Idle) = (border, self.mode) {
            if let Some(v) = self.border_viewpoint(m.index(), cell) {
                self.mode = Mode::Travel {
                    goal: Goal {
                        cluster: m,
                        cell: CellId(v as u16),
                    },
                    follow: Some(left - 1),
                };
                self.goal_blocked = 0;
                self.planner
                    .compute_to(self.grid.view(), v, self.field.view_mut(), Some(cell));
            }
        }
        if matches!(self.mode, Mode::Travel { .. }) && self.goal_blocked >= self.cfg.max_blocked {
            self.abandon_goal();
        }
        // Bounded: each failed attempt marks one cluster visited; refinement
        // happens at most once per level and the last level resets once.
        self.plan(pose, cell, 2 * M + 4, false)
    }

    /// What happens at the robot's cell before planning: a reached goal
    /// starts the look-around (`Ok(turn)` while it turns) and makes a
    /// border viewpoint of its cluster due, which is handed back
    /// (`Err(border)`) once the look-around is over; visiting a centroid on
    /// the way drops a goal whose cluster it makes inadmissible.
    fn follow_up(
        &mut self,
        pose: &Pose,
        cell: usize,
    ) -> Result<Primitive, Option<(ClusterId, u8)>> {
        let reached = match self.mode {
            Mode::Travel { goal, follow } if goal.cell.index() == cell => Some((goal, follow)),
            _ => None,
        };
        let look = self.cfg.look_around && self.policy.uses_goals();
        let scan = if reached.is_some() && look {
            self.scan_start(pose)
        } else {
            None
        };
        if self.clusters.visit_cell(cell) {
            // A border viewpoint's cluster is visited already.
            if let Mode::Travel { goal, follow: None } = self.mode {
                if !self.clusters.is_admissible(goal.cluster.index()) {
                    self.mode = Mode::Idle;
                }
            }
        }
        if let Some((goal, follow)) = reached {
            let left = follow.unwrap_or(self.cfg.border.goals);
            let gate = self.clusters.level() >= self.cfg.border.min_level;
            let border =
                (left > 0 && gate && self.policy.uses_goals()).then_some((goal.cluster, left));
            let Some((left, turn)) = scan else {
                self.mode = Mode::Idle;
                return Err(border);
            };
            self.mode = Mode::LookAround { left, turn, border };
        }
        let Mode::LookAround { left, turn, border } = self.mode else {
            return Err(None);
        };
        if left > 0 && self.unseen_ahead(pose, turn) {
            self.mode = Mode::LookAround {
                left: left - 1,
                turn,
                border,
            };
            return Ok(turn);
        }
        self.mode = Mode::Idle;
        Err(border)
    }

    /// The planning loop, `tries` rounds at most: with no goal, work ahead
    /// on the next cluster level (once, unless `worked_ahead`), refine when
    /// nothing is admissible, and decide (or hand the decision out: `None`);
    /// with a goal, steer along its path, abandoning it when the path ends.
    pub(super) fn plan(
        &mut self,
        pose: &Pose,
        cell: usize,
        tries: usize,
        mut worked_ahead: bool,
    ) -> Result<Option<Primitive>, SearchError> {
        for left in (0..tries).rev() {
            if self.mode == Mode::Idle {
                // Once per action, before a decision: more of the next level.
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
                let Some(choice) = self.decide(pose, cell) else {
                    let tries = u16::try_from(left).unwrap_or(u16::MAX);
                    self.phase = Phase::Deciding {
                        pose: *pose,
                        cell,
                        tries,
                    };
                    return Ok(None);
                };
                match self.apply(choice, cell) {
                    Applied::Act(p) => return Ok(Some(p)),
                    Applied::Again => continue,
                    Applied::Goal => {}
                }
            }
            if let Some(p) = self.follow_path(pose, cell) {
                return Ok(Some(p));
            }
        }
        // Unreachable in practice: every cluster was tried. Turn in place.
        Ok(Some(Primitive::TurnLeft))
    }

    /// Steer toward the goal: re-centre after a blocked move, then the next
    /// cell of the goal's path. `None` (the goal abandoned) if the path
    /// ends here, or if there is no goal.
    fn follow_path(&mut self, pose: &Pose, cell: usize) -> Option<Primitive> {
        let Mode::Travel { goal, .. } = self.mode else {
            return None;
        };
        let g = goal.cell.index();
        if self.recentre {
            let c = self.grid.center(cell);
            let (dx, dy) = (c.0 - pose.x, c.1 - pose.y);
            if dx * dx + dy * dy > 0.05 * 0.05 {
                return Some(steer(pose, c, &self.cfg.motion));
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
            Some(next) => Some(steer(pose, self.grid.center(next), &self.cfg.motion)),
            None => {
                self.abandon_goal();
                None
            }
        }
    }

    /// Apply a policy's choice at `cell`: a goal and its path, a primitive,
    /// or (nothing admissible) every cluster marked visited so the next
    /// round refines (or resets the last level).
    pub(super) fn apply(&mut self, choice: Choice, cell: usize) -> Applied {
        match choice {
            Choice::Primitive(p) => Applied::Act(p),
            Choice::Goal(m) => {
                let Some(g) = self.clusters.centroid(m.index()) else {
                    self.clusters.mark_visited(m.index());
                    return Applied::Again;
                };
                self.counters.decisions += 1;
                self.mode = Mode::Travel {
                    goal: Goal {
                        cluster: m,
                        cell: CellId(g as u16),
                    },
                    follow: None,
                };
                self.goal_blocked = 0;
                self.planner
                    .compute_to(self.grid.view(), g, self.field.view_mut(), Some(cell));
                Applied::Goal
            }
            Choice::Nothing => {
                for m in 0..self.clusters.len() {
                    self.clusters.mark_visited(m);
                }
                Applied::Again
            }
        }
    }

    /// Give the goal up (blocked or unreachable): its cluster is marked
    /// visited.
    pub(super) fn abandon_goal(&mut self) {
        if let Mode::Travel { goal, .. } = self.mode {
            self.clusters.mark_visited(goal.cluster.index());
            self.counters.abandoned += 1;
        }
        self.mode = Mode::Idle;
        self.goal_blocked = 0;
    }
}
