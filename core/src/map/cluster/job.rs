//! The level build as a resumable job (Sec. III-C b's k-means for
//! [`Refinement::Rebuild`]): the paper's passes over `F` (the mean, the
//! first seed, one farthest-point pass per further seed, Lloyd's
//! assignments, a renumbering after a dropped cluster, the snap), each one
//! resumable at any cell, so that a level can be built ahead of need in
//! pieces of any size ([`Clusters::work_ahead`]) with the same result as in
//! one call.
//!
//! **Work units.** The job counts its work in units, the currency of
//! [`crate::map::cluster::AheadBudget`]: a cell visited by a pass costs
//! [`VISIT`] = 2, each further squared distance 1 (so a seeding visit costs
//! 3 and a Lloyd assignment 3 plus the centres it compares), and a seeding
//! pass's set-up and end one per tile. A unit is **about 40
//! instructions**: it was sized at 20, and measured under callgrind
//! (x86-64) the level builds of willow_full (levels 0–4, 23.3 M units) take
//! 0.84 G instructions, 36 per unit (38 before the build was split into
//! this module; `docs/results/clusters.md`). So the budgets are given in
//! units, and the boards' instruction counts are measured, not derived
//! from them.
//!
//! The state between calls is [`Job`]: the centres, which every phase from
//! the first seed on reads, and a [`Phase`] whose variants hold exactly
//! what their pass needs. No per-cell scratch: each cell's nearest seed,
//! then its cluster, is in the spare label plane.

use super::kmeans::{
    cell_of, dist2, fixed, mean, nearest_center, nearest_from, separation, sort_by_x,
};
use super::region::{region_cells, Region, Tiles, FORGOTTEN};
use super::{Clusters, Refinement, NONE8, VISIT};
use crate::map::grid::GridRef;

/// The state of a level's build between calls (`M`-sized, no per-cell
/// scratch).
#[derive(Clone, Debug)]
pub(super) struct Job<const M: usize> {
    /// The level being built.
    level: u8,
    /// Its clusters: `k_ℓ` seeds, fewer once Lloyd drops an empty cluster.
    k: usize,
    /// The pass over `F` under way.
    pass: Pass,
    /// The centres (1/16-cell fixed point): the seeds, then Lloyd's means,
    /// then ([`Phase::Snap`]) each moved to its cluster's member nearest it,
    /// the centroids.
    centers: [(i32, i32); M],
    phase: Phase<M>,
}

/// Where the build of a level stands, with the state that only its phase
/// needs.
///
/// **Layout.** A phase's per-cluster arrays are written in place when the
/// phase begins ([`Phase::become_lloyd`] and the like), never built on the
/// stack and moved: the largest phase is ~2.5 KiB at `M = 128`. For that,
/// the tag is a whole word (`repr(u32)`) and every variant's arrays come
/// first (`repr` keeps the declared order), so that no padding lies
/// between the tag and an array and the compiler clears the array where
/// it lives.
#[derive(Clone, Debug)]
#[repr(u32)]
enum Phase<const M: usize> {
    /// No level being built.
    Idle,
    /// Summing the coordinates of `F` (its mean places the first seed).
    Mean { sum: (i64, i64) },
    /// Finding the cell of `F` nearest `mean` (fixed point): the first
    /// seed. `best`: the nearest so far, `(cell, squared distance)`.
    First {
        mean: (i32, i32),
        best: (usize, u32),
    },
    /// Folding seed `s` into each cell's nearest-seed label and finding the
    /// cell farthest from all seeds so far: seed `s + 1`.
    Seed {
        /// Per tile ([`Tiles`]), its farthest cell from the seeds:
        /// `(cell, squared distance)`.
        far: [(u32, u32); M],
        /// The first seed's cell (where the farthest-point search starts,
        /// at distance 0, so that it wins ties it is part of).
        first: usize,
        /// Seed `s`'s squared distance from the seeds before it: only cells
        /// nearer than that to it can change their nearest seed.
        reach: u32,
        s: u16,
    },
    /// Lloyd iteration `t`: assign each cell its nearest centre, sum the
    /// new clusters.
    Assign {
        /// Per cluster, coordinate sums and member count.
        sums: [(u32, u32, u32); M],
        /// The centres sorted by x, then index.
        order: [u16; M],
        /// Each centre's place in `order`.
        place: [u16; M],
        /// Each centre's squared distance to its nearest other centre
        /// (Elkan's bound), or [`SEP_UNKNOWN`].
        sep: [u32; M],
        t: u8,
        /// Whether a cell changed cluster (the first iteration always
        /// counts as a change: the labels held nearest seeds).
        changed: bool,
    },
    /// After iteration `t` dropped empty clusters: renumber the labels
    /// (`renumber[old]`, the clusters kept in their order).
    Remap { renumber: [u8; M], t: u8 },
    /// Each cluster's member nearest its centre (`nearest[m]`: `(cell,
    /// squared distance)` so far): the centroids.
    Snap { nearest: [(u32, u32); M] },
    /// Built: the centres are the centroids; [`Clusters::install`] makes the
    /// level the current one.
    Ready,
}

