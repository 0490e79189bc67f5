//! Compiled capacities: the apartment world of the paper (46 × 46 cells at
//! 0.30 m, 512 candidate cells), and the RAM budget they must fit.
//!
//! The build fails (a `const` assertion) if the application state (int8
//! scratch included) does not fit the STM32F405's SRAM with the reserve
//! below for the stack. `memory-budget.md` has the ELF's sections and the
//! stack high-water mark measured under QEMU.

use crate::app::App;
use crate::policies::Policies;
use objsearch_core::presets;
use objsearch_core::searcher::Searcher;

/// Tracked classes.
pub const K: usize = presets::K;
/// Grid cells (46 × 46).
pub const N: usize = presets::APARTMENT_CELLS;
/// Bit-set words for `N`.
pub const W: usize = presets::APARTMENT_WORDS;
/// Candidate cells.
pub const C: usize = presets::APARTMENT_CANDIDATES;
/// Clusters.
pub const M: usize = presets::M;
/// Largest grid side the DQN runs on (the scratch is sized for a square
/// grid of this side; smaller maps use less).
pub const DQN_SIDE: usize = 46;
/// int8 activation scratch for the larger (5-channel) variant.
pub const SCRATCH: usize = objsearch_core::nn::scratch_len(5, DQN_SIDE, DQN_SIDE);

/// The firmware's searcher type.
pub type FwSearcher = Searcher<Policies, K, N, W, C, M>;

/// SRAM (main RAM) of the STM32F405: 128 KiB at 0x2000_0000.
pub const SRAM: usize = 128 * 1024;
/// Core-coupled RAM: 64 KiB at 0x1000_0000 (CPU only, no DMA).
pub const CCM: usize = 64 * 1024;
/// SRAM the budget keeps free beyond the application state: the server's
/// framing buffers (about 5.5 KiB) and the stack (see `memory-budget.md`).
pub const SRAM_RESERVE: usize = 12 * 1024;
/// The application state (int8 scratch included), one static in SRAM built
/// at compile time (`firmware/src/main.rs`).
pub const APP_BYTES: usize = core::mem::size_of::<App>();
/// Of which the int8 scratch plus the Q accumulators (one per cluster).
pub const SCRATCH_BYTES: usize = SCRATCH + 4 * M;

const _: () = assert!(
    APP_BYTES + SRAM_RESERVE <= SRAM,
    "the application state and int8 scratch do not fit the STM32F405's 128 KiB SRAM"
);

/// Target-exact sizes of the application's parts, in this order, for
/// `scripts/memory-budget.sh` (the firmware puts them in the ELF as the
/// symbol `OBJSEARCH_MEMORY`): the whole app; its searcher; the searcher's
/// belief, planner, clusters and grid; the policy set; of which the BBDPS
/// input tensor and Q-map; of which the int8 scratch and accumulators; the
/// app's detection buffer; and the server's frame decoder.
pub const COMPONENTS: [(&str, usize); 11] = [
    ("App (all application state)", APP_BYTES),
    ("Searcher", core::mem::size_of::<FwSearcher>()),
    (
        "Belief",
        core::mem::size_of::<objsearch_core::Belief<K, N, C>>(),
    ),
    (
        "Planner",
        core::mem::size_of::<objsearch_core::map::planner::Planner<N, W>>(),
    ),
    (
        "Clusters",
        core::mem::size_of::<objsearch_core::map::cluster::Clusters<N, M>>(),
    ),
    ("Grid", core::mem::size_of::<objsearch_core::Grid<N, W>>()),
    ("Policies (4 methods)", core::mem::size_of::<Policies>()),
    (
        "BBDPS tensor + Q-map",
        core::mem::size_of::<Policies>() - core::mem::size_of::<crate::policies::FwNet>(),
    ),
    ("int8 scratch + accumulators", SCRATCH_BYTES),
    (
        "detection buffer",
        core::mem::size_of::<
            [objsearch_core::Detection; objsearch_core::perception::observation::MAX_DETECTIONS],
        >(),
    ),
    (
        "frame decoder",
        core::mem::size_of::<objsearch_core::wire::FrameDecoder<{ objsearch_core::wire::MAX_FRAME }>>(
        ),
    ),
];
