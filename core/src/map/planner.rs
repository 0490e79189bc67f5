//! Shortest paths on the grid (Sec. III-C d: "planning and traversing a
//! shortest path to g_t").
//!
//! Dijkstra over the 8-connected traversable cells with integer step costs
//! ([`ORTHO`] = 1000, [`DIAG`] = 1414, i.e. millicells), so distances are exact
//! integers on every platform. A diagonal step is allowed only if both
//! orthogonal neighbours are traversable (no corner cutting through walls).
//!
//! **Robot radius.** A cell is traversable if it is free and every cell within
//! `inflation` cells (Chebyshev) is free, with
//! `inflation = ceil(radius / resolution - 1/2)`. The paper's 0.15 m robot on
//! 0.30 m cells gives 0: the robot centred in a free cell touches no other
//! cell, and the no-corner-cutting rule keeps diagonal moves clear.
//!
//! **Queue.** Dijkstra with a bucket queue of width [`ORTHO`], the smallest
//! step cost (Dinitz's observation): every cell in the lowest non-empty bucket
//! `[b·1000, (b+1)·1000)` already has its final distance, because any path
//! through another unsettled cell costs at least one more step of ≥ 1000. So
//! the cells of a bucket are settled in any order, each pop and each
//! relaxation is O(1), and a relaxation from bucket `b` lands in `b + 1` or
//! `b + 2` (steps cost 1000 or 1414): three buckets in a ring suffice. The
//! buckets are doubly linked lists through two per-cell `u16` link arrays
//! (a cell whose tentative distance in `b + 2` improves into `b + 1` is
//! unlinked and moved). The distances are those of any exact
//! Dijkstra (shortest distances are unique); the order cells are settled in
//! is fixed by the grid, so the planner is deterministic. Compared with the
//! indexed binary heap it replaced (same 4 bytes per cell), a field on the
//! 182 × 198 willow_full floor is several times faster.
//!
//! The planner keeps the traversable set and the queue (a cell's allowed
//! moves are derived from the traversable bits when it is expanded,
//! [`Planner::moves_at`]); the distance fields it computes are the caller's
//! ([`DistanceField`]), so that no caller relies on the planner's last run.
//! The searcher keeps one field and uses it in turn from the robot (for the
//! policies) and from the goal (for steering). A
//! field computed *from the goal* is also the path: from any cell, the next waypoint is the neighbour that
//! minimises step cost + remaining distance, so a robot pushed off the path
//! simply continues from where it is.

use crate::map::bitset::BitSet;
use crate::map::grid::{GridRef, NEIGHBOURS8};

/// Cost of an orthogonal step.
pub const ORTHO: u32 = 1000;
/// Cost of a diagonal step (√2 · 1000, rounded).
pub const DIAG: u32 = 1414;
/// Distance of an unreachable cell.
pub const UNREACHED: u32 = u32::MAX;

/// Robot footprint for planning.
#[derive(Clone, Copy, PartialEq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct PlannerConfig {
    /// Collision radius, metres. Default 0.15 (Sec. IV-A).
    pub robot_radius: f32,
}

