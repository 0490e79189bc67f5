//! Goal policies (Sec. III-C c, IV-B) behind one trait.
//!
//! A [`Policy`] is asked for a [`Choice`] whenever the searcher has no goal.
//! Goal policies return an admissible cluster; RWS returns a primitive and so
//! is asked again at every step.
//!
//! - [`Rws`]: a uniformly random primitive; never reads the belief.
//! - [`Pcss`]: the admissible centroid with the shortest path, i.e. a greedy
//!   nearest-next sweep, coarse to fine through refinement.
//! - [`Bbums`]: `c* = argmax_m w_H H̄_m + w_d (1 - d̄_m) + w_p p̄_m`.
//! - [`Bbdps`]: a Q-map from a [`QNetwork`] over the tensor `T_t`, masked to
//!   the admissible centroids, eq. (q_mask).
//!
//! Every goal policy selects ε-greedily ([`epsilon_greedy`]): with
//! probability ε a uniformly random admissible reachable cluster, otherwise the
//! best-scoring one (lowest index on ties). ε = 0 by default.

use crate::belief::Belief;
use crate::camera::Pose;
use crate::cluster::{Clusters, NO_CLUSTER};
use crate::dqn::MAX_IN;
use crate::grid::{Grid, NEIGHBOURS8};
use crate::motion::Primitive;
use crate::planner::{Planner, UNREACHED};
use crate::rng::Rng;
use crate::tensor::write_tensor_u8;

/// What a policy decided.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Choice {
    /// Execute this primitive now (RWS).
    Primitive(Primitive),
    /// Navigate to this cluster's centroid.
    Goal(u16),
    /// No admissible reachable goal.
    Nothing,
}

/// What a policy may read when it decides.
pub struct Context<
    'a,
    const K: usize,
    const N: usize,
    const W: usize,
    const C: usize,
    const M: usize,
> {
    /// The occupancy grid.
    pub grid: &'a Grid<N, W>,
    /// The belief map.
    pub belief: &'a Belief<K, N, C>,
    /// Clusters and the admissible mask.
    pub clusters: &'a Clusters<N, M>,
    /// Path distance (millicells) from the robot to each centroid, or
    /// [`UNREACHED`].
    pub distances: &'a [u32; M],
    /// The planner, its field computed from the robot's cell (for goal
    /// policies; see [`Policy::uses_goals`]).
    pub planner: &'a Planner<N, W>,
    /// The robot's pose and cell.
    pub pose: Pose,
    /// The robot's cell.
    pub robot_cell: usize,
    /// Tracked index of the target class `κ`.
    pub target: usize,
    /// Exploration rate ε.
    pub epsilon: f32,
}

impl<const K: usize, const N: usize, const W: usize, const C: usize, const M: usize>
    Context<'_, K, N, W, C, M>
{
    /// Whether cluster `m` is admissible and reachable.
    pub fn selectable(&self, m: usize) -> bool {
        self.clusters.is_admissible(m) && self.distances.get(m).is_some_and(|&d| d != UNREACHED)
    }
}