/// A pass over the cells of `F` in `region`, resumable at `cursor`.
#[derive(Clone, Copy, Debug)]
struct Pass {
    /// The cells the pass visits: columns `x0..x1`, rows `y0..y1` (all of
    /// the grid but in a farthest-point pass after the first, which visits
    /// only the tiles near the new seed).
    region: Region,
    /// The next cell index ([`FRESH`]: the pass is not begun, its set-up
    /// still to run).
    cursor: usize,
}

/// [`Pass::cursor`] of a pass not begun.
const FRESH: usize = usize::MAX;

/// An entry of [`Phase::Assign`]'s `sep` not computed yet in this pass. A
/// real separation of 0 (two centres at one point) is then recomputed at
/// each use, which is only slower: with a bound of 0 no cell keeps its
/// cluster unsearched.
const SEP_UNKNOWN: u32 = 0;

impl<const N: usize, const M: usize> Clusters<N, M> {
    /// Begin building level `level` (`k_ℓ = min(2^ℓ k0, cap)` seeds) into
    /// the spare plane.
    pub(super) fn start(&mut self, grid: GridRef<'_>, level: u8) {
        let k = (self.cfg.k0 as usize)
            .checked_shl(level as u32)
            .unwrap_or(usize::MAX)
            .min(self.cap(grid))
            .max(1);
        // Field by field: a `Job` temporary would be ~3.6 KiB of stack on
        // a board. The per-cluster arrays are set as their phases begin.
        let job = &mut self.job;
        (job.level, job.k, job.pass.cursor) = (level, k, FRESH);
        job.phase = Phase::Mean { sum: (0, 0) };
    }

    /// Build the level under way further, by about `budget` work units
    /// (see the module's notes). Returns whether the level is ready (or
    /// none is being built). The result does not depend on how the work is
    /// divided between calls.
    pub(super) fn advance(&mut self, grid: GridRef<'_>, budget: u32) -> bool {
        let mut spent = 0u32;
        let tiles = Tiles::new(grid.width() as usize, grid.height() as usize, M);
        let max_iterations = self.cfg.max_iterations.max(1);
        let next = &mut self.plane[1 - self.cur][..grid.len()];
        let job = &mut self.job;
        loop {
            if matches!(job.phase, Phase::Idle | Phase::Ready) {
                return true;
            }
            if spent >= budget {
                return false;
            }
            if job.pass.cursor == FRESH {
                spent += job.begin_pass(grid, &tiles);
            }
            if !job.visit(grid, next, &tiles, budget, &mut spent) {
                return false;
            }
            spent += job.end_pass(grid, &tiles, max_iterations);
        }
    }

    /// Make the built level the current one: swap the planes, take its
    /// centroids, every cluster unvisited.
    pub(super) fn install(&mut self, grid: GridRef<'_>) {
        let job = &self.job;
        let w = grid.width() as usize;
        self.cur = 1 - self.cur;
        self.count = job.k as u16;
        for m in 0..job.k {
            self.centroid[m] = cell_of(job.centers[m], w) as u16;
            self.visited[m] = false;
        }
        self.level = job.level;
        self.last_level = job.k >= self.cap(grid);
        self.job.phase = Phase::Idle;
        if self.cfg.ahead.is_some()
            && !self.last_level
            && self.cfg.refinement == Refinement::Rebuild
        {
            self.start(grid, self.level.saturating_add(1));
        }
    }
}