impl PlannerConfig {
    /// The defaults: the paper's values where it gives them (see the
    /// fields). A `const`, so that firmware statics can be built at compile
    /// time.
    pub const DEFAULT: Self = Self { robot_radius: 0.15 };
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl PlannerConfig {
    /// Obstacle inflation in cells for a grid resolution.
    pub fn inflation(&self, resolution: f32) -> u8 {
        if !(self.robot_radius.is_finite() && self.robot_radius > 0.0 && resolution > 0.0) {
            return 0;
        }
        let k = libm::ceilf(self.robot_radius / resolution - 0.5);
        k.clamp(0.0, 8.0) as u8
    }
}

/// Dijkstra state for an `N`-cell grid: the traversable set and the bucket
/// queue's links. The allowed moves of a cell are derived from the
/// traversable bits of its 3 × 3 neighbourhood when it is expanded
/// ([`Planner::moves_at`]), not stored: a byte per cell less, for about
/// twenty instructions per settled cell.
#[derive(Clone, Debug)]
pub struct Planner<const N: usize, const W: usize> {
    trav: BitSet<W>,
    width: i32,
    height: i32,
    /// Bucket list links: `link[NEXT][cell]` and `link[PREV][cell]`; a cell
    /// linking to itself ends (or starts) its list.
    link: [[u16; N]; 2],
    inflation: u8,
}

/// The allowed moves for each 3 × 3 traversable mask (bit `(dr+1)·3 +
/// (dc+1)` set if the cell at offset (`dc`, `dr`) is traversable): bit `k`
/// set if neighbour `k` of [`NEIGHBOURS8`] is traversable and, for a
/// diagonal, both orthogonal cells are (no corner cutting). 512 bytes of
/// flash instead of a byte per cell of RAM.
pub const MOVES_OF: [u8; 512] = moves_table();

const fn moves_table() -> [u8; 512] {
    let mut t = [0u8; 512];
    let mut mask = 0;
    while mask < 512 {
        let mut m = 0u8;
        let mut k = 0;
        while k < 8 {
            let (dc, dr) = NEIGHBOURS8[k];
            let ok = if dc != 0 && dr != 0 {
                mask_has(mask, dc, dr) && mask_has(mask, dc, 0) && mask_has(mask, 0, dr)
            } else {
                mask_has(mask, dc, dr)
            };
            if ok {
                m |= 1 << k;
            }
            k += 1;
        }
        t[mask] = m;
        mask += 1;
    }
    t
}

/// Whether the 3 × 3 mask has the cell at offset (`dc`, `dr`).
const fn mask_has(mask: usize, dc: i32, dr: i32) -> bool {
    mask & (1 << ((dr + 1) * 3 + dc + 1)) != 0
}

/// Buckets in the ring: a step costs less than two bucket widths.
const RING: usize = 3;
/// An empty bucket's head.
const EMPTY: u32 = u32::MAX;
/// `link` rows.
const NEXT: usize = 0;
const PREV: usize = 1;

impl<const N: usize, const W: usize> Default for Planner<N, W> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize, const W: usize> Planner<N, W> {
    /// Lend one of the bucket-list link arrays (`N` × `u16`) as scratch,
    /// e.g. [`crate::map::grid::Grid::derive_in`]'s flood-fill queue. A
    /// computation links every cell it queues before reading its links, so
    /// whatever is left there does not matter.
    pub fn scratch_u16(&mut self) -> &mut [u16] {
        &mut self.link[0]
    }

    /// A planner with nothing traversable. Call [`Planner::prepare`].
    pub const fn new() -> Self {
        Self {
            trav: BitSet::new(),
            width: 0,
            height: 0,
            link: [[0; N]; 2],
            inflation: 0,
        }
    }

    /// Compute the traversable set of `grid` for an obstacle inflation of
    /// `inflation` cells, and clear the field. Call again when the grid
    /// changes.
    pub fn prepare(&mut self, grid: GridRef<'_>, inflation: u8) {
        self.inflation = inflation;
        self.width = grid.width() as i32;
        self.height = grid.height() as i32;
        self.trav.clear();
        let k = inflation as i32;
        for i in 0..grid.len().min(N) {
            let (c, r) = grid.coords(i);
            let mut ok = grid.is_free(i);
            for dr in -k..=k {
                for dc in -k..=k {
                    ok &= grid.is_free_at(c + dc, r + dr);
                }
            }
            self.trav.set(i, ok);
        }
    }

    /// The allowed moves from `cell`: bit `k` set if the step to neighbour
    /// `k` of [`NEIGHBOURS8`] is allowed (as [`Planner::step_allowed`]
    /// says; the target is then on the grid, since off-grid cells are not
    /// traversable). Three reads of three row neighbours each make the
    /// 3 × 3 traversable mask, and [`MOVES_OF`] turns it into moves. A cell
    /// off the grid has none.
    #[inline]
    pub fn moves_at(&self, cell: usize) -> u8 {
        if self.width <= 0 || cell >= (self.width * self.height) as usize {
            return 0;
        }
        let (c, r) = ((cell as i32) % self.width, (cell as i32) / self.width);
        let w = self.width;
        // Columns c - 1, c, c + 1 of row `rr` as bits 0, 1, 2: one window
        // of the traversable set, less what wraps to another row.
        let row = |rr: i32| -> usize {
            if rr < 0 || rr >= self.height {
                return 0;
            }
            let at = (rr * w + c) as usize;
            let mut m = if c == 0 {
                self.trav.window3(at) << 1
            } else {
                self.trav.window3(at - 1)
            };
            if c == w - 1 {
                m &= 0b011;
            }
            (m & 0b111) as usize
        };
        let mask = row(r - 1) | row(r) << 3 | row(r + 1) << 6;
        MOVES_OF[mask]
    }

