//! Compiled capacities: the apartment world of the paper (46 × 46 cells at
//! 0.30 m, 512 candidate cells), and the RAM budget they must fit.
//!
//! The build fails (a `const` assertion) if the application state and the
//! int8 scratch do not fit the STM32F405's memories with the stack reserve
//! below. `memory-budget.md` has the measured numbers.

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
pub const SCRATCH: usize = objsearch_core::dqn::scratch_len(5, DQN_SIDE, DQN_SIDE);

/// The firmware's searcher type.
pub type FwSearcher<'s> = Searcher<Policies<'s>, K, N, W, C, M>;

/// SRAM (main RAM) of the STM32F405: 128 KiB at 0x2000_0000.
pub const SRAM: usize = 128 * 1024;
/// Core-coupled RAM: 64 KiB at 0x1000_0000 (CPU only, no DMA).
pub const CCM: usize = 64 * 1024;
/// Stack beyond the application state that the budget keeps free for call
/// frames (the measured high-water mark is in `memory-budget.md`).
pub const STACK_RESERVE: usize = 16 * 1024;
/// The application state lives in `main`'s frame on the SRAM stack; the int8
/// scratch and accumulators live in CCM.
pub const APP_BYTES: usize = core::mem::size_of::<App<'static>>();
/// The int8 scratch plus accumulators.
pub const CCM_BYTES: usize = SCRATCH + 4 * N;

const _: () = assert!(
    APP_BYTES + STACK_RESERVE <= SRAM,
    "the application state does not fit the STM32F405's 128 KiB SRAM"
);
const _: () = assert!(
    CCM_BYTES <= CCM,
    "the int8 scratch does not fit the STM32F405's 64 KiB CCM"
);
