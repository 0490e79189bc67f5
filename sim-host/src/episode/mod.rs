//! One episode of one method: the simulator moves the robot and produces
//! frames; the core's `Searcher` decides (Sec. IV-A).
//!
//! **Collisions.** The robot centre must stay in a free cell (the planner's
//! configuration space for the paper's 0.15 m radius on 0.30 m cells, see
//! `objsearch_core::map::planner`), and a move that crosses a cell corner needs
//! both side cells free. A blocked `move_forward` leaves the pose unchanged.
//!
//! **Success.** The searcher returns `Found` and the declared cell is within
//! 1.0 m (centre to centre) of the target's cell. A `Found` anywhere else is a
//! failure and counts as a false declaration.
//!
//! **Who decides** is a [`Brain`]: the in-process core ([`Native`], the
//! default) or the firmware behind a link. Every brain runs through the same
//! code: started once, then one frame in and one decision out per step. The
//! episode measures the motion itself (primitives executed, distance from
//! successive poses); decisions and dropped detections come from the brain
//! when it shares its counters (the native one does), else they are 0.

pub mod config;
pub mod drive;
pub mod env;
pub mod external;
pub mod setup;

use crate::brain::{Brain, BrainError, Decision, Native, Setup};
use crate::net::qnet::HostNet;
use crate::world::sensor::{observe, partners, viewpoints, SensorConfig, SimDetection};
use crate::world::World;
use external::{External, ExternalFrame};
use objsearch_core::map::planner::{DistanceField, Planner};
use objsearch_core::motion::{apply, Primitive};
use objsearch_core::perception::observation::{calibrate, locate, Detection};
use objsearch_core::perception::visibility::for_each_visible;
use objsearch_core::policy::{BbumsWeights, Choice, Method};
use objsearch_core::searcher::{Goal, SearchConfig, SearchError, Step};
use objsearch_core::util::rng::Rng;
use objsearch_core::util::streams;
use objsearch_core::Pose;

/// Everything an episode needs besides the world.
#[derive(Clone)]
pub struct EpisodeConfig {
    /// The searcher's configuration (its `target` is overwritten per episode).
    pub search: SearchConfig,
    /// The simulated sensor.
    pub sensor: SensorConfig,
    /// Success radius, metres. Default 1.0.
    pub success_radius: f32,
    /// The network BBDPS uses (none: it falls back to the nearest centroid).
    pub net: HostNet,
    /// BBUMS's weights and normalisation (a remote brain runs only the
    /// default).
    pub bbums: BbumsWeights,
    /// A policy outside the harness that chooses BBDPS's goals (the core
    /// hands each decision out to it), if any.
    pub external: Option<External>,
}

/// The world an episode runs in: borrowed, or shared with its owner (an
/// environment that outlives each episode).
#[derive(Clone)]
pub enum WorldRef<'w> {
    /// Borrowed for the episode.
    Borrowed(&'w World),
    /// Shared.
    Shared(std::sync::Arc<World>),
}

impl std::ops::Deref for WorldRef<'_> {
    type Target = World;
    fn deref(&self) -> &World {
        match self {
            WorldRef::Borrowed(w) => w,
            WorldRef::Shared(w) => w,
        }
    }
}

impl<'w> From<&'w World> for WorldRef<'w> {
    fn from(w: &'w World) -> Self {
        WorldRef::Borrowed(w)
    }
}

impl From<std::sync::Arc<World>> for WorldRef<'static> {
    fn from(w: std::sync::Arc<World>) -> Self {
        WorldRef::Shared(w)
    }
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        Self {
            search: SearchConfig::default(),
            sensor: SensorConfig::default(),
            success_radius: 1.0,
            net: HostNet::None,
            bbums: BbumsWeights::DEFAULT,
            external: None,
        }
    }
}

/// How an episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Found, within the success radius of the target.
    Success,
    /// Found, somewhere else.
    FalseDeclaration,
    /// Horizon reached.
    GaveUp,
    /// The searcher returned an error (counted as a failure).
    Error,
}