impl<const M: usize> Job<M> {
    pub(super) const IDLE: Self = Self {
        level: 0,
        k: 0,
        pass: Pass {
            region: (0, 0, 0, 0),
            cursor: FRESH,
        },
        centers: [(0, 0); M],
        phase: Phase::Idle,
    };

    /// The level under way or built, if any.
    pub(super) fn level(&self) -> Option<u8> {
        match self.phase {
            Phase::Idle => None,
            _ => Some(self.level),
        }
    }

    /// Whether the level is built.
    pub(super) fn is_ready(&self) -> bool {
        matches!(self.phase, Phase::Ready)
    }

    /// The set-up at the start of a pass: its region, the phase's per-pass
    /// state. Returns the work units it cost.
    fn begin_pass(&mut self, grid: GridRef<'_>, tiles: &Tiles) -> u32 {
        let mut spent = 0;
        let mut region = (0, grid.width(), 0, grid.height());
        let k = self.k;
        match &mut self.phase {
            Phase::Seed { s, reach, far, .. } => {
                if *s > 0 {
                    // Only cells nearer the new seed than the farthest
                    // distance so far can change: the tiles of that box.
                    region = tiles.around(self.centers[*s as usize], *reach);
                    tiles.reset(region, far);
                } else {
                    // All tiles, those past the grid's edge too.
                    far[..tiles.count()].fill(FORGOTTEN);
                }
                spent += tiles.count() as u32;
            }
            Phase::Assign {
                t,
                changed,
                sums,
                order,
                place,
                sep,
            } => {
                sort_by_x(&self.centers[..k], &mut order[..k]);
                for (j, &m) in order[..k].iter().enumerate() {
                    place[m as usize] = j as u16;
                }
                // Computed when a cell first needs one (within the budget,
                // not all at the pass's start).
                sep[..k].fill(SEP_UNKNOWN);
                *sums = [(0, 0, 0); M];
                *changed = *t == 0;
            }
            // No member seen yet.
            Phase::Snap { nearest } => *nearest = [(0, u32::MAX); M],
            _ => {}
        }
        let (x0, _, y0, _) = region;
        let cursor = y0 as usize * grid.width() as usize + x0 as usize;
        self.pass = Pass { region, cursor };
        spent
    }

    /// Visit the cells of the pass under way, from its cursor, while `spent`
    /// is below `budget`; `next` is the spare label plane. Returns whether
    /// the pass is done.
    fn visit(
        &mut self,
        grid: GridRef<'_>,
        next: &mut [u8],
        tiles: &Tiles,
        budget: u32,
        spent: &mut u32,
    ) -> bool {
        let centers = &self.centers[..];
        let k = self.k;
        let pass = &mut self.pass;
        match &mut self.phase {
            Phase::Mean { sum } => pass.walk(grid, budget, spent, |_, c, r| {
                sum.0 += c as i64;
                sum.1 += r as i64;
                VISIT
            }),
            Phase::First { mean, best } => pass.walk(grid, budget, spent, |i, c, r| {
                let d = dist2(fixed((c, r)), *mean);
                if d < best.1 {
                    *best = (i, d);
                }
                VISIT
            }),
            Phase::Seed { s, far, .. } => pass.walk(grid, budget, spent, |i, c, r| {
                let d = fold_seed(next, centers, *s as usize, i, (c, r));
                let t = &mut far[tiles.of(c as usize, r as usize)];
                if d > t.1 {
                    *t = (i as u32, d);
                }
                VISIT + 1
            }),
            Phase::Assign {
                changed,
                sums,
                order,
                place,
                sep,
                ..
            } => {
                let lloyd = Lloyd {
                    centers: &centers[..k],
                    order: &order[..k],
                    place: &place[..k],
                };
                pass.walk(grid, budget, spent, |i, c, r| {
                    let (best, offered) = lloyd.nearest(next[i] as usize, (c, r), sep);
                    if next[i] != best as u8 {
                        next[i] = best as u8;
                        *changed = true;
                    }
                    let a = &mut sums[best as usize];
                    a.0 += c as u32;
                    a.1 += r as u32;
                    a.2 += 1;
                    VISIT + 1 + offered
                })
            }
            Phase::Remap { renumber, .. } => pass.walk(grid, budget, spent, |i, _, _| {
                next[i] = renumber[next[i] as usize];
                VISIT
            }),
            Phase::Snap { nearest } => pass.walk(grid, budget, spent, |i, c, r| {
                let m = next[i] as usize;
                let d = dist2(fixed((c, r)), centers[m]);
                if d < nearest[m].1 {
                    nearest[m] = (i as u32, d);
                }
                VISIT
            }),
            Phase::Idle | Phase::Ready => true,
        }
    }

