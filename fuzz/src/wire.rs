//! Fuzz target 1: the serial wire decoder.
//!
//! The input is turned into a byte stream (see [`stream`]) that is fed one
//! byte at a time to two [`FrameDecoder`]s: the firmware's (capacity
//! [`MAX_FRAME`]) and a small one (capacity [`SMALL`]) that reaches the
//! oversize path with short inputs. Every result is checked against
//! [`model_frames`], a plain independent model of the framing (split at
//! `0x00`, COBS-decode, check the CRC-32 trailer).
//!
//! Invariants asserted:
//! - no panic, whatever the bytes;
//! - `push` returns `None` between delimiters and, at each delimiter, exactly
//!   the model's verdict (the same payload bytes, or the same error kind);
//! - a refused frame leaves no partial state: right after every error the
//!   payload is empty, and (for the first [`PROBES`] errors of an input) a
//!   clone of the decoder fed a clean reference frame returns that frame
//!   exactly (resynchronisation at the next delimiter); the same holds at the
//!   end of the stream after one `0x00`; and every later frame of the stream
//!   gets the model's verdict;
//! - every accepted payload goes through `decode_host` and `decode_mcu`; a
//!   message that decodes re-encodes with the real encoder into a frame that
//!   decodes to the same message (compared as postcard bytes, since NaN
//!   floats are not equal to themselves).

use objsearch_core::util::crc::crc32;
use objsearch_core::wire::{
    cobs_encode, decode_host, decode_mcu, encode_frame, FrameDecoder, FrameError, HostMsg, McuMsg,
    MAX_FRAME,
};
use std::cell::RefCell;
use std::sync::OnceLock;

/// Capacity of the small decoder.
pub const SMALL: usize = 64;

/// The stream fed to the decoders. `data[0]` picks the mode: even, the rest
/// of the input is the raw stream; odd, the rest is a list of records
/// `[len, kind, len bytes]`, each appended as raw bytes (`kind` even) or as a
/// correctly framed payload (`kind` odd: COBS of bytes ‖ CRC-32, then
/// `0x00`), so the fuzzer reaches the message decoders past the CRC.
pub fn stream(data: &[u8]) -> Vec<u8> {
    let Some((&mode, rest)) = data.split_first() else {
        return Vec::new();
    };
    if mode & 1 == 0 {
        return rest.to_vec();
    }
    let mut out = Vec::new();
    let mut rest = rest;
    while let [len, kind, tail @ ..] = rest {
        let n = (*len as usize).min(tail.len());
        let (chunk, next) = tail.split_at(n);
        if kind & 1 == 0 {
            out.extend_from_slice(chunk);
        } else {
            out.extend_from_slice(&frame_payload(chunk));
        }
        rest = next;
    }
    out.extend_from_slice(rest);
    out
}

/// A complete frame carrying `payload`: COBS(payload ‖ CRC-32) and `0x00`.
pub fn frame_payload(payload: &[u8]) -> Vec<u8> {
    let mut body = payload.to_vec();
    body.extend_from_slice(&crc32(payload).to_le_bytes());
    let mut out = vec![0u8; body.len() + body.len() / 254 + 2];
    let n = cobs_encode(&body, &mut out).expect("COBS output sized for the worst case");
    out.truncate(n);
    out.push(0);
    out
}

/// What a decoder must report at one delimiter.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// A checked payload.
    Payload(Vec<u8>),
    /// A dropped frame.
    Dropped(FrameError),
}

/// Plain COBS decoding of one frame body (no zero inside), or `None`.
fn model_cobs(body: &[u8]) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(body.len());
    let mut i = 0;
    while i < body.len() {
        let code = body[i] as usize;
        let block = body.get(i + 1..i + code)?;
        out.extend_from_slice(block);
        i += code;
        if code != 0xFF && i < body.len() {
            out.push(0);
        }
    }
    Some(out)
}

