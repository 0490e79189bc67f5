//! Compiled capacities, one module per board, made from the board folders
//! (`firmware/boards/<board>/board.toml`, by `build/main.rs`). Plain constants,
//! at the bottom of the firmware's module graph: the policy set and the
//! application size their storage from them, and [`crate::budget`] checks
//! that the result fits each board's RAM.
//!
//! Every board's set is always compiled (the host links every board's
//! application for `objsearch eval --brain firmware --board <board>`); the
//! board feature picks the one the MCU binary runs ([`selected`]).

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

/// The body of a board's module: its capacities from its `board.toml`
/// (`grid_side`, `candidates`, `ahead_*`). `$OUT_DIR/capacity.rs` calls it
/// once per board folder.
macro_rules! board_capacity {
    (
        name: $name:literal,
        grid_side: $side:literal,
        candidates: $c:literal,
        ahead: ($step:literal, $decision:literal, $reset:literal)
    ) => {
        use super::*;
        /// Side of the largest square map (`crate::budget` fails the build
        /// if the application does not fit).
        pub const SIDE: usize = $side;
        /// Grid cells (`SIDE²`; any shape with at most this many cells).
        pub const N: usize = SIDE * SIDE;
        /// Bit-set words for `N`.
        pub const W: usize = N.div_ceil(32);
        /// Candidate cells.
        pub const C: usize = $c;
        /// Longest side (columns or rows) of a grid BBDPS runs on.
        pub const DQN_SIDE: usize = SIDE;
        /// int8 activation scratch for the larger (5-channel) variant:
        /// enough for every grid of at most `N` cells and sides of at most
        /// `DQN_SIDE`, asked about `M` centroids.
        pub const SCRATCH: usize = max_scratch_len(5, N, DQN_SIDE, M);
        /// Bytes of the 2-bit occupancy map at capacity.
        pub const MAP_BYTES: usize = N.div_ceil(4);
        /// The next cluster level is built ahead, this many work units per
        /// step, per decision and at the reset (the reasons are in the
        /// board's `board.toml`).
        pub const AHEAD: AheadBudget = AheadBudget {
            per_step: $step,
            per_decision: $decision,
            at_reset: $reset,
        };
        /// This board's capacity.
        pub const CAPACITY: Capacity = Capacity {
            board: $name,
            cells: N,
            candidates: C,
            clusters: M,
            dqn_scratch: SCRATCH,
        };
    };
}

// One module per board folder (`pub mod f405 { board_capacity! { .. } }`,
// ...), `AHEADS`, and `pub use <board> as selected` for the build's board
// feature (or a `compile_error!` unless exactly one is on).
include!(concat!(env!("OUT_DIR"), "/capacity.rs"));

/// The work-ahead budget for an application of `cells` grid cells: that of
/// the smallest board that holds `cells`, else the largest board's (an
/// application's capacity names its board; the host links every board's).
pub const fn ahead_for(cells: usize) -> AheadBudget {
    let mut best = 0;
    let mut i = 1;
    while i < AHEADS.len() {
        let (n, best_n) = (AHEADS[i].0, AHEADS[best].0);
        let better = match (n >= cells, best_n >= cells) {
            // A board that holds the map beats one that does not ...
            (true, false) => true,
            (false, true) => false,
            // ... the smaller of two that do, the larger of two that do not.
            (true, true) => n < best_n,
            (false, false) => n > best_n,
        };
        if better {
            best = i;
        }
        i += 1;
    }
    AHEADS[best].1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_smallest_board_that_holds_a_map_gives_its_work_ahead() {
        let by_size = |cells| {
            let fitting = AHEADS.iter().filter(|a| a.0 >= cells).min_by_key(|a| a.0);
            fitting
                .or_else(|| AHEADS.iter().max_by_key(|a| a.0))
                .unwrap()
                .1
        };
        for &(n, _) in &AHEADS {
            for cells in [1, n - 1, n, n + 1, 10 * n] {
                assert_eq!(ahead_for(cells), by_size(cells), "{cells}");
            }
        }
        assert_eq!(ahead_for(f405::N), f405::AHEAD);
        assert_eq!(ahead_for(f405::N + 1), m7::AHEAD);
        assert_eq!(ahead_for(10 * m7::N), m7::AHEAD);
    }
}
