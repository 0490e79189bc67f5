//! Random Walk Search (Sec. IV-B a): a uniformly random primitive.

use super::{Choice, Context, Policy};
use crate::motion::Primitive;
use crate::util::rng::Rng;

/// Random Walk Search (Sec. IV-B a).
#[derive(Clone, Copy, Debug, Default)]
pub struct Rws;

impl<const K: usize> Policy<K> for Rws {
    fn choose(&mut self, _ctx: &Context<'_, K>, rng: &mut Rng) -> Choice {
        Choice::Primitive(Primitive::ALL[rng.below(3) as usize])
    }

    fn uses_goals(&self) -> bool {
        false
    }
}
