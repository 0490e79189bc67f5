//! Who decides: one [`Brain`] trait for the core in-process ([`Native`]),
//! and the firmware of a [`Board`] behind the wire protocol
//! (`docs/protocol.md`), either linked in-process over a simulated serial
//! link ([`InProcess`], optionally with faults) or running in QEMU (the
//! board's machine: `netduinoplus2` or `mps2-an500`) over a loopback TCP
//! serial port ([`Qemu`]). An episode (`crate::episode`) runs any of them the same
//! way: start, then one frame in and one decision out per step.
//!
//! The host side of the protocol is [`LinkBrain`]: one request, one reply.
//! A reply that is a link error (`BadCrc`, `BadCobs`, `Oversize`,
//! `Malformed`), a reply that does not decode, or no reply within the link's
//! timeout makes it resend the same frame. Every host message is idempotent
//! on the MCU (observations by their `seq`), so resending is safe.

pub mod boards;

pub use crate::brain::boards::Board;
use crate::brain::boards::{check_fits, CapacityError};
use crate::net::qnet::HostNet;
use crate::world::World;
use crate::{class_map, CLUSTERS, HOST_CANDIDATES, HOST_CELLS, HOST_WORDS, K};
use objsearch_core::map::cluster::ClusterId;
use objsearch_core::map::grid::{CellId, CellState};
use objsearch_core::nn::format::WeightsError;
use objsearch_core::policy::tensor::TensorRows;
use objsearch_core::policy::{
    AnyPolicy, Bbdps, Bbums, BbumsWeights, Choice, Deferred, Method, Pcss, QNetwork, Rws,
};
use objsearch_core::searcher::{Counters, Goal, SearchConfig, SearchError, Searcher, Step};
use objsearch_core::util::rng::Rng;
use objsearch_core::wire::{
    decode_mcu, encode_frame, pack_detection, primitive_from_code, ErrorCode, FrameDecoder,
    FrameError, HostMsg, McuMsg, Stats, DETECTION_BYTES, MAP_CHUNK_BYTES, MAX_FRAME, MAX_PAYLOAD,
    PROTOCOL_VERSION, STAGE_CHUNK,
};
use objsearch_core::{Detection, Pose};
use std::collections::VecDeque;
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Why a brain failed.
#[derive(Debug, thiserror::Error)]
pub enum BrainError {
    /// The link failed (I/O), with what was being done.
    #[error("{what}: {source}")]
    Io {
        /// What was being done.
        what: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A host message or a detection did not fit its frame.
    #[error("encoding {what}: {reason:?}")]
    Encode {
        /// The message or detection.
        what: String,
        /// The framing error.
        reason: FrameError,
    },
    /// No firmware ELF at this path (for this board).
    #[error("{}: no firmware ELF for board {board}; build it with `{}`", .elf.display(), .board.build_command())]
    NoElf {
        /// The path.
        elf: PathBuf,
        /// The board it was to run on.
        board: Board,
    },
    /// The map does not fit the board (checked before it is sent).
    #[error(transparent)]
    TooLarge(#[from] CapacityError),
    /// The firmware sent no `Ready` after boot (QEMU's log is at the path).
    #[error("the firmware did not announce itself within 30 s (see {})", .0.display())]
    Silent(PathBuf),
    /// QEMU closed the serial port (its log is at the path).
    #[error("QEMU closed the serial port (see {})", .0.display())]
    Closed(PathBuf),
    /// No valid reply after this many attempts.
    #[error("no valid reply after {0} attempts")]
    NoReply(u32),
    /// The MCU answered with a non-link error (its wire code).
    #[error("{}", mcu_error_words(*.0))]
    Mcu(u8),
    /// The MCU answered with a message that does not fit the request.
    #[error("unexpected reply {0:?}")]
    Unexpected(McuMsg),
    /// The in-process firmware refused one of its embedded weight blobs.
    #[error("embedded weights refused: {0}")]
    Weights(WeightsError),
    /// The in-process searcher refused to start or step.
    #[error("searcher: {0}")]
    Search(SearchError),
    /// This brain does not hand decisions out (only the in-process core
    /// with a deferring policy does).
    #[error("this brain does not hand decisions out")]
    NoHandOff,
    /// A remote brain runs BBUMS only with its default weights and reading.
    #[error("the MCU runs BBUMS only with the default weights and {} reading (asked for {})", BbumsWeights::DEFAULT.normalisation.name(), .0.normalisation.name())]
    BbumsWeights(BbumsWeights),
}

/// Every non-success wire error code, to name a code the MCU sent.
const ERROR_CODES: [ErrorCode; 11] = [
    ErrorCode::BadCrc,
    ErrorCode::BadCobs,
    ErrorCode::Oversize,
    ErrorCode::Malformed,
    ErrorCode::BadVersion,
    ErrorCode::NotReady,
    ErrorCode::BadMap,
    ErrorCode::BadConfig,
    ErrorCode::BadObservation,
    ErrorCode::NoWeights,
    ErrorCode::Finished,
];

/// An MCU error code in words (core's `ErrorCode` display), with the code.
fn mcu_error_words(code: u8) -> String {
    match ERROR_CODES.iter().find(|&&c| c as u8 == code) {
        Some(c) => format!("the MCU answered: {c} (error code {code})"),
        None => format!("the MCU answered with an unknown error code {code}"),
    }
}

/// What a brain needs to start an episode.
#[derive(Clone, Copy)]
pub struct Setup<'a> {
    /// The world (its map goes to a remote brain).
    pub world: &'a World,
    /// The method deciding.
    pub method: Method,
    /// The searcher's configuration, with the episode's target.
    pub search: SearchConfig,
    /// The searcher's seed.
    pub seed: u64,
    /// The start pose (a remote brain gets it with the first frame).
    pub start: Pose,
    /// CRC-32 of the int8 network BBDPS must use on a remote brain (0: none).
    pub weights_crc: u32,
    /// Input channels of that network, when BBDPS runs one (a remote brain
    /// checks the DQN's scratch against its capacity).
    pub dqn_channels: Option<usize>,
    /// BBUMS's weights and normalisation (a remote brain runs only
    /// [`BbumsWeights::DEFAULT`]).
    pub bbums: BbumsWeights,
}

/// Who decides, as an episode sees it: started once per episode, then one
/// frame in and one [`Step`] out.
pub trait Brain {
    /// Start an episode.
    fn start(&mut self, setup: &Setup<'_>) -> Result<(), BrainError>;
    /// One frame in, the decision out.
    fn step(&mut self, pose: Pose, detections: &[Detection]) -> Result<Step, BrainError>;
    /// This episode's counters, if the brain shares them (the in-process
    /// searcher does; the firmware keeps its own).
    fn counters(&self) -> Option<Counters> {
        None
    }
    /// The current goal `(cluster, cell)`, if the brain shares it.
    fn goal(&self) -> Option<Goal> {
        None
    }
    /// Goal decisions made since [`Brain::start`], asked at the end of an
    /// episode: from the shared counters by default; a remote brain asks its
    /// MCU (which counts cumulatively) and subtracts the count at start.
    fn decisions(&mut self) -> Result<u32, BrainError> {
        Ok(self.counters().map_or(0, |c| c.decisions))
    }
    /// Cluster refinements this episode whose level was not built ahead in
    /// time (`Clusters::late_refinements`), if the brain shares it.
    fn late_refinements(&self) -> u16 {
        0
    }
    /// Answer a decision the brain handed out (`Step::Decide`); the step
    /// that follows. Only the in-process core hands decisions out.
    fn choose(&mut self, _choice: Choice) -> Result<Step, BrainError> {
        Err(BrainError::NoHandOff)
    }
    /// The decision handed out, as the DQN would see it (`channels`
    /// planes), if one is pending.
    fn decision(&self, _channels: usize) -> Option<Decision> {
        None
    }
}

/// A decision the core handed out (`Step::Decide`, Sec. III-C d's state
/// `s_t`): the tensor `T_t` BBDPS's network would read and the admissible,
/// reachable centroids `U(s_t)` it would be masked to, in cluster order.
#[derive(Clone, Debug, PartialEq)]
pub struct Decision {
    /// `T_t`: `channels` planes of `width × height` bytes (`x · 255`),
    /// channel-major.
    pub tensor: Vec<u8>,
    /// Grid width, cells.
    pub width: usize,
    /// Grid height, cells.
    pub height: usize,
    /// The admissible, reachable centroids' cells; never empty.
    pub cells: Vec<u16>,
    /// Their clusters.
    pub clusters: Vec<ClusterId>,
    /// Their path distances from the robot, millicells.
    pub distance: Vec<u32>,
}

impl Decision {
    /// The first admissible cluster whose centroid is `cell`.
    pub fn cluster_of(&self, cell: u16) -> Option<ClusterId> {
        let i = self.cells.iter().position(|&c| c == cell)?;
        self.clusters.get(i).copied()
    }