/// One episode's result.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct EpisodeResult {
    /// Outcome.
    pub outcome: Outcome,
    /// Primitives executed.
    pub primitives: u32,
    /// Distance travelled, metres.
    pub distance: f32,
    /// Goal decisions.
    pub decisions: u32,
    /// Declared cell, if any.
    pub found_cell: Option<usize>,
    /// Geodesic distance from the start to the nearest viewpoint of the
    /// target, metres (SPL's shortest path).
    pub shortest: f32,
    /// Success weighted by path length (Habitat's SPL), this episode.
    pub spl: f32,
    /// Detections dropped by the core.
    pub dropped: u32,
    /// Wall time, seconds (not part of determinism checks).
    #[serde(skip)]
    pub wall: f64,
    /// Cluster refinements not built ahead in time (with `search.cluster.ahead`; not
    /// in the CSV).
    #[serde(skip)]
    pub late_refinements: u16,
}

impl EpisodeResult {
    /// Whether the episode succeeded.
    pub fn success(&self) -> bool {
        self.outcome == Outcome::Success
    }
}

/// One step of a recorded trace.
#[derive(Clone, Debug)]
pub struct TraceStep {
    /// Pose at which the frame was taken.
    pub pose: Pose,
    /// The frame's detections, with ground truth.
    pub detections: Vec<SimDetection>,
    /// What the searcher answered.
    pub step: Step,
    /// The goal after the step.
    pub goal: Option<Goal>,
}

/// Apply a primitive in the world, with collisions.
pub fn move_robot(world: &World, pose: &Pose, p: Primitive, cfg: &SearchConfig) -> Pose {
    let next = apply(pose, p, &cfg.motion);
    if p != Primitive::MoveForward {
        return next;
    }
    let g = &world.grid;
    let (Some(a), Some(b)) = (g.cell_at(pose.x, pose.y), g.cell_at(next.x, next.y)) else {
        return *pose;
    };
    if !g.is_free(b) {
        return *pose;
    }
    let ((ac, ar), (bc, br)) = (g.coords(a), g.coords(b));
    if ac != bc && ar != br && !(g.is_free_at(bc, ar) && g.is_free_at(ac, br)) {
        return *pose;
    }
    next
}

/// Geodesic distance (m) from `start` to the nearest viewpoint of `target`.
pub fn shortest_to_view(world: &World, start: &Pose, target: usize, cfg: &SearchConfig) -> f32 {
    let mut planner = Box::new(Planner::<{ crate::HOST_CELLS }, { crate::HOST_WORDS }>::new());
    planner.prepare(
        world.grid.view(),
        cfg.planner.inflation(world.grid.resolution()),
    );
    let Some(s) = world.grid.cell_at(start.x, start.y) else {
        return f32::INFINITY;
    };
    let mut field = Box::new(DistanceField::<{ crate::HOST_CELLS }>::new());
    planner.compute(world.grid.view(), s, field.view_mut());
    viewpoints(world, target, &cfg.perception.camera)
        .into_iter()
        .filter_map(|c| field.distance_m(c, world.grid.resolution()))
        .fold(f32::INFINITY, f32::min)
}

/// A running episode: the world, the brain deciding, and the simulated
/// robot.
pub struct Episode<'w, B = Native> {
    /// The world.
    pub world: WorldRef<'w>,
    /// Who decides.
    pub brain: B,
    /// The searcher configuration in use.
    pub search: SearchConfig,
    /// The sensor configuration.
    pub sensor: SensorConfig,
    /// The robot's pose.
    pub pose: Pose,
    /// Poses so far, starting with the start pose.
    pub trajectory: Vec<Pose>,
    /// The last frame's detections.
    pub last_frame: Vec<SimDetection>,
    /// The last step's answer.
    pub last_step: Option<Step>,
    target_cell: Option<usize>,
    success_radius: f32,
    partner: [u8; objsearch_core::NUM_COCO],
    rng: Rng,
    outcome: Option<Outcome>,
    found_cell: Option<usize>,
    shortest: f32,
    t0: std::time::Instant,
    /// Why the episode ended in `Outcome::Error`, if it did.
    pub error: Option<BrainError>,
    /// Goal decisions, asked of the brain once the episode has ended.
    decisions: Option<u32>,
    /// The external policy that chooses BBDPS's goals, if any.
    external: Option<External>,
    /// A decision is handed out and waits for [`Episode::choose`].
    deciding: bool,
}

