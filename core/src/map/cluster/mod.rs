//! Free-space clusters and progressive refinement (Sec. III-C b).
//!
//! At level `ℓ` the reachable free cells `F` are split into
//! `k_ℓ = min(2^ℓ k0, |F|, M)` clusters by k-means (Lloyd) in cell
//! coordinates:
//! - **seeding**: farthest-point (maximin), deterministic and RNG-free: the
//!   first seed is the cell of `F` nearest the mean of `F`, each next seed the
//!   cell farthest from all seeds so far (lowest index on ties);
//! - **iterations**: at most [`ClusterConfig::max_iterations`], stopping early
//!   when no assignment changes;
//! - **arithmetic**: integers only (squared distances in cell units, means in
//!   1/16 cell), so clusters are identical on every platform;
//! - a cluster left empty by Lloyd is dropped, so a level can have fewer than
//!   `k_ℓ` clusters;
//! - each centroid is **snapped** to the member cell nearest the cluster mean,
//!   so every goal is a reachable free cell of its own cluster.
//!
//! The admissible mask `M_ℓ` is the set of unvisited centroids. When all are
//! visited the partition is refined to `ℓ + 1`.
//!
//! **Cost** (exact shortcuts: the same labels and centroids as the plain
//! algorithm, a property test compares them on grids of every shape):
//! - the farthest-point seeding keeps each tile's farthest cell
//!   ([`Tiles`]); a new seed at distance `D` from the others can take only
//!   cells nearer than `D` to it, so each pass after the first revisits the
//!   tiles of that box alone: `O(|F|)` for the whole seeding once `k` is
//!   large, instead of `O(k |F|)`;
//! - a Lloyd assignment keeps a cell's cluster when the cell is nearer its
//!   centre than half the distance from that centre to the nearest other
//!   one (Elkan's bound; C. Elkan, "Using the triangle inequality to
//!   accelerate k-means", ICML 2003), else it searches the centres outward
//!   in x ([`nearest_center`]). About 70% of willow_full's cells keep
//!   theirs at every level.
//!
//! Together: a level of willow_full (|F| = 31 426) is 4.0, 4.4, 5.4 and
//! 6.3 M work units at k = 16, 32, 64, 128, from 7.0, 9.6, 14.0 and 21.3 M
//! (`cargo run --release -p objsearch-sim --example levels -- MAP.yaml`).
//!
//! **The last level.** Once `k_ℓ` reaches `min(|F|, M)` no finer level
//! exists. When every centroid of that level has been visited, the visited
//! marks are cleared and the same centroids become admissible again: the
//! search sweeps the finest partition again until the horizon ends it.
//!
//! `k0` default: 8. The paper gives no value. With the 5 m camera range, 8
//! clusters put a first-level viewpoint in about every room of the
//! apartment (5 rooms + hall) and split the office into its desk areas, and
//! 8 · 2^4 = 128 = [`MAX_CLUSTERS`] is reached after four refinements.

use crate::map::bitset::Bits;
use crate::map::grid::GridRef;

/// Default compiled cluster capacity `M` (the paper's scenes; labels are
/// `u16`, so any `M < 65 535` compiles: see [`Clusters`]).
pub const MAX_CLUSTERS: usize = 128;

/// Label of a cell outside `F`.
pub const NO_CLUSTER: u16 = u16::MAX;

/// Clustering parameters.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ClusterConfig {
    /// Clusters at level 0, `k0`. Default 8.
    pub k0: u16,
    /// Lloyd iteration bound. Default 20.
    pub max_iterations: u8,
    /// How a level is refined. Default [`Refinement::Rebuild`] (the
    /// paper's k-means per level).
    pub refinement: Refinement,
    /// Most clusters at any level (also bounded by the compiled capacity
    /// `M`): the paper's schedule `k_ℓ = min(2^ℓ k0, |F|)` stops at
    /// `min(max_clusters, M, |F|)`. Default 128 ([`MAX_CLUSTERS`]); see
    /// the README's cluster-cap study for larger floors.
    pub max_clusters: u16,
    /// Build each next level ahead of need, spread over the calls of the
    /// level before ([`AheadBudget`]); `None` (the default) builds it in
    /// the call that exhausts the level, as the paper does. The levels are
    /// the same either way. Only with [`Refinement::Rebuild`].
    pub ahead: Option<AheadBudget>,
}

/// Work-ahead budgets, in work units (about 40 instructions each; see
/// [`Clusters::work_ahead`]) per call of the [`crate::searcher::Searcher`].
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct AheadBudget {
    /// Per step (in `Searcher::observe`, after the belief update).
    pub per_step: u32,
    /// Per decision (in `Searcher::act`, before a new goal is chosen).
    pub per_decision: u32,
    /// Once, right after [`Clusters::build`] has built the first level (in
    /// `Searcher::reset`, before the robot moves, which builds that level
    /// in one call anyway): a head start for level 1, whose build must
    /// otherwise fit in level 0's few decisions (`k0 = 8` of them at most).
    pub at_reset: u32,
}

impl ClusterConfig {
    /// The defaults: the paper's values where it gives them (see the
    /// fields). A `const`, so that firmware statics can be built at compile
    /// time.
    pub const DEFAULT: Self = Self {
        k0: 8,
        max_iterations: 20,
        max_clusters: MAX_CLUSTERS as u16,
        refinement: Refinement::Rebuild,
        ahead: None,
    };
}

impl Default for ClusterConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// How [`Clusters::refine_if_exhausted`] builds the next level.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Refinement {
    /// k-means over all of `F` again with `2^ℓ k0` farthest-point seeds
    /// (the paper's schedule as written): up to 20 Lloyd passes over `F`
    /// per refinement (see the module's cost notes), built ahead of need
    /// with [`ClusterConfig::ahead`].
    Rebuild,
    /// Split every cluster in two ([`Clusters::split`]): `O(|F|)` per
    /// iteration whatever `k` is, no per-cell scratch; nested levels. It
    /// meets issue 11's bound on a refinement's cost but loses success on
    /// some floors (README, "Clusters at scale"), so it is not the default.
    Split,
}

/// Why clusters could not be built.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ClusterError {
    /// `F` is empty.
    NoFreeCells,
    /// `k0` or `max_clusters` is zero, or `M` is 0 or 255 or more.
    BadConfig,
    /// The grid has more cells than the compiled capacity `N`.
    GridTooLarge,
}

impl core::fmt::Display for ClusterError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            ClusterError::NoFreeCells => "the reachable free set F is empty",
            ClusterError::BadConfig => {
                "k0 or max_clusters is zero, or the cluster capacity is 0 or 255 or more"
            }
            ClusterError::GridTooLarge => "the grid has more cells than the cluster capacity",
        })
    }
}

impl core::error::Error for ClusterError {}

/// A cluster of the current level, by index (`0..len`). A newtype so that a
/// cluster cannot be confused with a cell ([`crate::map::grid::CellId`]). It
/// serialises as its `u16`.
#[derive(
    Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Debug, serde::Serialize, serde::Deserialize,
)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ClusterId(pub u16);

