//! Compiled capacities, one set per board. Plain constants, at the bottom of
//! the firmware's module graph: the policy set and the application size their
//! storage from them, and [`crate::budget`] checks that the result fits each
//! board's RAM.
//!
//! Both sets are always compiled (the host links both boards' applications
//! for `objsearch eval --brain firmware --board f405|m7`); the board feature
//! picks the one the MCU binary runs ([`selected`]).

use objsearch_core::map::cluster::AheadBudget;
use objsearch_core::nn::max_scratch_len;
use objsearch_core::presets;

/// Tracked classes (the model's, the same on every board).
pub const K: usize = presets::K;
/// Clusters (the same on every board for now).
pub const M: usize = presets::M;

/// What a board holds, as the host needs to know it before it sends a map
/// (and as the firmware reports it in `McuMsg::Capacity`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Capacity {
    /// The board's name (`--board`).
    pub board: &'static str,
    /// Grid cells.
    pub cells: usize,
    /// Candidate cells (belief slots).
    pub candidates: usize,
    /// Clusters.
    pub clusters: usize,
    /// int8 activation scratch of the DQN, bytes: a map of `w x h` runs
    /// BBDPS if `nn::scratch_len(channels, w, h, clusters)` fits it (every
    /// map within `cells` does: the scratch is `nn::max_scratch_len`).
    pub dqn_scratch: usize,
}

/// The STM32F405 (128 KiB SRAM): 64 × 64 = 4096 cells (19 m square at
/// 0.30 m), 1024 candidate cells (a quarter of the cells: the built-in
/// worlds and the third-party maps have 14–30%).
pub mod f405 {
    use super::*;
    /// Grid cells (any shape up to 64 × 64 = 4096).
    pub const N: usize = 64 * 64;
    /// Bit-set words for `N`.
    pub const W: usize = N.div_ceil(32);
    /// Candidate cells.
    pub const C: usize = N / 4;
    /// Longest side (columns or rows) of a grid BBDPS runs on.
    pub const DQN_SIDE: usize = 64;
    /// int8 activation scratch for the larger (5-channel) variant: enough
    /// for every grid of at most `N` cells and sides of at most `DQN_SIDE`,
    /// asked about `M` centroids.
    pub const SCRATCH: usize = max_scratch_len(5, N, DQN_SIDE, M);
    /// Bytes of the 2-bit occupancy map at capacity.
    pub const MAP_BYTES: usize = N.div_ceil(4);
    /// The next cluster level is built ahead, this many work units per step
    /// and per decision: no refinement of the built-in worlds' 800 eval
    /// episodes is late (`eval --ahead 300,20000`; none at 200 either, since
    /// the level build got cheaper), and the instruction counts are in the
    /// README ("Clusters at scale").
    pub const AHEAD: AheadBudget = AheadBudget {
        per_step: 300,
        per_decision: 20_000,
        at_reset: 0,
    };
    /// This board's capacity.
    pub const CAPACITY: Capacity = Capacity {
        board: "f405",
        cells: N,
        candidates: C,
        clusters: M,
        dqn_scratch: SCRATCH,
    };
}

/// A 1 MiB-SRAM Cortex-M7 (STM32H743 / i.MX RT1062 class; QEMU's
/// `mps2-an500`): 200 × 200 = 40 000 cells (60 m square at 0.30 m), with
/// the stack's reserve (`crate::budget::m7::SRAM_RESERVE`).
pub mod m7 {
    use super::*;
    /// Side of the largest square map (`crate::budget` fails the build if
    /// the application does not fit).
    pub const SIDE: usize = 200;
    /// Grid cells (`SIDE²`; any shape with at most this many cells).
    pub const N: usize = SIDE * SIDE;
    /// Bit-set words for `N`.
    pub const W: usize = N.div_ceil(32);
    /// Candidate cells: a quarter of the cells (the built-in worlds and the
    /// third-party maps have 14–30% candidates, their free cells' borders).
    pub const C: usize = N / 4;
    /// Longest side (columns or rows) of a grid BBDPS runs on (willow_full
    /// is 182 × 198).
    pub const DQN_SIDE: usize = SIDE;
    /// int8 activation scratch for the larger (5-channel) variant: every
    /// grid of at most `N` cells and sides of at most `DQN_SIDE`.
    pub const SCRATCH: usize = max_scratch_len(5, N, DQN_SIDE, M);
    /// Bytes of the 2-bit occupancy map at capacity.
    pub const MAP_BYTES: usize = N.div_ceil(4);
    /// The next cluster level is built ahead, this many work units per step
    /// and per decision: on willow_full (|F| = 31 426) a level's k-means is
    /// 4.0–6.3 M units (the tiled seeding, Elkan's bound, the walk from
    /// the cell's own centre) and level 0 lasts about 8 decisions, so level
    /// 1 gets 2 M units at the reset (which builds level 0 in one call
    /// anyway) and the rest lands mostly in decisions; no refinement of 100
    /// willow_full or 60 nav2_warehouse episodes is late (`eval --ahead
    /// 400,250000,2000000`; 191 of 200 willow_full episodes have one at
    /// 200 000 per decision, and without the head start 400 000 are
    /// needed). README, "Clusters at scale".
    pub const AHEAD: AheadBudget = AheadBudget {
        per_step: 400,
        per_decision: 250_000,
        at_reset: 2_000_000,
    };
    /// This board's capacity.
    pub const CAPACITY: Capacity = Capacity {
        board: "m7",
        cells: N,
        candidates: C,
        clusters: M,
        dqn_scratch: SCRATCH,
    };
}

#[cfg(all(feature = "board-f405", feature = "board-m7"))]
compile_error!(
    "objsearch-firmware: enable exactly one board feature, not both `board-f405` and `board-m7` \
     (for the m7: --no-default-features --features board-m7,semihosting)"
);
#[cfg(not(any(feature = "board-f405", feature = "board-m7")))]
compile_error!(
    "objsearch-firmware: enable one board feature, `board-f405` (the default) or `board-m7` \
     (with --no-default-features, add e.g. --features board-f405,semihosting)"
);

/// The work-ahead budget for an application of `cells` grid cells: the
/// f405's if it fits the f405, else the m7's (an application's capacity
/// names its board; the host links both).
pub const fn ahead_for(cells: usize) -> AheadBudget {
    if cells <= f405::N {
        f405::AHEAD
    } else {
        m7::AHEAD
    }
}

/// The capacities of the board the binary is built for (its feature).
#[cfg(feature = "board-f405")]
pub use f405 as selected;
/// The capacities of the board the binary is built for (its feature).
#[cfg(all(feature = "board-m7", not(feature = "board-f405")))]
pub use m7 as selected;