    /// The admissible cluster with the nearest centroid (lowest index on
    /// ties): BBDPS's choice without a network.
    pub fn nearest(&self) -> Option<ClusterId> {
        let mut best: Option<(u32, ClusterId)> = None;
        for (&d, &m) in self.distance.iter().zip(&self.clusters) {
            if best.is_none_or(|(b, _)| d < b) {
                best = Some((d, m));
            }
        }
        best.map(|(_, m)| m)
    }
}

impl<T: Brain + ?Sized> Brain for &mut T {
    fn choose(&mut self, choice: Choice) -> Result<Step, BrainError> {
        (**self).choose(choice)
    }
    fn decision(&self, channels: usize) -> Option<Decision> {
        (**self).decision(channels)
    }
    fn start(&mut self, setup: &Setup<'_>) -> Result<(), BrainError> {
        (**self).start(setup)
    }
    fn step(&mut self, pose: Pose, detections: &[Detection]) -> Result<Step, BrainError> {
        (**self).step(pose, detections)
    }
    fn counters(&self) -> Option<Counters> {
        (**self).counters()
    }
    fn goal(&self) -> Option<Goal> {
        (**self).goal()
    }
    fn decisions(&mut self) -> Result<u32, BrainError> {
        (**self).decisions()
    }
    fn late_refinements(&self) -> u16 {
        (**self).late_refinements()
    }
}

impl<T: Brain + ?Sized> Brain for Box<T> {
    fn choose(&mut self, choice: Choice) -> Result<Step, BrainError> {
        (**self).choose(choice)
    }
    fn decision(&self, channels: usize) -> Option<Decision> {
        (**self).decision(channels)
    }
    fn start(&mut self, setup: &Setup<'_>) -> Result<(), BrainError> {
        (**self).start(setup)
    }
    fn step(&mut self, pose: Pose, detections: &[Detection]) -> Result<Step, BrainError> {
        (**self).step(pose, detections)
    }
    fn counters(&self) -> Option<Counters> {
        (**self).counters()
    }
    fn goal(&self) -> Option<Goal> {
        (**self).goal()
    }
    fn decisions(&mut self) -> Result<u32, BrainError> {
        (**self).decisions()
    }
    fn late_refinements(&self) -> u16 {
        (**self).late_refinements()
    }
}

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

/// A byte link to an MCU.
pub trait Wire {
    /// Write all of `bytes`.
    fn send(&mut self, bytes: &[u8]) -> Result<(), BrainError>;
    /// Read some bytes into `buf`, waiting at most the link's timeout;
    /// `Ok(0)` means the timeout passed.
    fn recv(&mut self, buf: &mut [u8]) -> Result<usize, BrainError>;
    /// Drop bytes that arrived after the last complete reply (stale
    /// duplicates of it). Only a link that knows it has no reply in flight
    /// can do this; the default does nothing.
    fn discard(&mut self) {}
    /// Attempts per request a [`LinkBrain`] makes over this link before it
    /// gives up ([`DEFAULT_ATTEMPTS`] unless the link knows its fault rate).
    fn attempts(&self) -> u32 {
        DEFAULT_ATTEMPTS
    }
}

/// Attempts per request over a link without known faults.
pub const DEFAULT_ATTEMPTS: u32 = 200;

/// The protocol client over any [`Wire`].
pub struct LinkBrain<L: Wire> {
    /// The link.
    pub link: L,
    decoder: Box<FrameDecoder<256>>,
    seq: u16,
    /// Frames resent so far.
    pub resends: u64,
    /// Attempts per request before giving up.
    pub max_attempts: u32,
    /// Send detections in short `Detections` chunks (for lossy links)
    /// instead of inline in the `Observation` frame.
    pub chunked: bool,
    /// The MCU's cumulative decision count when this episode started.
    decisions_at_start: u32,
    /// Who is at the other end, for a capacity error: `the MCU` unless told
    /// (`board f405`, [`LinkBrain::for_board`]).
    pub holder: String,
}

impl<L: Wire> LinkBrain<L> {
    /// A client over `link`.
    pub fn new(link: L) -> Self {
        Self {
            max_attempts: link.attempts(),
            link,
            decoder: Box::new(FrameDecoder::new()),
            seq: 0,
            resends: 0,
            chunked: false,
            decisions_at_start: 0,
            holder: "the MCU".into(),
        }
    }

