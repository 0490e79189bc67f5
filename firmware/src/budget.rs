//! The RAM budget: the STM32F405's memories, the compile-time check that the
//! application state fits them, and the sizes of its parts.
//!
//! The build fails (a `const` assertion) if the application state (int8
//! scratch included) does not fit the STM32F405's SRAM with
//! [`SRAM_RESERVE`] left for the stack. `memory-budget.md` has the ELF's
//! sections and the stack high-water mark measured under QEMU. This module
//! sits on top of the others: it only measures them.

use crate::app::{App, FwSearcher};
use crate::capacity::{C, K, M, N, SCRATCH, W};
use crate::policies::{FwNet, Policies};
use core::mem::size_of;
use objsearch_core::map::cluster::Clusters;
use objsearch_core::map::planner::Planner;
use objsearch_core::perception::observation::MAX_DETECTIONS;
use objsearch_core::wire::{FrameDecoder, MAX_FRAME};
use objsearch_core::{Belief, Detection, Grid};

/// SRAM (main RAM) of the STM32F405: 128 KiB at 0x2000_0000.
pub const SRAM: usize = 128 * 1024;
/// Core-coupled RAM: 64 KiB at 0x1000_0000 (CPU only, no DMA).
pub const CCM: usize = 64 * 1024;
/// SRAM the budget keeps free beyond the application state: the server's
/// framing buffers (about 5.5 KiB) and the stack (see `memory-budget.md`).
pub const SRAM_RESERVE: usize = 12 * 1024;
/// The application state (int8 scratch included), one static in SRAM built
/// at compile time (`firmware/src/main.rs`).
pub const APP_BYTES: usize = size_of::<App>();
/// Of which the int8 scratch plus the Q accumulators (one per cluster).
pub const SCRATCH_BYTES: usize = SCRATCH + 4 * M;

const _: () = assert!(
    APP_BYTES + SRAM_RESERVE <= SRAM,
    "the application state and int8 scratch do not fit the STM32F405's 128 KiB SRAM"
);

/// Target-exact sizes of the application's parts, in this order, for
/// `scripts/memory-budget.sh` (the firmware puts them in the ELF as the
/// symbol `OBJSEARCH_MEMORY`, and `scripts/memory_budget.py` names them in
/// the same order): the whole app; its searcher; the searcher's belief,
/// planner, clusters and grid; the policy set; of which the BBDPS input
/// tensor and Q-map; of which the int8 scratch and accumulators; the app's
/// detection buffer; and the server's frame decoder.
pub const COMPONENTS: [(&str, usize); 11] = [
    ("App (all application state)", APP_BYTES),
    ("Searcher", size_of::<FwSearcher>()),
    ("Belief", size_of::<Belief<K, W, C>>()),
    ("Planner", size_of::<Planner<N, W>>()),
    ("Clusters", size_of::<Clusters<N, M>>()),
    ("Grid", size_of::<Grid<N, W>>()),
    ("Policies (4 methods)", size_of::<Policies>()),
    (
        "BBDPS tensor + Q-map",
        size_of::<Policies>() - size_of::<FwNet>(),
    ),
    ("int8 scratch + accumulators", SCRATCH_BYTES),
    ("detection buffer", size_of::<[Detection; MAX_DETECTIONS]>()),
    ("frame decoder", size_of::<FrameDecoder<MAX_FRAME>>()),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_parts_nest_inside_the_app() {
        let size = |name: &str| COMPONENTS.iter().find(|c| c.0 == name).unwrap().1;
        let searcher = size("Searcher");
        assert!(searcher < APP_BYTES);
        let parts = [
            "Belief",
            "Planner",
            "Clusters",
            "Grid",
            "Policies (4 methods)",
        ];
        assert!(parts.iter().map(|p| size(p)).sum::<usize>() <= searcher);
        assert!(SCRATCH_BYTES < size_of::<FwNet>());
        assert!(size("detection buffer") < APP_BYTES - searcher);
    }
}
