//! Bayesian Belief-Driven Policy Search (Sec. III-C c-d): the masked Q-map
//! of a [`QNetwork`], eq. (q_mask).

use super::tensor::write_tensor_u8;
use super::{epsilon_greedy, random_selectable, Choice, Context, Policy};
use crate::map::cluster::MAX_CLUSTERS;
use crate::nn::arch::MAX_IN;
use crate::nn::QNetwork;
use crate::util::rng::Rng;

/// Bayesian Belief-Driven Policy Search (Sec. III-C c-d): the goal is
/// `argmax` of the masked Q-map, eq. (q_mask), over the admissible centroids.
///
/// Owns its input (`5 × N` bytes) and Q (`N` floats) buffers. If the network
/// fails, it falls back to the nearest admissible centroid (PCSS's choice) and
/// counts the failure.
#[derive(Clone, Debug)]
pub struct Bbdps<Q, const N: usize> {
    /// The network.
    pub net: Q,
    tensor: [[u8; N]; MAX_IN],
    q: [f32; N],
    /// Forward passes that failed.
    pub failures: u32,
}

impl<Q, const N: usize> Bbdps<Q, N> {
    /// Wrap a network.
    pub const fn new(net: Q) -> Self {
        Self {
            net,
            tensor: [[0; N]; MAX_IN],
            q: [0.0; N],
            failures: 0,
        }
    }
    /// The last Q-map. With a network that computes only the requested
    /// cells ([`QNetwork::q_cells`]), only the selectable centroids' entries
    /// are from the last decision.
    pub fn q_values(&self) -> &[f32; N] {
        &self.q
    }
    /// The last input, channel-major; only the first `grid.len()` bytes of
    /// each plane, and only the network's channels, are meaningful.
    pub fn tensor(&self) -> &[[u8; N]; MAX_IN] {
        &self.tensor
    }
}

impl<Q: QNetwork, const K: usize, const N: usize> Policy<K> for Bbdps<Q, N> {
    fn choose(&mut self, ctx: &Context<'_, K>, rng: &mut Rng) -> Choice {
        let n = ctx.grid.len();
        let ch = self.net.channels();
        // The input planes are packed at stride n (not N) for the network.
        let flat = self.tensor.as_flattened_mut();
        let written = write_tensor_u8(
            ctx.grid,
            ctx.belief,
            ctx.robot_field,
            ctx.target,
            ctx.robot_cell,
            ch,
            flat,
        )
        .is_ok();
        // ε is drawn first, so an exploratory decision skips the forward pass.
        if written && ctx.epsilon > 0.0 && rng.unit() < ctx.epsilon {
            return random_selectable(ctx, rng);
        }
        // Q is read only at the selectable clusters' centroids.
        let mut cells = [0u16; MAX_CLUSTERS];
        let mut nc = 0;
        for m in 0..ctx.clusters.len().min(MAX_CLUSTERS) {
            if let (true, Some(c)) = (ctx.selectable(m), ctx.clusters.centroid(m)) {
                cells[nc] = c as u16;
                nc += 1;
            }
        }
        let ok = written
            && self
                .net
                .q_cells(
                    &flat[..ch * n],
                    ctx.grid.width(),
                    ctx.grid.height(),
                    &cells[..nc],
                    &mut self.q[..n],
                )
                .is_ok();
        let greedy = Context {
            epsilon: 0.0,
            ..*ctx
        };
        if !ok {
            self.failures = self.failures.saturating_add(1);
            return epsilon_greedy(&greedy, rng, |m| -(ctx.centroid_distance[m] as f32));
        }
        let q = &self.q;
        epsilon_greedy(&greedy, rng, |m| {
            ctx.clusters.centroid(m).map_or(f32::NEG_INFINITY, |c| q[c])
        })
    }
}