    /// A client over `link` to `board`'s firmware (named in capacity errors).
    pub fn for_board(link: L, board: Board) -> Self {
        Self {
            holder: format!("board {board}"),
            ..Self::new(link)
        }
    }

    /// What the MCU holds (`QueryCapacity`), in the firmware's terms.
    pub fn capacity(&mut self) -> Result<objsearch_firmware::Capacity, BrainError> {
        match self.request(&HostMsg::QueryCapacity)? {
            McuMsg::Capacity {
                cells,
                candidates,
                clusters,
                dqn_scratch,
            } => Ok(objsearch_firmware::Capacity {
                board: "",
                cells: cells as usize,
                candidates: candidates as usize,
                clusters: clusters as usize,
                dqn_scratch: dqn_scratch as usize,
            }),
            McuMsg::Error(c) => Err(BrainError::Mcu(c)),
            other => Err(BrainError::Unexpected(other)),
        }
    }

    /// Send `msg` and return the MCU's reply, resending on link errors and
    /// timeouts.
    pub fn request(&mut self, msg: &HostMsg<'_>) -> Result<McuMsg, BrainError> {
        let mut scratch = vec![0u8; MAX_PAYLOAD];
        let mut frame = vec![0u8; MAX_FRAME + 1];
        let n =
            encode_frame(msg, &mut scratch, &mut frame).map_err(|reason| BrainError::Encode {
                what: format!("{msg:?}"),
                reason,
            })?;
        let mut buf = [0u8; 512];
        for attempt in 0..self.max_attempts {
            if attempt > 0 {
                self.resends += 1;
            }
            self.link.discard();
            *self.decoder = FrameDecoder::new();
            self.link.send(&frame[..n])?;
            'read: loop {
                let got = self.link.recv(&mut buf)?;
                if got == 0 {
                    break 'read; // timeout: resend
                }
                for &b in &buf[..got] {
                    match self.decoder.push(b) {
                        None | Some(Err(_)) => {}
                        Some(Ok(())) => match decode_mcu(self.decoder.payload()) {
                            Ok(McuMsg::Error(c)) if is_link_error(c) => break 'read,
                            Ok(reply) => return Ok(reply),
                            Err(_) => break 'read,
                        },
                    }
                }
            }
        }
        Err(BrainError::NoReply(self.max_attempts))
    }

