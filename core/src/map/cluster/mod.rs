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
//!   (`region::Tiles`); a new seed at distance `D` from the others can take
//!   only cells nearer than `D` to it, so each pass after the first
//!   revisits the tiles of that box alone: `O(|F|)` for the whole seeding
//!   once `k` is large, instead of `O(k |F|)`;
//! - a Lloyd assignment keeps a cell's cluster when the cell is nearer its
//!   centre than half the distance from that centre to the nearest other
//!   one (Elkan's bound; C. Elkan, "Using the triangle inequality to
//!   accelerate k-means", ICML 2003), else it searches the centres outward
//!   in x (`kmeans::nearest_center`). About 70% of willow_full's cells keep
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
//!
//! **Layout.** This module holds the public types (the configuration,
//! [`Clusters`] and its build and refinement entry points); `labels` the
//! current level as the policies read it ([`ClustersRef`], the visited
//! marks); `job` the level build as a resumable job of phases, counted in
//! work units (about 40 instructions each), which [`Clusters::work_ahead`]
//! runs ahead of need; `kmeans` the integer arithmetic and the
//! nearest-centre search; `region` the cells a pass visits (a rectangle,
//! the seeding's tiles); `split` the [`Refinement::Split`] refinement.

mod job;
mod kmeans;
mod labels;
mod region;
mod split;
#[cfg(test)]
mod tests;

pub use labels::ClustersRef;

use crate::map::grid::GridRef;
use job::Job;

/// Default compiled cluster capacity `M` (the paper's scenes; labels are
/// `u8`, so any `M ≤ 254` compiles: see [`Clusters`]).
pub const MAX_CLUSTERS: usize = 128;

/// Label of a cell outside `F`, as [`Clusters::label`] returns it (the
/// planes store labels as `u8`, where 255 marks such a cell).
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
    /// the cluster-cap study (`docs/results/clusters.md`, "The cap") for larger floors.
    pub max_clusters: u16,
    /// Build each next level ahead of need, spread over the calls of the
    /// level before ([`AheadBudget`]); `None` (the default) builds it in
    /// the call that exhausts the level, as the paper does. The levels are
    /// the same either way. Only with [`Refinement::Rebuild`].
    pub ahead: Option<AheadBudget>,
}

/// Work-ahead budgets, in work units per call of the
/// [`crate::searcher::Searcher`]. A unit is about 40 instructions (a cell
/// visited by a pass of the level build costs 2, each further squared
/// distance 1; measured, see [`Clusters::work_ahead`] and the level build's
/// notes).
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
    /// some floors (`docs/results/clusters.md`), so it is not the default.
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

    /// Build the next level ahead of need by about `budget` work units
    /// (about 40 instructions each; see [`AheadBudget`]); a no-op without a
    /// level under way. Returns whether the next level is ready (or none is
    /// being built). The level is the same however the work is divided.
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
                if self.job.level() != Some(next) {
                    self.start(grid, next);
                }
                if !self.job.is_ready() && self.cfg.ahead.is_some() {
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
