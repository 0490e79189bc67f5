//! The firmware application on the host: the serve loop over embedded-io
//! with a mock link, pin and delay; session errors; and random bytes.

use embedded_hal::delay::DelayNs;
use embedded_hal::digital::{ErrorType as PinErrorType, OutputPin};
use embedded_io::{ErrorKind, ErrorType, Read, Write};
use objsearch_core::util::rng::Rng;
use objsearch_core::wire::*;
use objsearch_firmware::{blobs::WEIGHTS, App, BlobStatus, Platform, Server};
use std::collections::VecDeque;

#[derive(Debug)]
struct Empty;
impl embedded_io::Error for Empty {
    fn kind(&self) -> ErrorKind {
        ErrorKind::Other
    }
}

/// Bytes in, bytes out; reading an empty queue is an error (a UART overrun
/// stands in for it), which the serve loop must survive.
#[derive(Default)]
struct MockLink {
    rx: VecDeque<u8>,
    tx: Vec<u8>,
}
impl ErrorType for MockLink {
    type Error = Empty;
}
impl Read for MockLink {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Empty> {
        if self.rx.is_empty() {
            return Err(Empty);
        }
        let n = buf.len().min(self.rx.len()).min(7); // odd chunks
        for b in buf.iter_mut().take(n) {
            *b = self.rx.pop_front().unwrap();
        }
        Ok(n)
    }
}
impl Write for MockLink {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Empty> {
        self.tx.extend_from_slice(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> Result<(), Empty> {
        Ok(())
    }
}

#[derive(Default)]
struct Pin {
    rises: u32,
    high: bool,
}
impl PinErrorType for Pin {
    type Error = core::convert::Infallible;
}
impl OutputPin for Pin {
    fn set_low(&mut self) -> Result<(), Self::Error> {
        self.high = false;
        Ok(())
    }
    fn set_high(&mut self) -> Result<(), Self::Error> {
        self.rises += 1;
        self.high = true;
        Ok(())
    }
}

#[derive(Default)]
struct Delay(u64);
impl DelayNs for Delay {
    fn delay_ns(&mut self, ns: u32) {
        self.0 += ns as u64;
    }
}

fn server() -> Box<Server> {
    let mut s = Box::new(Server::new(App::new(Platform::NONE)));
    let status = s.app.load_weights(&WEIGHTS);
    assert!(status
        .iter()
        .all(|s| matches!(s, Some(BlobStatus::Valid(_)))));
    s
}

fn frame(m: &HostMsg<'_>) -> Vec<u8> {
    let mut scratch = vec![0u8; MAX_PAYLOAD];
    let mut out = vec![0u8; MAX_FRAME + 1];
    let n = encode_frame(m, &mut scratch, &mut out).unwrap();
    out[..n].to_vec()
}

fn replies(bytes: &[u8]) -> Vec<McuMsg> {
    let mut d = FrameDecoder::<128>::new();
    let mut out = Vec::new();
    for &b in bytes {
        if let Some(Ok(())) = d.push(b) {
            out.push(decode_mcu(d.payload()).unwrap());
        }
    }
    out
}

fn ask(s: &mut Server, m: &HostMsg<'_>) -> McuMsg {
    let mut out = Vec::new();
    for b in frame(m) {
        if let Some(f) = s.push(b) {
            out.extend_from_slice(f);
        }
    }
    let r = replies(&out);
    assert_eq!(r.len(), 1, "{m:?}");
    r[0]
}

#[test]
fn serve_loop_over_embedded_io() {
    let mut s = server();
    let mut link = MockLink::default();
    link.rx.extend(frame(&HostMsg::Hello {
        version: PROTOCOL_VERSION,
    }));
    let mut bad = frame(&HostMsg::Reset);
    bad[2] ^= 0x40;
    link.rx.extend(bad);
    link.rx.extend([0x13, 0x37, 0x00]); // garbage then a delimiter
    link.rx.extend(frame(&HostMsg::QueryStats));
    let (mut pin, mut delay) = (Pin::default(), Delay::default());
    let mut served = 0;
    while !link.rx.is_empty() {
        served += s.serve(&mut link, &mut pin, &mut delay).replies;
    }
    // One more read finds the link empty (an error): the loop backs off.
    assert_eq!(s.serve(&mut link, &mut pin, &mut delay).replies, 0);
    assert_eq!(delay.0, 100_000);
    let r = replies(&link.tx);
    assert_eq!(served, 4);
    assert_eq!(pin.rises, 4);
    assert!(!pin.high);
    assert_eq!(r[0], McuMsg::Ready);
    assert_eq!(r[1], McuMsg::Error(ErrorCode::BadCrc as u8));
    assert!(matches!(r[2], McuMsg::Error(_)));
    let McuMsg::Stats(st) = r[3] else {
        panic!("{:?}", r[3])
    };
    assert_eq!(st.dropped_frames, 2);
}

#[test]
fn session_errors_are_typed_and_change_nothing() {
    let mut s = server();
    let obs = HostMsg::Observation {
        seq: 1,
        x: 1.0,
        y: 1.0,
        yaw: 0.0,
        detections: &[],
        staged: 0,
    };
    assert_eq!(ask(&mut s, &obs), McuMsg::Error(ErrorCode::NotReady as u8));
    assert_eq!(
        ask(&mut s, &HostMsg::Hello { version: 1 }),
        McuMsg::Error(ErrorCode::BadVersion as u8)
    );
    let big = HostMsg::MapInit {
        width: 100,
        height: 100,
        resolution: 0.3,
        origin_x: 0.0,
        origin_y: 0.0,
        chunk: 0,
        chunks: 10,
        cells: &[0; 256],
    };
    assert_eq!(ask(&mut s, &big), McuMsg::Error(ErrorCode::BadMap as u8));
    let nan = HostMsg::MapInit {
        width: 4,
        height: 4,
        resolution: f32::NAN,
        origin_x: 0.0,
        origin_y: 0.0,
        chunk: 0,
        chunks: 1,
        cells: &[0; 4],
    };
    assert_eq!(ask(&mut s, &nan), McuMsg::Error(ErrorCode::BadMap as u8));
    assert_eq!(
        ask(&mut s, &HostMsg::SetTarget { class: 0 }),
        McuMsg::Error(ErrorCode::BadConfig as u8)
    );
    let cfg = |method, crc| HostMsg::Config {
        temperature: 1.5,
        tau: 0.8,
        eta: 0.1,
        lambda: 0.25,
        method,
        seed: 1,
        weights_crc: crc,
    };
    assert_eq!(
        ask(&mut s, &cfg(3, 0xdead_beef)),
        McuMsg::Error(ErrorCode::NoWeights as u8)
    );
    assert_eq!(
        ask(&mut s, &cfg(9, 0)),
        McuMsg::Error(ErrorCode::BadConfig as u8)
    );
    assert_eq!(ask(&mut s, &cfg(1, 0)), McuMsg::Ready);
    // A 4x4 room: walls around a 2x2 free square.
    let mut cells = [0u8; 4];
    for i in 0..16 {
        let (c, r) = (i % 4, i / 4);
        if c == 0 || r == 0 || c == 3 || r == 3 {
            cells[i / 4] |= 1 << (2 * (i % 4));
        }
    }
    let map = HostMsg::MapInit {
        width: 4,
        height: 4,
        resolution: 0.3,
        origin_x: 0.0,
        origin_y: 0.0,
        chunk: 0,
        chunks: 1,
        cells: &cells,
    };
    assert_eq!(ask(&mut s, &map), McuMsg::Ready);
    assert_eq!(
        ask(&mut s, &HostMsg::SetTarget { class: 62 }),
        McuMsg::Ready
    );
    // In a wall: refused, and the episode has not started.
    let wall = HostMsg::Observation {
        seq: 1,
        x: 0.1,
        y: 0.1,
        yaw: 0.0,
        detections: &[],
        staged: 0,
    };
    assert_eq!(
        ask(&mut s, &wall),
        McuMsg::Error(ErrorCode::BadObservation as u8)
    );
    assert!(!s.app.in_episode());
    let ok = HostMsg::Observation {
        seq: 2,
        x: 0.45,
        y: 0.45,
        yaw: 0.0,
        detections: &[],
        staged: 0,
    };
    let first = ask(&mut s, &ok);
    assert!(matches!(first, McuMsg::Primitive(_)), "{first:?}");
    // The same seq again is a retry: the same answer, not a second step.
    assert_eq!(ask(&mut s, &ok), first);
    assert_eq!(s.app.stats().steps, 1);
    assert_eq!(s.app.stats().retries, 1);
    // Detections that are not whole records are refused.
    let partial = HostMsg::Observation {
        seq: 3,
        x: 0.45,
        y: 0.45,
        yaw: 0.0,
        detections: &[0; 10],
        staged: 0,
    };
    assert_eq!(
        ask(&mut s, &partial),
        McuMsg::Error(ErrorCode::Malformed as u8)
    );
    // Staged detections that never arrived are refused.
    let staged = HostMsg::Observation {
        seq: 4,
        x: 0.45,
        y: 0.45,
        yaw: 0.0,
        detections: &[],
        staged: 1,
    };
    assert_eq!(
        ask(&mut s, &staged),
        McuMsg::Error(ErrorCode::BadObservation as u8)
    );
    assert_eq!(s.app.stats().steps, 1);
}

#[test]
fn random_bytes_never_panic_and_every_reply_decodes() {
    let mut s = server();
    let mut rng = Rng::new(99);
    let mut out = Vec::new();
    let mut frames = 0;
    for _ in 0..300_000 {
        let b = match rng.below(50) {
            0 => 0,
            _ => rng.next_u32() as u8,
        };
        if let Some(f) = s.push(b) {
            out.extend_from_slice(f);
            frames += 1;
        }
    }
    let r = replies(&out);
    assert_eq!(r.len(), frames);
    assert!(frames > 1000, "{frames}");
    assert!(r.iter().all(|m| matches!(m, McuMsg::Error(_))));
    // Still serving after all that: a delimiter ends whatever partial frame
    // the noise left, and the next frame is read cleanly.
    if let Some(f) = s.push(0) {
        assert!(matches!(replies(f)[0], McuMsg::Error(_)));
    }
    assert_eq!(
        ask(
            &mut s,
            &HostMsg::Hello {
                version: PROTOCOL_VERSION
            }
        ),
        McuMsg::Ready
    );
}

#[test]
fn a_refused_weights_blob_is_never_used() {
    let mut bad = WEIGHTS[1].to_vec();
    bad[20] ^= 0xff; // the trailer still names the office file
    let t = bad.len() - 4;
    let crc = u32::from_le_bytes([bad[t], bad[t + 1], bad[t + 2], bad[t + 3]]);
    let bad: &'static [u8] = Box::leak(bad.into_boxed_slice());
    let mut s = Box::new(Server::new(App::new(Platform::NONE)));
    let status = s.app.load_weights(&[WEIGHTS[0], bad]);
    let Some(BlobStatus::Valid(good)) = status[0] else {
        panic!("{:?}", status[0])
    };
    assert!(
        matches!(status[1], Some(BlobStatus::Invalid(_))),
        "{:?}",
        status[1]
    );
    let cfg = |crc| HostMsg::Config {
        temperature: 1.5,
        tau: 0.8,
        eta: 0.1,
        lambda: 0.25,
        method: 3,
        seed: 1,
        weights_crc: crc,
    };
    assert_eq!(
        ask(&mut s, &cfg(crc)),
        McuMsg::Error(ErrorCode::NoWeights as u8)
    );
    assert_eq!(ask(&mut s, &cfg(good)), McuMsg::Ready);
}

/// Random messages of every kind, with fields that are often plausible (a
/// real map size, tracked classes, valid methods and weights, poses on the
/// map) and otherwise anything (NaN, infinities, random bytes): the app
/// answers each with a decodable reply and never panics, also mid-episode.
#[test]
fn random_messages_of_every_kind_never_panic() {
    let mut s = server();
    let mut rng = Rng::new(4242);
    let crcs: Vec<u32> = WEIGHTS
        .iter()
        .map(|b| {
            let t = b.len() - 4;
            u32::from_le_bytes([b[t], b[t + 1], b[t + 2], b[t + 3]])
        })
        .collect();
    let f = |r: &mut Rng, lo: f32, hi: f32| match r.below(10) {
        0 => f32::from_bits(r.next_u32()),
        1 => f32::NAN,
        _ => lo + (hi - lo) * r.unit(),
    };
    let mut buf = vec![0u8; 17 * DETECTION_BYTES];
    let mut answered = [0u32; 7];
    let mut map_chunks = 0u32;
    for seq in 0..20_000u32 {
        for b in buf.iter_mut() {
            *b = rng.next_u32() as u8;
        }
        // Logits and geometry that are mostly finite and in range.
        if rng.below(2) == 0 {
            for (k, w) in buf.chunks_exact_mut(4).enumerate() {
                let v = match k % 83 {
                    0 => f(&mut rng, 0.0, 1024.0),
                    1 => f(&mut rng, 0.0, 576.0),
                    2 => f(&mut rng, 0.1, 6.0),
                    _ => f(&mut rng, -8.0, 8.0),
                };
                w.copy_from_slice(&v.to_le_bytes());
            }
        }
        let (w, h) = if rng.below(10) == 0 {
            (rng.below(70) as u16, rng.below(70) as u16)
        } else {
            (46, 46)
        };
        let bytes = (w as usize * h as usize).div_ceil(4);
        let chunks = bytes.div_ceil(MAP_CHUNK_BYTES).max(1) as u16;
        // In order, so that a map completes every `chunks` of them.
        let chunk = (map_chunks % chunks as u32) as u16;
        let start = chunk as usize * MAP_CHUNK_BYTES;
        let len = bytes.saturating_sub(start).min(MAP_CHUNK_BYTES);
        // Cells: mostly free (0), some occupied (1), and in one chunk in
        // 100 the invalid state 3.
        let bad = rng.below(100) == 0;
        let cells: Vec<u8> = (0..len)
            .map(|i| match rng.below(10) {
                _ if bad && i == 7 => 0xFF,
                0 => 0x55,
                _ => 0x00,
            })
            .collect();
        let ndet = rng.below(17) as usize; // 16 fit a frame
        let msg = match rng.below(12) {
            0 if rng.below(8) == 0 => HostMsg::Hello {
                version: if rng.below(4) == 0 {
                    1
                } else {
                    PROTOCOL_VERSION
                },
            },
            0..=2 => {
                map_chunks += 1;
                HostMsg::MapInit {
                    width: w,
                    height: h,
                    resolution: if rng.below(8) == 0 {
                        f(&mut rng, 0.1, 0.5)
                    } else {
                        0.3
                    },
                    origin_x: if rng.below(8) == 0 {
                        f(&mut rng, -5.0, 5.0)
                    } else {
                        0.0
                    },
                    origin_y: 0.0,
                    chunk,
                    chunks,
                    cells: &cells,
                }
            }
            3 => HostMsg::SetTarget {
                class: [62, 63, 58, 0, rng.next_u32() as u8][rng.below(5) as usize],
            },
            4 => HostMsg::Config {
                temperature: f(&mut rng, 0.5, 3.0),
                tau: f(&mut rng, 0.0, 1.2),
                eta: f(&mut rng, 0.0, 1.0),
                lambda: f(&mut rng, 0.0, 1.0),
                method: rng.below(5) as u8,
                seed: rng.next_u32() as u64,
                weights_crc: crcs[rng.below(4) as usize] ^ (rng.below(8) == 0) as u32,
            },
            5 => HostMsg::Reset,
            6 => HostMsg::QueryStats,
            7 => HostMsg::Detections {
                seq: seq as u16,
                count: ndet as u8,
                offset: (rng.below(90) as usize * STAGE_CHUNK) as u16,
                bytes: &buf[..rng.below(STAGE_CHUNK as u32 + 4) as usize],
            },
            _ => HostMsg::Observation {
                seq: if rng.below(10) == 0 { 0 } else { seq as u16 },
                x: f(&mut rng, -1.0, 15.0),
                y: f(&mut rng, -1.0, 15.0),
                yaw: f(&mut rng, -4.0, 4.0),
                detections: &buf[..(ndet * DETECTION_BYTES).min(buf.len())],
                staged: (rng.below(8) == 0) as u8,
            },
        };
        let reply = ask(&mut s, &msg);
        let k = match reply {
            McuMsg::Ready => 0,
            McuMsg::Primitive(_) => 1,
            McuMsg::Found { .. } => 2,
            McuMsg::GaveUp => 3,
            McuMsg::Error(_) => 4,
            McuMsg::Stats(_) => 5,
            McuMsg::Capacity { .. } => 6,
        };
        answered[k] += 1;
    }
    // The fuzz reached the search itself, not only the refusals.
    assert!(answered[0] > 1000 && answered[4] > 1000, "{answered:?}");
    assert!(answered[1] > 100, "{answered:?}");
    eprintln!("replies by kind: {answered:?}");
}
