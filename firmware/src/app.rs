//! The MCU side of the wire protocol (`docs/design/protocol.md`): one host message
//! in, one reply out, over the core's [`Searcher`].
//!
//! Session ([`Phase`]): `Hello`, the `MapInit` chunks, `SetTarget` and
//! `Config` may come in any order and be repeated (each is idempotent, so a
//! host may resend any of them after a lost reply); until all of the map,
//! the target and the configuration are in place the session is `Idle`,
//! then `Configured`. The first `Observation` after that (or after `Reset`)
//! starts the episode (`Running`): its pose is the start pose that picks
//! the reachable component `F` (the simulator's
//! `Searcher::reset(.., Some(start))` does the same). Each `Observation` is
//! fused and answered with a `Primitive`, `Found` or `GaveUp` (then the
//! session is `Finished` until `Reset` or a new setup); the reply is cached
//! under the observation's `seq`, so a resent observation is answered again
//! without being fused twice.
//!
//! Every step is split into the core's two halves, [`Searcher::observe`]
//! (belief update with visibility) and [`Searcher::act`] (goal selection
//! and steering), and each is timed with the platform clock for
//! [`Stats`]. The session's states are in `app/session.rs`.

mod session;
pub use session::Phase;
use session::{Cached, Session, Setup};

use crate::capacity::K;
use crate::policies::{FwNet, Policies};
use objsearch_core::map::grid::{CellState, Grid};
use objsearch_core::map::pose::Pose;
use objsearch_core::nn::format::WeightsError;
use objsearch_core::nn::Int8Net;
use objsearch_core::perception::classes::ClassMap;
use objsearch_core::perception::observation::{Detection, UpdateError, MAX_DETECTIONS};
use objsearch_core::policy::Method;
use objsearch_core::presets::TRACKED;
use objsearch_core::searcher::{SearchConfig, SearchError, Searcher, Step};
use objsearch_core::wire::{
    method_from_code, primitive_code, unpack_detection, ErrorCode, HostMsg, McuMsg, Stats,
    DETECTION_BYTES, MAP_CHUNK_BYTES, PROTOCOL_VERSION, STAGE_CHUNK,
};
use objsearch_core::NUM_COCO;

/// The firmware's searcher type for a board's capacities (`N` cells, `W`
/// bit-set words, `C` candidates, `M` clusters, `S` bytes of DQN scratch).
pub type FwSearcher<
    const N: usize,
    const W: usize,
    const C: usize,
    const M: usize,
    const S: usize,
> = Searcher<Policies<M, S>, K, N, W, C, M>;

/// Most `MapInit` chunks of any map: 256 chunks of [`MAP_CHUNK_BYTES`] are
/// 65 536 cells, the most a `u16` cell index names.
pub const MAX_CHUNKS: usize = 256;

/// Which `MapInit` chunks have arrived: one bit per chunk.
#[derive(Clone, Copy)]
struct ChunkSet([u32; MAX_CHUNKS / 32]);

impl ChunkSet {
    const EMPTY: ChunkSet = ChunkSet([0; MAX_CHUNKS / 32]);

    /// Mark chunk `i` (< [`MAX_CHUNKS`], checked by the caller).
    fn insert(&mut self, i: usize) {
        self.0[i / 32] |= 1 << (i % 32);
    }

    fn len(&self) -> usize {
        self.0.iter().map(|w| w.count_ones() as usize).sum()
    }
}

/// Most embedded weight files.
pub const MAX_NETS: usize = 4;

/// What the application needs from the board: a monotonic tick counter
/// (SysTick under QEMU, see `firmware/src/main.rs`; a stub on the host) and
/// the stack high-water mark.
#[derive(Clone, Copy)]
pub struct Platform {
    /// Monotonic clock ticks.
    pub now: fn() -> u64,
    /// Converts clock ticks to instructions (the calibrated ratio).
    pub to_instructions: fn(u64) -> u64,
    /// Stack bytes ever used.
    pub stack_used: fn() -> u32,
}

