//! Border viewpoints (beyond the paper; [`BorderConfig`]): after a reached
//! goal and its look-around, a viewpoint of the reached cluster's largest
//! never-observed border face (the module docs of [`super`], "Border
//! viewpoints").

use super::{BorderConfig, Searcher};
use crate::map::grid::NEIGHBOURS8;
use crate::map::planner::UNREACHED;
use crate::perception::visibility::line_of_sight;
use crate::policy::Policy;

impl<P, const K: usize, const N: usize, const W: usize, const C: usize, const M: usize>
    Searcher<P, K, N, W, C, M>
where
    P: Policy<K>,
{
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
    pub(super) fn border_viewpoint(&mut self, m: usize, cell: usize) -> Option<usize> {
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
    pub(super) fn pending_sees(&self, u: usize) -> bool {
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
    pub(super) fn viewpoint_of(&self, unseen: usize, cell: usize) -> Option<usize> {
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
}
