//! The serial wire protocol between the robot's perception computer (or the
//! simulator) and the MCU running the search. See `docs/design/protocol.md` for the
//! byte-level description and examples.
//!
//! **Frames.** `COBS(postcard(message) ‖ crc32(postcard(message)))` followed
//! by one `0x00` delimiter. COBS (Cheshire & Baker, 1999) removes every zero
//! byte from the body, so `0x00` always marks a frame end and a receiver
//! resynchronises at the next delimiter after any corruption. CRC-32/IEEE,
//! little-endian, as in [`crate::util::crc::crc32`].
//!
//! **Decoder.** [`FrameDecoder`] takes bytes one at a time into a fixed
//! buffer. At a delimiter it returns the checked payload or a typed
//! [`FrameError`]; bytes beyond its capacity mark the frame oversize and it is
//! dropped at the next delimiter. No input byte sequence can make it panic
//! or grow.

use crate::motion::Primitive;
use crate::perception::classes::NUM_COCO;
use crate::perception::observation::Detection;
use crate::policy::Method;
pub mod framing;

pub use framing::{cobs_decode_in_place, cobs_encode, encode_frame, FrameDecoder, FrameError};
use serde::{Deserialize, Serialize};

/// Protocol version carried by `Hello` (3: `QueryCapacity` / `Capacity`).
pub const PROTOCOL_VERSION: u16 = 3;
/// Bytes per detection in an `Observation`: `u, v, depth` and 80 logits,
/// little-endian `f32`.
pub const DETECTION_BYTES: usize = 4 * (3 + NUM_COCO);
/// Largest decoded payload (message + CRC) the MCU accepts: 16 detections
/// plus headers.
pub const MAX_PAYLOAD: usize = 16 * DETECTION_BYTES + 64;
/// Largest encoded frame body (COBS adds one byte per 254).
pub const MAX_FRAME: usize = MAX_PAYLOAD + MAX_PAYLOAD / 254 + 2;
/// Map bytes per `MapInit` chunk (2 bits per cell: 256 cells). Short, like
/// [`STAGE_CHUNK`], so that a chunk gets through a link that corrupts a
/// percent of its bytes; the 46 × 46 apartment takes 9 chunks.
pub const MAP_CHUNK_BYTES: usize = 64;

/// Host → MCU.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum HostMsg<'a> {
    /// Start of a session; the MCU answers `Ready` or `Error(BadVersion)`.
    Hello {
        /// [`PROTOCOL_VERSION`].
        version: u16,
    },
    /// One chunk of the occupancy grid: 2 bits per cell in row-major order,
    /// four cells per byte, low bits first (0 free, 1 occupied, 2 unknown).
    MapInit {
        /// Width in cells.
        width: u16,
        /// Height in cells.
        height: u16,
        /// Metres per cell.
        resolution: f32,
        /// World x of cell (0, 0)'s corner.
        origin_x: f32,
        /// World y of cell (0, 0)'s corner.
        origin_y: f32,
        /// Index of this chunk.
        chunk: u16,
        /// Number of chunks.
        chunks: u16,
        /// At most [`MAP_CHUNK_BYTES`] bytes of cells.
        #[serde(borrow)]
        cells: &'a [u8],
    },
    /// The target class (COCO id).
    SetTarget {
        /// COCO id.
        class: u8,
    },
    /// Search configuration.
    Config {
        /// Softmax temperature.
        temperature: f32,
        /// Termination threshold τ.
        tau: f32,
        /// False-negative rate η.
        eta: f32,
        /// Distance decay λ.
        lambda: f32,
        /// Method code ([`method_code`]).
        method: u8,
        /// Episode seed.
        seed: u64,
        /// CRC-32 of the int8 weights file BBDPS must use (the MCU picks the
        /// embedded blob with this CRC); 0 when the method needs none.
        weights_crc: u32,
    },
    /// One frame: pose and detections ([`DETECTION_BYTES`] each). `seq`
    /// increases by one per new observation; a repeated `seq` is a retry, and
    /// the MCU answers it with its cached reply instead of fusing it again.
    Observation {
        /// Sequence number (wrapping).
        seq: u16,
        /// World x.
        x: f32,
        /// World y.
        y: f32,
        /// Heading.
        yaw: f32,
        /// Packed detections sent inline (empty when `staged > 0`).
        #[serde(borrow)]
        detections: &'a [u8],
        /// Detections sent beforehand in `Detections` chunks of this `seq`
        /// (0: the inline ones are used).
        staged: u8,
    },
    /// Start a new episode with the same map and configuration.
    Reset,
    /// Ask for the MCU's measurements; answered with `Stats`.
    QueryStats,
    /// One chunk of packed detections for observation `seq`, for lossy
    /// links: a short frame survives byte errors that would almost surely
    /// hit a 5 KiB one. `offset` is a multiple of [`STAGE_CHUNK`]; every
    /// chunk but the last is [`STAGE_CHUNK`] bytes. Answered with `Ready`.
    Detections {
        /// The observation these belong to.
        seq: u16,
        /// Detections staged in all (the observation's `staged`).
        count: u8,
        /// Byte offset into the packed detections.
        offset: u16,
        /// The bytes.
        #[serde(borrow)]
        bytes: &'a [u8],
    },
    /// Ask what the MCU was compiled to hold; answered with `Capacity`, at
    /// any time. A host checks a map against it before sending the map.
    QueryCapacity,
}