impl ClusterId {
    /// The index as `usize`.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// Work units of one cell visited by a pass of the level build (the
/// iteration, its coordinates and one squared distance).
const VISIT: u32 = 2;

/// Label of a cell outside `F` in the `u8` label planes.
const NONE8: u8 = u8::MAX;

/// The partition of `F` at the current level, for an `N`-cell grid and at most
/// `M` clusters (`M ≤ 254`: labels are `u8`, 255 marks cells outside `F`).
///
/// **Two label planes.** `plane[cur]` holds the current level's labels; the
/// other holds the next level while it is built ahead of need
/// ([`Clusters::work_ahead`]), so that a refinement is spread over the
/// steps and decisions of the level before it instead of landing in one
/// decision. The two `u8` planes take the bytes one `u16` plane would.
#[derive(Clone, Debug)]
pub struct Clusters<const N: usize, const M: usize> {
    plane: [[u8; N]; 2],
    cur: usize,
    centroid: [u16; M],
    visited: [bool; M],
    count: u16,
    level: u8,
    last_level: bool,
    cfg: ClusterConfig,
    job: Job<M>,
    late: u16,
}

/// Where the build of a level stands: the passes over `F` of the
/// paper's k-means (farthest-point seeding, Lloyd, snapping), each
/// resumable at any cell.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Phase {
    /// No level being built.
    Idle,
    /// Summing the coordinates of `F` (its mean places the first seed).
    Mean,
    /// Finding the cell of `F` nearest that mean: the first seed.
    First,
    /// Folding seed `s` into each cell's nearest-seed label and finding
    /// the cell farthest from all seeds so far: seed `s + 1`.
    Seed(u16),
    /// Lloyd iteration `t`: assign each cell its nearest centre, sum the
    /// new clusters.
    Assign(u8),
    /// After iteration `t` dropped empty clusters: renumber the labels.
    Remap(u8),
    /// Each cluster's member nearest its mean: the centroids.
    Snap,
    /// Built; [`Clusters::install`] makes it the current level.
    Ready,
}

/// The state of a level's build between calls (`M`-sized, no per-cell
/// scratch: the seeding distances are recomputed from each cell's
/// nearest seed, which the spare label plane holds).
#[derive(Clone, Copy, Debug)]
struct Job<const M: usize> {
    phase: Phase,
    /// The next cell index of the current pass ([`FRESH`]: not begun).
    cursor: usize,
    /// The cells the current pass visits: columns `x0..x1`, rows `y0..y1`
    /// (all of the grid but in a farthest-point pass after the first, which
    /// visits only the tiles near the new seed).
    region: Region,
    level: u8,
    k: usize,
    /// Seeds, then Lloyd centres (1/16-cell fixed point).
    centers: [(i32, i32); M],
    /// Per-cluster coordinate sums and counts in `Assign`; the best member
    /// `(cell, squared distance, _)` in `Snap`.
    sums: [(u32, u32, u32); M],
    /// Centres sorted by x in `Assign`; the renumbering in `Remap`.
    order: [u16; M],
    /// Each centre's place in `order`, in `Assign`.
    place: [u16; M],
    /// Each centre's squared distance to its nearest other centre, in
    /// `Assign` (Elkan's bound), or [`SEP_UNKNOWN`].
    sep: [u32; M],
    /// Coordinate sums of `F` in `Mean`; then its mean (fixed point).
    mean: (i64, i64),
    /// Best cell so far `(cell, squared distance)` in `First`; in `Seed`
    /// the farthest cell found by the pass before (the new seed).
    best: (usize, u32),
    /// The first seed's cell (the farthest-point search's start).
    first: usize,
    changed: bool,
}

impl<const M: usize> Job<M> {
    const IDLE: Self = Self {
        phase: Phase::Idle,
        cursor: FRESH,
        region: (0, 0, 0, 0),
        level: 0,
        k: 0,
        centers: [(0, 0); M],
        sums: [(0, 0, 0); M],
        order: [0; M],
        place: [0; M],
        sep: [0; M],
        mean: (0, 0),
        best: (0, 0),
        first: 0,
        changed: false,
    };
}

impl<const N: usize, const M: usize> Default for Clusters<N, M> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize, const M: usize> Clusters<N, M> {
    /// No clusters yet. Call [`Clusters::build`].
    pub const fn new() -> Self {
        Self {
            plane: [[NONE8; N]; 2],
            cur: 0,
            centroid: [0; M],
            visited: [false; M],
            count: 0,
            level: 0,
            last_level: false,
            cfg: ClusterConfig::DEFAULT,
            job: Job::IDLE,
            late: 0,
        }
    }

    /// Partition `F` at level `level` (0 = coarsest), now: with
    /// [`Refinement::Rebuild`] the paper's k-means with `k_ℓ` seeds, with
    /// [`Refinement::Split`] level 0 and then splits. With a work-ahead
    /// budget ([`ClusterConfig::ahead`]) the build of level `ℓ + 1` starts.
    pub fn build(
        &mut self,
        grid: GridRef<'_>,
        cfg: ClusterConfig,
        level: u8,
    ) -> Result<(), ClusterError> {
        if cfg.k0 == 0 || cfg.max_clusters == 0 || M == 0 || M >= NONE8 as usize {
            return Err(ClusterError::BadConfig);
        }
        if grid.len() > N {
            return Err(ClusterError::GridTooLarge);
        }
        if grid.reachable_count() == 0 {
            return Err(ClusterError::NoFreeCells);
        }
        self.cfg = cfg;
        self.late = 0;
        // Cells outside `F` are `NONE8` in both planes for the episode (`F`
        // changes only here); the passes write only cells of `F`.
        for plane in self.plane.iter_mut() {
            plane.iter_mut().for_each(|l| *l = NONE8);
        }
        let start_level = match cfg.refinement {
            Refinement::Rebuild => level,
            Refinement::Split => 0,
        };
        self.start(grid, start_level);
        self.advance(grid, u32::MAX);
        self.install(grid);
        if let Some(a) = cfg.ahead {
            self.advance(grid, a.at_reset);
        }
        // With `Split`, finer levels split these clusters.
        while self.level < level && !self.last_level {
            self.split(grid);
        }
        Ok(())
    }

    /// The most clusters a level can have: `min(|F|, M, max_clusters)`.
    fn cap(&self, grid: GridRef<'_>) -> usize {
        grid.reachable_count()
            .min(M)
            .min(self.cfg.max_clusters as usize)
    }

    /// Begin building level `level` (`k_ℓ = min(2^ℓ k0, cap)` seeds) into
    /// the spare plane.
    fn start(&mut self, grid: GridRef<'_>, level: u8) {
        let k = (self.cfg.k0 as usize)
            .checked_shl(level as u32)
            .unwrap_or(usize::MAX)
            .min(self.cap(grid))
            .max(1);
        // Field by field: a `Job` temporary would be ~2.9 KiB of stack on
        // a board. The per-cluster arrays are set by the passes.
        let job = &mut self.job;
        (job.phase, job.cursor, job.level, job.k) = (Phase::Mean, FRESH, level, k);
        (job.mean, job.best, job.first, job.changed) = ((0, 0), (0, 0), 0, false);
    }

