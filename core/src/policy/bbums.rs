//! Bayesian Belief-Utility Maximisation Search (Sec. IV-B c):
//! `c* = argmax_m w_H H̄_m + w_d (1 - d̄_m) + w_p p̄_m`.

use super::{epsilon_greedy, Choice, Context, Policy};
use crate::map::cluster::{MAX_CLUSTERS, NO_CLUSTER};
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
#[derive(Clone, Copy, Debug, Default)]
pub struct Bbums {
    /// The utility weights.
    pub weights: BbumsWeights,
}

impl Bbums {
    /// BBUMS with the paper's weights.
    pub const DEFAULT: Self = Bbums {
        weights: BbumsWeights::DEFAULT,
    };
}

/// Per-cluster summaries, indexed by cluster (at most [`MAX_CLUSTERS`]).
pub type PerCluster<T> = [T; MAX_CLUSTERS];

/// Per-cluster belief summaries used by BBUMS: `(mean entropy, max target
/// posterior, bordering candidate count)`.
pub fn cluster_summaries<const K: usize>(
    ctx: &Context<'_, K>,
) -> (PerCluster<f32>, PerCluster<f32>, PerCluster<u16>) {
    const M: usize = MAX_CLUSTERS;
    let mut h_sum = [0.0f32; M];
    let mut p_max = [0.0f32; M];
    let mut count = [0u16; M];
    for (cell, beta) in ctx.belief.iter() {
        let (c, r) = ctx.grid.coords(cell);
        let mut seen = [NO_CLUSTER; 8];
        let mut n_seen = 0;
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
            if m < M {
                h_sum[m] += beta.entropy();
                p_max[m] = p_max[m].max(beta.posterior(ctx.target));
                count[m] = count[m].saturating_add(1);
            }
        }
    }
    for m in 0..M {
        if count[m] > 0 {
            h_sum[m] /= count[m] as f32;
        }
    }
    (h_sum, p_max, count)
}

fn max_over(values: &[f32], selectable: impl Fn(usize) -> bool) -> f32 {
    let mut hi = 0.0f32;
    for (m, &v) in values.iter().enumerate() {
        if selectable(m) && v > hi {
            hi = v;
        }
    }
    hi
}

fn ratio(v: f32, hi: f32) -> f32 {
    if hi > 0.0 {
        v / hi
    } else {
        0.0
    }
}

impl Bbums {
    /// The BBUMS utility of every cluster (0 for non-selectable ones).
    pub fn utilities<const K: usize>(&self, ctx: &Context<'_, K>) -> PerCluster<f32> {
        const M: usize = MAX_CLUSTERS;
        let (h, p, _) = cluster_summaries(ctx);
        let mut d = [0.0f32; M];
        for m in 0..ctx.clusters.len().min(M) {
            d[m] = ctx.centroid_distance[m] as f32;
        }
        let sel = |m: usize| ctx.selectable(m);
        let (p_hi, d_hi) = (max_over(&p, sel), max_over(&d, sel));
        let w = self.weights;
        let mut u = [0.0f32; M];
        for m in 0..ctx.clusters.len().min(M) {
            if sel(m) {
                u[m] = w.entropy * h[m]
                    + w.distance * (1.0 - ratio(d[m], d_hi))
                    + w.posterior * ratio(p[m], p_hi);
            }
        }
        u
    }
}

impl<const K: usize> Policy<K> for Bbums {
    fn choose(&mut self, ctx: &Context<'_, K>, rng: &mut Rng) -> Choice {
        let u = self.utilities(ctx);
        epsilon_greedy(ctx, rng, |m| u[m])
    }
}