impl Platform {
    /// A platform without a clock or stack probe (the host).
    pub const NONE: Platform = Platform {
        now: zero_u64,
        to_instructions: identity,
        stack_used: zero_u32,
    };
}

fn zero_u64() -> u64 {
    0
}
fn zero_u32() -> u32 {
    0
}
fn identity(x: u64) -> u64 {
    x
}

/// How one embedded weights blob fared at boot.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum BlobStatus {
    /// Valid; its CRC-32 trailer names it on the wire.
    Valid(u32),
    /// Refused, with why.
    Invalid(WeightsError),
}

/// The occupancy map being assembled from `MapInit` chunks (`MB` bytes: 2
/// bits per cell at capacity).
struct MapAssembly<const MB: usize> {
    width: u16,
    height: u16,
    resolution: f32,
    origin: (f32, f32),
    chunks: u16,
    received: ChunkSet,
    cells: [u8; MB],
}

/// `Detections` chunks received for one observation.
#[derive(Clone, Copy)]
struct Staged {
    seq: u16,
    count: u8,
    /// Bit `b` set: the chunk at `b * STAGE_CHUNK` has arrived.
    blocks: u128,
}

/// The MCU application: the searcher, the session state and the embedded
/// networks. Lives in one place for the firmware's whole run.
///
/// Sized by the board (`crate::capacity::{f405, m7}`; `crate::boards` names
/// each board's type): `N` grid cells, `W = ⌈N/32⌉` bit-set words, `C`
/// candidate cells, `M` clusters, `S` bytes of DQN scratch and `MB = ⌈N/4⌉`
/// bytes of map assembly (stable Rust cannot compute `W` and `MB` from `N`
/// in a type, so they are parameters, checked in [`App::new`]).
pub struct App<
    const N: usize,
    const W: usize,
    const C: usize,
    const M: usize,
    const S: usize,
    const MB: usize,