/// The verdict at each delimiter of `bytes` for a decoder of capacity
/// `cap`: a frame of more than `cap` bytes is oversize, an empty one is
/// skipped, else COBS then the CRC trailer decide.
pub fn model_frames(bytes: &[u8], cap: usize) -> Vec<Option<Verdict>> {
    let mut out = Vec::new();
    let mut start = 0;
    for (i, &b) in bytes.iter().enumerate() {
        if b != 0 {
            continue;
        }
        let body = &bytes[start..i];
        start = i + 1;
        out.push(if body.len() > cap {
            Some(Verdict::Dropped(FrameError::Oversize))
        } else if body.is_empty() {
            None
        } else {
            Some(match model_cobs(body) {
                None => Verdict::Dropped(FrameError::BadCobs),
                Some(p) if p.len() < 4 => Verdict::Dropped(FrameError::BadCrc),
                Some(p) => {
                    let (msg, tail) = p.split_at(p.len() - 4);
                    if crc32(msg).to_le_bytes() == tail {
                        Verdict::Payload(msg.to_vec())
                    } else {
                        Verdict::Dropped(FrameError::BadCrc)
                    }
                }
            })
        });
    }
    out
}

/// The reference message used to check resynchronisation.
const REFERENCE: HostMsg<'static> = HostMsg::Config {
    temperature: 0.5,
    tau: 0.9,
    eta: 0.1,
    lambda: 0.25,
    method: 3,
    seed: 0x0123_4567_89AB_CDEF,
    weights_crc: 0xDEAD_BEEF,
};

/// A clean frame of `msg`, whose postcard form has at most `cap` bytes.
fn encode<M: serde::Serialize>(msg: &M, cap: usize) -> Vec<u8> {
    let mut scratch = vec![0u8; cap + 4];
    let mut out = vec![0u8; cap + 4 + cap / 254 + 3];
    let n = encode_frame(msg, &mut scratch, &mut out).expect("message fits a frame");
    out.truncate(n);
    out
}

/// Postcard bytes of `msg` (the comparison key for messages with NaN), at
/// most `cap` of them.
fn bytes_of<M: serde::Serialize>(msg: &M, cap: usize) -> Vec<u8> {
    let mut buf = vec![0u8; cap];
    postcard::to_slice(msg, &mut buf)
        .expect("a decoded message re-serialises")
        .to_vec()
}

/// The reference frame and its payload, encoded once.
fn reference() -> &'static (Vec<u8>, Vec<u8>) {
    static R: OnceLock<(Vec<u8>, Vec<u8>)> = OnceLock::new();
    R.get_or_init(|| (encode(&REFERENCE, 64), bytes_of(&REFERENCE, 64)))
}

/// Feed a whole frame to `dec`; the verdict at its delimiter.
fn feed_frame<const B: usize>(dec: &mut FrameDecoder<B>, frame: &[u8]) -> Option<Verdict> {
    let (last, body) = frame.split_last().expect("non-empty frame");
    assert_eq!(*last, 0, "a frame ends with its delimiter");
    for &b in body {
        assert!(dec.push(b).is_none(), "verdict before the delimiter");
    }
    dec.push(0).map(|r| match r {
        Ok(()) => Verdict::Payload(dec.payload().to_vec()),
        Err(e) => Verdict::Dropped(e),
    })
}

/// Refused frames per input and decoder after which a clean reference frame
/// is fed to a clone of the decoder.
const PROBES: usize = 16;

/// The next clean frame is accepted exactly (on a clone of `dec`).
fn assert_resyncs<const B: usize>(dec: &FrameDecoder<B>) {
    let (frame, payload) = reference();
    if frame.len() - 1 > B {
        return;
    }
    let mut probe = dec.clone();
    let got = feed_frame(&mut probe, frame);
    let want = Verdict::Payload(payload.clone());
    assert_eq!(
        got,
        Some(want),
        "no resynchronisation after a refused frame"
    );
}

