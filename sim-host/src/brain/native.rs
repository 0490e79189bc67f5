//! The core's searcher in this process ([`Native`]): the method's policy
//! ([`policy`]) with BBDPS's network, or BBDPS's decisions handed out
//! (`Step::Decide`) to the decision-level environment and external
//! policies.

use crate::brain::{Brain, BrainError, Decision, Setup};
use crate::net::qnet::HostNet;
use crate::world::World;
use crate::{class_map, CLUSTERS, HOST_CANDIDATES, HOST_CELLS, HOST_WORDS, K};
use objsearch_core::map::cluster::ClusterId;
use objsearch_core::policy::tensor::TensorRows;
use objsearch_core::policy::{
    AnyPolicy, Bbdps, Bbums, BbumsWeights, Choice, Deferred, Method, Pcss, QNetwork, Rws,
};
use objsearch_core::searcher::{Counters, Goal, Searcher, Step};
use objsearch_core::{Detection, Pose};

/// The host searcher with BBDPS's network `Q`.
pub type NativeSearcher<Q> =
    Searcher<AnyPolicy<Q, CLUSTERS>, K, HOST_CELLS, HOST_WORDS, HOST_CANDIDATES, CLUSTERS>;

/// The policy for a method. BBDPS uses `net`; without one it falls back to
/// PCSS's nearest-centroid choice (see `objsearch_core::policy::Bbdps`).
pub fn policy<Q: Clone>(method: Method, net: &Q, bbums: BbumsWeights) -> AnyPolicy<Q, CLUSTERS> {
    match method {
        Method::Rws => AnyPolicy::Rws(Rws),
        Method::Pcss => AnyPolicy::Pcss(Pcss),
        Method::Bbums => AnyPolicy::Bbums(Bbums::new(bbums)),
        Method::Bbdps => AnyPolicy::Bbdps(Bbdps::new(net.clone())),
    }
}

/// The core's searcher in this process, deciding with BBDPS's network `Q`
/// ([`HostNet`] by default).
pub struct Native<Q = HostNet> {
    /// The searcher (on the heap: it is a few hundred KiB). Read it for
    /// pictures and inspection; [`Brain::start`] resets it.
    pub searcher: Box<NativeSearcher<Q>>,
    net: Q,
    /// Hand BBDPS's decisions out (`Step::Decide`) instead of asking `net`.
    deferred: bool,
}

impl<Q: QNetwork + Clone> Native<Q> {
    /// An unstarted searcher on `world`'s grid, deciding with `method`.
    pub fn new(world: &World, method: Method, net: Q) -> Self {
        Self {
            searcher: Box::new(Searcher::new(
                world.grid.clone(),
                class_map(),
                policy(method, &net, BbumsWeights::DEFAULT),
            )),
            net,
            deferred: false,
        }
    }

    /// The policy a start sets up: the method's, or the hand-off.
    fn policy_for(&self, method: Method, bbums: BbumsWeights) -> AnyPolicy<Q, CLUSTERS> {
        if self.deferred && method == Method::Bbdps {
            AnyPolicy::Deferred(Deferred)
        } else {
            policy(method, &self.net, bbums)
        }
    }
}

impl Native {
    /// An unstarted searcher on `world`'s grid that hands BBDPS's decisions
    /// out ([`Brain::decision`], answered by [`Brain::choose`]): the
    /// decision-level environment's and external policies' brain.
    pub fn deferred(world: &World) -> Self {
        let mut n = Self::new(world, Method::Bbdps, HostNet::None);
        n.deferred = true;
        *n.searcher.policy_mut() = AnyPolicy::Deferred(Deferred);
        n
    }
}

impl<Q: QNetwork + Clone> Brain for Native<Q> {
    /// Resets the searcher on the setup's grid with a fresh policy for its
    /// method (what a new searcher would be).
    fn start(&mut self, s: &Setup<'_>) -> Result<(), BrainError> {
        self.searcher.set_grid(s.world.grid.clone());
        *self.searcher.policy_mut() = self.policy_for(s.method, s.bbums);
        self.searcher
            .reset(s.search, s.seed, Some(s.start))
            .map_err(BrainError::Search)
    }

    fn step(&mut self, pose: Pose, detections: &[Detection]) -> Result<Step, BrainError> {
        self.searcher
            .step(pose, detections)
            .map_err(BrainError::Search)
    }

    fn counters(&self) -> Option<Counters> {
        Some(*self.searcher.counters())
    }

    fn goal(&self) -> Option<Goal> {
        self.searcher.goal()
    }

    fn late_refinements(&self) -> u16 {
        self.searcher.clusters().late_refinements()
    }

    fn choose(&mut self, choice: Choice) -> Result<Step, BrainError> {
        self.searcher.choose(choice).map_err(BrainError::Search)
    }

    fn decision(&self, channels: usize) -> Option<Decision> {
        let ctx = self.searcher.decision()?;
        let (width, height) = (ctx.grid.width() as usize, ctx.grid.height() as usize);
        let rows = TensorRows::new(
            ctx.grid,
            ctx.belief,
            ctx.robot_field,
            ctx.target,
            ctx.robot_cell,
            channels,
        )
        .ok()?;
        let tensor = crate::net::qnet::planes(&rows, width, height, channels);
        let (mut cells, mut clusters, mut distance) = (Vec::new(), Vec::new(), Vec::new());
        for m in ctx.selectable_clusters() {
            if let Some(c) = ctx.clusters.centroid(m) {
                cells.push(c as u16);
                clusters.push(ClusterId(m as u16));
                distance.push(ctx.centroid_distance[m]);
            }
        }
        Some(Decision {
            tensor,
            width,
            height,
            cells,
            clusters,
            distance,
        })
    }
}