/// Bytes per `Detections` chunk.
pub const STAGE_CHUNK: usize = 64;

/// MCU → host.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum McuMsg {
    /// Ready for the next message.
    Ready,
    /// Execute this primitive ([`primitive_code`]).
    Primitive(u8),
    /// Target found.
    Found {
        /// Candidate cell.
        cell: u16,
        /// Calibrated confidence.
        confidence: f32,
    },
    /// Horizon reached.
    GaveUp,
    /// Something was wrong; see [`ErrorCode`].
    Error(u8),
    /// The MCU's measurements since boot (answer to `QueryStats`).
    Stats(Stats),
    /// The MCU's compiled capacity (answer to `QueryCapacity`): a larger
    /// map is refused with `Error(BadMap)`.
    Capacity {
        /// Grid cells (width × height).
        cells: u32,
        /// Candidate cells (the belief's slots).
        candidates: u32,
        /// Clusters.
        clusters: u16,
        /// Bytes of int8 DQN activation scratch: BBDPS runs on a `w × h` map
        /// if `nn::scratch_len(channels, w, h)` fits.
        dqn_scratch: u32,
    },
}

/// Measurements the MCU keeps since boot. Instruction counts come from
/// SysTick under QEMU's `-icount shift=0` (see `firmware/`); on hardware
/// they are core cycles. Zero where the target has no counter (the host).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Stats {
    /// Observations fused (perception halves timed).
    pub steps: u32,
    /// Sum of instructions over the perception halves (belief update with
    /// visibility).
    pub step_total: u64,
    /// Largest perception half.
    pub step_max: u32,
    /// Goal decisions timed (action halves that chose a new goal).
    pub decisions: u32,
    /// Sum of instructions over decision halves (goal selection, DQN).
    pub decision_total: u64,
    /// Largest decision half.
    pub decision_max: u32,
    /// Largest DQN forward pass alone.
    pub dqn_max: u32,
    /// Stack bytes ever used (stack painting).
    pub stack_used: u32,
    /// Frames dropped by the decoder (CRC, COBS, oversize).
    pub dropped_frames: u32,
    /// Retried observations answered from the cache.
    pub retries: u32,
}

impl Stats {
    /// Nothing measured yet.
    pub const ZERO: Stats = Stats {
        steps: 0,
        step_total: 0,
        step_max: 0,
        decisions: 0,
        decision_total: 0,
        decision_max: 0,
        dqn_max: 0,
        stack_used: 0,
        dropped_frames: 0,
        retries: 0,
    };
}