    /// Build the level under way further, by about `budget` work units
    /// (about 20 Cortex-M instructions each: a cell visited costs 2, each
    /// further squared distance 1, so a seeding visit costs 3 and a Lloyd
    /// assignment 3 plus the centres it compares). Returns whether
    /// the level is ready (or none is being built). The result does not
    /// depend on how the work is divided between calls.
    fn advance(&mut self, grid: GridRef<'_>, budget: u32) -> bool {
        let mut spent = 0u32;
        let spare = 1 - self.cur;
        loop {
            let phase = self.job.phase;
            if matches!(phase, Phase::Idle | Phase::Ready) {
                return true;
            }
            if spent >= budget {
                return false;
            }
            let job = &mut self.job;
            let next = &mut self.plane[spare][..grid.len()];
            let k = job.k;
            let tiles = Tiles::new(grid.width() as usize, grid.height() as usize, M);
            if job.cursor == FRESH {
                // Set-up at the start of a pass.
                job.region = (0, grid.width(), 0, grid.height());
                match phase {
                    Phase::First => job.best = (0, u32::MAX),
                    Phase::Seed(s) => {
                        // Only cells nearer the new seed than the farthest
                        // distance so far can change: the tiles of that box.
                        if s > 0 {
                            job.region = tiles.around(job.centers[s as usize], job.best.1);
                            tiles.reset(job.region, &mut job.sums);
                        } else {
                            // All tiles, those past the grid's edge too.
                            job.sums[..tiles.count()].fill((u32::MAX, 0, 0));
                        }
                        spent += tiles.count() as u32;
                    }
                    Phase::Assign(t) => {
                        sort_by_x(&job.centers[..k], &mut job.order[..k]);
                        for (j, &m) in job.order[..k].iter().enumerate() {
                            job.place[m as usize] = j as u16;
                        }
                        // Computed when a cell first needs one (within the
                        // budget, not all at the pass's start).
                        job.sep[..k].fill(SEP_UNKNOWN);
                        job.sums = [(0, 0, 0); M];
                        // The first assignment always counts as a change
                        // (the labels held nearest seeds, not clusters).
                        job.changed = t == 0;
                    }
                    Phase::Snap => job.sums = [(0, u32::MAX, 0); M],
                    _ => {}
                }
                let (x0, _, y0, _) = job.region;
                job.cursor = y0 as usize * grid.width() as usize + x0 as usize;
            }
            let mut done = true;
            let w = grid.width() as usize;
            for (i, c, r) in region_cells(grid.reachable(), w, job.region, job.cursor) {
                if spent >= budget {
                    job.cursor = i;
                    done = false;
                    break;
                }
                let p = fixed((c, r));
                match phase {
                    Phase::Mean => {
                        job.mean.0 += c as i64;
                        job.mean.1 += r as i64;
                        spent += VISIT;
                    }
                    Phase::First => {
                        let m = (job.mean.0 as i32, job.mean.1 as i32);
                        let d = dist2(p, m);
                        if d < job.best.1 {
                            job.best = (i, d);
                        }
                        spent += VISIT;
                    }
                    Phase::Seed(s) => {
                        let d_new = dist2(p, job.centers[s as usize]);
                        let d = if s == 0 {
                            next[i] = 0;
                            d_new
                        } else {
                            let d_old = dist2(p, job.centers[next[i] as usize]);
                            if d_new < d_old {
                                next[i] = s as u8;
                                d_new
                            } else {
                                d_old
                            }
                        };
                        let t = &mut job.sums[tiles.of(c as usize, r as usize)];
                        if d > t.1 {
                            *t = (i as u32, d, 0);
                        }
                        spent += VISIT + 1;
                    }
                    Phase::Assign(_) => {
                        let centers = &job.centers[..k];
                        let order = &job.order[..k];
                        // The cell's cluster so far, when it is within half
                        // the distance to that centre's nearest other centre,
                        // is strictly nearest (Elkan's bound); otherwise the
                        // outward search.
                        // From there, the outward search starts at that centre
                        // with its distance as the bound to beat.
                        let a = next[i] as usize;
                        let (best, offered) = if a < k {
                            if job.sep[a] == SEP_UNKNOWN {
                                let (s2, offered) = separation(centers, order, job.place[a]);
                                job.sep[a] = s2;
                                spent += offered;
                            }
                            let d = dist2(p, centers[a]);
                            if 4 * (d as u64) < job.sep[a] as u64 {
                                (a as u16, 0)
                            } else {
                                nearest_from(
                                    p,
                                    centers,
                                    order,
                                    job.place[a] as usize,
                                    (d, a as u16),
                                )
                            }
                        } else {
                            nearest_center(p, centers, order)
                        };
                        if next[i] != best as u8 {
                            next[i] = best as u8;
                            job.changed = true;
                        }
                        let a = &mut job.sums[best as usize];
                        a.0 += c as u32;
                        a.1 += r as u32;
                        a.2 += 1;
                        spent += VISIT + 1 + offered;
                    }
                    Phase::Remap(_) => {
                        next[i] = job.order[next[i] as usize] as u8;
                        spent += VISIT;
                    }
                    Phase::Snap => {
                        let m = next[i] as usize;
                        let d = dist2(p, job.centers[m]);
                        if d < job.sums[m].1 {
                            job.sums[m] = (i as u32, d, 0);
                        }
                        spent += VISIT;
                    }
                    Phase::Idle | Phase::Ready => {}
                }
            }
            if !done {
                return false;
            }
            // End of a pass: the next phase.
            job.cursor = FRESH;
            job.phase = match phase {
                Phase::Mean => {
                    let f = grid.reachable_count().max(1) as i64;
                    job.mean = (job.mean.0 * 16 / f + 8, job.mean.1 * 16 / f + 8);
                    Phase::First
                }
                Phase::First => {
                    job.first = job.best.0;
                    job.centers[0] = fixed(grid.coords(job.first));
                    // The farthest-point search starts from the first seed
                    // at distance 0 (lowest index on ties).
                    if k > 1 {
                        Phase::Seed(0)
                    } else {
                        Phase::Assign(0)
                    }
                }
                Phase::Seed(s) => {
                    // The farthest cell (lowest index on ties): the tiles'
                    // farthest cells, as one scan of `F` would find it.
                    job.best = (job.first, 0);
                    for t in &job.sums[..tiles.count()] {
                        let b = &mut job.best;
                        if t.1 > b.1 || (t.1 == b.1 && t.1 > 0 && (t.0 as usize) < b.0) {
                            *b = (t.0 as usize, t.1);
                        }
                    }
                    spent += tiles.count() as u32;
                    let s = s as usize + 1;
                    job.centers[s] = fixed(grid.coords(job.best.0));
                    if s + 1 < k {
                        Phase::Seed(s as u16)
                    } else {
                        Phase::Assign(0)
                    }
                }
                Phase::Assign(t) => {
                    // Drop empty clusters, keeping the order of the rest.
                    let mut kept = 0usize;
                    for m in 0..k {
                        if job.sums[m].2 > 0 {
                            job.order[m] = kept as u16;
                            job.centers[kept] = mean(job.sums[m]);
                            kept += 1;
                        } else {
                            job.order[m] = NO_CLUSTER;
                        }
                    }
                    if kept != k {
                        job.k = kept;
                        job.changed = true;
                        Phase::Remap(t)
                    } else if !job.changed || t + 1 >= self.cfg.max_iterations.max(1) {
                        Phase::Snap
                    } else {
                        Phase::Assign(t + 1)
                    }
                }
                Phase::Remap(t) => {
                    if t + 1 >= self.cfg.max_iterations.max(1) {
                        Phase::Snap
                    } else {
                        Phase::Assign(t + 1)
                    }
                }
                Phase::Snap => Phase::Ready,
                Phase::Idle | Phase::Ready => phase,
            };
        }
    }