    fn expect_ready(&mut self, msg: &HostMsg<'_>) -> Result<(), BrainError> {
        match self.request(msg)? {
            McuMsg::Ready => Ok(()),
            McuMsg::Error(c) => Err(BrainError::Mcu(c)),
            other => Err(BrainError::Unexpected(other)),
        }
    }

    /// The MCU's measurements.
    pub fn stats(&mut self) -> Result<Stats, BrainError> {
        match self.request(&HostMsg::QueryStats)? {
            McuMsg::Stats(s) => Ok(s),
            McuMsg::Error(c) => Err(BrainError::Mcu(c)),
            other => Err(BrainError::Unexpected(other)),
        }
    }
}

fn is_link_error(code: u8) -> bool {
    [
        ErrorCode::BadCrc,
        ErrorCode::BadCobs,
        ErrorCode::Oversize,
        ErrorCode::Malformed,
    ]
    .iter()
    .any(|&c| c as u8 == code)
}

/// The world's occupancy as the protocol's 2-bit cells.
pub fn map_bytes(world: &World) -> Vec<u8> {
    let g = &world.grid;
    let mut out = vec![0u8; g.len().div_ceil(4)];
    for i in 0..g.len() {
        let v = match g.state(i) {
            CellState::Free => 0u8,
            CellState::Occupied => 1,
            CellState::Unknown => 2,
        };
        out[i / 4] |= v << (2 * (i % 4));
    }
    out
}

impl<L: Wire> Brain for LinkBrain<L> {
    /// Hello, the capacity check (`QueryCapacity`: a map the MCU cannot hold
    /// is refused here, in words), the map in chunks, the target, the
    /// configuration, and reset.
    fn start(&mut self, setup: &Setup<'_>) -> Result<(), BrainError> {
        let Setup {
            world,
            method,
            search,
            seed,
            weights_crc,
            dqn_channels,
            bbums,
            ..
        } = *setup;
        if method == Method::Bbums && bbums != BbumsWeights::DEFAULT {
            return Err(BrainError::BbumsWeights(bbums));
        }
        self.expect_ready(&HostMsg::Hello {
            version: PROTOCOL_VERSION,
        })?;
        let cap = self.capacity()?;
        check_fits(&cap, &self.holder, world, dqn_channels)?;
        let g = &world.grid;
        let cells = map_bytes(world);
        let chunks = cells.len().div_ceil(MAP_CHUNK_BYTES);
        for (i, c) in cells.chunks(MAP_CHUNK_BYTES).enumerate() {
            self.expect_ready(&HostMsg::MapInit {
                width: g.width(),
                height: g.height(),
                resolution: g.resolution(),
                origin_x: g.origin().0,
                origin_y: g.origin().1,
                chunk: i as u16,
                chunks: chunks as u16,
                cells: c,
            })?;
        }
        self.expect_ready(&HostMsg::SetTarget {
            class: search.target,
        })?;
        self.expect_ready(&HostMsg::Config {
            temperature: search.perception.temperature,
            tau: search.tau,
            eta: search.perception.evidence.eta,
            lambda: search.perception.evidence.lambda,
            method: method as u8,
            seed,
            weights_crc,
        })?;
        self.expect_ready(&HostMsg::Reset)?;
        self.decisions_at_start = self.stats()?.decisions;
        Ok(())
    }