impl<'w> Episode<'w, Native> {
    /// Set up an episode decided by the core in this process. `seed` fixes
    /// the searcher's RNG and the sensor noise.
    pub fn new(
        world: &'w World,
        method: Method,
        target: u8,
        start: Pose,
        seed: u64,
        cfg: &EpisodeConfig,
    ) -> Self {
        let brain = match cfg.external {
            Some(_) if method == Method::Bbdps => Native::deferred(world),
            _ => Native::new(world, method, cfg.net.clone()),
        };
        Self::with_brain(world, method, target, start, seed, cfg, brain)
    }
}

impl<'w, B: Brain> Episode<'w, B> {
    /// Set up an episode decided by `brain`, and start the brain. BBDPS on a
    /// remote brain uses the int8 network of `cfg.net` (by its CRC). A brain
    /// that refuses to start ends the episode at once in `Outcome::Error`.
    pub fn with_brain(
        world: impl Into<WorldRef<'w>>,
        method: Method,
        target: u8,
        start: Pose,
        seed: u64,
        cfg: &EpisodeConfig,
        mut brain: B,
    ) -> Self {
        let t0 = std::time::Instant::now();
        let world = world.into();
        let mut search = cfg.search;
        search.target = target;
        search.perception.camera = cfg.sensor.camera;
        let target_cell = world.target(target).map(|o| o.cell);
        let shortest = target_cell.map_or(f32::INFINITY, |t| {
            shortest_to_view(&world, &start, t, &search)
        });
        let weights_crc = match &cfg.net {
            HostNet::Int8(n) => n.crc(),
            HostNet::Int8Owned(n) => n.net().crc(),
            _ => 0,
        };
        let dqn_channels = (method == Method::Bbdps && weights_crc != 0)
            .then(|| objsearch_core::policy::QNetwork::channels(&cfg.net));
        let setup = Setup {
            world: &world,
            method,
            search,
            seed,
            start,
            weights_crc,
            dqn_channels,
            bbums: cfg.bbums,
        };
        let error = brain.start(&setup).err();
        let external = cfg.external.clone().filter(|_| method == Method::Bbdps);
        Self {
            world,
            brain,
            search,
            sensor: cfg.sensor,
            pose: start,
            trajectory: vec![start],
            last_frame: Vec::new(),
            last_step: None,
            target_cell,
            success_radius: cfg.success_radius,
            partner: partners(),
            rng: Rng::with_stream(seed, streams::SENSOR),
            outcome: error.as_ref().map(|_| Outcome::Error),
            found_cell: None,
            shortest,
            t0,
            error,
            decisions: None,
            external,
            deciding: false,
        }
    }

    /// Whether the episode has ended.
    pub fn is_done(&self) -> bool {
        self.outcome.is_some()
    }

    /// One frame: observe, ask the brain, move ([`Episode::think`], then
    /// [`Episode::apply`]). Returns the brain's answer, or `None` once the
    /// episode has ended. A decision handed out with no external policy to
    /// answer it stays pending (`Step::Decide`) until [`Episode::choose`].
    pub fn advance(&mut self) -> Option<Step> {
        let step = self.think()?;
        self.apply(step)
    }

    /// The first half of a frame: the camera observes at the current pose
    /// and the brain answers; the robot has not moved yet. `None` once the
    /// episode has ended (a brain that fails ends it in `Outcome::Error`);
    /// `Step::Decide` while a decision is pending.
    pub fn think(&mut self) -> Option<Step> {
        if self.outcome.is_some() {
            return None;
        }
        if self.deciding {
            return Some(Step::Decide);
        }
        let frame = observe(
            &self.world,
            &self.pose,
            &self.sensor,
            &self.partner,
            &mut self.rng,
        );
        let dets: Vec<_> = frame.iter().map(|d| d.detection).collect();
        self.last_frame = frame;
        if let Some(x) = self.external.as_ref().filter(|x| x.policy.wants_frames()) {
            x.policy.observe(x.key, &self.external_frame(&dets));
        }
        let step = self.brain.step(self.pose, &dets);
        self.settle(step)
    }

