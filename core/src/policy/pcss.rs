//! Progressive Cluster Sweep Search (Sec. IV-B b): the nearest admissible
//! centroid, a greedy sweep coarse to fine through refinement.

use super::{epsilon_greedy, Choice, Context, Policy};
use crate::util::rng::Rng;

/// Progressive Cluster Sweep Search (Sec. IV-B b).
#[derive(Clone, Copy, Debug, Default)]
pub struct Pcss;

impl<const K: usize> Policy<K> for Pcss {
    fn choose(&mut self, ctx: &Context<'_, K>, rng: &mut Rng) -> Choice {
        epsilon_greedy(ctx, rng, |m| -(ctx.centroid_distance[m] as f32))
    }
}
