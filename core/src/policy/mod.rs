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
//! - [`Deferred`]: no choice of its own: the searcher hands each decision to
//!   its caller (training environments, policies outside the core).
//!
//! Every goal policy selects ε-greedily ([`epsilon_greedy`]): with
//! probability ε a uniformly random admissible reachable cluster, otherwise the
//! best-scoring one (lowest index on ties). ε = 0 by default.

use crate::belief::BeliefRef;
use crate::map::cluster::{ClusterId, ClustersRef};
use crate::map::grid::{CellId, GridRef};
use crate::map::planner::{FieldRef, UNREACHED};
use crate::map::pose::Pose;
use crate::motion::Primitive;
use crate::util::rng::Rng;

pub mod bbdps;
pub mod bbums;
pub mod deferred;
pub mod pcss;
pub mod rws;
pub mod tensor;

/// The network interface BBDPS uses (defined in the network layer).
pub use crate::nn::{NoNetwork, QNetwork};
pub use bbdps::Bbdps;
pub use bbums::{Bbums, BbumsWeights, Normalisation};
pub use deferred::Deferred;
pub use pcss::Pcss;
pub use rws::Rws;

/// What a policy decided.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Choice {
    /// Execute this primitive now (RWS).
    Primitive(Primitive),
    /// Navigate to this cluster's centroid.
    Goal(ClusterId),
    /// No admissible reachable goal.
    Nothing,
}

/// What a policy may read when it decides: borrowed, capacity-free views of
/// the searcher's state. `K` is the model's class count, not a capacity.
#[derive(Clone, Copy)]
pub struct Context<'a, const K: usize> {
    /// The occupancy grid.
    pub grid: GridRef<'a>,
    /// The belief map.
    pub belief: BeliefRef<'a, K>,
    /// Clusters and the admissible mask.
    pub clusters: ClustersRef<'a>,
    /// Path distance (millicells) from the robot to each cluster's centroid,
    /// or [`UNREACHED`] (all [`UNREACHED`] for policies that do not
    /// [`Policy::uses_goals`]).
    pub centroid_distance: &'a [u32],
    /// The distance field from the robot's cell, for goal policies: all of
    /// it for those that [`Policy::reads_robot_field`] (the geodesic
    /// channel of BBDPS's tensor), else exact out to the farthest admissible
    /// centroid ([`FieldRef::covers`]).
    pub robot_field: FieldRef<'a>,
    /// The robot's pose.
    pub pose: Pose,
    /// The robot's cell.
    pub robot_cell: CellId,
    /// Tracked index of the target class `κ`.
    pub target: usize,
    /// Exploration rate ε.
    pub epsilon: f32,
}

impl<const K: usize> Context<'_, K> {
    /// Whether cluster `m` is admissible and reachable.
    pub fn selectable(&self, m: usize) -> bool {
        self.clusters.is_admissible(m)
            && self
                .centroid_distance
                .get(m)
                .is_some_and(|&d| d != UNREACHED)
    }

    /// The selectable clusters, ascending.
    pub fn selectable_clusters(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.clusters.len()).filter(|&m| self.selectable(m))
    }
}

