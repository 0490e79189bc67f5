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
//! **The last level.** Once `k_ℓ` reaches `min(|F|, M)` no finer level
//! exists. When every centroid of that level has been visited, the visited
//! marks are cleared and the same centroids become admissible again: the
//! search sweeps the finest partition again until the horizon ends it.
//!
//! `k0` default: 8. The paper gives no value. With the 5 m camera range, 8
//! clusters put a first-level viewpoint in about every room of the
//! apartment (5 rooms + hall) and split the office into its desk areas, and
//! 8 · 2^4 = 128 = [`MAX_CLUSTERS`] is reached after four refinements.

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
    /// (the paper's schedule as written): `O(k |F|)` per refinement, 23 M
    /// instructions in one decision on the apartment at `k = 128`.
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
    /// `k0` or `max_clusters` is zero, or `M` is 0 or 65 535 or more.
    BadConfig,
    /// The scratch slice is shorter than the grid.
    ScratchTooSmall,
}

impl core::fmt::Display for ClusterError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            ClusterError::NoFreeCells => "the reachable free set F is empty",
            ClusterError::BadConfig => {
                "k0 or max_clusters is zero, or the cluster capacity is 0 or 65535 or more"
            }
            ClusterError::ScratchTooSmall => "the scratch slice is shorter than the grid",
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

