//! The host side of the wire protocol (`docs/design/protocol.md`): [`LinkBrain`],
//! one request and one reply over any byte link ([`Wire`]), resending on
//! link errors and timeouts; the map as the protocol's 2-bit cells.

use crate::brain::boards::check_fits;
use crate::brain::{Board, Brain, BrainError, Setup};
use crate::world::World;
use objsearch_core::map::grid::{CellId, CellState};
use objsearch_core::policy::{BbumsWeights, Method};
use objsearch_core::searcher::Step;
use objsearch_core::wire::{
    decode_mcu, encode_frame, pack_detection, primitive_from_code, ErrorCode, FrameDecoder,
    HostMsg, McuMsg, Stats, DETECTION_BYTES, MAP_CHUNK_BYTES, MAX_FRAME, MAX_PAYLOAD,
    PROTOCOL_VERSION, STAGE_CHUNK,
};
use objsearch_core::{Detection, Pose};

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
