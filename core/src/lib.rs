//! # objsearch-core
//!
//! The onboard half of object search, after "Integrating Deep RL and Bayesian
//! Inference for ObjectNav in Mobile Robotics" (`shared/paper/bbdps-paper.tex`).
//!
//! `#![no_std]`, no `alloc`, no `unsafe` (but one Arm `SMLAD` in [`dsp`],
//! behind the `arm-dsp` feature). Every buffer is either a const-generic
//! array inside a struct or a slice the caller passes in, so the same code runs
//! on a host and on a Cortex-M4F with its memory fixed at link time.
//!
//! One concept per module, named after the paper:
//!
//! | module | paper | what |
//! |---|---|---|
//! | [`grid`] | Sec. III, IV-A | occupancy grid `M`, reachable free cells `F`, candidate cells |
//! | [`calibration`] | Sec. III-A | temperature-scaled softmax |
//! | [`classes`] | Sec. III-A | folding the detector's 80 COCO labels into `K` tracked classes |
//! | [`camera`] | Sec. III-A | pinhole back-projection of a detection into the grid |
//! | [`visibility`] | Sec. III-B a | the candidate cells visible from a pose |
//! | [`evidence`] | Sec. III-B a, eq. (obs_from_det) | observation vectors `o` |
//! | [`fusion`] | Sec. III-B b, eq. (kaplan_update) | Kaplan's conservative Dirichlet update |
//! | [`belief`] | Sec. III-B | the Dirichlet belief map `B`, posterior mean, entropy |
//! | [`observation`] | Sec. III-A/B | one camera frame: projection, visibility, evidence, fusion |
//! | [`cluster`] | Sec. III-C b | free-space clusters, progressive refinement, admissible mask |
//! | [`planner`], [`motion`] | Sec. III-C d | shortest paths and motion primitives |
//! | [`policy`] | Sec. III-C c, IV-B | RWS, PCSS, BBUMS, BBDPS behind one trait |
//! | [`tensor`] | Sec. III-C a | the DQN input `T_t` and the admissible mask |
//! | [`dqn`], [`weights`] | Sec. III-C c | the Q-network, its int8 engine and weights file |
//! | [`dsp`] | – | two-lane 16-bit multiply-accumulate (`SMLAD`) for the engine |
//! | [`searcher`] | Sec. III-C d, IV-A | the search state machine |
//! | [`protocol`] | – | the serial wire protocol (COBS + CRC framed postcard) |
//!
//! Determinism: all transcendental functions come from `libm`, no fused
//! multiply-add is requested anywhere, and every loop runs in index order, so
//! x86_64 and thumbv7em produce bit-identical results (see `README.md`).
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
pub mod bitset;
pub mod calibration;
pub mod camera;
pub mod classes;
pub mod cluster;
pub mod dqn;
pub mod dsp;
pub mod evidence;
pub mod fusion;
pub mod grid;
pub mod motion;
pub mod observation;
pub mod planner;
pub mod policy;
pub mod protocol;
pub mod rng;
pub mod searcher;
pub mod tensor;
pub mod visibility;
pub mod weights;

pub use belief::{Belief, BeliefError, Dirichlet};
pub use camera::{Camera, CameraMount, Intrinsics, Pose};
pub use classes::{ClassMap, COCO_CLASSES, NUM_COCO};
pub use evidence::{Evidence, EvidenceConfig};
pub use grid::{Cell, CellState, Grid, GridError};
pub use observation::{Detection, DropReason, FrameReport, PerceptionConfig, UpdateError};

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
    use crate::words_for;

    /// Tracked classes in the presets: the paper's six targets.
    pub const K: usize = 6;
    /// The COCO ids of the tracked classes: the union of the paper's training
    /// and evaluation targets (Sec. IV-C): potted plant, laptop, teddy bear,
    /// tv, couch, toilet. The simulator and the firmware share this order.
    pub const TRACKED: [u8; K] = [58, 63, 77, 62, 57, 61];
    /// Cluster capacity.
    pub const M: usize = crate::cluster::MAX_CLUSTERS;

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
}
