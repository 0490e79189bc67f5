//! The belief layer (Sec. III-B): Dirichlet parameters per candidate cell
//! ([`dirichlet`]), observation vectors ([`evidence`], eq. (obs_from_det)),
//! Kaplan's conservative update ([`fusion`], eq. (kaplan_update)) and the
//! belief map over the grid's candidate cells ([`map`]).
//!
//! Depends on [`crate::map`] (the grid says which cells are candidates).

pub mod dirichlet;
pub mod evidence;
pub mod fusion;
pub mod map;

pub use dirichlet::Dirichlet;
pub use map::{Belief, BeliefError, BeliefMut, BeliefRef, SlotIndex, MAX_SLOTS};