    /// The end of a pass: the next phase. Returns the work units it cost.
    fn end_pass(&mut self, grid: GridRef<'_>, tiles: &Tiles, max_iterations: u8) -> u32 {
        self.pass.cursor = FRESH;
        let k = self.k;
        let mut spent = 0;
        match &mut self.phase {
            Phase::Mean { sum } => {
                let f = grid.reachable_count().max(1) as i64;
                let mean = ((sum.0 * 16 / f + 8) as i32, (sum.1 * 16 / f + 8) as i32);
                let best = (0, u32::MAX);
                self.phase = Phase::First { mean, best };
            }
            Phase::First { best, .. } => {
                let first = best.0;
                self.centers[0] = fixed(grid.coords(first));
                // The farthest-point search starts from the first seed at
                // distance 0 (lowest index on ties).
                if k > 1 {
                    self.phase.become_seeding(first);
                } else {
                    self.phase.become_lloyd(0);
                }
            }
            Phase::Seed {
                s,
                first,
                reach,
                far,
            } => {
                // The farthest cell (lowest index on ties): the tiles'
                // farthest cells, as one scan of `F` would find it.
                let mut best = (*first, 0);
                for t in &far[..tiles.count()] {
                    if t.1 > best.1 || (t.1 == best.1 && t.1 > 0 && (t.0 as usize) < best.0) {
                        best = (t.0 as usize, t.1);
                    }
                }
                spent += tiles.count() as u32;
                let next = *s as usize + 1;
                self.centers[next] = fixed(grid.coords(best.0));
                if next + 1 < k {
                    (*s, *reach) = (next as u16, best.1);
                } else {
                    self.phase.become_lloyd(0);
                }
            }
            Phase::Assign {
                t, changed, sums, ..
            } => {
                // Drop empty clusters, keeping the order of the rest (a
                // bit per cluster kept, so no `M`-sized array on the stack).
                let mut kept = Kept::NONE;
                let mut n = 0usize;
                for m in 0..k {
                    if sums[m].2 > 0 {
                        kept.set(m);
                        self.centers[n] = mean(sums[m]);
                        n += 1;
                    }
                }
                if n != k {
                    self.k = n;
                    let t = *t;
                    self.phase.become_remap(t, &kept, k);
                } else if !*changed || *t + 1 >= max_iterations {
                    self.phase.become_snap();
                } else {
                    *t += 1;
                }
            }
            Phase::Remap { t, .. } => {
                if *t + 1 >= max_iterations {
                    self.phase.become_snap();
                } else {
                    let t = *t + 1;
                    self.phase.become_lloyd(t);
                }
            }
            Phase::Snap { nearest } => {
                for (c, &(cell, _)) in self.centers[..k].iter_mut().zip(nearest.iter()) {
                    *c = fixed(grid.coords(cell as usize));
                }
                self.phase = Phase::Ready;
            }
            Phase::Idle | Phase::Ready => {}
        }
        spent
    }
}

/// Phase changes that clear a phase's arrays in place (see [`Phase`]'s
/// layout notes); each phase's set-up ([`Job::begin_pass`]) then gives them
/// their starting values.
impl<const M: usize> Phase<M> {
    /// Become the first farthest-point pass, from the first seed's cell.
    fn become_seeding(&mut self, first: usize) {
        *self = Phase::Seed {
            far: [(0, 0); M],
            first,
            reach: 0,
            s: 0,
        };
    }