    /// The obstacle inflation in cells.
    pub fn inflation(&self) -> u8 {
        self.inflation
    }

    /// Whether the robot centre may occupy cell (`c`, `r`).
    #[inline]
    pub fn traversable(&self, c: i32, r: i32) -> bool {
        c >= 0
            && r >= 0
            && c < self.width
            && r < self.height
            && self.trav.get((r * self.width + c) as usize)
    }

    /// Compute the distance field from `source` over traversable cells into
    /// `field`. A non-traversable source leaves every cell unreached.
    pub fn compute(&mut self, grid: GridRef<'_>, source: usize, field: FieldMut<'_>) {
        self.compute_to(grid, source, field, None);
    }

    /// [`Planner::compute`], stopping once `stop`'s distance is final: every
    /// cell up to the end of `stop`'s bucket is exact, and the field says so
    /// ([`FieldRef::covers`]). Steering from the robot to a goal needs the
    /// goal's field only that far (a next step always goes to a closer
    /// cell), so a near goal costs a small disc of the map, not all of it.
    /// With `stop` unreachable (or `None`) the whole field is computed.
    pub fn compute_to(
        &mut self,
        grid: GridRef<'_>,
        source: usize,
        field: FieldMut<'_>,
        stop: Option<usize>,
    ) {
        let n = grid.len();
        self.run(grid, source, field, |dist, bucket| {
            stop.filter(|&t| t < n)
                .and_then(|t| dist.get(t))
                .is_some_and(|&d| d / ORTHO == bucket)
        });
    }

    /// [`Planner::compute`], stopping once the distances of all of
    /// `targets` are final (or the reachable set is exhausted): what a goal
    /// policy needs to rank its goals, without the far side of the map. The
    /// field is exact up to the end of the farthest target's bucket
    /// ([`FieldRef::covers`]); an unreachable target reads
    /// [`UNREACHED`]. `targets` is reordered (settled ones move to its end).
    pub fn compute_to_all(
        &mut self,
        grid: GridRef<'_>,
        source: usize,
        field: FieldMut<'_>,
        targets: &mut [u16],
    ) {
        let n = grid.len();
        let mut open = targets.len();
        self.run(grid, source, field, |dist, bucket| {
            // Drop the targets settled in this bucket (or off the grid).
            let mut i = 0;
            while i < open {
                let t = targets[i] as usize;
                if t >= n || dist.get(t).is_none_or(|&d| d / ORTHO <= bucket) {
                    open -= 1;
                    targets.swap(i, open);
                } else {
                    i += 1;
                }
            }
            open == 0
        });
    }