    /// The second half: carry out `step` (move, declare, give up). A
    /// decision handed out goes to the external policy if the episode has
    /// one, else it waits for [`Episode::choose`]. Returns the step carried
    /// out, or `None` if the episode ended in an error on the way.
    pub fn apply(&mut self, step: Step) -> Option<Step> {
        self.last_step = Some(step);
        match step {
            Step::Act(p) => {
                self.pose = move_robot(&self.world, &self.pose, p, &self.search);
                self.trajectory.push(self.pose);
            }
            Step::Found { cell, .. } => {
                self.found_cell = Some(cell.index());
                self.outcome = Some(if self.near_target(cell.index()) {
                    Outcome::Success
                } else {
                    Outcome::FalseDeclaration
                });
            }
            Step::GaveUp => self.outcome = Some(Outcome::GaveUp),
            Step::Decide => {
                let Some(x) = self.external.clone() else {
                    self.deciding = true;
                    return Some(step);
                };
                let next = self.ask(&x);
                let next = self.settle(next)?;
                return self.apply(next);
            }
        }
        if self.outcome.is_some() {
            self.finish();
        }
        Some(step)
    }

    /// Answer the pending decision with the caller's `choice` and carry out
    /// the step it leads to (as [`Episode::apply`]). A choice the searcher
    /// refuses (not selectable) leaves the decision pending.
    pub fn choose(&mut self, choice: Choice) -> Result<Option<Step>, BrainError> {
        if !self.deciding {
            return Err(BrainError::Search(SearchError::NoDecision));
        }
        let step = match self.brain.choose(choice) {
            Err(e @ BrainError::Search(SearchError::NotSelectable)) => return Err(e),
            other => other,
        };
        self.deciding = false;
        Ok(self.settle(step).and_then(|s| self.apply(s)))
    }

    /// The pending decision as the DQN would see it (`channels` planes).
    pub fn decision(&self, channels: usize) -> Option<Decision> {
        self.deciding
            .then(|| self.brain.decision(channels))
            .flatten()
    }

    /// Whether a decision waits for [`Episode::choose`].
    pub fn is_deciding(&self) -> bool {
        self.deciding
    }

    /// The brain's answer, or the end of the episode in an error.
    fn settle(&mut self, step: Result<Step, BrainError>) -> Option<Step> {
        match step {
            Ok(step) => Some(step),
            Err(e) => {
                self.outcome = Some(Outcome::Error);
                self.error = Some(e);
                None
            }
        }
    }

    /// Ask the external policy `x` for the handed-out decision's goal; one
    /// that gives none, or one that is not admissible, gets the nearest
    /// centroid (what BBDPS does when its network fails).
    fn ask(&mut self, x: &External) -> Result<Step, BrainError> {
        let d = self
            .brain
            .decision(x.channels)
            .ok_or(BrainError::Search(SearchError::NoDecision))?;
        let chosen = x
            .policy
            .choose(x.key, &d.tensor, d.width, d.height, x.channels, &d.cells)
            .and_then(|g| d.cluster_of(g));
        let m = chosen
            .or_else(|| d.nearest())
            .ok_or(BrainError::Search(SearchError::NoDecision))?;
        self.brain.choose(Choice::Goal(m))
    }

    /// This frame as an external policy sees it ([`ExternalFrame`]): the
    /// core's visibility and detection placement at the current pose.
    fn external_frame(&self, dets: &[Detection]) -> ExternalFrame {
        let grid = self.world.grid.view();
        let perception = &self.search.perception;
        let mut visible = Vec::new();
        for_each_visible(grid, &perception.camera, &self.pose, |c, rho| {
            visible.push((c as u16, rho))
        });
        let detections = dets
            .iter()
            .filter_map(|d| {
                let cell = locate(grid, perception, &self.pose, d).ok()?;
                let p = calibrate(d, perception.temperature).ok()?;
                Some((cell as u16, p[self.search.target as usize]))
            })
            .collect();
        ExternalFrame {
            pose: (self.pose.x, self.pose.y, self.pose.yaw),
            visible,
            detections,
        }
    }