    /// Make the built level the current one: swap the planes, take its
    /// centroids, every cluster unvisited.
    fn install(&mut self, grid: GridRef<'_>) {
        let job = &self.job;
        self.cur = 1 - self.cur;
        self.count = job.k as u16;
        for m in 0..job.k {
            self.centroid[m] = job.sums[m].0 as u16;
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

    /// Build the next level ahead of need by about `budget` work units
    /// (see [`AheadBudget`]); a no-op without a level under way. Returns
    /// whether the next level is ready (or none is being built).
    pub fn work_ahead(&mut self, grid: GridRef<'_>, budget: u32) -> bool {
        if grid.len() > N {
            return true;
        }
        self.advance(grid, budget)
    }

    /// Refinements this episode whose level was not ready when the one
    /// before was exhausted, so the rest of the build ran in that call
    /// (0 when the work-ahead budgets suffice; always 0 without them, when
    /// every refinement is built in the call that needs it).
    pub fn late_refinements(&self) -> u16 {
        self.late
    }

    /// Refine to the next level by splitting clusters in two: every cluster
    /// of at least two cells, largest first (lowest index on ties), while
    /// the count stays within `min(|F|, M)`, so `k` doubles as the paper's
    /// schedule `k_ℓ = min(2^ℓ k0, |F|)` says. Each split is a 2-means
    /// inside the cluster: seeds are the member farthest from the cluster's
    /// mean and the member farthest from that one (lowest index on ties),
    /// then Lloyd iterations between the two halves only. A cell never
    /// changes parent, so every pass is one walk over `F` for all clusters
    /// at once: the cost is `O(|F|)` per iteration whatever `k` is, with no
    /// per-cell scratch (the plain global Lloyd with farthest-point seeding
    /// was `O(k |F|)`: 23 M instructions in one decision on the apartment
    /// at `k = 128`). The first half keeps the parent's index; the
    /// second gets the next free one.
    // Not inlined: its ~5.6 KiB of per-cluster arrays would otherwise be in
    // the frame of every caller of a refinement, used or not.
    #[inline(never)]
    pub fn split(&mut self, grid: GridRef<'_>) {
        let k = self.count as usize;
        let cap = self.cap(grid);
        let cur = self.cur;
        self.level = self.level.saturating_add(1);
        // Members and coordinate sums per cluster (a sum of x over at most
        // N ≤ 65 536 cells of a grid w wide is below N·w/2 ≤ 2^31).
        let mut sum = [(0u32, 0u32, 0u32); M];
        for i in grid.reachable().iter() {
            let l = self.plane[cur][i] as usize;
            if l < k {
                let (c, r) = grid.coords(i);
                sum[l].0 += c as u32;
                sum[l].1 += r as u32;
                sum[l].2 += 1;
            }
        }
        // Which clusters split, and the index of each one's second half.
        let mut order = [0u16; M];
        for (m, o) in order.iter_mut().enumerate().take(k) {
            *o = m as u16;
        }
        order[..k].sort_unstable_by_key(|&m| (core::cmp::Reverse(sum[m as usize].2), m));
        let mut second = [NO_CLUSTER; M];
        let mut parent = [NO_CLUSTER; M];
        let mut total = k;
        for &m in &order[..k] {
            if total >= cap || sum[m as usize].2 < 2 {
                break;
            }
            second[m as usize] = total as u16;
            parent[total] = m;
            total += 1;
        }
        if total == k {
            self.last_level = true;
            return;
        }
        // Seeds: the member farthest from the mean, then the member
        // farthest from that seed.
        let mut centers = [(0i32, 0i32); M];
        for m in 0..k {
            centers[m] = mean(sum[m]);
        }
        let mut from = centers;
        for round in 0..2 {
            // With two or more distinct members, some member is at a
            // positive distance, so `far` is a member.
            let mut far = [(0u32, 0u32); M];
            for i in grid.reachable().iter() {
                let m = self.plane[cur][i] as usize;
                if m < k && second[m] != NO_CLUSTER {
                    let d = dist2(fixed(grid.coords(i)), from[m]);
                    if d > far[m].1 {
                        far[m] = (i as u32, d);
                    }
                }
            }
            for m in 0..k {
                let s = second[m] as usize;
                if s != NO_CLUSTER as usize {
                    let seed = fixed(grid.coords(far[m].0 as usize));
                    if round == 0 {
                        centers[m] = seed;
                        from[m] = seed;
                    } else {
                        centers[s] = seed;
                    }
                }
            }
        }
        // 2-means inside each split cluster.
        for _ in 0..self.cfg.max_iterations.max(1) {
            let mut changed = false;
            sum = [(0, 0, 0); M];
            for i in grid.reachable().iter() {
                let l = self.plane[cur][i] as u16;
                let m = if (l as usize) < k {
                    l
                } else {
                    parent[l as usize]
                } as usize;
                let s = second[m];
                let p = fixed(grid.coords(i));
                let l2 = if s != NO_CLUSTER && dist2(p, centers[s as usize]) < dist2(p, centers[m])
                {
                    s
                } else {
                    m as u16
                };
                if l2 != l {
                    self.plane[cur][i] = l2 as u8;
                    changed = true;
                }
                let (c, r) = grid.coords(i);
                let a = &mut sum[l2 as usize];
                a.0 += c as u32;
                a.1 += r as u32;
                a.2 += 1;
            }
            for (m, a) in sum.iter().enumerate().take(total) {
                if a.2 > 0 {
                    centers[m] = mean(*a);
                }
            }
            if !changed {
                break;
            }
        }
        // A half left empty is dropped (as in `build`), keeping the order
        // of the rest.
        let mut remap = [NO_CLUSTER; M];
        let mut kept = 0usize;
        for m in 0..total {
            if sum[m].2 > 0 {
                remap[m] = kept as u16;
                centers[kept] = centers[m];
                kept += 1;
            }
        }
        if kept != total {
            for i in grid.reachable().iter() {
                self.plane[cur][i] = remap[self.plane[cur][i] as usize] as u8;
            }
        }
        self.last_level = kept >= cap;
        self.snap(grid, &centers, kept);
    }

    /// Centroids: per cluster, the member cell nearest its mean (lowest
    /// index on ties), all clusters in one pass over `F`; every cluster
    /// unvisited.
    fn snap(&mut self, grid: GridRef<'_>, centers: &[(i32, i32)], k: usize) {
        self.count = k as u16;
        let mut snap = [(0usize, u32::MAX); M];
        for i in grid.reachable().iter() {
            let m = self.plane[self.cur][i] as usize;
            if m < k {
                let d = dist2(fixed(grid.coords(i)), centers[m]);
                if d < snap[m].1 {
                    snap[m] = (i, d);
                }
            }
        }
        for m in 0..k {
            self.centroid[m] = snap[m].0 as u16;
            self.visited[m] = false;
        }
    }

    /// A borrowed, capacity-free view for the policies.
    pub fn view(&self) -> ClustersRef<'_> {
        let n = self.count as usize;
        ClustersRef {
            label: &self.plane[self.cur],
            centroid: &self.centroid[..n],
            visited: &self.visited[..n],
            level: self.level,
            last_level: self.last_level,
            cfg: self.cfg,
        }
    }

    /// Number of clusters at this level.
    pub fn len(&self) -> usize {
        self.count as usize
    }
    /// Whether there are no clusters.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }
    /// The refinement level `ℓ`.
    pub fn level(&self) -> u8 {
        self.level
    }
    /// Whether no finer level exists.
    pub fn is_last_level(&self) -> bool {
        self.last_level
    }
    /// See [`ClustersRef::label`].
    pub fn label(&self, cell: usize) -> u16 {
        self.view().label(cell)
    }
    /// See [`ClustersRef::centroid`].
    pub fn centroid(&self, m: usize) -> Option<usize> {
        self.view().centroid(m)
    }
    /// See [`ClustersRef::is_admissible`].
    pub fn is_admissible(&self, m: usize) -> bool {
        self.view().is_admissible(m)
    }
    /// See [`ClustersRef::admissible`].
    pub fn admissible(&self) -> impl Iterator<Item = usize> + '_ {
        self.view().admissible()
    }
    /// See [`ClustersRef::admissible_count`].
    pub fn admissible_count(&self) -> usize {
        self.view().admissible_count()
    }