    /// The bucket-queue Dijkstra of [`Planner::compute`], asking `done`
    /// after each bucket (with the distances and the bucket just settled)
    /// whether to stop there.
    fn run(
        &mut self,
        grid: GridRef<'_>,
        source: usize,
        field: FieldMut<'_>,
        mut done: impl FnMut(&[u32], u32) -> bool,
    ) {
        let dist = field.dist;
        *field.source = Some(source);
        *field.limit = UNREACHED;
        let n = grid.len().min(N).min(dist.len());
        // Only the grid's cells: the capacity may be far larger than the map.
        dist[..n].iter_mut().for_each(|d| *d = UNREACHED);
        if source >= n {
            return;
        }
        let (sc, sr) = grid.coords(source);
        if !self.traversable(sc, sr) {
            return;
        }
        let mut head = [EMPTY; RING];
        let mut queued = 1usize;
        dist[source] = 0;
        self.insert(&mut head, 0, source);
        let offsets = self.offsets();
        let mut bucket = 0u32;
        // Every cell is queued once, moved at most once, settled once.
        while queued > 0 {
            let slot = bucket as usize % RING;
            // Relaxations land in later buckets, so only these pops change
            // this list while it is emptied.
            while head[slot] != EMPTY {
                let cell = head[slot] as usize;
                self.unlink(&mut head, slot, cell);
                queued -= 1;
                let d = dist[cell];
                let moves = self.moves_at(cell);
                for (i, off) in offsets.iter().enumerate() {
                    if moves & (1 << i) == 0 {
                        continue;
                    }
                    // An allowed move stays on the grid (`moves_at`).
                    let j = (cell as isize + off) as usize;
                    if j >= n {
                        continue;
                    }
                    let nd = d.saturating_add(if i < 4 { ORTHO } else { DIAG });
                    let old = dist[j];
                    if nd < old {
                        dist[j] = nd;
                        if old == UNREACHED {
                            self.insert(&mut head, nd, j);
                            queued += 1;
                        } else if old / ORTHO != nd / ORTHO {
                            self.unlink(&mut head, (old / ORTHO) as usize % RING, j);
                            self.insert(&mut head, nd, j);
                        }
                    }
                }
            }
            // Everything below the next bucket is exact.
            if done(dist, bucket) {
                if queued > 0 {
                    *field.limit = (bucket + 1) * ORTHO - 1;
                }
                return;
            }
            bucket += 1;
        }
    }

    /// Put `cell` at the head of the bucket of distance `d`.
    fn insert(&mut self, head: &mut [u32; RING], d: u32, cell: usize) {
        let slot = (d / ORTHO) as usize % RING;
        let c = cell as u16;
        self.link[PREV][cell] = c;
        if head[slot] == EMPTY {
            self.link[NEXT][cell] = c;
        } else {
            let h = head[slot] as usize;
            self.link[NEXT][cell] = h as u16;
            self.link[PREV][h] = c;
        }
        head[slot] = cell as u32;
    }

    /// Take `cell` out of bucket `slot`'s list.
    fn unlink(&mut self, head: &mut [u32; RING], slot: usize, cell: usize) {
        let (prev, next) = (
            self.link[PREV][cell] as usize,
            self.link[NEXT][cell] as usize,
        );
        let last = next == cell;
        if prev == cell {
            head[slot] = if last { EMPTY } else { next as u32 };
            if !last {
                self.link[PREV][next] = next as u16;
            }
        } else {
            self.link[NEXT][prev] = if last { prev as u16 } else { next as u16 };
            if !last {
                self.link[PREV][next] = prev as u16;
            }
        }
    }

    /// Index offsets of the [`NEIGHBOURS8`] on this grid.
    fn offsets(&self) -> [isize; 8] {
        let w = self.width as isize;
        let mut o = [0isize; 8];
        for (k, (dc, dr)) in NEIGHBOURS8.iter().enumerate() {
            o[k] = *dr as isize * w + *dc as isize;
        }
        o
    }

    /// Whether a single step from (`c`, `r`) to the 8-neighbour (`nc`, `nr`)
    /// is allowed: the target is traversable and, for a diagonal, both
    /// orthogonal cells are too.
    pub fn step_allowed(&self, c: i32, r: i32, nc: i32, nr: i32) -> bool {
        if !self.traversable(nc, nr) {
            return false;
        }
        if nc != c && nr != r {
            self.traversable(nc, r) && self.traversable(c, nr)
        } else {
            true
        }
    }