    /// The MCU's cumulative count now, less the count at start (`QueryStats`
    /// changes no state on the MCU, so asking does not alter the episode).
    fn decisions(&mut self) -> Result<u32, BrainError> {
        Ok(self
            .stats()?
            .decisions
            .wrapping_sub(self.decisions_at_start))
    }

    fn step(&mut self, pose: Pose, detections: &[Detection]) -> Result<Step, BrainError> {
        self.seq = self.seq.wrapping_add(1);
        let mut packed = vec![0u8; detections.len() * DETECTION_BYTES];
        for (d, out) in detections
            .iter()
            .zip(packed.chunks_exact_mut(DETECTION_BYTES))
        {
            pack_detection(d, out).map_err(|reason| BrainError::Encode {
                what: format!("{d:?}"),
                reason,
            })?;
        }
        let staged = if self.chunked && !packed.is_empty() {
            for (i, c) in packed.chunks(STAGE_CHUNK).enumerate() {
                self.expect_ready(&HostMsg::Detections {
                    seq: self.seq,
                    count: detections.len() as u8,
                    offset: (i * STAGE_CHUNK) as u16,
                    bytes: c,
                })?;
            }
            detections.len() as u8
        } else {
            0
        };
        let inline: &[u8] = if staged > 0 { &[] } else { &packed };
        let reply = self.request(&HostMsg::Observation {
            seq: self.seq,
            x: pose.x,
            y: pose.y,
            yaw: pose.yaw,
            detections: inline,
            staged,
        })?;
        match reply {
            McuMsg::Primitive(p) => primitive_from_code(p)
                .map(Step::Act)
                .ok_or(BrainError::Unexpected(reply)),
            McuMsg::Found { cell, confidence } => Ok(Step::Found {
                cell: CellId(cell),
                confidence,
            }),
            McuMsg::GaveUp => Ok(Step::GaveUp),
            McuMsg::Error(c) => Err(BrainError::Mcu(c)),
            other => Err(BrainError::Unexpected(other)),
        }
    }
}

/// Byte faults on a simulated link: each byte, in each direction, is
/// dropped with probability `drop` and has one random bit flipped with
/// probability `flip`. Seeded, so a run is reproducible.
#[derive(Clone, Copy, Debug)]
pub struct Faults {
    /// Flip probability per byte.
    pub flip: f32,
    /// Drop probability per byte.
    pub drop: f32,
    /// Seed of the fault stream.
    pub seed: u64,
}

/// The largest per-byte fault rate [`Faults::symmetric`] accepts. Every
/// request is one frame there and one back, at most [`ROUND_TRIP_BYTES`]
/// in all (a 64-byte map or detection chunk with its header, CRC and COBS
/// overhead, and the reply), and it gets through only if no byte of either
/// is hit: at rate `p` (flip and drop each) with probability
/// `(1 - p)^(2 · 128)`. That is 1/175 at 0.02 and 1/500 000 at 0.05, so
/// above 0.02 the retries a run needs grow without useful bound.
pub const MAX_FAULT_RATE: f32 = 0.02;

/// An upper bound on the bytes of one request and its reply (see
/// [`MAX_FAULT_RATE`]).
pub const ROUND_TRIP_BYTES: i32 = 128;

/// A fault rate [`Faults::symmetric`] refuses.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error(
    "link fault rate {0} is outside [0, {MAX_FAULT_RATE}]: above {MAX_FAULT_RATE} a \
     {ROUND_TRIP_BYTES}-byte request and reply almost never cross the link intact, \
     so the run could not finish"
)]
pub struct FaultRateError(pub f32);