    /// Mark cluster `m` visited (e.g. its centroid was reached or found
    /// unreachable).
    pub fn mark_visited(&mut self, m: usize) {
        if m < self.len() {
            self.visited[m] = true;
        }
    }
    /// Mark every centroid located at `cell` visited. Returns whether any was.
    pub fn visit_cell(&mut self, cell: usize) -> bool {
        let mut any = false;
        for m in 0..self.len() {
            if self.centroid[m] as usize == cell && !self.visited[m] {
                self.visited[m] = true;
                any = true;
            }
        }
        any
    }

    /// If every centroid is visited, refine to the next level (or, at the last
    /// level, clear the visited marks). Returns whether anything changed.
    pub fn refine_if_exhausted(&mut self, grid: GridRef<'_>) -> Result<bool, ClusterError> {
        if self.admissible_count() > 0 {
            return Ok(false);
        }
        if self.last_level {
            self.visited = [false; M];
            return Ok(true);
        }
        if grid.len() > N {
            return Err(ClusterError::GridTooLarge);
        }
        match self.cfg.refinement {
            Refinement::Rebuild => {
                let next = self.level.saturating_add(1);
                if self.job.phase == Phase::Idle || self.job.level != next {
                    self.start(grid, next);
                }
                if self.job.phase != Phase::Ready && self.cfg.ahead.is_some() {
                    self.late = self.late.saturating_add(1);
                }
                self.advance(grid, u32::MAX);
                self.install(grid);
            }
            Refinement::Split => self.split(grid),
        }
        Ok(true)
    }
}

/// A borrowed, capacity-free view of [`Clusters`]: labels, centroids and the
/// admissible mask of the current level.
#[derive(Clone, Copy, Debug)]
pub struct ClustersRef<'a> {
    label: &'a [u8],
    centroid: &'a [u16],
    visited: &'a [bool],
    level: u8,
    last_level: bool,
    cfg: ClusterConfig,
}

impl<'a> ClustersRef<'a> {
    /// Number of clusters at this level.
    pub fn len(&self) -> usize {
        self.centroid.len()
    }
    /// Whether there are no clusters.
    pub fn is_empty(&self) -> bool {
        self.centroid.is_empty()
    }
    /// The refinement level `ℓ`.
    pub fn level(&self) -> u8 {
        self.level
    }
    /// Whether no finer level exists.
    pub fn is_last_level(&self) -> bool {
        self.last_level
    }
    /// The configuration of the last build.
    pub fn config(&self) -> ClusterConfig {
        self.cfg
    }
    /// Cluster label of a cell, or [`NO_CLUSTER`].
    pub fn label(&self, cell: usize) -> u16 {
        match self.label.get(cell) {
            Some(&l) if l != NONE8 => l as u16,
            _ => NO_CLUSTER,
        }
    }
    /// The snapped centroid cell of cluster `m`.
    pub fn centroid(&self, m: usize) -> Option<usize> {
        if m < self.len() {
            Some(self.centroid[m] as usize)
        } else {
            None
        }
    }
    /// Whether cluster `m` is in the admissible mask `M_ℓ`.
    pub fn is_admissible(&self, m: usize) -> bool {
        m < self.len() && !self.visited[m]
    }
    /// Admissible cluster indices, ascending.
    pub fn admissible(&self) -> impl Iterator<Item = usize> + 'a {
        let visited = self.visited;
        (0..visited.len()).filter(move |&m| !visited[m])
    }
    /// Number of admissible clusters.
    pub fn admissible_count(&self) -> usize {
        self.admissible().count()
    }
}

fn fixed((c, r): (i32, i32)) -> (i32, i32) {
    (c * 16 + 8, r * 16 + 8)
}

fn dist2(a: (i32, i32), b: (i32, i32)) -> u32 {
    let dx = (a.0 - b.0) as i64;
    let dy = (a.1 - b.1) as i64;
    (dx * dx + dy * dy).min(u32::MAX as i64) as u32
}

/// A pass's columns `x0..x1` and rows `y0..y1`.
type Region = (u16, u16, u16, u16);

/// [`Job::cursor`] of a pass not begun (its set-up still to run).
const FRESH: usize = usize::MAX;

/// [`Job::sep`] not computed yet in this pass. A real separation of 0 (two
/// centres at one point) is then recomputed at each use, which is only
/// slower: with a bound of 0 no cell keeps its cluster unsearched.
const SEP_UNKNOWN: u32 = 0;

/// The cells of `F` (`bits`) in `region` of a `w`-wide grid, at or after
/// cell `from`, in index order, with their column and row (known from the
/// row walked, so no division per cell).
fn region_cells(bits: Bits<'_>, w: usize, region: Region, from: usize) -> RegionCells<'_> {
    let w = w.max(1);
    RegionCells {
        words: bits.0,
        w,
        x0: region.0 as usize,
        x1: region.1 as usize,
        y1: region.3 as usize,
        row: from / w,
        at: from,
    }
}

/// The iterator of [`region_cells`]: a word of the bit set at a time,
/// row by row (a few instructions per cell; the passes of a level build
/// are most of its cost).
struct RegionCells<'a> {
    words: &'a [u32],
    w: usize,
    x0: usize,
    x1: usize,
    y1: usize,
    /// The row being walked and the next cell index to look at.
    row: usize,
    at: usize,
}

