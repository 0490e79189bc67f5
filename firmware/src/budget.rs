//! The RAM budget per board: its memories, the compile-time check that the
//! application state fits them, and the sizes of its parts.
//!
//! The build fails (a `const` assertion) if a board's application state
//! (int8 scratch included) does not fit its SRAM with the board's stack
//! reserve left; every board is checked in every build for the MCU,
//! whichever the binary is for. The memories and the reserve come from the
//! board folders (`firmware/boards/<board>/memory.x`, `board.toml`). `memory-budget.md` has the ELFs' sections and the stack
//! high-water marks measured under QEMU. This module sits on top of the
//! others: it only measures them.

use crate::app::{App, FwSearcher};
use crate::capacity::K;
use crate::policies::{FwNet, Policies};
use core::mem::size_of;
use objsearch_core::map::cluster::Clusters;
use objsearch_core::map::planner::Planner;
use objsearch_core::perception::observation::MAX_DETECTIONS;
use objsearch_core::wire::{FrameDecoder, MAX_FRAME};
use objsearch_core::{Belief, Detection, Grid};

/// How many parts [`components`] names.
pub const PARTS: usize = 11;

/// Target-exact sizes of an application's parts, in this order, for
/// `scripts/memory-budget.sh` (the firmware puts them in the ELF as the
/// symbol `OBJSEARCH_MEMORY`, and `scripts/memory_budget.py` names them in
/// the same order): the whole app; its searcher; the searcher's belief,
/// planner, clusters and grid; the policy set; of which the BBDPS input
/// tensor and Q-map; of which the int8 scratch and accumulators; the app's
/// detection buffer; and the server's frame decoder. Generic over the
/// board's capacities (the parameters of [`App`]).
pub const fn components<
    const N: usize,
    const W: usize,
    const C: usize,
    const M: usize,
    const S: usize,
    const MB: usize,
>() -> [(&'static str, usize); PARTS] {
    [
        (
            "App (all application state)",
            size_of::<App<N, W, C, M, S, MB>>(),
        ),
        ("Searcher", size_of::<FwSearcher<N, W, C, M, S>>()),
        ("Belief", size_of::<Belief<K, W, C>>()),
        ("Planner", size_of::<Planner<N, W>>()),
        ("Clusters", size_of::<Clusters<N, M>>()),
        ("Grid", size_of::<Grid<N, W>>()),
        ("Policies (4 methods)", size_of::<Policies<M, S>>()),
        (
            "BBDPS and BBUMS per-cluster arrays",
            size_of::<Policies<M, S>>() - size_of::<FwNet<M, S>>(),
        ),
        ("int8 scratch + accumulators", S + 4 * M),
        ("detection buffer", size_of::<[Detection; MAX_DETECTIONS]>()),
        ("frame decoder", size_of::<FrameDecoder<MAX_FRAME>>()),
    ]
}

/// The body of a board's module: its memories, the compile-time check and
/// the sizes of its parts. `$OUT_DIR/budget.rs` calls it once per board
/// folder, with its `memory.x`'s RAM length and its `board.toml`'s
/// `stack_reserve`.
macro_rules! board_budget {
    (name: $name:ident, sram: $sram:literal, stack_reserve: $reserve:literal) => {
        use crate::capacity::M;
        use core::mem::size_of;

        use crate::capacity::$name as cap;
        /// SRAM (`memory.x`'s RAM).
        pub const SRAM: usize = $sram;
        /// SRAM the budget keeps free beyond the whole static for the stack
        /// (`board.toml`'s `stack_reserve`, with the measurement behind it).
        pub const SRAM_RESERVE: usize = $reserve;
        /// The application state (int8 scratch included), one static in
        /// SRAM built at compile time (`firmware/src/main.rs`).
        pub const APP_BYTES: usize = size_of::<crate::boards::$name::App>();
        /// The whole static: the application and the server's frame buffers
        /// (`crate::boards::<board>::Server`, what `firmware/src/main.rs`
        /// holds).
        pub const SERVER_BYTES: usize = size_of::<crate::boards::$name::Server>();
        /// Of which the int8 scratch plus the Q accumulators (one per
        /// cluster).
        pub const SCRATCH_BYTES: usize = cap::SCRATCH + 4 * M;
        /// The parts of [`APP_BYTES`] ([`super::components`]).
        pub const COMPONENTS: [(&str, usize); super::PARTS] = super::components::<
            { cap::N },
            { cap::W },
            { cap::C },
            M,
            { cap::SCRATCH },
            { cap::MAP_BYTES },
        >();

        // On the board's target only: the host links this crate too
        // (in-process firmware), and there `usize` is 8 bytes.
        #[cfg(target_arch = "arm")]
        const _: () = assert!(
            SERVER_BYTES + SRAM_RESERVE <= SRAM,
            concat!(
                "the ",
                stringify!($name),
                " application state and int8 scratch do not fit its SRAM with its stack \
                 reserve: lower grid_side in firmware/boards/",
                stringify!($name),
                "/board.toml (or its stack_reserve)"
            )
        );
    };
}

// One module per board folder (`pub mod f405 { board_budget! { .. } }`,
// ...) and `pub use <board> as selected`.
include!(concat!(env!("OUT_DIR"), "/budget.rs"));

#[cfg(test)]
mod tests {
    use super::*;

    fn check_nesting(components: &[(&str, usize); PARTS], app: usize, scratch: usize, net: usize) {
        let size = |name: &str| components.iter().find(|c| c.0 == name).unwrap().1;
        assert_eq!(size("App (all application state)"), app);
        let searcher = size("Searcher");
        assert!(searcher < app);
        let parts = [
            "Belief",
            "Planner",
            "Clusters",
            "Grid",
            "Policies (4 methods)",
        ];
        assert!(parts.iter().map(|p| size(p)).sum::<usize>() <= searcher);
        assert!(scratch < net);
        assert!(size("detection buffer") < app - searcher);
    }

    #[test]
    fn the_parts_nest_inside_the_app_on_both_boards() {
        check_nesting(
            &f405::COMPONENTS,
            f405::APP_BYTES,
            f405::SCRATCH_BYTES,
            size_of::<crate::boards::f405::Net>(),
        );
        check_nesting(
            &m7::COMPONENTS,
            m7::APP_BYTES,
            m7::SCRATCH_BYTES,
            size_of::<crate::boards::m7::Net>(),
        );
    }
}