/// A goal-selection policy.
pub trait Policy<const K: usize, const N: usize, const W: usize, const C: usize, const M: usize> {
    /// Decide. Must return only selectable clusters.
    fn choose(&mut self, ctx: &Context<'_, K, N, W, C, M>, rng: &mut Rng) -> Choice;

    /// Whether this policy chooses goals (and so needs path distances in its
    /// context). Policies that return primitives say `false`, and their
    /// context's distances are all [`UNREACHED`].
    fn uses_goals(&self) -> bool {
        true
    }
}

/// ε-greedy over the selectable clusters: with probability `epsilon` a
/// uniform one, else the maximum of `score` (lowest index on ties). Scores
/// that are NaN never win.
pub fn epsilon_greedy<
    const K: usize,
    const N: usize,
    const W: usize,
    const C: usize,
    const M: usize,
>(
    ctx: &Context<'_, K, N, W, C, M>,
    rng: &mut Rng,
    mut score: impl FnMut(usize) -> f32,
) -> Choice {
    let n = (0..ctx.clusters.len())
        .filter(|&m| ctx.selectable(m))
        .count();
    if n == 0 {
        return Choice::Nothing;
    }
    if ctx.epsilon > 0.0 && rng.unit() < ctx.epsilon {
        let pick = rng.below(n as u32) as usize;
        if let Some(m) = (0..ctx.clusters.len())
            .filter(|&m| ctx.selectable(m))
            .nth(pick)
        {
            return Choice::Goal(m as u16);
        }
    }
    let mut best: Option<(usize, f32)> = None;
    for m in (0..ctx.clusters.len()).filter(|&m| ctx.selectable(m)) {
        let s = score(m);
        match best {
            None => best = Some((m, s)),
            Some((_, b)) if s > b || (b.is_nan() && !s.is_nan()) => best = Some((m, s)),
            _ => {}
        }
    }
    best.map_or(Choice::Nothing, |(m, _)| Choice::Goal(m as u16))
}

/// A uniformly random selectable cluster.
pub fn random_selectable<
    const K: usize,
    const N: usize,
    const W: usize,
    const C: usize,
    const M: usize,
>(
    ctx: &Context<'_, K, N, W, C, M>,
    rng: &mut Rng,
) -> Choice {
    let n = (0..ctx.clusters.len())
        .filter(|&m| ctx.selectable(m))
        .count();
    if n == 0 {
        return Choice::Nothing;
    }
    let pick = rng.below(n as u32) as usize;
    match (0..ctx.clusters.len())
        .filter(|&m| ctx.selectable(m))
        .nth(pick)
    {
        Some(m) => Choice::Goal(m as u16),
        None => Choice::Nothing,
    }
}

/// Random Walk Search (Sec. IV-B a).
#[derive(Clone, Copy, Debug, Default)]
pub struct Rws;

impl<const K: usize, const N: usize, const W: usize, const C: usize, const M: usize>
    Policy<K, N, W, C, M> for Rws
{
    fn choose(&mut self, _ctx: &Context<'_, K, N, W, C, M>, rng: &mut Rng) -> Choice {
        Choice::Primitive(Primitive::ALL[rng.below(3) as usize])
    }

    fn uses_goals(&self) -> bool {
        false
    }
}

/// Progressive Cluster Sweep Search (Sec. IV-B b).
#[derive(Clone, Copy, Debug, Default)]
pub struct Pcss;

impl<const K: usize, const N: usize, const W: usize, const C: usize, const M: usize>
    Policy<K, N, W, C, M> for Pcss
{
    fn choose(&mut self, ctx: &Context<'_, K, N, W, C, M>, rng: &mut Rng) -> Choice {
        epsilon_greedy(ctx, rng, |m| -(ctx.distances[m] as f32))
    }
}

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

/// Per-cluster belief summaries used by BBUMS: `(mean entropy, max target
/// posterior, bordering candidate count)`.
pub fn cluster_summaries<
    const K: usize,
    const N: usize,
    const W: usize,
    const C: usize,
    const M: usize,
>(
    ctx: &Context<'_, K, N, W, C, M>,
) -> ([f32; M], [f32; M], [u16; M]) {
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
    pub fn utilities<
        const K: usize,
        const N: usize,
        const W: usize,
        const C: usize,
        const M: usize,
    >(
        &self,
        ctx: &Context<'_, K, N, W, C, M>,
    ) -> [f32; M] {
        let (h, p, _) = cluster_summaries(ctx);
        let mut d = [0.0f32; M];
        for m in 0..ctx.clusters.len().min(M) {
            d[m] = ctx.distances[m] as f32;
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

impl<const K: usize, const N: usize, const W: usize, const C: usize, const M: usize>
    Policy<K, N, W, C, M> for Bbums
{
    fn choose(&mut self, ctx: &Context<'_, K, N, W, C, M>, rng: &mut Rng) -> Choice {
        let u = self.utilities(ctx);
        epsilon_greedy(ctx, rng, |m| u[m])
    }
}

/// A Q-network for BBDPS: maps the tensor `T_t` (`channels()` planes of
/// `width × height` bytes, see [`crate::tensor::write_tensor_u8`]) to a dense
/// Q-map over the grid's cells.
pub trait QNetwork {
    /// Why a forward pass failed.
    type Error;
    /// Input planes the network reads (4 or 5).
    fn channels(&self) -> usize;
    /// Fill `q[..width * height]` from `input`.
    fn q_map(
        &mut self,
        input: &[u8],
        width: u16,
        height: u16,
        q: &mut [f32],
    ) -> Result<(), Self::Error>;
    /// Fill `q[cell]` for every cell in `cells` (other entries of `q` are
    /// unspecified afterwards). BBDPS only reads Q at the selectable
    /// centroids, so a network may skip the rest; the default computes the
    /// dense map.
    fn q_cells(
        &mut self,
        input: &[u8],
        width: u16,
        height: u16,
        cells: &[u16],
        q: &mut [f32],
    ) -> Result<(), Self::Error> {
        let _ = cells;
        self.q_map(input, width, height, q)
    }
}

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

impl<
        Q: QNetwork,
        const K: usize,
        const N: usize,
        const W: usize,
        const C: usize,
        const M: usize,
    > Policy<K, N, W, C, M> for Bbdps<Q, N>
{
    fn choose(&mut self, ctx: &Context<'_, K, N, W, C, M>, rng: &mut Rng) -> Choice {
        let n = ctx.grid.len();
        let ch = self.net.channels();
        // The input planes are packed at stride n (not N) for the network.
        let flat = self.tensor.as_flattened_mut();
        let written = write_tensor_u8(
            ctx.grid,
            ctx.belief,
            ctx.planner,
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
        let mut cells = [0u16; M];
        let mut nc = 0;
        for m in 0..ctx.clusters.len().min(M) {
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
            return epsilon_greedy(&greedy, rng, |m| -(ctx.distances[m] as f32));
        }
        let q = &self.q;
        epsilon_greedy(&greedy, rng, |m| {
            ctx.clusters.centroid(m).map_or(f32::NEG_INFINITY, |c| q[c])
        })
    }
}

/// The method names of Sec. IV-B.
#[derive(Clone, Copy, PartialEq, Eq, Debug, PartialOrd, Ord, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Method {
    /// Random Walk Search.
    Rws = 0,
    /// Progressive Cluster Sweep Search.
    Pcss = 1,
    /// Bayesian Belief-Utility Maximisation Search.
    Bbums = 2,
    /// Bayesian Belief-Driven Policy Search.
    Bbdps = 3,
}

impl Method {
    /// All methods, in the paper's table order.
    pub const ALL: [Method; 4] = [Method::Rws, Method::Pcss, Method::Bbums, Method::Bbdps];

    /// Lower-case name as in the CLI (`rws`, `pcss`, `bbums`, `bbdps`).
    pub fn name(self) -> &'static str {
        match self {
            Method::Rws => "rws",
            Method::Pcss => "pcss",
            Method::Bbums => "bbums",
            Method::Bbdps => "bbdps",
        }
    }

    /// Parse a lower-case name.
    pub fn from_name(s: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == s)
    }

    /// From the wire code.
    pub fn from_code(c: u8) -> Option<Method> {
        Method::ALL.get(c as usize).copied()
    }
}

/// Any of the four policies, chosen at run time (the firmware and the
/// simulator pick the method from their configuration).
#[derive(Clone, Debug)]
pub enum AnyPolicy<Q, const N: usize> {
    /// RWS.
    Rws(Rws),
    /// PCSS.
    Pcss(Pcss),
    /// BBUMS.
    Bbums(Bbums),
    /// BBDPS.
    Bbdps(Bbdps<Q, N>),
}

impl<Q, const N: usize> AnyPolicy<Q, N> {
    /// Which method this is.
    pub fn method(&self) -> Method {
        match self {
            AnyPolicy::Rws(_) => Method::Rws,
            AnyPolicy::Pcss(_) => Method::Pcss,
            AnyPolicy::Bbums(_) => Method::Bbums,
            AnyPolicy::Bbdps(_) => Method::Bbdps,
        }
    }
}

impl<
        Q: QNetwork,
        const K: usize,
        const N: usize,
        const W: usize,
        const C: usize,
        const M: usize,
    > Policy<K, N, W, C, M> for AnyPolicy<Q, N>
{
    fn choose(&mut self, ctx: &Context<'_, K, N, W, C, M>, rng: &mut Rng) -> Choice {
        match self {
            AnyPolicy::Rws(p) => p.choose(ctx, rng),
            AnyPolicy::Pcss(p) => p.choose(ctx, rng),
            AnyPolicy::Bbums(p) => p.choose(ctx, rng),
            AnyPolicy::Bbdps(p) => p.choose(ctx, rng),
        }
    }

    fn uses_goals(&self) -> bool {
        !matches!(self, AnyPolicy::Rws(_))
    }
}

/// A [`QNetwork`] that always fails: for builds without a trained network.
/// BBDPS with it falls back to the nearest admissible centroid.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoNetwork;

impl QNetwork for NoNetwork {
    type Error = ();
    fn channels(&self) -> usize {
        4
    }
    fn q_map(&mut self, _: &[u8], _: u16, _: u16, _: &mut [f32]) -> Result<(), ()> {
        Err(())
    }
}