/// The partition of `F` at the current level, for an `N`-cell grid and at most
/// `M` clusters.
#[derive(Clone, Debug)]
pub struct Clusters<const N: usize, const M: usize> {
    label: [u16; N],
    centroid: [u16; M],
    visited: [bool; M],
    count: u16,
    level: u8,
    last_level: bool,
    cfg: ClusterConfig,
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
            label: [NO_CLUSTER; N],
            centroid: [0; M],
            visited: [false; M],
            count: 0,
            level: 0,
            last_level: false,
            cfg: ClusterConfig::DEFAULT,
        }
    }

    /// Partition `F` at level `level` (0 = coarsest): level 0 by a global
    /// Lloyd over `k0` farthest-point seeds, each finer level by splitting
    /// the clusters of the one before ([`Clusters::refine_if_exhausted`]).
    /// `scratch` holds one `u32` per cell for the seeding distances.
    pub fn build(
        &mut self,
        grid: GridRef<'_>,
        cfg: ClusterConfig,
        level: u8,
        scratch: &mut [u32],
    ) -> Result<(), ClusterError> {
        if cfg.k0 == 0 || cfg.max_clusters == 0 || M == 0 || M >= NO_CLUSTER as usize {
            return Err(ClusterError::BadConfig);
        }
        if scratch.len() < grid.len() || grid.len() > N {
            return Err(ClusterError::ScratchTooSmall);
        }
        let f = grid.reachable_count();
        if f == 0 {
            return Err(ClusterError::NoFreeCells);
        }
        self.cfg = cfg;
        let cap = f.min(M).min(cfg.max_clusters as usize);
        // Rebuild: level `level` directly, `k_ℓ = min(2^ℓ k0, cap)`. Split:
        // level 0 here, finer levels by splitting below.
        let start_level = match cfg.refinement {
            Refinement::Rebuild => level,
            Refinement::Split => 0,
        };
        let k = (cfg.k0 as usize)
            .checked_shl(start_level as u32)
            .unwrap_or(usize::MAX)
            .min(cap)
            .max(1);

        // Seeding: farthest-point, in 1/16-cell fixed point.
        let mut centers = [(0i32, 0i32); M];
        let (mut sx, mut sy) = (0i64, 0i64);
        for i in grid.reachable().iter() {
            let (c, r) = grid.coords(i);
            sx += c as i64;
            sy += r as i64;
        }
        let mean = (
            (sx * 16 / f as i64) as i32 + 8,
            (sy * 16 / f as i64) as i32 + 8,
        );
        let first = nearest_member(grid, None, mean, &self.label, 0);
        let fp = fixed(grid.coords(first));
        centers[0] = fp;
        for i in grid.reachable().iter() {
            scratch[i] = dist2(fixed(grid.coords(i)), fp);
        }
        for slot in centers.iter_mut().take(k).skip(1) {
            let mut best = (first, 0u32);
            for i in grid.reachable().iter() {
                if scratch[i] > best.1 {
                    best = (i, scratch[i]);
                }
            }
            let p = fixed(grid.coords(best.0));
            *slot = p;
            for i in grid.reachable().iter() {
                scratch[i] = scratch[i].min(dist2(fixed(grid.coords(i)), p));
            }
        }

        // Lloyd iterations.
        self.label.iter_mut().for_each(|l| *l = NO_CLUSTER);
        let mut k = k;
        let mut order = [0u16; M];
        for _ in 0..cfg.max_iterations.max(1) {
            let mut changed = false;
            sort_by_x(&centers[..k], &mut order[..k]);
            for i in grid.reachable().iter() {
                let best = nearest_center(fixed(grid.coords(i)), &centers[..k], &order[..k]);
                if self.label[i] != best {
                    self.label[i] = best;
                    changed = true;
                }
            }
            // Coordinate sums fit u32 (see `split`).
            let mut sum = [(0u32, 0u32, 0u32); M];
            for i in grid.reachable().iter() {
                let (c, r) = grid.coords(i);
                let s = &mut sum[self.label[i] as usize];
                s.0 += c as u32;
                s.1 += r as u32;
                s.2 += 1;
            }
            // Drop empty clusters, keeping the order of the rest.
            let mut remap = [NO_CLUSTER; M];
            let mut kept = 0usize;
            for m in 0..k {
                if sum[m].2 > 0 {
                    remap[m] = kept as u16;
                    centers[kept] = self::mean(sum[m]);
                    kept += 1;
                }
            }
            if kept != k {
                for i in grid.reachable().iter() {
                    self.label[i] = remap[self.label[i] as usize];
                }
                k = kept;
                changed = true;
            }
            if !changed {
                break;
            }
        }
        self.level = start_level;
        self.last_level = k >= cap;
        self.snap(grid, &centers, k);
        // With `Split`, finer levels split these clusters.
        while self.level < level && !self.last_level {
            self.split(grid);
        }
        Ok(())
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
    /// per-cell scratch (a global Lloyd over `k` centres with farthest-point
    /// seeding is `O(k |F|)`: 23 M instructions in one decision on the
    /// apartment at `k = 128`). The first half keeps the parent's index; the
    /// second gets the next free one.
    pub fn split(&mut self, grid: GridRef<'_>) {
        let k = self.count as usize;
        let cap = grid
            .reachable_count()
            .min(M)
            .min(self.cfg.max_clusters as usize);
        self.level = self.level.saturating_add(1);
        // Members and coordinate sums per cluster (a sum of x over at most
        // N ≤ 65 536 cells of a grid w wide is below N·w/2 ≤ 2^31).
        let mut sum = [(0u32, 0u32, 0u32); M];
        for i in grid.reachable().iter() {
            let l = self.label[i] as usize;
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
                let m = self.label[i] as usize;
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
                let l = self.label[i];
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
                    self.label[i] = l2;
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
                self.label[i] = remap[self.label[i] as usize];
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
            let m = self.label[i] as usize;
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
            label: &self.label,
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
    pub fn refine_if_exhausted(
        &mut self,
        grid: GridRef<'_>,
        scratch: &mut [u32],
    ) -> Result<bool, ClusterError> {
        if self.admissible_count() > 0 {
            return Ok(false);
        }
        if self.last_level {
            self.visited = [false; M];
            return Ok(true);
        }
        match self.cfg.refinement {
            Refinement::Rebuild => {
                let next = self.level.saturating_add(1);
                self.build(grid, self.cfg, next, scratch)?;
            }
            Refinement::Split => {
                if grid.len() > N {
                    return Err(ClusterError::ScratchTooSmall);
                }
                self.split(grid);
            }
        }
        Ok(true)
    }
}

/// A borrowed, capacity-free view of [`Clusters`]: labels, centroids and the
/// admissible mask of the current level.
#[derive(Clone, Copy, Debug)]
pub struct ClustersRef<'a> {
    label: &'a [u16],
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
        self.label.get(cell).copied().unwrap_or(NO_CLUSTER)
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

/// The index of the centre nearest `p` (squared distance, then lowest
/// index), as a scan of all centres would find it, but visiting centres
/// outward from `p`'s x in `order` (sorted by x) and stopping each side once
/// the x distance alone exceeds the best squared distance: a centre further
/// out in x cannot be nearer, nor tie.
fn nearest_center(p: (i32, i32), centers: &[(i32, i32)], order: &[u16]) -> u16 {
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
    while left_open || right_open {
        if right_open {
            right_open = offer(p, centers, order[right], &mut best);
            if right_open {
                right += 1;
                right_open = right < k;
            }
        }
        if left_open {
            left_open = offer(p, centers, order[left - 1], &mut best);
            if left_open {
                left -= 1;
                left_open = left > 0;
            }
        }
    }
    best.1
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

/// The cell of `F` (restricted to cluster `only` if given) nearest fixed-point
/// `p`; lowest index on ties. Returns `fallback` if there is none.
fn nearest_member(
    grid: GridRef<'_>,
    only: Option<u16>,
    p: (i32, i32),
    label: &[u16],
    fallback: usize,
) -> usize {
    let mut best = (fallback, u32::MAX);
    for i in grid.reachable().iter() {
        if only.is_some_and(|m| label[i] != m) {
            continue;
        }
        let d = dist2(fixed(grid.coords(i)), p);
        if d < best.1 {
            best = (i, d);
        }
    }
    best.0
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
            prop_assert_eq!(nearest_center(p, centers, order), want.1);
        }
    }

    proptest! {
        /// Deterministic, covers F exactly, centroids are members, and k is right.
        #[test]
        fn covers_f_and_is_deterministic(walls in proptest::collection::vec(proptest::bool::weighted(0.2), 400), level in 0u8..6) {
            let g = grid(&walls);
            let mut a = Clusters::<400, 64>::new();
            let mut b = Clusters::<400, 64>::new();
            let mut s = [0u32; 400];
            a.build(g.view(), ClusterConfig::default(), level, &mut s).unwrap();
            b.build(g.view(), ClusterConfig::default(), level, &mut s).unwrap();
            prop_assert_eq!(&a.label[..], &b.label[..]);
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

    #[test]
    fn refinement_splits_each_cluster_within_the_cap() {
        // Walls in a ring pattern so that clusters have uneven sizes.
        let walls: [bool; 400] = core::array::from_fn(|i| i % 7 == 3 && i % 20 != 0);
        let g = grid(&walls);
        for cap in [5u16, 12, 32] {
            let mut cl = Clusters::<400, 32>::new();
            let mut s = [0u32; 400];
            let cfg = ClusterConfig {
                k0: 3,
                max_clusters: cap,
                refinement: Refinement::Split,
                ..ClusterConfig::DEFAULT
            };
            cl.build(g.view(), cfg, 0, &mut s).unwrap();
            let mut last = cl.len();
            for _ in 0..6 {
                let before: [u16; 400] = core::array::from_fn(|i| cl.label(i));
                let centroids: heapless::Vec<usize, 32> =
                    (0..cl.len()).filter_map(|m| cl.centroid(m)).collect();
                for m in 0..cl.len() {
                    cl.mark_visited(m);
                }
                cl.refine_if_exhausted(g.view(), &mut s).unwrap();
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
        let mut s = [0u32; 400];
        cl.build(
            g.view(),
            ClusterConfig {
                k0: 4,
                ..ClusterConfig::DEFAULT
            },
            0,
            &mut s,
        )
        .unwrap();
        assert_eq!(cl.len(), 4);
        let mut sizes = heapless::Vec::<usize, 8>::new();
        for _ in 0..6 {
            for m in 0..cl.len() {
                assert!(!cl.refine_if_exhausted(g.view(), &mut s).unwrap());
                cl.mark_visited(m);
            }
            assert!(cl.refine_if_exhausted(g.view(), &mut s).unwrap());
            sizes.push(cl.len()).unwrap();
        }
        assert_eq!(sizes.as_slice(), &[8, 16, 32, 32, 32, 32]);
        assert!(cl.is_last_level());
        assert_eq!(cl.admissible_count(), 32);
    }
}