/// Error codes carried by `McuMsg::Error`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum ErrorCode {
    /// The CRC did not match.
    BadCrc = 1,
    /// COBS decoding failed.
    BadCobs = 2,
    /// The frame exceeded [`MAX_FRAME`].
    Oversize = 3,
    /// The payload is not a valid message.
    Malformed = 4,
    /// `Hello` carried another protocol version.
    BadVersion = 5,
    /// A message arrived before the map and configuration were complete.
    NotReady = 6,
    /// The map is invalid or does not fit.
    BadMap = 7,
    /// The configuration is out of range.
    BadConfig = 8,
    /// The observation was refused (pose off the map or in a wall).
    BadObservation = 9,
    /// BBDPS was asked for but the weights failed validation.
    NoWeights = 10,
    /// The episode has ended; send `Reset`.
    Finished = 11,
}

impl core::fmt::Display for ErrorCode {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            ErrorCode::BadCrc => "frame CRC mismatch",
            ErrorCode::BadCobs => "bad COBS encoding",
            ErrorCode::Oversize => "frame too large",
            ErrorCode::Malformed => "malformed message",
            ErrorCode::BadVersion => "protocol version mismatch",
            ErrorCode::NotReady => "not ready (no map or configuration yet)",
            ErrorCode::BadMap => "the map was refused (too large for this board, or invalid)",
            ErrorCode::BadConfig => "the configuration was refused",
            ErrorCode::BadObservation => "the observation was refused",
            ErrorCode::NoWeights => "no valid weights with that CRC on the MCU",
            ErrorCode::Finished => "the episode has ended",
        })
    }
}

impl core::error::Error for ErrorCode {}

impl FrameError {
    /// The wire error code for a dropped frame.
    pub fn code(self) -> ErrorCode {
        match self {
            FrameError::Oversize | FrameError::BufferTooSmall => ErrorCode::Oversize,
            FrameError::BadCobs => ErrorCode::BadCobs,
            FrameError::BadCrc => ErrorCode::BadCrc,
            FrameError::Serialize => ErrorCode::Malformed,
        }
    }
}

/// The wire code of a primitive. Fixed here, apart from any list order, so
/// that reordering [`Primitive::ALL`] cannot change the protocol.
pub const fn primitive_code(p: Primitive) -> u8 {
    match p {
        Primitive::MoveForward => 0,
        Primitive::TurnLeft => 1,
        Primitive::TurnRight => 2,
    }
}

/// The primitive of a wire code, or `None` for an unknown code.
pub const fn primitive_from_code(c: u8) -> Option<Primitive> {
    match c {
        0 => Some(Primitive::MoveForward),
        1 => Some(Primitive::TurnLeft),
        2 => Some(Primitive::TurnRight),
        _ => None,
    }
}

/// The wire code of a method. Fixed here, apart from [`Method::ALL`]'s order.
pub const fn method_code(m: Method) -> u8 {
    match m {
        Method::Rws => 0,
        Method::Pcss => 1,
        Method::Bbums => 2,
        Method::Bbdps => 3,
    }
}

/// The method of a wire code, or `None` for an unknown code.
pub const fn method_from_code(c: u8) -> Option<Method> {
    match c {
        0 => Some(Method::Rws),
        1 => Some(Method::Pcss),
        2 => Some(Method::Bbums),
        3 => Some(Method::Bbdps),
        _ => None,
    }
}

/// Decode a host message from a checked payload.
pub fn decode_host(payload: &[u8]) -> Result<HostMsg<'_>, ErrorCode> {
    postcard::from_bytes(payload).map_err(|_| ErrorCode::Malformed)
}

/// Decode an MCU message from a checked payload.
pub fn decode_mcu(payload: &[u8]) -> Result<McuMsg, ErrorCode> {
    postcard::from_bytes(payload).map_err(|_| ErrorCode::Malformed)
}

/// Pack a detection into [`DETECTION_BYTES`] little-endian bytes.
pub fn pack_detection(d: &Detection, out: &mut [u8]) -> Result<(), FrameError> {
    let out = out
        .get_mut(..DETECTION_BYTES)
        .ok_or(FrameError::BufferTooSmall)?;
    let vals = [d.u, d.v, d.depth].into_iter().chain(d.logits);
    for (chunk, v) in out.chunks_exact_mut(4).zip(vals) {
        chunk.copy_from_slice(&v.to_le_bytes());
    }
    Ok(())
}