/// Frame capacity for re-encoded messages: a re-encoded payload is never
/// longer than the accepted one (at most the decoder's capacity), and COBS
/// may add a code byte more than the original frame had.
const REFRAME: usize = MAX_FRAME + MAX_FRAME / 254 + 8;

thread_local! {
    /// A decoder for re-encoded frames, reused: each frame fed to it ends
    /// with a delimiter, which leaves it empty.
    static REDECODER: RefCell<Box<FrameDecoder<REFRAME>>> =
        RefCell::new(Box::new(FrameDecoder::new()));
}

/// Decode an accepted payload both ways; re-encode what decodes.
fn check_payload(payload: &[u8]) {
    let cap = payload.len();
    if let Ok(msg) = decode_host(payload) {
        let frame = encode(&msg, cap);
        let p = REDECODER.with(|d| match feed_frame(&mut **d.borrow_mut(), &frame) {
            Some(Verdict::Payload(p)) => p,
            other => panic!("re-encoded host message {msg:?} gave {other:?}"),
        });
        let again = decode_host(&p).expect("re-encoded host message decodes");
        assert_eq!(
            bytes_of(&again, cap),
            bytes_of(&msg, cap),
            "host message changed"
        );
    }
    if let Ok(msg) = decode_mcu(payload) {
        let frame = encode(&msg, cap);
        let mut dec = FrameDecoder::<256>::new();
        let Some(Verdict::Payload(p)) = feed_frame(&mut dec, &frame) else {
            panic!("re-encoded MCU message {msg:?} refused");
        };
        let again: McuMsg = decode_mcu(&p).expect("re-encoded MCU message decodes");
        assert_eq!(
            bytes_of(&again, cap),
            bytes_of(&msg, cap),
            "MCU message changed"
        );
    }
}

/// Run `bytes` through a decoder of capacity `B` against the model.
fn run<const B: usize>(bytes: &[u8]) {
    let mut dec = Box::new(FrameDecoder::<B>::new());
    // Each probe clones the decoder (its whole buffer): the first few
    // refusals of an input get one. Every later frame of the stream is still
    // checked against the model, which is resynchronisation too.
    let mut probes = PROBES;
    let mut want = model_frames(bytes, B).into_iter();
    for &b in bytes {
        let got = dec.push(b);
        if b != 0 {
            assert!(got.is_none(), "verdict at a non-delimiter byte");
            continue;
        }
        let got = got.map(|r| match r {
            Ok(()) => Verdict::Payload(dec.payload().to_vec()),
            Err(e) => Verdict::Dropped(e),
        });
        let expected = want.next().expect("model has a verdict per delimiter");
        assert_eq!(
            got, expected,
            "decoder (capacity {B}) disagrees with the model"
        );
        match got {
            Some(Verdict::Payload(p)) => check_payload(&p),
            Some(Verdict::Dropped(_)) => {
                assert!(
                    dec.payload().is_empty(),
                    "payload left after a refused frame"
                );
                if probes > 0 {
                    probes -= 1;
                    assert_resyncs(&*dec);
                }
            }
            None => {}
        }
    }
    // Whatever is left half-received, one delimiter ends it.
    if let Some(Ok(())) = dec.push(0) {
        check_payload(dec.payload());
    } else {
        assert!(
            dec.payload().is_empty(),
            "payload left after a refused frame"
        );
    }
    assert_resyncs(&*dec);
}

/// The fuzz target: see the module docs.
pub fn check(data: &[u8]) {
    let bytes = stream(data);
    run::<MAX_FRAME>(&bytes);
    run::<SMALL>(&bytes);
}