    /// With a field computed from the goal: the neighbour of `cell` to step to
    /// next (minimum step cost + remaining distance, first in
    /// [`NEIGHBOURS8`] order on ties), or `None` at the goal or when the goal
    /// is unreachable from `cell`.
    pub fn next_step(&self, field: FieldRef<'_>, cell: usize) -> Option<usize> {
        let here = field.distance(cell);
        if here == 0 || here == UNREACHED {
            return None;
        }
        let n = ((self.width * self.height) as usize)
            .min(N)
            .min(field.dist.len());
        let moves = self.moves_at(cell);
        let mut best: Option<(usize, u32)> = None;
        for (i, off) in self.offsets().iter().enumerate() {
            if moves & (1 << i) == 0 {
                continue;
            }
            let j = (cell as isize + off) as usize;
            if j >= n {
                continue;
            }
            let dj = field.dist[j];
            if dj == UNREACHED || dj >= here {
                continue;
            }
            let total = dj.saturating_add(if i < 4 { ORTHO } else { DIAG });
            if best.is_none_or(|(_, b)| total < b) {
                best = Some((j, total));
            }
        }
        best.map(|(j, _)| j)
    }

    /// Write the path from `cell` to the field's source into `out` (starting
    /// with `cell`). Returns the number of cells written; stops when `out` is
    /// full.
    pub fn path(&self, field: FieldRef<'_>, cell: usize, out: &mut [u16]) -> usize {
        if field.distance(cell) == UNREACHED {
            return 0;
        }
        let mut n = 0;
        let mut cur = Some(cell);
        while let (Some(c), Some(slot)) = (cur, out.get_mut(n)) {
            *slot = c as u16;
            n += 1;
            cur = self.next_step(field, c);
        }
        n
    }
}

/// A distance field over the grid's cells (millicells from its source, or
/// [`UNREACHED`]), owned by the caller of [`Planner::compute`].
#[derive(Clone, Debug)]
pub struct DistanceField<const N: usize> {
    dist: [u32; N],
    source: Option<usize>,
    /// Largest exact distance ([`UNREACHED`]: the whole field is exact).
    limit: u32,
}

impl<const N: usize> Default for DistanceField<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> DistanceField<N> {
    /// A field with every cell unreached and no source.
    pub const fn new() -> Self {
        Self {
            dist: [UNREACHED; N],
            source: None,
            limit: UNREACHED,
        }
    }
    /// Every cell unreached, no source (in place: no `[u32; N]` temporary).
    pub fn clear(&mut self) {
        // Nothing to do if nothing was written since the last clear: a
        // policy without goals (RWS) clears the robot's field every step.
        if self.source.is_none() {
            return;
        }
        self.dist.iter_mut().for_each(|d| *d = UNREACHED);
        self.source = None;
        self.limit = UNREACHED;
    }
    /// The read-only view.
    pub fn view(&self) -> FieldRef<'_> {
        FieldRef {
            dist: &self.dist,
            source: self.source,
            limit: self.limit,
        }
    }
    /// The view [`Planner::compute`] writes.
    pub fn view_mut(&mut self) -> FieldMut<'_> {
        FieldMut {
            dist: &mut self.dist,
            source: &mut self.source,
            limit: &mut self.limit,
        }
    }
    /// See [`FieldRef::source`].
    pub fn source(&self) -> Option<usize> {
        self.source
    }
    /// See [`FieldRef::distance`].
    pub fn distance(&self, cell: usize) -> u32 {
        self.view().distance(cell)
    }
    /// See [`FieldRef::distance_m`].
    pub fn distance_m(&self, cell: usize, resolution: f32) -> Option<f32> {
        self.view().distance_m(cell, resolution)
    }
}

/// A borrowed, capacity-free distance field.
#[derive(Clone, Copy, Debug)]
pub struct FieldRef<'a> {
    dist: &'a [u32],
    source: Option<usize>,
    limit: u32,
}

impl<'a> FieldRef<'a> {
    /// The cell the field was computed from (`None`: not computed).
    pub fn source(&self) -> Option<usize> {
        self.source
    }
    /// Distance (millicells) from the source to `cell`, or [`UNREACHED`].
    /// Exact where [`FieldRef::covers`] holds.
    pub fn distance(&self, cell: usize) -> u32 {
        self.dist.get(cell).copied().unwrap_or(UNREACHED)
    }
    /// Whether `cell`'s distance is final: always for a whole field; for one
    /// stopped early ([`Planner::compute_to`]), for the cells up to the
    /// stop's bucket. [`Planner::next_step`] from a covered cell is the
    /// whole field's next step.
    pub fn covers(&self, cell: usize) -> bool {
        self.distance(cell) <= self.limit
    }
    /// Distance in metres, or `None` if unreachable.
    pub fn distance_m(&self, cell: usize, resolution: f32) -> Option<f32> {
        match self.distance(cell) {
            UNREACHED => None,
            d => Some(d as f32 * 1e-3 * resolution),
        }
    }
    /// The distances, one per cell of the capacity: only the first
    /// `grid.len()` are the field's (the planner writes the grid's cells
    /// only; the rest may hold an earlier, larger map's values).
    pub fn as_slice(&self) -> &'a [u32] {
        self.dist
    }
}

