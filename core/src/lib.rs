//! # objsearch-core
//!
//! The onboard half of object search, after "Integrating Deep RL and Bayesian
//! Inference for ObjectNav in Mobile Robotics" (`shared/paper/bbdps-paper.tex`).
//!
//! `#![no_std]`, no `alloc`, no `unsafe` (but one Arm `SMLAD` in [`nn::kernels`],
//! behind the `arm-dsp` feature). Every buffer is either a const-generic
//! array inside a struct or a slice the caller passes in, so the same code runs
//! on a host and on a Cortex-M4F with its memory fixed at link time.
//!
//! The modules are the paper's layers, each a folder whose modules depend
//! only on the layers listed before it (no cycles):
//!
//! | layer | paper | what |
//! |---|---|---|
//! | [`util`] | – | seeded RNG (PCG32), CRC-32 |
//! | [`map`] | Sec. III, III-C b, III-C d | occupancy grid `M`, reachable `F`, candidate cells, pose, Dijkstra planner, free-space clusters |
//! | [`belief`] | Sec. III-B, eqs. (obs_from_det), (kaplan_update) | Dirichlet per candidate cell, evidence, Kaplan fusion, the belief map `B` |
//! | [`perception`] | Sec. III-A, III-B a | temperature softmax, COCO→K classes, camera, visibility, the per-frame update |
//! | [`nn`] | Sec. III-C c | the Q-network: architecture, int8 weights file, int8 engine, `SMLAD` kernels |
//! | [`motion`] | Sec. III-C d | motion primitives and steering |
//! | [`policy`] | Sec. III-C a/c, IV-B | RWS, PCSS, BBUMS, BBDPS behind one trait, the tensor `T_t` |
//! | [`searcher`] | Sec. III-C d, IV-A | the search state machine |
//! | [`wire`] | – | the serial wire protocol (messages; COBS + CRC framing) |
//!
//! Determinism: all transcendental functions come from `libm`, no fused
//! multiply-add is requested anywhere, and every loop runs in index order, so
//! x86_64 and thumbv7em produce bit-identical results (see `docs/design/determinism.md`).
#![no_std]
// `unsafe` only in `dsp`, for one Arm DSP instruction behind a feature.
#![deny(unsafe_code)]
#![warn(missing_docs)]
// `!(x > 0.0)` is how this crate rejects NaN along with non-positive values;
// clippy's rewrites of it would let NaN through.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::nonminimal_bool)]
// Index loops over parallel fixed-size arrays read more plainly than zips.
#![allow(clippy::needless_range_loop)]

pub mod belief;
pub mod map;
pub mod motion;
pub mod nn;
pub mod perception;
pub mod policy;
pub mod searcher;
pub mod util;
pub mod wire;

pub use belief::evidence::{Evidence, EvidenceConfig};
pub use belief::{Belief, BeliefError, Dirichlet};
pub use map::grid::{Cell, CellState, Grid, GridError};
pub use map::pose::Pose;
pub use nn::WeightsName;
pub use perception::camera::{Camera, CameraMount, Intrinsics};
pub use perception::classes::{ClassMap, COCO_CLASSES, NUM_COCO};
pub use perception::observation::{
    Detection, DropReason, FrameReport, PerceptionConfig, UpdateError,
};
pub use searcher::{SearchConfig, SearchError, Searcher, Step};

/// Number of `u32` words a [`bitset::BitSet`] needs for `cells` cells.
///
/// Stable Rust cannot compute array lengths from a const generic, so types that
/// hold both per-cell arrays (`N` entries) and bit sets (`W` words) take both,
/// and check `W == words_for(N)` when they are built.
pub const fn words_for(cells: usize) -> usize {
    cells.div_ceil(32)
}

/// Compiled capacities for the paper's two scenes (see `memory-budget.md`).
pub mod presets {
    use crate::map::grid::Grid;
    use crate::searcher::Searcher;
    use crate::words_for;

    /// Tracked classes in the presets: the paper's six targets.
    pub const K: usize = 6;
    /// The COCO ids of the tracked classes: the union of the paper's training
    /// and evaluation targets (Sec. IV-C): potted plant, laptop, teddy bear,
    /// tv, couch, toilet. The simulator and the firmware share this order.
    pub const TRACKED: [u8; K] = {
        use crate::perception::classes::coco::*;
        [POTTED_PLANT, LAPTOP, TEDDY_BEAR, TV, COUCH, TOILET]
    };
    /// Cluster capacity.
    pub const M: usize = crate::map::cluster::MAX_CLUSTERS;

    /// Office grid: 33 × 20 cells at 0.30 m.
    pub const OFFICE_CELLS: usize = 33 * 20;
    /// Office bit-set words.
    pub const OFFICE_WORDS: usize = words_for(OFFICE_CELLS);
    /// Office candidate capacity (the built-in office has 198).
    pub const OFFICE_CANDIDATES: usize = 256;

    /// Apartment grid: 46 × 46 cells at 0.30 m.
    pub const APARTMENT_CELLS: usize = 46 * 46;
    /// Apartment bit-set words.
    pub const APARTMENT_WORDS: usize = words_for(APARTMENT_CELLS);
    /// Apartment candidate capacity (the built-in apartment has 468).
    pub const APARTMENT_CANDIDATES: usize = 512;

    /// The office grid type: `N` and `W` filled in.
    pub type OfficeGrid = Grid<OFFICE_CELLS, OFFICE_WORDS>;
    /// The office searcher type for policy `P`.
    pub type OfficeSearcher<P> = Searcher<P, K, OFFICE_CELLS, OFFICE_WORDS, OFFICE_CANDIDATES, M>;
    /// The apartment grid type.
    pub type ApartmentGrid = Grid<APARTMENT_CELLS, APARTMENT_WORDS>;
    /// The apartment searcher type for policy `P`.
    pub type ApartmentSearcher<P> =
        Searcher<P, K, APARTMENT_CELLS, APARTMENT_WORDS, APARTMENT_CANDIDATES, M>;
}

/// The README's examples, compiled and run as doctests (`cargo test --doc`).
#[cfg(doctest)]
#[doc = include_str!("../../README.md")]
pub struct ReadmeDoctests;
