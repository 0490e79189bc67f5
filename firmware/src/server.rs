//! Framing around [`App`]: bytes in, reply frames out (COBS + CRC, see
//! `objsearch_core::wire`), and the serve loop over embedded-io.
//!
//! A frame the decoder drops (bad CRC, bad COBS, oversize) or a payload that
//! is not a message is answered with `Error(code)`; the decoder has already
//! resynchronised at that frame's delimiter. No byte sequence can make this
//! panic: the decoder is bounded and every reply fits [`REPLY_FRAME`].

use crate::app::App;
use embedded_hal::delay::DelayNs;
use embedded_hal::digital::OutputPin;
use embedded_io::{Read, Write};
use objsearch_core::wire::{
    decode_host, encode_frame, ErrorCode, FrameDecoder, HostMsg, McuMsg, MAX_FRAME,
};

/// Largest reply payload (`Stats` is the longest, about 45 bytes).
pub const REPLY_PAYLOAD: usize = 64;
/// Largest reply frame.
pub const REPLY_FRAME: usize = REPLY_PAYLOAD + 8;

/// What a [`Server`] serves: one decoded message in, one reply out, and a
/// reply for a frame the decoder dropped. [`App`] of any board's capacity.
pub trait Handler {
    /// Handle one message; returns the reply.
    fn handle(&mut self, msg: &HostMsg<'_>) -> McuMsg;
    /// Count a dropped frame and build its reply.
    fn dropped_frame(&mut self, code: ErrorCode) -> McuMsg;
}

impl<
        const N: usize,
        const W: usize,
        const C: usize,
        const M: usize,
        const S: usize,
        const MB: usize,
    > Handler for App<N, W, C, M, S, MB>
{
    fn handle(&mut self, msg: &HostMsg<'_>) -> McuMsg {
        App::handle(self, msg)
    }
    fn dropped_frame(&mut self, code: ErrorCode) -> McuMsg {
        App::dropped_frame(self, code)
    }
}

/// The app behind its frame decoder.
pub struct Server<A> {
    /// The application.
    pub app: A,
    decoder: FrameDecoder<MAX_FRAME>,
    scratch: [u8; REPLY_PAYLOAD],
    out: [u8; REPLY_FRAME],
}

/// What one [`Server::serve`] call did.
#[derive(Clone, Copy, PartialEq, Eq, Debug, Default)]
pub struct Served {
    /// Bytes read.
    pub bytes: usize,
    /// Replies written.
    pub replies: usize,
}

impl<A> Server<A> {
    /// Wrap an app.
    pub const fn new(app: A) -> Self {
        Self {
            app,
            decoder: FrameDecoder::new(),
            scratch: [0; REPLY_PAYLOAD],
            out: [0; REPLY_FRAME],
        }
    }
}

impl<A: Handler> Server<A> {
    /// Take one byte from the link; at a frame's end, returns the reply frame.
    pub fn push(&mut self, byte: u8) -> Option<&[u8]> {
        let reply = match self.decoder.push(byte)? {
            Err(e) => self.app.dropped_frame(e.code()),
            Ok(()) => match decode_host(self.decoder.payload()) {
                Ok(msg) => self.app.handle(&msg),
                Err(code) => self.app.dropped_frame(code),
            },
        };
        self.encode(&reply)
    }

    /// The frame the firmware sends once at boot, unasked: `Ready`, so the
    /// host knows the link is up before it sends anything.
    pub fn boot_frame(&mut self) -> Option<&[u8]> {
        self.encode(&McuMsg::Ready)
    }

    fn encode(&mut self, reply: &McuMsg) -> Option<&[u8]> {
        match encode_frame(reply, &mut self.scratch, &mut self.out) {
            Ok(n) => Some(&self.out[..n]),
            // Every McuMsg fits REPLY_PAYLOAD (a unit test checks Stats at its
            // largest); if not, say so with the shortest reply.
            Err(_) => {
                let n = encode_frame(
                    &McuMsg::Error(ErrorCode::Oversize as u8),
                    &mut self.scratch,
                    &mut self.out,
                )
                .ok()?;
                Some(&self.out[..n])
            }
        }
    }

    /// One blocking read from `link`, then a reply written for every frame
    /// that ended in it. `status` is high while a reply is being written;
    /// after a link error the loop backs off for `delay` 100 µs.
    pub fn serve<L: Read + Write, P: OutputPin, D: DelayNs>(
        &mut self,
        link: &mut L,
        status: &mut P,
        delay: &mut D,
    ) -> Served {
        let mut buf = [0u8; 64];
        let n = match link.read(&mut buf) {
            Ok(n) => n,
            Err(_) => {
                delay.delay_us(100);
                return Served::default();
            }
        };
        let mut served = Served {
            bytes: n,
            replies: 0,
        };
        for &b in &buf[..n] {
            if let Some(frame) = self.push(b) {
                let _ = status.set_high();
                // A write error loses this reply; the host times out and resends.
                let _ = link.write_all(frame).and_then(|_| link.flush());
                let _ = status.set_low();
                served.replies += 1;
            }
        }
        served
    }
}