/// Unpack detection `i` of a packed list, or `None` past the end.
pub fn unpack_detection(bytes: &[u8], i: usize) -> Option<Detection> {
    let b = bytes.get(i * DETECTION_BYTES..(i + 1) * DETECTION_BYTES)?;
    let f = |k: usize| f32::from_le_bytes([b[4 * k], b[4 * k + 1], b[4 * k + 2], b[4 * k + 3]]);
    let mut logits = [0.0f32; NUM_COCO];
    for (j, l) in logits.iter_mut().enumerate() {
        *l = f(3 + j);
    }
    Some(Detection {
        u: f(0),
        v: f(1),
        depth: f(2),
        logits,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wire_codes_are_fixed_and_round_trip() {
        // The codes of docs/design/protocol.md, whatever the order of the lists.
        assert_eq!(primitive_code(Primitive::MoveForward), 0);
        assert_eq!(primitive_code(Primitive::TurnLeft), 1);
        assert_eq!(primitive_code(Primitive::TurnRight), 2);
        assert_eq!(method_code(Method::Rws), 0);
        assert_eq!(method_code(Method::Bbdps), 3);
        for p in Primitive::ALL {
            assert_eq!(primitive_from_code(primitive_code(p)), Some(p));
        }
        for m in Method::ALL {
            assert_eq!(method_from_code(method_code(m)), Some(m));
        }
        assert_eq!(primitive_from_code(3), None);
        assert_eq!(method_from_code(4), None);
    }

    #[test]
    fn cobs_known_vectors() {
        // From the COBS paper's examples.
        let cases: [(&[u8], &[u8]); 4] = [
            (&[0x00], &[0x01, 0x01]),
            (&[0x00, 0x00], &[0x01, 0x01, 0x01]),
            (&[0x11, 0x22, 0x00, 0x33], &[0x03, 0x11, 0x22, 0x02, 0x33]),
            (&[0x11, 0x00, 0x00, 0x00], &[0x02, 0x11, 0x01, 0x01, 0x01]),
        ];
        for (raw, enc) in cases {
            let mut out = [0u8; 16];
            let n = cobs_encode(raw, &mut out).unwrap();
            assert_eq!(&out[..n], enc);
            let mut b = [0u8; 16];
            b[..n].copy_from_slice(enc);
            let m = cobs_decode_in_place(&mut b[..n]).unwrap();
            assert_eq!(&b[..m], raw);
        }
        // 254 non-zero bytes: one 0xFF block.
        let raw = [7u8; 254];
        let mut out = [0u8; 300];
        let n = cobs_encode(&raw, &mut out).unwrap();
        assert_eq!(out[0], 0xFF);
        let m = cobs_decode_in_place(&mut out[..n]).unwrap();
        assert_eq!(&out[..m], &raw[..]);
    }

    #[test]
    fn frames_round_trip_and_resync() {
        let mut scratch = [0u8; 64];
        let mut frame = [0u8; 80];
        let msg = McuMsg::Found {
            cell: 513,
            confidence: 0.9,
        };
        let n = encode_frame(&msg, &mut scratch, &mut frame).unwrap();
        assert_eq!(frame[n - 1], 0);
        assert!(frame[..n - 1].iter().all(|&b| b != 0));
        let mut dec = FrameDecoder::<128>::new();
        // Garbage, a corrupted copy, then a clean copy.
        for &b in &[0x42u8, 0x17, 0x00] {
            let _ = dec.push(b);
        }
        let mut bad = frame;
        bad[2] ^= 0x20;
        let mut results = heapless::Vec::<Result<(), FrameError>, 4>::new();
        for &b in bad[..n].iter().chain(frame[..n].iter()) {
            if let Some(r) = dec.push(b) {
                results.push(r).unwrap();
                if r.is_ok() {
                    assert_eq!(decode_mcu(dec.payload()), Ok(msg));
                }
            }
        }
        assert_eq!(results.len(), 2);
        assert!(results[0].is_err());
        assert!(results[1].is_ok());
    }
}