impl Iterator for RegionCells<'_> {
    type Item = (usize, i32, i32);

    fn next(&mut self) -> Option<Self::Item> {
        while self.row < self.y1 {
            let start = self.row * self.w;
            let end = start + self.x1;
            self.at = self.at.max(start + self.x0);
            while self.at < end {
                let word = self.words.get(self.at / 32).copied().unwrap_or(0) >> (self.at % 32);
                if word == 0 {
                    self.at = (self.at / 32 + 1) * 32;
                    continue;
                }
                let i = self.at + word.trailing_zeros() as usize;
                if i >= end {
                    break;
                }
                self.at = i + 1;
                return Some((i, (i - start) as i32, self.row as i32));
            }
            self.row += 1;
        }
        None
    }
}

/// The grid cut into at most `⌊√M⌋²` equal tiles, for the farthest-point
/// seeding: each tile keeps its farthest cell from the seeds in the job's
/// per-cluster array (free while seeding). A new seed at squared distance
/// `D²` from the others can only take cells nearer than `D` to it, so a
/// seeding pass after the first revisits only the tiles meeting that box
/// and rescans the tiles' maxima for the next seed: about `4 |F| / k`
/// cells instead of `|F|` once `k` is large, with the same seeds.
#[derive(Clone, Copy)]
struct Tiles {
    /// Tiles per side.
    side: usize,
    /// Tile width and height in cells.
    tw: usize,
    th: usize,
    w: usize,
    h: usize,
}

impl Tiles {
    fn new(w: usize, h: usize, m: usize) -> Self {
        let side = m.isqrt().max(1);
        Self {
            side,
            tw: w.div_ceil(side).max(1),
            th: h.div_ceil(side).max(1),
            w,
            h,
        }
    }

    fn count(&self) -> usize {
        self.side * self.side
    }

    fn of(&self, c: usize, r: usize) -> usize {
        (r / self.th) * self.side + c / self.tw
    }

    /// The tiles meeting the box of half-side `√d2` (1/16-cell fixed
    /// point, rounded out) around `p`, as a region of whole tiles.
    fn around(&self, p: (i32, i32), d2: u32) -> Region {
        let reach = d2.isqrt() as i64 + 1;
        let span = |p: i32, n: usize, t: usize| {
            // Cell `c`'s centre is at 16 c + 8.
            let lo = ((p as i64 - reach - 8).div_euclid(16)).clamp(0, n as i64 - 1) as usize;
            let hi = ((p as i64 + reach - 8).div_euclid(16) + 1).clamp(0, n as i64 - 1) as usize;
            ((lo / t * t) as u16, ((hi / t + 1) * t).min(n) as u16)
        };
        let (x0, x1) = span(p.0, self.w, self.tw);
        let (y0, y1) = span(p.1, self.h, self.th);
        (x0, x1, y0, y1)
    }

    /// Forget the farthest cells of the tiles in `region`.
    fn reset(&self, (x0, x1, y0, y1): Region, far: &mut [(u32, u32, u32)]) {
        if x0 >= x1 || y0 >= y1 {
            return;
        }
        let (tx0, tx1) = (x0 as usize / self.tw, (x1 as usize - 1) / self.tw);
        let (ty0, ty1) = (y0 as usize / self.th, (y1 as usize - 1) / self.th);
        for ty in ty0..=ty1 {
            for tx in tx0..=tx1 {
                far[ty * self.side + tx] = (u32::MAX, 0, 0);
            }
        }
    }
}

/// The squared distance from the centre at `place` in `order` (sorted by
/// x, then index) to its nearest other centre (`u32::MAX` alone), by the
/// outward walk of [`nearest_center`] from there; and the centres it
/// compared.
fn separation(centers: &[(i32, i32)], order: &[u16], place: u16) -> (u32, u32) {
    let lo = place as usize;
    let k = order.len();
    let c = centers[order[lo] as usize];
    let mut best = (u32::MAX, u16::MAX);
    let mut offered = 0u32;
    for j in lo + 1..k {
        offered += 1;
        if !offer(c, centers, order[j], &mut best) {
            break;
        }
    }
    for j in (0..lo).rev() {
        offered += 1;
        if !offer(c, centers, order[j], &mut best) {
            break;
        }
    }
    (best.0, offered)
}

/// `order[..k]`: the indices of `centers` sorted by x, then index.
fn sort_by_x(centers: &[(i32, i32)], order: &mut [u16]) {
    for (m, o) in order.iter_mut().enumerate() {
        *o = m as u16;
    }
    // Insertion sort: k ≤ M, and the centres move little between
    // iterations, so the order is nearly sorted already.
    for a in 1..order.len() {
        let mut b = a;
        while b > 0 && key(centers, order[b]) < key(centers, order[b - 1]) {
            order.swap(b, b - 1);
            b -= 1;
        }
    }
}

fn key(centers: &[(i32, i32)], m: u16) -> (i32, u16) {
    (centers[m as usize].0, m)
}

/// [`nearest_center`] started from a known centre: `best` is the centre at
/// `place` in `order` and its squared distance to `p`, and the walk goes
/// outward from that place. Exact from any start: on each side the x gap
/// first shrinks towards `p` (never above the bound, which comes from
/// centres further back on that side, or the start) and then grows, where
/// the stop is the usual one. A good start (the cell's cluster so far)
/// closes both sides after a few centres.
fn nearest_from(
    p: (i32, i32),
    centers: &[(i32, i32)],
    order: &[u16],
    place: usize,
    mut best: (u32, u16),
) -> (u16, u32) {
    let k = order.len();
    let mut offered = 0u32;
    for &m in &order[(place + 1).min(k)..] {
        offered += 1;
        if !offer(p, centers, m, &mut best) {
            break;
        }
    }
    for &m in order[..place.min(k)].iter().rev() {
        offered += 1;
        if !offer(p, centers, m, &mut best) {
            break;
        }
    }
    (best.1, offered)
}

