//! Framing: `COBS(payload ‖ crc32(payload))` and a `0x00` delimiter, and the
//! byte-at-a-time [`FrameDecoder`] (see [`crate::wire`]).

use crate::util::crc::crc32;
use serde::Serialize;

/// Why a frame was dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum FrameError {
    /// More than the decoder's capacity before a delimiter.
    Oversize,
    /// Not valid COBS.
    BadCobs,
    /// Shorter than a CRC, or the CRC does not match.
    BadCrc,
    /// The output buffer is too small (encoder).
    BufferTooSmall,
    /// The message could not be serialised (encoder).
    Serialize,
}

impl core::fmt::Display for FrameError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            FrameError::Oversize => "more bytes than the decoder holds before a delimiter",
            FrameError::BadCobs => "bad COBS encoding",
            FrameError::BadCrc => "CRC mismatch",
            FrameError::BufferTooSmall => "the output buffer is too small",
            FrameError::Serialize => "the message could not be serialised",
        })
    }
}

impl core::error::Error for FrameError {}

/// COBS-encode `src` into `dst` (no delimiter). Returns the encoded length.
pub fn cobs_encode(src: &[u8], dst: &mut [u8]) -> Result<usize, FrameError> {
    let mut code_at = 0usize;
    let mut out = 1usize;
    let mut code = 1u8;
    if dst.is_empty() {
        return Err(FrameError::BufferTooSmall);
    }
    for &b in src {
        if b == 0 {
            dst[code_at] = code;
            code_at = out;
            out += 1;
            code = 1;
        } else {
            *dst.get_mut(out).ok_or(FrameError::BufferTooSmall)? = b;
            out += 1;
            code += 1;
            if code == 0xFF {
                dst[code_at] = code;
                code_at = out;
                out += 1;
                code = 1;
            }
        }
        if out > dst.len() {
            return Err(FrameError::BufferTooSmall);
        }
    }
    *dst.get_mut(code_at).ok_or(FrameError::BufferTooSmall)? = code;
    Ok(out)
}

/// COBS-decode `buf` in place (no delimiter inside). Returns the decoded
/// length.
pub fn cobs_decode_in_place(buf: &mut [u8]) -> Result<usize, FrameError> {
    let (mut read, mut write) = (0usize, 0usize);
    while read < buf.len() {
        let code = buf[read];
        if code == 0 {
            return Err(FrameError::BadCobs);
        }
        read += 1;
        for _ in 1..code {
            let b = *buf.get(read).ok_or(FrameError::BadCobs)?;
            if b == 0 {
                return Err(FrameError::BadCobs);
            }
            buf[write] = b;
            write += 1;
            read += 1;
        }
        if code != 0xFF && read < buf.len() {
            buf[write] = 0;
            write += 1;
        }
    }
    Ok(write)
}

/// Encode a message as a complete frame (body and delimiter) into `out`,
/// using `scratch` for the payload. Returns the frame length.
///
/// ```
/// use objsearch_core::wire::{decode_mcu, encode_frame, FrameDecoder, McuMsg, MAX_FRAME};
/// let (mut scratch, mut frame) = ([0u8; 64], [0u8; 64]);
/// let n = encode_frame(&McuMsg::GaveUp, &mut scratch, &mut frame).unwrap();
/// assert_eq!(frame[n - 1], 0); // the delimiter
/// let mut rx = FrameDecoder::<MAX_FRAME>::new();
/// let mut got = None;
/// for &b in &frame[..n] {
///     if let Some(done) = rx.push(b) {
///         done.unwrap();
///         got = Some(decode_mcu(rx.payload()).unwrap());
///     }
/// }
/// assert_eq!(got, Some(McuMsg::GaveUp));
/// ```
pub fn encode_frame<M: Serialize>(
    msg: &M,
    scratch: &mut [u8],
    out: &mut [u8],
) -> Result<usize, FrameError> {
    let n = postcard::to_slice(msg, scratch)
        .map_err(|_| FrameError::Serialize)?
        .len();
    let crc = crc32(&scratch[..n]);
    scratch
        .get_mut(n..n + 4)
        .ok_or(FrameError::BufferTooSmall)?
        .copy_from_slice(&crc.to_le_bytes());
    let len = cobs_encode(&scratch[..n + 4], out)?;
    *out.get_mut(len).ok_or(FrameError::BufferTooSmall)? = 0;
    Ok(len + 1)
}

/// A streaming frame decoder with a `B`-byte buffer.
#[derive(Clone, Debug)]
pub struct FrameDecoder<const B: usize> {
    buf: [u8; B],
    len: usize,
    oversize: bool,
    payload: usize,
}

impl<const B: usize> Default for FrameDecoder<B> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const B: usize> FrameDecoder<B> {
    /// An empty decoder.
    pub const fn new() -> Self {
        Self {
            buf: [0; B],
            len: 0,
            oversize: false,
            payload: 0,
        }
    }

    /// Feed one byte. At a delimiter, returns `Some(Ok(()))` when a checked
    /// payload is ready in [`FrameDecoder::payload`], or `Some(Err(_))` for a
    /// dropped frame. Empty frames (back-to-back delimiters) are ignored.
    pub fn push(&mut self, byte: u8) -> Option<Result<(), FrameError>> {
        if byte != 0 {
            if self.len < B {
                self.buf[self.len] = byte;
                self.len += 1;
            } else {
                self.oversize = true;
            }
            return None;
        }
        let (len, oversize) = (self.len, self.oversize);
        self.len = 0;
        self.oversize = false;
        self.payload = 0;
        if oversize {
            return Some(Err(FrameError::Oversize));
        }
        if len == 0 {
            return None;
        }
        let n = match cobs_decode_in_place(&mut self.buf[..len]) {
            Ok(n) => n,
            Err(e) => return Some(Err(e)),
        };
        if n < 4 {
            return Some(Err(FrameError::BadCrc));
        }
        let (body, tail) = self.buf[..n].split_at(n - 4);
        if crc32(body) != u32::from_le_bytes([tail[0], tail[1], tail[2], tail[3]]) {
            return Some(Err(FrameError::BadCrc));
        }
        self.payload = n - 4;
        Some(Ok(()))
    }

    /// The last checked payload (postcard bytes of one message).
    pub fn payload(&self) -> &[u8] {
        &self.buf[..self.payload]
    }
}