/// A borrowed distance field for [`Planner::compute`] to write.
#[derive(Debug)]
pub struct FieldMut<'a> {
    dist: &'a mut [u32],
    source: &'a mut Option<usize>,
    limit: &'a mut u32,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::grid::CellState;
    use crate::map::grid::Grid;
    use proptest::prelude::*;

    type G = Grid<100, 4>;

    /// Reference: Bellman-Ford relaxation to a fixed point with the same moves.
    fn reference(g: &G, p: &Planner<100, 4>, src: usize) -> [u32; 100] {
        let mut d = [UNREACHED; 100];
        let (sc, sr) = g.coords(src);
        if !p.traversable(sc, sr) {
            return d;
        }
        d[src] = 0;
        loop {
            let mut changed = false;
            for cell in 0..g.len() {
                if d[cell] == UNREACHED {
                    continue;
                }
                let (c, r) = g.coords(cell);
                for (i, (dc, dr)) in NEIGHBOURS8.iter().enumerate() {
                    if !p.step_allowed(c, r, c + dc, r + dr) {
                        continue;
                    }
                    let j = g.index(c + dc, r + dr).unwrap();
                    let nd = d[cell] + if i < 4 { ORTHO } else { DIAG };
                    if nd < d[j] {
                        d[j] = nd;
                        changed = true;
                    }
                }
            }
            if !changed {
                return d;
            }
        }
    }

    #[test]
    fn no_corner_cutting() {
        let mut g = G::new(3, 3, 0.3, (0.0, 0.0)).unwrap();
        g.set(1, 0, CellState::Occupied).unwrap();
        let mut p = Planner::<100, 4>::new();
        p.prepare(g.view(), 0);
        let mut f = DistanceField::<100>::new();
        p.compute(g.view(), g.index(0, 0).unwrap(), f.view_mut());
        // The diagonal (0,0)->(1,1) would clip the wall at (1,0): go via (0,1).
        assert_eq!(f.distance(g.index(1, 1).unwrap()), 2 * ORTHO);
        // (1,1)->(2,0) is blocked the same way: (0,0)->(0,1)->(1,1)->(2,1)->(2,0).
        assert_eq!(f.distance(g.index(2, 0).unwrap()), 4 * ORTHO);
    }

    #[test]
    fn inflation_for_the_paper_robot_is_zero() {
        assert_eq!(PlannerConfig::default().inflation(0.30), 0);
        assert_eq!(PlannerConfig { robot_radius: 0.3 }.inflation(0.30), 1);
    }

    /// A 10 x 10 grid with `walls[i]` occupied where `i % 3 == phase`, and
    /// its prepared planner.
    fn walled(walls: &[bool], phase: usize) -> (G, Planner<100, 4>) {
        let mut g = G::new(10, 10, 0.3, (0.0, 0.0)).unwrap();
        for (i, w) in walls.iter().enumerate() {
            if *w && i % 3 == phase {
                g.set_index(i, CellState::Occupied);
            }
        }
        let mut p = Planner::<100, 4>::new();
        p.prepare(g.view(), 0);
        (g, p)
    }

    proptest! {
        /// Paths avoid walls, follow allowed steps, and have the length a
        /// reference relaxation gives.
        #[test]
        fn matches_reference(walls in proptest::collection::vec(any::<bool>(), 100), src in 0usize..100, dst in 0usize..100) {
            let (g, mut p) = walled(&walls, 0);
            let mut f = DistanceField::<100>::new();
            p.compute(g.view(), src, f.view_mut());
            let want = reference(&g, &p, src);
            for c in 0..100 { prop_assert_eq!(f.distance(c), want[c]); }
            // The path from dst back to src steps through traversable cells and sums to the distance.
            let mut path = [0u16; 100];
            let n = p.path(f.view(), dst, &mut path);
            if want[dst] == UNREACHED { prop_assert_eq!(n, 0); } else {
                prop_assert_eq!(path[n - 1] as usize, src);
                let mut len = 0;
                for w in path[..n].windows(2) {
                    let (a, b) = (g.coords(w[0] as usize), g.coords(w[1] as usize));
                    prop_assert!(g.is_free(w[1] as usize));
                    prop_assert!(p.step_allowed(a.0, a.1, b.0, b.1));
                    len += if a.0 != b.0 && a.1 != b.1 { DIAG } else { ORTHO };
                }
                prop_assert_eq!(len, want[dst]);
            }
        }

        /// A field stopped at all of `targets` is exact wherever it covers,
        /// which includes every target, and has the whole field's distance
        /// there (unreachable ones unreached).
        #[test]
        fn field_stopped_at_targets_covers_them(walls in proptest::collection::vec(any::<bool>(), 100), src in 0usize..100, targets in proptest::collection::vec(0u16..100, 0..8)) {
            let (g, mut p) = walled(&walls, 2);
            let mut full = DistanceField::<100>::new();
            p.compute(g.view(), src, full.view_mut());
            let mut part = DistanceField::<100>::new();
            let mut t = [0u16; 8];
            t[..targets.len()].copy_from_slice(&targets);
            p.compute_to_all(g.view(), src, part.view_mut(), &mut t[..targets.len()]);
            for &c in &targets {
                prop_assert_eq!(part.distance(c as usize), full.distance(c as usize));
            }
            for c in 0..100 {
                if part.view().covers(c) {
                    prop_assert_eq!(part.distance(c), full.distance(c));
                }
            }
        }

        /// The moves read from row windows are the single-cell rule of
        /// [`Planner::step_allowed`], on grids of any width (edges and
        /// row wraps included).
        #[test]
        fn moves_are_the_allowed_steps(w in 1u16..=12, walls in proptest::collection::vec(any::<bool>(), 100)) {
            let h = 100 / w;
            let mut g = G::new(w, h, 0.3, (0.0, 0.0)).unwrap();
            for (i, &x) in walls.iter().enumerate().take((w * h) as usize) {
                if x {
                    g.set_index(i, CellState::Occupied);
                }
            }
            let mut p = Planner::<100, 4>::new();
            p.prepare(g.view(), 0);
            for cell in 0..g.len() {
                let (c, r) = g.coords(cell);
                let mut want = 0u8;
                for (k, (dc, dr)) in NEIGHBOURS8.iter().enumerate() {
                    if p.step_allowed(c, r, c + dc, r + dr) {
                        want |= 1 << k;
                    }
                }
                prop_assert_eq!(p.moves_at(cell), want, "cell {} of {}x{}", cell, w, h);
            }
        }

        /// A field stopped at `stop` is exact wherever it says it covers,
        /// covers `stop` and every cell closer than it, and steps like the
        /// whole field from every covered cell.
        #[test]
        fn stopped_field_is_exact_where_it_covers(walls in proptest::collection::vec(any::<bool>(), 100), src in 0usize..100, stop in 0usize..100) {
            let (g, mut p) = walled(&walls, 1);
            let mut full = DistanceField::<100>::new();
            p.compute(g.view(), src, full.view_mut());
            let mut part = DistanceField::<100>::new();
            p.compute_to(g.view(), src, part.view_mut(), Some(stop));
            prop_assert!(part.view().covers(stop));
            for c in 0..100 {
                if full.distance(c) <= full.distance(stop) {
                    prop_assert!(part.view().covers(c));
                }
                if part.view().covers(c) {
                    prop_assert_eq!(part.distance(c), full.distance(c));
                    prop_assert_eq!(p.next_step(part.view(), c), p.next_step(full.view(), c));
                }
            }
        }
    }
}
