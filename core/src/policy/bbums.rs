//! Bayesian Belief-Utility Maximisation Search (Sec. IV-B c):
//! `c* = argmax_m w_H H̄_m + w_d (1 - d̄_m) + w_p p̄_m`, with two readings
//! of the paper's "normalized" ([`Normalisation`]).

use super::{epsilon_greedy, Choice, Context, Policy};
use crate::map::cluster::NO_CLUSTER;
use crate::map::grid::NEIGHBOURS8;
use crate::util::rng::Rng;

/// How BBUMS brings `H̄`, `p̄` and `d̄` to a common scale before weighting
/// them. The paper says each is "normalized" (Sec. IV-B c) without saying
/// how; these are the two readings we run.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Normalisation {
    /// `H̄_m` as it is (a mean of normalised entropies, already in
    /// `[0, 1]`); `p̄_m` and `d̄_m` divided by their largest value over the
    /// selectable clusters. Keeps magnitudes: a nearly flat entropy stays a
    /// nearly flat term (so `w_d` dominates, and BBUMS often acts like PCSS).
    Ratio,
    /// Each of `H̄`, `p̄`, `d̄` min-max scaled over the selectable clusters,
    /// `(v − min) / (max − min)` (0 when all are equal): every term spans
    /// `[0, 1]` whenever it differs at all, so the entropy term weighs
    /// `w_H` as much as the distance term weighs `w_d`.
    MinMax,
}

impl Normalisation {
    /// Name in the CLI and tables (`ratio`, `minmax`).
    pub fn name(self) -> &'static str {
        match self {
            Normalisation::Ratio => "ratio",
            Normalisation::MinMax => "minmax",
        }
    }
}

/// BBUMS weights and normalisation (Sec. IV-B c).
#[derive(Clone, Copy, PartialEq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct BbumsWeights {
    /// `w_H`, default 0.4.
    pub entropy: f32,
    /// `w_d`, default 0.5.
    pub distance: f32,
    /// `w_p`, default 0.1.
    pub posterior: f32,
    /// How the three terms are scaled; default [`Normalisation::MinMax`],
    /// the stronger reading on the built-in worlds: over 600 episodes per
    /// world (seeds 2024 and 7) the same success rate within noise
    /// (office 0.93 vs 0.945, apartment 0.99 vs 0.985) and a third / a
    /// fifth fewer actions on joint episodes (office 105 vs 159, apartment
    /// 175–198 vs 221–240). See `docs/results/bbums-readings.md`.
    pub normalisation: Normalisation,
}

impl BbumsWeights {
    /// The defaults: the paper's values where it gives them (see the
    /// fields). A `const`, so that firmware statics can be built at compile
    /// time.
    pub const DEFAULT: Self = Self {
        entropy: 0.4,
        distance: 0.5,
        posterior: 0.1,
        normalisation: Normalisation::MinMax,
    };

    /// The paper's weights with the [`Normalisation::Ratio`] reading.
    pub const RATIO: Self = Self {
        normalisation: Normalisation::Ratio,
        ..Self::DEFAULT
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
/// **Normalisation** ([`Normalisation`]): `H̄_m` is the mean normalised
/// entropy of the cluster's border cells, `p̄_m` their maximum target
/// posterior, `d̄_m` the path distance to its centroid; then either ratios to
/// the largest over the selectable clusters (`H̄` left as it is) or min-max
/// over the selectable clusters. A cluster that borders no candidate cell has
/// `H̄ = p̄ = 0` before scaling.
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
        let scales = self.normalisers(ctx);
        for (m, u) in out.iter_mut().enumerate() {
            *u = if ctx.selectable(m) {
                self.utility(ctx, m, &scales)
            } else {
                0.0
            };
        }
    }

    /// The ranges of `H̄`, max posterior and distance over the selectable
    /// clusters.
    fn normalisers<const K: usize>(&self, ctx: &Context<'_, K>) -> Scales {
        let mut s = Scales {
            h: Range::EMPTY,
            p: Range::EMPTY,
            d: Range::EMPTY,
        };
        for m in 0..ctx.clusters.len().min(M) {
            if ctx.selectable(m) {
                s.h.add(self.entropy[m]);
                s.p.add(self.posterior[m]);
                s.d.add(ctx.centroid_distance[m] as f32);
            }
        }
        s
    }

    fn utility<const K: usize>(&self, ctx: &Context<'_, K>, m: usize, s: &Scales) -> f32 {
        if m >= M {
            return 0.0;
        }
        let w = self.weights;
        let d = ctx.centroid_distance[m] as f32;
        let (h, p) = (self.entropy[m], self.posterior[m]);
        let (h, p, d) = match w.normalisation {
            Normalisation::Ratio => (h, s.p.ratio(p), s.d.ratio(d)),
            Normalisation::MinMax => (s.h.min_max(h), s.p.min_max(p), s.d.min_max(d)),
        };
        w.entropy * h + w.distance * (1.0 - d) + w.posterior * p
    }
}

/// The smallest and largest of a term over the selectable clusters.
#[derive(Clone, Copy, Debug)]
struct Range {
    lo: f32,
    hi: f32,
}

impl Range {
    const EMPTY: Range = Range {
        lo: f32::INFINITY,
        hi: 0.0,
    };

    fn add(&mut self, v: f32) {
        self.lo = self.lo.min(v);
        self.hi = self.hi.max(v);
    }

    /// `v / max` (0 when the largest is 0).
    fn ratio(&self, v: f32) -> f32 {
        if self.hi > 0.0 {
            v / self.hi
        } else {
            0.0
        }
    }

    /// `(v − min) / (max − min)` (0 when all are equal).
    fn min_max(&self, v: f32) -> f32 {
        let span = self.hi - self.lo;
        if span > 0.0 && span.is_finite() {
            ((v - self.lo) / span).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }
}

/// Per-term ranges for one decision.
#[derive(Clone, Copy, Debug)]
struct Scales {
    h: Range,
    p: Range,
    d: Range,
}

impl<const K: usize, const M: usize> Policy<K> for Bbums<M> {
    fn choose(&mut self, ctx: &Context<'_, K>, rng: &mut Rng) -> Choice {
        self.summarise(ctx);
        let scales = self.normalisers(ctx);
        epsilon_greedy(ctx, rng, |m| self.utility(ctx, m, &scales))
    }
}
