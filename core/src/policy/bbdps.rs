//! Bayesian Belief-Driven Policy Search (Sec. III-C c-d): the masked Q-map
//! of a [`QNetwork`], eq. (q_mask).

use super::tensor::TensorRows;
use super::{epsilon_greedy, random_selectable, Choice, Context, Policy};
use crate::nn::QNetwork;
use crate::util::rng::Rng;

/// Bayesian Belief-Driven Policy Search (Sec. III-C c-d): the goal is
/// `argmax` of the masked Q-map, eq. (q_mask), over the admissible centroids.
///
/// Eq. (q_mask) sets Q to −∞ outside the admissible centroids, so only Q at
/// those centroids matters: the network is asked for them alone
/// ([`QNetwork::q_cells`]), and it reads the tensor `T_t` a row at a time
/// ([`TensorRows`]). So BBDPS owns no per-cell buffer: its memory is the
/// network's scratch plus a cell and a Q value per cluster (`6 M` bytes). If the network fails, it
/// falls back to the nearest admissible centroid (PCSS's choice) and counts
/// the failure.
#[derive(Clone, Debug)]
pub struct Bbdps<Q, const M: usize> {
    /// The network.
    pub net: Q,
    /// The centroids asked for at the last decision, and their Q values.
    cells: [u16; M],
    q: [f32; M],
    asked: usize,
    /// Forward passes that failed.
    pub failures: u32,
}

impl<Q, const M: usize> Bbdps<Q, M> {
    /// Wrap a network.
    pub const fn new(net: Q) -> Self {
        Self {
            net,
            cells: [0; M],
            q: [0.0; M],
            asked: 0,
            failures: 0,
        }
    }
    /// The last decision's selectable centroids (cells) and their Q values
    /// (meaningful only if that forward pass succeeded).
    pub fn q_values(&self) -> impl Iterator<Item = (usize, f32)> + '_ {
        self.cells[..self.asked]
            .iter()
            .zip(&self.q[..self.asked])
            .map(|(&c, &q)| (c as usize, q))
    }
}

impl<Q: QNetwork, const K: usize, const M: usize> Policy<K> for Bbdps<Q, M> {
    fn reads_robot_field(&self) -> bool {
        true
    }

    fn choose(&mut self, ctx: &Context<'_, K>, rng: &mut Rng) -> Choice {
        let tensor = TensorRows::new(
            ctx.grid,
            ctx.belief,
            ctx.robot_field,
            ctx.target,
            ctx.robot_cell,
            self.net.channels(),
        );
        // ε is drawn first, so an exploratory decision skips the forward pass.
        if tensor.is_ok() && ctx.epsilon > 0.0 && rng.unit() < ctx.epsilon {
            return random_selectable(ctx, rng);
        }
        // Q is read only at the selectable clusters' centroids; `slot[m]`
        // is cluster m's index among them.
        let mut slot = [u16::MAX; M];
        let mut nc = 0;
        for m in 0..ctx.clusters.len().min(M) {
            if let (true, Some(c)) = (ctx.selectable(m), ctx.clusters.centroid(m)) {
                self.cells[nc] = c as u16;
                slot[m] = nc as u16;
                nc += 1;
            }
        }
        self.asked = nc;
        let ok = match &tensor {
            Ok(t) => self
                .net
                .q_cells(
                    t,
                    ctx.grid.width(),
                    ctx.grid.height(),
                    &self.cells[..nc],
                    &mut self.q[..nc],
                )
                .is_ok(),
            Err(_) => false,
        };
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
            slot.get(m)
                .and_then(|&s| q.get(s as usize))
                .copied()
                .unwrap_or(f32::NEG_INFINITY)
        })
    }
}