> {
    searcher: FwSearcher<N, W, C, M, S>,
    nets: [Option<Int8Net<'static>>; MAX_NETS],
    map: MapAssembly<MB>,
    session: Session,
    dets: [Detection; MAX_DETECTIONS],
    /// The `Detections` chunks in `dets`, if any.
    staged: Option<Staged>,
    stats: Stats,
    platform: Platform,
    /// The last error this app answered with (for the firmware's log).
    pub last_error: Option<ErrorCode>,
}

const CLASSES: ClassMap<K> = match ClassMap::new(TRACKED) {
    Ok(c) => c,
    Err(_) => panic!("the preset tracked classes are distinct COCO ids"),
};
const NO_DETECTION: Detection = Detection {
    u: 0.0,
    v: 0.0,
    depth: 0.0,
    logits: [0.0; NUM_COCO],
};

impl<
        const N: usize,
        const W: usize,
        const C: usize,
        const M: usize,
        const S: usize,
        const MB: usize,
    > App<N, W, C, M, S, MB>
{
    const IDLE_GRID: Grid<N, W> = match Grid::new(1, 1, 1.0, (0.0, 0.0)) {
        Ok(g) => g,
        Err(_) => panic!("a 1 x 1 grid fits any capacity"),
    };
    /// The parameters agree: `W` and `MB` are `N`'s, and a map at capacity
    /// takes at most [`MAX_CHUNKS`] chunks (cell indices are `u16`).
    const PARAMETERS_AGREE: () = {
        assert!(W == N.div_ceil(32), "W must be ceil(N / 32)");
        assert!(MB == N.div_ceil(4), "MB must be ceil(N / 4)");
        assert!(N <= 1 << 16, "cell indices are u16");
        assert!(MB.div_ceil(MAP_CHUNK_BYTES) <= MAX_CHUNKS);
    };

    /// This app's compiled capacity, as `McuMsg::Capacity` reports it.
    pub const CAPACITY: McuMsg = McuMsg::Capacity {
        cells: N as u32,
        candidates: C as u32,
        clusters: M as u16,
        dqn_scratch: S as u32,
    };

    /// An app with no map, no weights and no session. A `const fn`: the
    /// firmware builds it at compile time into a static, because building
    /// its ~110 KiB (f405) or ~1 MiB (m7) at run time would need as much
    /// again in stack temporaries. (The `panic!`s and `assert!`s above are
    /// compile-time checks.)
    pub const fn new(platform: Platform) -> Self {
        #[allow(clippy::let_unit_value)]
        let () = Self::PARAMETERS_AGREE;
        Self {
            searcher: Searcher::new(
                Self::IDLE_GRID,
                CLASSES,
                Policies::new(FwNet::new(platform.now)),
            ),
            nets: [None; MAX_NETS],
            map: MapAssembly {
                width: 0,
                height: 0,
                resolution: 0.0,
                origin: (0.0, 0.0),
                chunks: 0,
                received: ChunkSet::EMPTY,
                cells: [0; MB],
            },
            session: Session::Idle(Setup::NONE),
            dets: [NO_DETECTION; MAX_DETECTIONS],
            staged: None,
            stats: Stats::ZERO,
            platform,
            last_error: None,
        }
    }

    /// Validate the embedded weight files (at most [`MAX_NETS`]); a refused
    /// file is reported and never used, so BBDPS naming it is answered
    /// with `Error(NoWeights)`.
    pub fn load_weights(&mut self, blobs: &[&'static [u8]]) -> [Option<BlobStatus>; MAX_NETS] {
        let mut status = [None; MAX_NETS];
        self.nets = [None; MAX_NETS];
        for (i, b) in blobs.iter().take(MAX_NETS).enumerate() {
            status[i] = Some(match Int8Net::from_bytes(b) {
                Ok(n) => {
                    self.nets[i] = Some(n);
                    BlobStatus::Valid(n.crc())
                }
                Err(e) => BlobStatus::Invalid(e),
            });
        }
        status
    }

    /// Handle one message; returns the reply.
    pub fn handle(&mut self, msg: &HostMsg<'_>) -> McuMsg {
        let r = match *msg {
            HostMsg::Hello { version } => self.hello(version),
            HostMsg::MapInit {
                width,
                height,
                resolution,
                origin_x,
                origin_y,
                chunk,
                chunks,
                cells,
            } => self.map_init(
                (width, height),
                resolution,
                (origin_x, origin_y),
                (chunk, chunks),
                cells,
            ),
            HostMsg::SetTarget { class } => self.set_target(class),
            HostMsg::Config {
                temperature,
                tau,
                eta,
                lambda,
                method,
                seed,
                weights_crc,
            } => self.configure(temperature, tau, eta, lambda, method, seed, weights_crc),
            HostMsg::Observation {
                seq,
                x,
                y,
                yaw,
                detections,
                staged,
            } => self.observation(seq, Pose { x, y, yaw }, detections, staged),
            HostMsg::Detections {
                seq,
                count,
                offset,
                bytes,
            } => self.stage(seq, count, offset, bytes),
            HostMsg::Reset => {
                self.new_episode();
                Ok(McuMsg::Ready)
            }
            HostMsg::QueryStats => {
                let mut s = self.stats;
                s.stack_used = (self.platform.stack_used)();
                Ok(McuMsg::Stats(s))
            }
            HostMsg::QueryCapacity => Ok(Self::CAPACITY),
        };
        match r {
            Ok(m) => m,
            Err(code) => self.error(code),
        }
    }

    /// Count a frame the decoder dropped and build its reply.
    pub fn dropped_frame(&mut self, code: ErrorCode) -> McuMsg {
        self.stats.dropped_frames = self.stats.dropped_frames.saturating_add(1);
        self.error(code)
    }

    /// The measurements so far.
    pub fn stats(&self) -> &Stats {
        &self.stats
    }

    fn error(&mut self, code: ErrorCode) -> McuMsg {
        self.last_error = Some(code);
        McuMsg::Error(code as u8)
    }

    /// Enter the session `setup` allows (`Configured` or `Idle`), dropping
    /// any episode, its cached reply and staged detections.
    fn enter(&mut self, setup: Setup) {
        self.session = setup.session();
        self.staged = None;
    }

    fn new_episode(&mut self) {
        self.enter(self.session.setup());
    }

    fn hello(&mut self, version: u16) -> Result<McuMsg, ErrorCode> {
        if version != PROTOCOL_VERSION {
            return Err(ErrorCode::BadVersion);
        }
        self.map.received = ChunkSet::EMPTY;
        self.enter(Setup::NONE);
        Ok(McuMsg::Ready)
    }

    // `map_init`, `configure` and `stage` stay out of `handle`, whose frame
    // is on the deepest stack path (an observation's decision and DQN
    // pass): inlined, their temporaries (a whole `Grid` for a map) would
    // sit under it (about 0.7 KiB of stack, measured under QEMU).
    #[inline(never)]
    fn map_init(
        &mut self,
        (width, height): (u16, u16),
        resolution: f32,
        origin: (f32, f32),
        (chunk, chunks): (u16, u16),
        cells: &[u8],
    ) -> Result<McuMsg, ErrorCode> {
        let n = width as usize * height as usize;
        let bytes = n.div_ceil(4);
        if n == 0 || n > N || !(resolution.is_finite() && resolution > 0.0) {
            return Err(ErrorCode::BadMap);
        }
        if !(origin.0.is_finite() && origin.1.is_finite()) {
            return Err(ErrorCode::BadMap);
        }
        if chunks as usize != bytes.div_ceil(MAP_CHUNK_BYTES) || chunk >= chunks {
            return Err(ErrorCode::BadMap);
        }
        let start = chunk as usize * MAP_CHUNK_BYTES;
        let len = (bytes - start).min(MAP_CHUNK_BYTES);
        if cells.len() != len {
            return Err(ErrorCode::BadMap);
        }
        let m = &mut self.map;
        let same = m.width == width
            && m.height == height
            && m.resolution.to_bits() == resolution.to_bits()
            && m.origin.0.to_bits() == origin.0.to_bits()
            && m.origin.1.to_bits() == origin.1.to_bits()
            && m.chunks == chunks;
        if !same {
            // A new map: start collecting its chunks afresh.
            (m.width, m.height, m.resolution) = (width, height, resolution);
            (m.origin, m.chunks, m.received) = (origin, chunks, ChunkSet::EMPTY);
        }
        m.cells[start..start + len].copy_from_slice(cells);
        m.received.insert(chunk as usize);
        if m.received.len() == chunks as usize {
            // Not ready until the whole map is checked: a refused map
            // leaves the session idle (with the old grid unused).
            let setup = self.session.setup();
            self.session = Session::Idle(Setup {
                map: false,
                ..setup
            });
            // In place: a `Grid` temporary is 2 KiB on the f405 and 20 KiB
            // on the m7, and building one took three (`memory-budget.md`).
            let grid = self
                .searcher
                .load_grid(width, height, resolution, origin)
                .map_err(|_| ErrorCode::BadMap)?;
            for i in 0..n {
                let state = match (m.cells[i / 4] >> (2 * (i % 4))) & 3 {
                    0 => CellState::Free,
                    1 => CellState::Occupied,
                    2 => CellState::Unknown,
                    _ => return Err(ErrorCode::BadMap),
                };
                grid.set_index(i, state);
            }
            self.enter(Setup { map: true, ..setup });
        }
        Ok(McuMsg::Ready)
    }

    fn set_target(&mut self, class: u8) -> Result<McuMsg, ErrorCode> {
        if !TRACKED.contains(&class) {
            return Err(ErrorCode::BadConfig);
        }
        let setup = self.session.setup();
        self.enter(Setup {
            target: Some(class),
            ..setup
        });
        Ok(McuMsg::Ready)
    }

    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    fn configure(
        &mut self,
        temperature: f32,
        tau: f32,
        eta: f32,
        lambda: f32,
        method: u8,
        seed: u64,
        weights_crc: u32,
    ) -> Result<McuMsg, ErrorCode> {
        let method = method_from_code(method).ok_or(ErrorCode::BadConfig)?;
        let ok = temperature.is_finite()
            && temperature > 0.0
            && tau.is_finite()
            && tau > 0.0
            && tau <= 1.0
            && eta.is_finite()
            && (0.0..1.0).contains(&eta)
            && lambda.is_finite()
            && lambda >= 0.0;
        if !ok {
            return Err(ErrorCode::BadConfig);
        }
        let mut cfg = SearchConfig::default();
        // The next cluster level is built ahead over steps and decisions,
        // so that no one call pays for a whole refinement (same levels).
        // Evaluated at compile time, per board.
        cfg.cluster.ahead = Some(const { crate::capacity::ahead_for(N) });
        cfg.perception.temperature = temperature;
        cfg.perception.evidence.eta = eta;
        cfg.perception.evidence.lambda = lambda;
        cfg.tau = tau;
        if method == Method::Bbdps {
            let net = self
                .nets
                .iter()
                .flatten()
                .find(|n| n.crc() == weights_crc)
                .ok_or(ErrorCode::NoWeights)?;
            self.searcher.policy_mut().bbdps.net.net = Some(*net);
        }
        self.searcher.policy_mut().method = method;
        let setup = self.session.setup();
        self.enter(Setup {
            config: Some((cfg, seed)),
            ..setup
        });
        Ok(McuMsg::Ready)
    }

    /// Store one `Detections` chunk straight into the detection array.
    #[inline(never)]
    fn stage(
        &mut self,
        seq: u16,
        count: u8,
        offset: u16,
        bytes: &[u8],
    ) -> Result<McuMsg, ErrorCode> {
        if self.session.last().is_some_and(|c| c.seq == seq) {
            return Ok(McuMsg::Ready); // a late duplicate of a fused frame
        }
        let total = count as usize * DETECTION_BYTES;
        let offset = offset as usize;
        if count as usize > MAX_DETECTIONS
            || !offset.is_multiple_of(STAGE_CHUNK)
            || offset >= total
            || bytes.len() != (total - offset).min(STAGE_CHUNK)
        {
            return Err(ErrorCode::BadObservation);
        }
        let blocks = match self.staged {
            Some(s) if s.seq == seq && s.count == count => s.blocks,
            _ => 0,
        };
        for (k, w) in bytes.chunks_exact(4).enumerate() {
            let g = offset / 4 + k;
            set_word(
                &mut self.dets[g / WORDS],
                g % WORDS,
                [w[0], w[1], w[2], w[3]],
            );
        }
        self.staged = Some(Staged {
            seq,
            count,
            blocks: blocks | 1 << (offset / STAGE_CHUNK),
        });
        Ok(McuMsg::Ready)
    }

    fn observation(
        &mut self,
        seq: u16,
        pose: Pose,
        bytes: &[u8],
        staged: u8,
    ) -> Result<McuMsg, ErrorCode> {
        let episode = self.session.episode().ok_or(ErrorCode::NotReady)?;
        if let Some(c) = self.session.last() {
            if c.seq == seq {
                self.stats.retries = self.stats.retries.saturating_add(1);
                return Ok(reply(c.step));
            }
        }
        let count = if staged > 0 {
            let blocks = (staged as usize * DETECTION_BYTES).div_ceil(STAGE_CHUNK);
            let full = if blocks >= 128 {
                u128::MAX
            } else {
                (1u128 << blocks) - 1
            };
            match self.staged {
                Some(s) if s.seq == seq && s.count == staged && s.blocks & full == full => {}
                _ => return Err(ErrorCode::BadObservation),
            }
            staged as usize
        } else {
            let count = bytes.len() / DETECTION_BYTES;
            if !bytes.len().is_multiple_of(DETECTION_BYTES) || count > MAX_DETECTIONS {
                return Err(ErrorCode::Malformed);
            }
            for i in 0..count {
                // In range: `count` whole detections are present.
                if let Some(d) = unpack_detection(bytes, i) {
                    self.dets[i] = d;
                }
            }
            count
        };
        if let Session::Configured(e) = self.session {
            self.searcher
                .reset(e.config, e.seed, Some(pose))
                .map_err(search_code)?;
            self.session = Session::Running {
                episode: e,
                last: None,
            };
        }
        let now = self.platform.now;
        let t0 = now();
        let seen = self.searcher.observe(pose, &self.dets[..count]);
        let t1 = now();
        let step = match seen.map_err(search_code)? {
            Some(end) => end,
            None => {
                let decisions = self.searcher.counters().decisions;
                // The board's policies choose themselves: a hand-out
                // (`Step::Decide`) cannot happen here; refuse it as an error.
                let step = match self.searcher.act(pose).map_err(search_code)? {
                    Step::Decide => return Err(ErrorCode::NotReady),
                    step => step,
                };
                let t2 = now();
                if self.searcher.counters().decisions != decisions {
                    let ins = self.insns(t2.wrapping_sub(t1));
                    let dqn = self.insns(self.searcher.policy().bbdps.net.last_ticks);
                    let bbdps = self.searcher.policy().method == Method::Bbdps;
                    let s = &mut self.stats;
                    s.decisions = s.decisions.saturating_add(1);
                    s.decision_total = s.decision_total.saturating_add(ins);
                    s.decision_max = s.decision_max.max(ins.min(u32::MAX as u64) as u32);
                    if bbdps {
                        s.dqn_max = s.dqn_max.max(dqn.min(u32::MAX as u64) as u32);
                    }
                }
                step
            }
        };
        let ins = self.insns(t1.wrapping_sub(t0));
        let s = &mut self.stats;
        s.steps = s.steps.saturating_add(1);
        s.step_total = s.step_total.saturating_add(ins);
        s.step_max = s.step_max.max(ins.min(u32::MAX as u64) as u32);
        let last = Cached { seq, step };
        self.session = match step {
            Step::Act(_) | Step::Decide => Session::Running {
                episode,
                last: Some(last),
            },
            Step::Found { .. } | Step::GaveUp => Session::Finished { episode, last },
        };
        Ok(reply(step))
    }

    fn insns(&self, ticks: u64) -> u64 {
        (self.platform.to_instructions)(ticks)
    }

    /// Where the session stands.
    pub fn phase(&self) -> Phase {
        match self.session {
            Session::Idle(_) => Phase::Idle,
            Session::Configured(_) => Phase::Configured,
            Session::Running { .. } => Phase::Running,
            Session::Finished { .. } => Phase::Finished,
        }
    }

    /// Whether an episode is running (started by its first observation).
    pub fn in_episode(&self) -> bool {
        self.phase() == Phase::Running
    }
}

/// The reply that carries `step`.
fn reply(step: Step) -> McuMsg {
    match step {
        Step::Act(p) => McuMsg::Primitive(primitive_code(p)),
        Step::Found { cell, confidence } => McuMsg::Found {
            cell: cell.0,
            confidence,
        },
        Step::GaveUp => McuMsg::GaveUp,
        Step::Decide => McuMsg::Error(ErrorCode::NotReady as u8),
    }
}

fn search_code(e: SearchError) -> ErrorCode {
    match e {
        SearchError::Update(UpdateError::BadConfig) => ErrorCode::BadConfig,
        SearchError::Update(_) => ErrorCode::BadObservation,
        SearchError::Grid(_) | SearchError::Belief(_) | SearchError::Cluster(_) => {
            ErrorCode::BadMap
        }
        SearchError::TargetNotTracked | SearchError::BadConfig => ErrorCode::BadConfig,
        SearchError::Finished => ErrorCode::Finished,
        SearchError::NotReady
        | SearchError::Deciding
        | SearchError::NoDecision
        | SearchError::NotSelectable => ErrorCode::NotReady,
    }
}

/// `f32` words per packed detection.
const WORDS: usize = DETECTION_BYTES / 4;

/// Word `k` of a packed detection (`u, v, depth`, then the logits).
fn set_word(d: &mut Detection, k: usize, le: [u8; 4]) {
    let v = f32::from_le_bytes(le);
    match k {
        0 => d.u = v,
        1 => d.v = v,
        2 => d.depth = v,
        _ => {
            if let Some(l) = d.logits.get_mut(k - 3) {
                *l = v;
            }
        }
    }
}