/// The index of the centre nearest `p` (squared distance, then lowest
/// index), as a scan of all centres would find it, but visiting centres
/// outward from `p`'s x in `order` (sorted by x) and stopping each side once
/// the x distance alone exceeds the best squared distance: a centre further
/// out in x cannot be nearer, nor tie. Also returns how many centres it
/// compared (the work it did).
fn nearest_center(p: (i32, i32), centers: &[(i32, i32)], order: &[u16]) -> (u16, u32) {
    let k = order.len();
    // First position whose centre has x ≥ p.x.
    let (mut lo, mut hi) = (0usize, k);
    while lo < hi {
        let mid = (lo + hi) / 2;
        if centers[order[mid] as usize].0 < p.0 {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    let mut best = (u32::MAX, u16::MAX);
    let (mut left, mut right) = (lo, lo);
    let (mut left_open, mut right_open) = (left > 0, right < k);
    let mut offered = 0u32;
    while left_open || right_open {
        if right_open {
            offered += 1;
            right_open = offer(p, centers, order[right], &mut best);
            if right_open {
                right += 1;
                right_open = right < k;
            }
        }
        if left_open {
            offered += 1;
            left_open = offer(p, centers, order[left - 1], &mut best);
            if left_open {
                left -= 1;
                left_open = left > 0;
            }
        }
    }
    (best.1, offered)
}

/// Offer centre `m` to `best` (squared distance, index) in the outward
/// walk of [`nearest_center`]; `false` when its x gap alone exceeds the best
/// distance, which closes that side of the walk.
fn offer(p: (i32, i32), centers: &[(i32, i32)], m: u16, best: &mut (u32, u16)) -> bool {
    let c = centers[m as usize];
    let dx = (c.0 - p.0) as i64;
    if (dx * dx).min(u32::MAX as i64) as u32 > best.0 {
        return false;
    }
    let d = dist2(p, c);
    if (d, m) < *best {
        *best = (d, m);
    }
    true
}

/// The mean of a cluster's (x sum, y sum, count) in 1/16-cell fixed point,
/// at the cell centre (`+ 8`): the centre update of both Lloyd loops.
fn mean((sx, sy, n): (u32, u32, u32)) -> (i32, i32) {
    let n = n.max(1) as u64;
    (
        (sx as u64 * 16 / n) as i32 + 8,
        (sy as u64 * 16 / n) as i32 + 8,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::grid::CellState;
    use crate::map::grid::Grid;
    use proptest::prelude::*;

    type G = Grid<400, 13>;

    fn grid(walls: &[bool]) -> G {
        let mut g = G::new(20, 20, 0.3, (0.0, 0.0)).unwrap();
        for (i, &w) in walls.iter().enumerate() {
            if w {
                g.set_index(i, CellState::Occupied);
            }
        }
        g.derive(None).unwrap();
        g
    }

    proptest! {
        /// The pruned nearest-centre search is the full scan (distance, then
        /// lowest index), ties and duplicates included.
        #[test]
        fn nearest_center_is_the_full_scan(
            centers in proptest::collection::vec((0i32..40, 0i32..40), 1..60),
            p in (0i32..40, 0i32..40),
        ) {
            // Coarse coordinates make ties and duplicate centres common.
            let n = centers.len();
            let mut fixed_centers = [(0i32, 0i32); 60];
            for (f, &(x, y)) in fixed_centers.iter_mut().zip(centers.iter()) {
                *f = (x * 16, y * 16);
            }
            let centers = &fixed_centers[..n];
            let p = (p.0 * 16 + 8, p.1 * 16);
            let mut order = [0u16; 60];
            let order = &mut order[..n];
            sort_by_x(centers, order);
            let mut want = (u32::MAX, 0u16);
            for (m, &c) in centers.iter().enumerate() {
                let d = dist2(p, c);
                if d < want.0 {
                    want = (d, m as u16);
                }
            }
            prop_assert_eq!(nearest_center(p, centers, order).0, want.1);
        }
    }

    /// The level build written plainly, for the tests: every pass over all
    /// of `F` and every centre compared (no tiles, no bounds, no walk).
    /// Labels per cell and centroids (first `k` of the returned count).
    fn reference_level(
        g: GridRef<'_>,
        k: usize,
        max_iterations: u8,
    ) -> ([u8; 400], [u16; 64], usize) {
        let p = |i: usize| fixed(g.coords(i));
        let (mut sx, mut sy, mut f) = (0i64, 0i64, 0i64);
        for i in g.reachable().iter() {
            let (c, r) = g.coords(i);
            sx += c as i64;
            sy += r as i64;
            f += 1;
        }
        let m = ((sx * 16 / f + 8) as i32, (sy * 16 / f + 8) as i32);
        let mut first = (0usize, u32::MAX);
        for i in g.reachable().iter() {
            if dist2(p(i), m) < first.1 {
                first = (i, dist2(p(i), m));
            }
        }
        let mut centers = [(0i32, 0i32); 64];
        centers[0] = p(first.0);
        let mut n = 1;
        let mut label = [NONE8; 400];
        while n < k {
            let mut far = (first.0, 0u32);
            let s = n - 1;
            for i in g.reachable().iter() {
                if s == 0 || dist2(p(i), centers[s]) < dist2(p(i), centers[label[i] as usize]) {
                    label[i] = s as u8;
                }
                let d = dist2(p(i), centers[label[i] as usize]);
                if d > far.1 {
                    far = (i, d);
                }
            }
            centers[n] = p(far.0);
            n += 1;
        }
        for t in 0..max_iterations.max(1) {
            let mut changed = t == 0;
            let mut sums = [(0u32, 0u32, 0u32); 64];
            for i in g.reachable().iter() {
                let mut best = (u32::MAX, 0usize);
                for (j, &c) in centers[..n].iter().enumerate() {
                    if dist2(p(i), c) < best.0 {
                        best = (dist2(p(i), c), j);
                    }
                }
                changed |= label[i] != best.1 as u8;
                label[i] = best.1 as u8;
                let (c, r) = g.coords(i);
                sums[best.1].0 += c as u32;
                sums[best.1].1 += r as u32;
                sums[best.1].2 += 1;
            }
            let mut renumber = [0u8; 64];
            let mut kept = 0;
            for j in 0..n {
                if sums[j].2 > 0 {
                    renumber[j] = kept as u8;
                    centers[kept] = mean(sums[j]);
                    kept += 1;
                }
            }
            if kept != n {
                n = kept;
                for i in g.reachable().iter() {
                    label[i] = renumber[label[i] as usize];
                }
            } else if !changed {
                break;
            }
        }
        let mut snap = [(0usize, u32::MAX); 64];
        for i in g.reachable().iter() {
            let j = label[i] as usize;
            if dist2(p(i), centers[j]) < snap[j].1 {
                snap[j] = (i, dist2(p(i), centers[j]));
            }
        }
        let mut centroids = [0u16; 64];
        for j in 0..n {
            centroids[j] = snap[j].0 as u16;
        }
        (label, centroids, n)
    }

    proptest! {
        /// The level build (tiled farthest-point seeding, Elkan's bound,
        /// the outward centre search, any division of the work) is the plain
        /// k-means of [`reference_level`], on grids of any shape.
        #[test]
        fn levels_are_the_plain_kmeans(
            (w, walls) in (1u16..=40).prop_flat_map(|w| {
                (Just(w), proptest::collection::vec(proptest::bool::weighted(0.25), (400 / w as usize) * w as usize))
            }),
            level in 0u8..6,
            budget in prop_oneof![Just(u32::MAX), 1u32..500],
        ) {
            let h = walls.len() as u16 / w;
            let mut g = G::new(w, h, 0.3, (0.0, 0.0)).unwrap();
            for (i, &x) in walls.iter().enumerate() {
                if x {
                    g.set_index(i, CellState::Occupied);
                }
            }
            prop_assume!(g.derive(None).is_ok());
            let cfg = ClusterConfig { max_iterations: 6, ..ClusterConfig::DEFAULT };
            let mut a = Clusters::<400, 64>::new();
            if budget == u32::MAX {
                a.build(g.view(), cfg, level).unwrap();
            } else {
                // Level 0 now, then each finer level in pieces of `budget`.
                // A head start at the build too (`at_reset`).
                let ahead = ClusterConfig { ahead: Some(AheadBudget { per_step: 1, per_decision: 1, at_reset: 7 * budget }), ..cfg };
                a.build(g.view(), ahead, 0).unwrap();
                while a.level() < level && !a.is_last_level() {
                    while !a.work_ahead(g.view(), budget) {}
                    for m in 0..a.len() {
                        a.mark_visited(m);
                    }
                    a.refine_if_exhausted(g.view()).unwrap();
                }
            }
            let k = (8usize << a.level()).min(g.reachable_count()).min(64);
            let (label, centroids, count) = reference_level(g.view(), k, 6);
            let n = g.len();
            prop_assert_eq!(&a.plane[a.cur][..n], &label[..n]);
            prop_assert_eq!(&a.centroid[..a.len()], &centroids[..count]);
        }
    }

    proptest! {
        /// Deterministic, covers F exactly, centroids are members, and k is right.
        #[test]
        fn covers_f_and_is_deterministic(walls in proptest::collection::vec(proptest::bool::weighted(0.2), 400), level in 0u8..6) {
            let g = grid(&walls);
            let mut a = Clusters::<400, 64>::new();
            let mut b = Clusters::<400, 64>::new();
            a.build(g.view(), ClusterConfig::default(), level).unwrap();
            b.build(g.view(), ClusterConfig::default(), level).unwrap();
            prop_assert_eq!(&a.plane[a.cur][..], &b.plane[b.cur][..]);
            prop_assert_eq!(&a.centroid[..a.len()], &b.centroid[..b.len()]);
            let f = g.reachable_count();
            let want = (8usize << level).min(f).min(64);
            prop_assert!(a.len() <= want && !a.is_empty());
            for i in 0..400 {
                prop_assert_eq!(g.is_reachable(i), a.label(i) != NO_CLUSTER);
                if g.is_reachable(i) { prop_assert!((a.label(i) as usize) < a.len()); }
            }
            for m in 0..a.len() {
                let c = a.centroid(m).unwrap();
                prop_assert!(g.is_reachable(c));
                prop_assert_eq!(a.label(c) as usize, m);
            }
        }
    }

    proptest! {
        /// A level built ahead, in any division of the work (budgets of a
        /// few units to thousands, between any visits), is the level built
        /// in one call: same labels, same centroids, at every level.
        #[test]
        fn work_ahead_builds_the_same_levels(
            walls in proptest::collection::vec(proptest::bool::weighted(0.2), 400),
            budgets in proptest::collection::vec(1u32..3000, 1..40),
            k0 in 1u16..6,
        ) {
            let g = grid(&walls);
            let base = ClusterConfig { k0, max_clusters: 40, ..ClusterConfig::DEFAULT };
            let ahead = ClusterConfig {
                ahead: Some(AheadBudget { per_step: 1, per_decision: 1, at_reset: 0 }),
                ..base
            };
            let mut a = Clusters::<400, 64>::new();
            let mut b = Clusters::<400, 64>::new();
            a.build(g.view(), base, 0).unwrap();
            b.build(g.view(), ahead, 0).unwrap();
            for round in 0..6 {
                for cell in 0..400 {
                    prop_assert_eq!(a.label(cell), b.label(cell));
                }
                prop_assert_eq!(&a.centroid[..a.len()], &b.centroid[..b.len()]);
                prop_assert_eq!((a.level(), a.is_last_level()), (b.level(), b.is_last_level()));
                // Some work ahead, in pieces; on odd rounds not enough, so
                // the refinement finishes the build (and counts it late).
                let pieces = if round % 2 == 0 { budgets.len() } else { 1 };
                let mut ready = false;
                for &w in budgets.iter().take(pieces) {
                    ready = b.work_ahead(g.view(), w);
                }
                for m in 0..a.len() {
                    a.mark_visited(m);
                    b.mark_visited(m);
                }
                let late = b.late_refinements();
                a.refine_if_exhausted(g.view()).unwrap();
                b.refine_if_exhausted(g.view()).unwrap();
                if ready {
                    prop_assert_eq!(b.late_refinements(), late);
                }
                prop_assert_eq!(a.late_refinements(), 0);
            }
        }
    }

    #[test]
    fn refinement_splits_each_cluster_within_the_cap() {
        // Walls in a ring pattern so that clusters have uneven sizes.
        let walls: [bool; 400] = core::array::from_fn(|i| i % 7 == 3 && i % 20 != 0);
        let g = grid(&walls);
        for cap in [5u16, 12, 32] {
            let mut cl = Clusters::<400, 32>::new();
            let cfg = ClusterConfig {
                k0: 3,
                max_clusters: cap,
                refinement: Refinement::Split,
                ..ClusterConfig::DEFAULT
            };
            cl.build(g.view(), cfg, 0).unwrap();
            let mut last = cl.len();
            for _ in 0..6 {
                let before: [u16; 400] = core::array::from_fn(|i| cl.label(i));
                let centroids: heapless::Vec<usize, 32> =
                    (0..cl.len()).filter_map(|m| cl.centroid(m)).collect();
                for m in 0..cl.len() {
                    cl.mark_visited(m);
                }
                cl.refine_if_exhausted(g.view()).unwrap();
                if cl.len() == last {
                    // The last level resets instead: same clusters.
                    assert!(cl.is_last_level());
                    assert_eq!(cl.admissible_count(), cl.len());
                    continue;
                }
                // k doubles (up to the cap), and every new cluster lies
                // inside one cluster of the level before: cells keep their
                // parent, so a label maps to exactly one old label.
                assert_eq!(cl.len(), (2 * last).min(cap as usize));
                let mut parent = [NO_CLUSTER; 32];
                for i in 0..400 {
                    let (old, new) = (before[i], cl.label(i));
                    assert_eq!(old == NO_CLUSTER, new == NO_CLUSTER);
                    if new != NO_CLUSTER {
                        let p = &mut parent[new as usize];
                        assert!(
                            *p == NO_CLUSTER || *p == old,
                            "cluster {new} spans two parents"
                        );
                        *p = old;
                    }
                }
                // Every centroid is a member of its own cluster.
                for m in 0..cl.len() {
                    assert_eq!(cl.label(cl.centroid(m).unwrap()) as usize, m);
                }
                let _ = centroids;
                last = cl.len();
            }
            assert!(cl.len() <= cap as usize);
        }
    }

    #[test]
    fn refinement_doubles_and_last_level_resets() {
        let g = grid(&[false; 400]);
        let mut cl = Clusters::<400, 32>::new();
        cl.build(
            g.view(),
            ClusterConfig {
                k0: 4,
                ..ClusterConfig::DEFAULT
            },
            0,
        )
        .unwrap();
        assert_eq!(cl.len(), 4);
        let mut sizes = heapless::Vec::<usize, 8>::new();
        for _ in 0..6 {
            for m in 0..cl.len() {
                assert!(!cl.refine_if_exhausted(g.view()).unwrap());
                cl.mark_visited(m);
            }
            assert!(cl.refine_if_exhausted(g.view()).unwrap());
            sizes.push(cl.len()).unwrap();
        }
        assert_eq!(sizes.as_slice(), &[8, 16, 32, 32, 32, 32]);
        assert!(cl.is_last_level());
        assert_eq!(cl.admissible_count(), 32);
    }
}