impl Faults {
    /// Flips and drops each at `rate`, which must be in
    /// `[0, MAX_FAULT_RATE]`.
    pub fn symmetric(rate: f32, seed: u64) -> Result<Self, FaultRateError> {
        if !(0.0..=MAX_FAULT_RATE).contains(&rate) {
            return Err(FaultRateError(rate));
        }
        Ok(Self {
            flip: rate,
            drop: rate,
            seed,
        })
    }

    /// Attempts per request so that one fails with probability below
    /// 1e-12 (at least [`DEFAULT_ATTEMPTS`]): with `s` the chance a round
    /// trip of [`ROUND_TRIP_BYTES`] is clean, `ln(1e-12) / ln(1 - s)`. About
    /// 4 900 at [`MAX_FAULT_RATE`]; an in-process attempt costs microseconds.
    pub fn attempts(&self) -> u32 {
        let clean = ((1.0 - self.drop as f64) * (1.0 - self.flip as f64)).powi(ROUND_TRIP_BYTES);
        let n = (1e-12f64).ln() / (1.0 - clean).ln();
        if n.is_finite() {
            (n.ceil() as u32).max(DEFAULT_ATTEMPTS)
        } else {
            // `clean` is 0 (rate 1) or 1 (no faults).
            if clean > 0.5 {
                DEFAULT_ATTEMPTS
            } else {
                u32::MAX
            }
        }
    }
}

fn corrupt(bytes: &[u8], faults: &Faults, rng: &mut Rng, out: &mut Vec<u8>, count: &mut u64) {
    for &b in bytes {
        if rng.unit() < faults.drop {
            *count += 1;
            continue;
        }
        if rng.unit() < faults.flip {
            *count += 1;
            out.push(b ^ (1 << rng.below(8)));
        } else {
            out.push(b);
        }
    }
}

/// A board's firmware server as [`InProcess`] drives it, whatever its
/// capacity: bytes in, reply frames out.
trait LinkedFirmware {
    fn push(&mut self, byte: u8) -> Option<&[u8]>;
    fn stats(&self) -> Stats;
}

impl<
        const N: usize,
        const W: usize,
        const C: usize,
        const M: usize,
        const S: usize,
        const MB: usize,
    > LinkedFirmware
    for objsearch_firmware::server::Server<objsearch_firmware::app::App<N, W, C, M, S, MB>>
{
    fn push(&mut self, byte: u8) -> Option<&[u8]> {
        objsearch_firmware::server::Server::push(self, byte)
    }
    fn stats(&self) -> Stats {
        *self.app.stats()
    }
}