    /// Ask the brain for the episode's decisions (a remote brain counts them
    /// on the MCU); a brain that cannot answer ends the episode in an error.
    fn finish(&mut self) {
        if let Some(x) = &self.external {
            x.policy.finish(x.key);
        }
        match self.brain.decisions() {
            Ok(n) => self.decisions = Some(n),
            Err(e) => {
                self.outcome = Some(Outcome::Error);
                self.error = Some(e);
            }
        }
    }

    /// Whether `cell` is within the success radius of the target's cell.
    fn near_target(&self, cell: usize) -> bool {
        let g = &self.world.grid;
        self.target_cell.is_some_and(|t| {
            let (a, b) = (g.center(t), g.center(cell));
            ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt() <= self.success_radius + 1e-4
        })
    }

    /// Primitives executed so far.
    pub fn primitives(&self) -> u32 {
        self.trajectory.len() as u32 - 1
    }

    /// Distance travelled, metres: the sum over successive poses, in order
    /// (the same sum the searcher keeps from the poses it observes).
    pub fn distance(&self) -> f32 {
        let mut d = 0.0f32;
        for w in self.trajectory.windows(2) {
            let (dx, dy) = (w[1].x - w[0].x, w[1].y - w[0].y);
            d += (dx * dx + dy * dy).sqrt();
        }
        d
    }

    /// The result so far (final once [`Episode::is_done`]).
    pub fn result(&self) -> EpisodeResult {
        let counters = self.brain.counters();
        let distance = self.distance();
        let outcome = self.outcome.unwrap_or(Outcome::Error);
        let mut spl = 0.0;
        if outcome == Outcome::Success && self.shortest.is_finite() {
            spl = if self.shortest <= 0.0 {
                1.0
            } else {
                self.shortest / distance.max(self.shortest)
            };
        }
        EpisodeResult {
            outcome,
            primitives: self.primitives(),
            distance,
            decisions: self
                .decisions
                .or(counters.map(|c| c.decisions))
                .unwrap_or(0),
            found_cell: self.found_cell,
            shortest: self.shortest,
            spl,
            dropped: counters.map_or(0, |c| c.dropped.total()),
            wall: self.t0.elapsed().as_secs_f64(),
            late_refinements: self.brain.late_refinements(),
        }
    }

    /// Advance to the end. With `trace`, record every step.
    pub fn run(&mut self, mut trace: Option<&mut Vec<TraceStep>>) {
        while !self.is_done() {
            let pose = self.pose;
            let Some(step) = self.advance() else { break };
            if let Some(t) = trace.as_deref_mut() {
                t.push(TraceStep {
                    pose,
                    detections: self.last_frame.clone(),
                    step,
                    goal: self.brain.goal(),
                });
            }
        }
    }
}

/// Run one episode of the in-process core to its end. With `trace`, record
/// every step.
pub fn run_episode(
    world: &World,
    method: Method,
    target: u8,
    start: Pose,
    seed: u64,
    cfg: &EpisodeConfig,
    trace: Option<&mut Vec<TraceStep>>,
) -> EpisodeResult {
    let mut ep = Episode::new(world, method, target, start, seed, cfg);
    ep.run(trace);
    ep.result()
}

/// [`run_episode`] on `brain` (the in-process core if `None`); also returns
/// why the episode ended in [`Outcome::Error`], if it did.
#[allow(clippy::too_many_arguments)]
pub fn run_episode_on<'w>(
    world: &'w World,
    method: Method,
    target: u8,
    start: Pose,
    seed: u64,
    cfg: &EpisodeConfig,
    brain: Option<Box<dyn Brain + 'w>>,
    trace: Option<&mut Vec<TraceStep>>,
) -> (EpisodeResult, Option<BrainError>) {
    let brain = brain.unwrap_or_else(|| Box::new(Native::new(world, method, cfg.net.clone())));
    let mut ep = Episode::with_brain(world, method, target, start, seed, cfg, brain);
    ep.run(trace);
    (ep.result(), ep.error.take())
}
