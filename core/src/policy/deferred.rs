//! A policy that hands every decision to the searcher's caller
//! ([`Policy::defers`]): the searcher returns
//! [`Step::Decide`](crate::searcher::Step::Decide) where it would ask a
//! policy, with the same context BBDPS would read (the robot's whole
//! distance field, so the tensor `T_t` is BBDPS's), and the caller answers
//! with [`Searcher::choose`](crate::searcher::Searcher::choose). This is how
//! a DQN is trained on the decision process of Sec. III-C d, and how a
//! policy outside the core (Python, a planner) chooses goals, without
//! pausing a thread inside a network call.

use super::{Choice, Context, Policy};
use crate::util::rng::Rng;

/// The caller decides ([`Policy::defers`]); draws nothing from the RNG.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Deferred;

impl<const K: usize> Policy<K> for Deferred {
    /// Never called by the searcher (the decision is handed out); as a
    /// plain policy it has no choice to make.
    fn choose(&mut self, _ctx: &Context<'_, K>, _rng: &mut Rng) -> Choice {
        Choice::Nothing
    }

    fn reads_robot_field(&self) -> bool {
        true
    }

    fn defers(&self) -> bool {
        true
    }
}