/// A board's firmware server on the heap (the m7's is about 1 MiB), with
/// its embedded weights loaded.
fn linked_firmware<
    const N: usize,
    const W: usize,
    const C: usize,
    const M: usize,
    const S: usize,
    const MB: usize,
>() -> Result<Box<dyn LinkedFirmware>, BrainError> {
    use objsearch_firmware::{app::App, server::Server, BlobStatus, Platform};
    let mut server: Box<Server<App<N, W, C, M, S, MB>>> =
        Box::new(Server::new(App::new(Platform::NONE)));
    for s in server
        .app
        .load_weights(&objsearch_firmware::blobs::WEIGHTS)
        .iter()
        .flatten()
    {
        if let BlobStatus::Invalid(e) = s {
            return Err(BrainError::Weights(*e));
        }
    }
    Ok(server)
}

/// The firmware application of a [`Board`] linked into this process, behind
/// a simulated serial link: every byte the host sends is fed to the
/// firmware's server (`objsearch_firmware::boards::<board>::Server`) at
/// once, and its replies queue up for the host to read. Synchronous, so a
/// timeout is simply an empty queue.
pub struct InProcess {
    server: Box<dyn LinkedFirmware>,
    rx: VecDeque<u8>,
    faults: Option<(Faults, Rng)>,
    /// Bytes dropped or flipped so far.
    pub faulted: u64,
}

impl InProcess {
    /// The f405's firmware with its embedded weights.
    pub fn new(faults: Option<Faults>) -> Result<Self, BrainError> {
        Self::on(Board::F405, faults)
    }

    /// `board`'s firmware with its embedded weights.
    pub fn on(board: Board, faults: Option<Faults>) -> Result<Self, BrainError> {
        let server = board.linked()?;
        Ok(Self {
            server,
            rx: VecDeque::new(),
            faults: faults.map(|f| (f, Rng::with_stream(f.seed, 0xfa17))),
            faulted: 0,
        })
    }

    /// The firmware's measurements (zero clocks on the host).
    pub fn stats(&self) -> Stats {
        self.server.stats()
    }
}

impl Wire for InProcess {
    fn send(&mut self, bytes: &[u8]) -> Result<(), BrainError> {
        let mut tx = Vec::with_capacity(bytes.len());
        match &mut self.faults {
            Some((f, rng)) => corrupt(bytes, f, rng, &mut tx, &mut self.faulted),
            None => tx.extend_from_slice(bytes),
        }
        let mut replies = Vec::new();
        for b in tx {
            if let Some(frame) = self.server.push(b) {
                replies.extend_from_slice(frame);
            }
        }
        match &mut self.faults {
            Some((f, rng)) => {
                let mut out = Vec::with_capacity(replies.len());
                corrupt(&replies, f, rng, &mut out, &mut self.faulted);
                self.rx.extend(out);
            }
            None => self.rx.extend(replies),
        }
        Ok(())
    }

    fn recv(&mut self, buf: &mut [u8]) -> Result<usize, BrainError> {
        let n = buf.len().min(self.rx.len());
        for b in buf.iter_mut().take(n) {
            // n ≤ rx.len()
            *b = self.rx.pop_front().unwrap_or(0);
        }
        Ok(n)
    }

    fn discard(&mut self) {
        self.rx.clear();
    }

    fn attempts(&self) -> u32 {
        self.faults
            .as_ref()
            .map_or(DEFAULT_ATTEMPTS, |(f, _)| f.attempts())
    }
}

/// A board's firmware in `qemu-system-arm -machine <its machine> -icount
/// shift=0`, its link on a loopback TCP socket ([`Board::serial_args`]).
pub struct Qemu {
    child: Child,
    stream: TcpStream,
    /// The log file holding QEMU's stdout and stderr (defmt frames from
    /// semihosting, QEMU's messages).
    pub log: PathBuf,
}

/// Where the f405's release firmware ELF is built by
/// `cargo build -p objsearch-firmware --release --target thumbv7em-none-eabihf`
/// (the m7's: [`Board::default_elf`]).
pub const DEFAULT_ELF: &str = "target/thumbv7em-none-eabihf/release/objsearch-firmware";

