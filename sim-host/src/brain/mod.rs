//! Who decides: one [`Brain`] trait for the core in-process ([`Native`]),
//! and the firmware of a [`Board`] behind the wire protocol
//! (`docs/design/protocol.md`), either linked in-process over a simulated serial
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
//!
//! The parts: the in-process core ([`Native`], `native`), the protocol
//! client over a byte link ([`LinkBrain`], [`Wire`], `link`), byte faults on
//! a simulated link ([`Faults`], `faults`), the firmware linked into this
//! process ([`InProcess`], `inprocess`), the firmware in QEMU ([`Qemu`],
//! `qemu`), and the boards ([`boards`]).

pub mod boards;
mod faults;
mod inprocess;
mod link;
mod native;
mod qemu;

pub use crate::brain::boards::Board;
pub use faults::{FaultRateError, Faults, MAX_FAULT_RATE, ROUND_TRIP_BYTES};
pub use inprocess::InProcess;
pub use link::{map_bytes, LinkBrain, Wire, DEFAULT_ATTEMPTS};
pub use native::{policy, Native, NativeSearcher};
pub use qemu::{qemu_command, Qemu};

use crate::brain::boards::CapacityError;
use crate::world::World;
use objsearch_core::map::cluster::ClusterId;
use objsearch_core::nn::format::WeightsError;
use objsearch_core::policy::{BbumsWeights, Choice, Method};
use objsearch_core::searcher::{Counters, Goal, SearchConfig, SearchError, Step};
use objsearch_core::wire::{ErrorCode, FrameError, McuMsg};
use objsearch_core::{Detection, Pose};
use std::path::PathBuf;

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
