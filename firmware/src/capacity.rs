//! Compiled capacities: the apartment world of the paper (46 × 46 cells at
//! 0.30 m, 512 candidate cells). Plain constants, at the bottom of the
//! firmware's module graph: the policy set and the application size their
//! storage from them, and [`crate::budget`] checks that the result fits the
//! MCU's RAM.

use objsearch_core::nn::scratch_len;
use objsearch_core::presets;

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
/// int8 activation scratch for the larger (5-channel) variant, asked
/// about every cluster's centroid.
pub const SCRATCH: usize = scratch_len(5, DQN_SIDE, DQN_SIDE, M);