/// A goal-selection policy over `K` tracked classes.
pub trait Policy<const K: usize> {
    /// Decide. Must return only selectable clusters.
    fn choose(&mut self, ctx: &Context<'_, K>, rng: &mut Rng) -> Choice;

    /// Whether this policy chooses goals (and so needs path distances in its
    /// context). Policies that return primitives say `false`, and their
    /// context's distances are all [`UNREACHED`].
    fn uses_goals(&self) -> bool {
        true
    }

    /// Whether it reads [`Context::robot_field`] beyond the admissible
    /// centroids (BBDPS's geodesic channel does). For those that do not,
    /// the searcher stops the robot's Dijkstra once every admissible
    /// centroid's distance is final ([`crate::map::planner::Planner::compute_to_all`]):
    /// the same distances, without the far side of the map.
    fn reads_robot_field(&self) -> bool {
        false
    }

    /// Whether it hands its decisions out instead of choosing: the
    /// searcher then returns [`crate::searcher::Step::Decide`] where it
    /// would call [`Policy::choose`], and the caller answers with
    /// [`crate::searcher::Searcher::choose`] ([`Deferred`]).
    fn defers(&self) -> bool {
        false
    }
}

/// ε-greedy over the selectable clusters: with probability `epsilon` a
/// uniform one, else the maximum of `score` (lowest index on ties). Scores
/// that are NaN never win.
pub fn epsilon_greedy<const K: usize>(
    ctx: &Context<'_, K>,
    rng: &mut Rng,
    mut score: impl FnMut(usize) -> f32,
) -> Choice {
    let n = ctx.selectable_clusters().count();
    if n == 0 {
        return Choice::Nothing;
    }
    if ctx.epsilon > 0.0 && rng.unit() < ctx.epsilon {
        let pick = rng.below(n as u32) as usize;
        if let Some(m) = ctx.selectable_clusters().nth(pick) {
            return Choice::Goal(ClusterId(m as u16));
        }
    }
    let mut best: Option<(usize, f32)> = None;
    for m in ctx.selectable_clusters() {
        let s = score(m);
        match best {
            None => best = Some((m, s)),
            Some((_, b)) if s > b || (b.is_nan() && !s.is_nan()) => best = Some((m, s)),
            _ => {}
        }
    }
    best.map_or(Choice::Nothing, |(m, _)| Choice::Goal(ClusterId(m as u16)))
}

/// A uniformly random selectable cluster.
pub fn random_selectable<const K: usize>(ctx: &Context<'_, K>, rng: &mut Rng) -> Choice {
    let n = ctx.selectable_clusters().count();
    if n == 0 {
        return Choice::Nothing;
    }
    let pick = rng.below(n as u32) as usize;
    match ctx.selectable_clusters().nth(pick) {
        Some(m) => Choice::Goal(ClusterId(m as u16)),
        None => Choice::Nothing,
    }
}

/// The method names of Sec. IV-B.
#[derive(Clone, Copy, PartialEq, Eq, Debug, PartialOrd, Ord, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Method {
    /// Random Walk Search.
    Rws,
    /// Progressive Cluster Sweep Search.
    Pcss,
    /// Bayesian Belief-Utility Maximisation Search.
    Bbums,
    /// Bayesian Belief-Driven Policy Search.
    Bbdps,
}

impl Method {
    /// All methods, in the paper's table order (an iteration order only: the
    /// wire has its own codes, [`crate::wire::method_code`]).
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
}

/// Any of the four policies, chosen at run time (the firmware and the
/// simulator pick the method from their configuration).
#[derive(Clone, Debug)]
pub enum AnyPolicy<Q, const M: usize> {
    /// RWS.
    Rws(Rws),
    /// PCSS.
    Pcss(Pcss),
    /// BBUMS.
    Bbums(Bbums<M>),
    /// BBDPS.
    Bbdps(Bbdps<Q, M>),
    /// Goals chosen by the caller in BBDPS's place ([`Deferred`]): the
    /// decision-level training environment, external policies.
    Deferred(Deferred),
}

impl<Q, const M: usize> AnyPolicy<Q, M> {
    /// Which method this is.
    pub fn method(&self) -> Method {
        match self {
            AnyPolicy::Rws(_) => Method::Rws,
            AnyPolicy::Pcss(_) => Method::Pcss,
            AnyPolicy::Bbums(_) => Method::Bbums,
            AnyPolicy::Bbdps(_) | AnyPolicy::Deferred(_) => Method::Bbdps,
        }
    }
}

impl<Q: QNetwork, const K: usize, const M: usize> Policy<K> for AnyPolicy<Q, M> {
    fn choose(&mut self, ctx: &Context<'_, K>, rng: &mut Rng) -> Choice {
        match self {
            AnyPolicy::Rws(p) => p.choose(ctx, rng),
            AnyPolicy::Pcss(p) => p.choose(ctx, rng),
            AnyPolicy::Bbums(p) => p.choose(ctx, rng),
            AnyPolicy::Bbdps(p) => p.choose(ctx, rng),
            AnyPolicy::Deferred(p) => Policy::<K>::choose(p, ctx, rng),
        }
    }

    fn uses_goals(&self) -> bool {
        !matches!(self, AnyPolicy::Rws(_))
    }

    fn reads_robot_field(&self) -> bool {
        matches!(self, AnyPolicy::Bbdps(_) | AnyPolicy::Deferred(_))
    }

    fn defers(&self) -> bool {
        matches!(self, AnyPolicy::Deferred(_))
    }
}
