//! Bayesian Belief-Utility Maximisation Search (Sec. IV-B c):
//! `c* = argmax_m w_H H̄_m + w_d (1 - d̄_m) + w_p p̄_m`.

use super::{epsilon_greedy, Choice, Context, Policy};
use crate::map::cluster::NO_CLUSTER;
use crate::map::grid::NEIGHBOURS8;
use crate::util::rng::Rng;

/// BBUMS weights (Sec. IV-B c).
#[derive(Clone, Copy, PartialEq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct BbumsWeights {
    /// `w_H`, default 0.4.
    pub entropy: f32,
    /// `w_d`, default 0.5.
    pub distance: f32,
    /// `w_p`, default 0.1.
    pub posterior: f32,
}

impl BbumsWeights {
    /// The defaults: the paper's values where it gives them (see the
    /// fields). A `const`, so that firmware statics can be built at compile
    /// time.
    pub const DEFAULT: Self = Self {
        entropy: 0.4,
        distance: 0.5,
        posterior: 0.1,
    };
}

impl Default for BbumsWeights {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Bayesian Belief-Utility Maximisation Search (Sec. IV-B c).
///
/// **Which cells belong to a cluster:** the candidate cells that border it,
/// i.e. that are 8-adjacent to at least one free cell of the cluster (a
/// candidate on a cluster boundary belongs to each cluster it touches). These
/// are the cells the robot sees at close range from inside the cluster.
///
/// **Normalisation:** `H̄_m` is the mean normalised entropy (already in
/// `[0, 1]`); `p̄_m` is the cluster's maximum target posterior divided by the
/// largest over the selectable clusters; `d̄_m` is the path distance divided by
/// the largest over the selectable clusters. Ratios rather than min-max keep
/// magnitudes: with min-max, one detection that lowers the entropy of one of a
/// cluster's forty border cells would swing its entropy term across the whole
/// `[0, w_H]` range and outweigh the posterior term. A cluster that borders no
/// candidate cell has `H̄ = p̄ = 0`.
///
/// **Storage:** the per-cluster sums live in the policy (`10 M` bytes for
/// `M` clusters), not on the stack, so a large `M` costs RAM the budget
/// counts rather than stack it does not.
#[derive(Clone, Debug)]
pub struct Bbums<const M: usize> {
    /// The utility weights.
    pub weights: BbumsWeights,
    /// Per cluster: mean border entropy `H̄_m`, max target posterior, and
    /// border candidate count, from the last [`Bbums::summarise`].
    entropy: [f32; M],
    posterior: [f32; M],
    count: [u16; M],
}

impl<const M: usize> Default for Bbums<M> {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl<const M: usize> Bbums<M> {
    /// BBUMS with the paper's weights.
    pub const DEFAULT: Self = Self::new(BbumsWeights::DEFAULT);

    /// BBUMS with `weights`.
    pub const fn new(weights: BbumsWeights) -> Self {
        Bbums {
            weights,
            entropy: [0.0; M],
            posterior: [0.0; M],
            count: [0; M],
        }
    }

    /// Per-cluster belief summaries: mean entropy, max target posterior and
    /// the number of bordering candidate cells of every selectable cluster
    /// `m < M` ([`Context::selectable`]; the others read 0: the utility
    /// never asks for them, and a cell that borders none is skipped before
    /// its eight `logf`s).
    pub fn summarise<const K: usize>(&mut self, ctx: &Context<'_, K>) {
        self.entropy = [0.0; M];
        self.posterior = [0.0; M];
        self.count = [0; M];
        let mut selectable = [false; M];
        for (m, s) in selectable.iter_mut().enumerate() {
            *s = ctx.selectable(m);
        }
        for (cell, beta) in ctx.belief.iter() {
            let (c, r) = ctx.grid.coords(cell);
            let mut seen = [NO_CLUSTER; 8];
            let mut n_seen = 0;
            // The cell's entropy and posterior, once (eight `logf`s), when
            // its first bordering cluster is found.
            let mut hp: Option<(f32, f32)> = None;
            for (dc, dr) in NEIGHBOURS8 {
                let Some(j) = ctx.grid.index(c + dc, r + dr) else {
                    continue;
                };
                let m = ctx.clusters.label(j);
                if m == NO_CLUSTER || seen[..n_seen].contains(&m) {
                    continue;
                }
                seen[n_seen] = m;
                n_seen += 1;
                let m = m as usize;
                if m < M && selectable[m] {
                    let (h, p) =
                        *hp.get_or_insert_with(|| (beta.entropy(), beta.posterior(ctx.target)));
                    self.entropy[m] += h;
                    self.posterior[m] = self.posterior[m].max(p);
                    self.count[m] = self.count[m].saturating_add(1);
                }
            }
        }
        for m in 0..M {
            if self.count[m] > 0 {
                self.entropy[m] /= self.count[m] as f32;
            }
        }
    }

    /// The last summaries of cluster `m`: `(H̄_m, max posterior, border
    /// candidates)`.
    pub fn summary(&self, m: usize) -> Option<(f32, f32, u16)> {
        Some((*self.entropy.get(m)?, self.posterior[m], self.count[m]))
    }

    /// The BBUMS utility of every cluster into `out[m]` (0 for
    /// non-selectable ones), after summarising.
    pub fn utilities<const K: usize>(&mut self, ctx: &Context<'_, K>, out: &mut [f32]) {
        self.summarise(ctx);
        let (p_hi, d_hi) = self.normalisers(ctx);
        for (m, u) in out.iter_mut().enumerate() {
            *u = if ctx.selectable(m) {
                self.utility(ctx, m, p_hi, d_hi)
            } else {
                0.0
            };
        }
    }

    /// The largest posterior and distance over the selectable clusters.
    fn normalisers<const K: usize>(&self, ctx: &Context<'_, K>) -> (f32, f32) {
        let (mut p_hi, mut d_hi) = (0.0f32, 0.0f32);
        for m in 0..ctx.clusters.len().min(M) {
            if ctx.selectable(m) {
                p_hi = p_hi.max(self.posterior[m]);
                d_hi = d_hi.max(ctx.centroid_distance[m] as f32);
            }
        }
        (p_hi, d_hi)
    }

    fn utility<const K: usize>(&self, ctx: &Context<'_, K>, m: usize, p_hi: f32, d_hi: f32) -> f32 {
        if m >= M {
            return 0.0;
        }
        let w = self.weights;
        let d = ctx.centroid_distance[m] as f32;
        w.entropy * self.entropy[m]
            + w.distance * (1.0 - ratio(d, d_hi))
            + w.posterior * ratio(self.posterior[m], p_hi)
    }
}

fn ratio(v: f32, hi: f32) -> f32 {
    if hi > 0.0 {
        v / hi
    } else {
        0.0
    }
}

impl<const K: usize, const M: usize> Policy<K> for Bbums<M> {
    fn choose(&mut self, ctx: &Context<'_, K>, rng: &mut Rng) -> Choice {
        self.summarise(ctx);
        let (p_hi, d_hi) = self.normalisers(ctx);
        epsilon_greedy(ctx, rng, |m| self.utility(ctx, m, p_hi, d_hi))
    }
}