/// `qemu-system-arm` for `board`'s machine with `elf` loaded, counting
/// instructions (`-icount shift=0`) and semihosting on (defmt goes to QEMU's
/// stdout). The caller adds the `-serial` ports ([`Board::serial_args`]).
pub fn qemu_command(board: Board, elf: &Path) -> Command {
    let mut c = Command::new("qemu-system-arm");
    c.args(["-machine", board.qemu_machine()])
        .args(["-nographic", "-monitor", "none"])
        .args(["-icount", "shift=0"])
        .args(["-semihosting-config", "enable=on,target=native"])
        .arg("-kernel")
        .arg(elf);
    c
}

impl Qemu {
    /// Start QEMU with `board`'s machine on `elf`, listening on a free
    /// loopback port, and connect. `timeout` bounds every read (it must
    /// exceed the slowest decision).
    pub fn start(
        board: Board,
        elf: &Path,
        log: &Path,
        timeout: Duration,
    ) -> Result<Self, BrainError> {
        let io = |what: &str, source: std::io::Error| BrainError::Io {
            what: what.to_string(),
            source,
        };
        if !elf.exists() {
            return Err(BrainError::NoElf {
                elf: elf.to_path_buf(),
                board,
            });
        }
        let port = TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .map_err(|e| io("finding a free port", e))?
            .port();
        let logf = std::fs::File::create(log).map_err(|e| io(&log.display().to_string(), e))?;
        let child = qemu_command(board, elf)
            .args(board.serial_args(&format!("tcp:127.0.0.1:{port},server=on,wait=on")))
            .stdin(Stdio::null())
            .stdout(logf.try_clone().map_err(|e| io("log", e))?)
            .stderr(logf)
            .spawn()
            .map_err(|e| {
                io(
                    "starting qemu-system-arm (apt-get install qemu-system-arm)",
                    e,
                )
            })?;
        let t0 = Instant::now();
        let stream = loop {
            match TcpStream::connect(("127.0.0.1", port)) {
                Ok(s) => break s,
                Err(e) if t0.elapsed() > Duration::from_secs(20) => {
                    return Err(io("connecting to QEMU's serial port", e))
                }
                Err(_) => std::thread::sleep(Duration::from_millis(20)),
            }
        };
        stream.set_nodelay(true).map_err(|e| io("nodelay", e))?;
        let mut q = Self {
            child,
            stream,
            log: log.to_path_buf(),
        };
        // The firmware announces itself with one `Ready` once its USART is up;
        // bytes sent before that would be lost.
        q.stream
            .set_read_timeout(Some(Duration::from_secs(30)))
            .map_err(|e| io("timeout", e))?;
        let mut dec = FrameDecoder::<64>::new();
        let mut b = [0u8; 1];
        loop {
            if q.recv(&mut b)? == 0 {
                return Err(BrainError::Silent(q.log.clone()));
            }
            if let Some(Ok(())) = dec.push(b[0]) {
                if decode_mcu(dec.payload()) == Ok(McuMsg::Ready) {
                    break;
                }
            }
        }
        q.stream
            .set_read_timeout(Some(timeout))
            .map_err(|e| io("timeout", e))?;
        Ok(q)
    }

    /// Stop QEMU and return its exit status, if it had exited by itself.
    pub fn stop(mut self) -> Option<std::process::ExitStatus> {
        let exited = self.child.try_wait().ok().flatten();
        let _ = self.child.kill();
        let _ = self.child.wait();
        exited
    }
}

impl Drop for Qemu {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Wire for Qemu {
    fn send(&mut self, bytes: &[u8]) -> Result<(), BrainError> {
        self.stream
            .write_all(bytes)
            .map_err(|source| BrainError::Io {
                what: "writing to QEMU".into(),
                source,
            })
    }

    fn recv(&mut self, buf: &mut [u8]) -> Result<usize, BrainError> {
        match self.stream.read(buf) {
            Ok(0) => Err(BrainError::Closed(self.log.clone())),
            Ok(n) => Ok(n),
            Err(e)
                if e.kind() == std::io::ErrorKind::WouldBlock
                    || e.kind() == std::io::ErrorKind::TimedOut =>
            {
                Ok(0)
            }
            Err(source) => Err(BrainError::Io {
                what: "reading from QEMU".into(),
                source,
            }),
        }
    }
}