/// Seed inputs: clean frames of every message kind from the real encoder,
/// in mode 0 (raw stream), plus framed-payload records in mode 1.
pub fn seeds() -> Vec<(String, Vec<u8>)> {
    use objsearch_core::wire::{Stats, DETECTION_BYTES};
    let cells = [0x24u8; 64];
    let dets = [0x3Fu8; 2 * DETECTION_BYTES];
    let host: Vec<(&str, HostMsg<'_>)> = vec![
        ("hello", HostMsg::Hello { version: 2 }),
        (
            "mapinit",
            HostMsg::MapInit {
                width: 16,
                height: 16,
                resolution: 0.3,
                origin_x: -1.5,
                origin_y: 2.0,
                chunk: 0,
                chunks: 1,
                cells: &cells,
            },
        ),
        ("settarget", HostMsg::SetTarget { class: 62 }),
        ("config", REFERENCE),
        (
            "observation",
            HostMsg::Observation {
                seq: 7,
                x: 1.0,
                y: 2.0,
                yaw: 0.5,
                detections: &dets,
                staged: 0,
            },
        ),
        ("reset", HostMsg::Reset),
        ("querystats", HostMsg::QueryStats),
        (
            "detections",
            HostMsg::Detections {
                seq: 9,
                count: 2,
                offset: 64,
                bytes: &dets[..64],
            },
        ),
    ];
    let mcu: Vec<(&str, McuMsg)> = vec![
        ("ready", McuMsg::Ready),
        ("primitive", McuMsg::Primitive(3)),
        (
            "found",
            McuMsg::Found {
                cell: 513,
                confidence: 0.9,
            },
        ),
        ("gaveup", McuMsg::GaveUp),
        ("error", McuMsg::Error(7)),
        (
            "stats",
            McuMsg::Stats(Stats {
                steps: 10,
                step_total: 12345,
                decisions: 3,
                ..Stats::ZERO
            }),
        ),
    ];
    let mut out = Vec::new();
    for (name, m) in &host {
        let mut v = vec![0u8];
        v.extend(encode(m, MAX_FRAME));
        out.push((format!("host-{name}"), v));
    }
    for (name, m) in &mcu {
        let mut v = vec![0u8];
        v.extend(encode(m, MAX_FRAME));
        out.push((format!("mcu-{name}"), v));
    }
    // Garbage, a corrupted frame, then a clean one.
    let clean = reference().0.clone();
    let mut bad = clean.clone();
    bad[3] ^= 0x20;
    let mut v = vec![0u8, 0x42, 0x17, 0x00];
    v.extend(&bad);
    v.extend(&clean);
    out.push(("resync".into(), v));
    // Mode 1: one raw record, one framed payload (a `Hello`).
    let mut v = vec![1u8, 3, 0, 0x11, 0x22, 0x33];
    v.extend([2, 1, 0x00, 0x02]);
    out.push(("records".into(), v));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn model_agrees_with_the_encoder() {
        let frame = reference().0.clone();
        let v = model_frames(&frame, MAX_FRAME);
        assert_eq!(v, vec![Some(Verdict::Payload(reference().1.clone()))]);
        assert_eq!(
            model_frames(&frame, 4),
            vec![Some(Verdict::Dropped(FrameError::Oversize))]
        );
        // Valid COBS, but the last four bytes are not the CRC of the rest.
        let mut junk = [0u8; 16];
        let n = cobs_encode(&[1, 2, 3, 0, 5, 6, 7], &mut junk).unwrap();
        let mut bad = junk[..n].to_vec();
        bad.push(0);
        assert_eq!(
            model_frames(&bad, MAX_FRAME),
            vec![Some(Verdict::Dropped(FrameError::BadCrc))]
        );
        // The real decoder agrees on it, and resynchronises after it.
        run::<MAX_FRAME>(&bad);
        // A code byte pointing past the end.
        assert_eq!(
            model_frames(&[5, 1, 0], MAX_FRAME),
            vec![Some(Verdict::Dropped(FrameError::BadCobs))]
        );
    }

    #[test]
    fn framed_records_reach_the_message_decoder() {
        let s = stream(&[1, 2, 1, 0x00, 0x02]);
        let v = model_frames(&s, MAX_FRAME);
        let Some(Verdict::Payload(p)) = &v[0] else {
            panic!("record not framed: {v:?}");
        };
        assert_eq!(decode_host(p), Ok(HostMsg::Hello { version: 2 }));
    }
}