    /// Become Lloyd iteration `t`.
    fn become_lloyd(&mut self, t: u8) {
        *self = Phase::Assign {
            sums: [(0, 0, 0); M],
            order: [0; M],
            place: [0; M],
            sep: [SEP_UNKNOWN; M],
            t,
            changed: false,
        };
    }

    /// Become the renumbering after Lloyd iteration `t` kept the clusters
    /// `kept` of `k`.
    fn become_remap(&mut self, t: u8, kept: &Kept, k: usize) {
        *self = Phase::Remap {
            renumber: [NONE8; M],
            t,
        };
        if let Phase::Remap { renumber, .. } = self {
            let mut n = 0;
            for (m, new) in renumber.iter_mut().enumerate().take(k) {
                if kept.get(m) {
                    *new = n;
                    n += 1;
                }
            }
        }
    }

    /// Become the snap.
    fn become_snap(&mut self) {
        *self = Phase::Snap {
            nearest: [(0, 0); M],
        };
    }
}

/// A set of clusters, a bit each (`M ≤ 254`).
struct Kept([u32; 8]);

impl Kept {
    const NONE: Self = Kept([0; 8]);

    fn set(&mut self, m: usize) {
        self.0[m / 32] |= 1 << (m % 32);
    }

    fn get(&self, m: usize) -> bool {
        self.0[m / 32] & (1 << (m % 32)) != 0
    }
}

impl Pass {
    /// Run `visit` on the cells of the pass from its cursor, adding the units
    /// each returns to `spent`, until it reaches `budget` (then the cursor
    /// keeps the next cell). Returns whether the pass is done.
    fn walk(
        &mut self,
        grid: GridRef<'_>,
        budget: u32,
        spent: &mut u32,
        mut visit: impl FnMut(usize, i32, i32) -> u32,
    ) -> bool {
        let w = grid.width() as usize;
        for (i, c, r) in region_cells(grid.reachable(), w, self.region, self.cursor) {
            if *spent >= budget {
                self.cursor = i;
                return false;
            }
            *spent += visit(i, c, r);
        }
        true
    }
}

/// Fold seed `s` into cell `i`'s nearest-seed label in `next` (seed 0
/// labels every cell); returns the cell's squared distance to its nearest
/// seed. (Per cell, so inlined into the pass's loop.)
#[inline(always)]
fn fold_seed(next: &mut [u8], centers: &[(i32, i32)], s: usize, i: usize, cell: (i32, i32)) -> u32 {
    let p = fixed(cell);
    let d_new = dist2(p, centers[s]);
    if s == 0 {
        next[i] = 0;
        return d_new;
    }
    let d_old = dist2(p, centers[next[i] as usize]);
    if d_new < d_old {
        next[i] = s as u8;
        d_new
    } else {
        d_old
    }
}

/// The centres of a Lloyd assignment, sorted by x (`order`, and each
/// centre's `place` in it).
struct Lloyd<'a> {
    centers: &'a [(i32, i32)],
    order: &'a [u16],
    place: &'a [u16],
}

impl Lloyd<'_> {
    /// The centre nearest `cell`, whose cluster so far is `a`, and the work
    /// units beyond the visit's it cost (the centres compared). The cell's
    /// cluster so far, when the cell is within half the distance from that
    /// centre to its nearest other centre (`sep`, computed when first
    /// needed), is strictly nearest (Elkan's bound); otherwise the outward
    /// search, which starts at that centre with its distance as the bound to
    /// beat. (Per cell, so inlined into the pass's loop.)
    #[inline(always)]
    fn nearest(&self, a: usize, cell: (i32, i32), sep: &mut [u32]) -> (u16, u32) {
        let p = fixed(cell);
        let (centers, order) = (self.centers, self.order);
        if a >= centers.len() {
            return nearest_center(p, centers, order);
        }
        let mut spent = 0;
        if sep[a] == SEP_UNKNOWN {
            let (s2, offered) = separation(centers, order, self.place[a]);
            sep[a] = s2;
            spent += offered;
        }
        let d = dist2(p, centers[a]);
        if 4 * (d as u64) < sep[a] as u64 {
            return (a as u16, spent);
        }
        let place = self.place[a] as usize;
        let (best, offered) = nearest_from(p, centers, order, place, (d, a as u16));
        (best, spent + offered)
    }
}
