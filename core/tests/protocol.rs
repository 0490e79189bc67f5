//! The frame decoder never panics and never accepts a corrupted frame, over
//! more than a million random and mutated frames; clean frames after garbage
//! are recovered (resynchronisation at the next delimiter).

use objsearch_core::util::rng::Rng;
use objsearch_core::wire::*;

fn random_msg<'a>(rng: &mut Rng, buf: &'a mut [u8]) -> HostMsg<'a> {
    for b in buf.iter_mut() {
        *b = rng.next_u32() as u8;
    }
    let f = |r: &mut Rng| f32::from_bits(r.next_u32());
    match rng.below(8) {
        0 => HostMsg::Hello {
            version: rng.next_u32() as u16,
        },
        1 => {
            let n = rng.below(MAP_CHUNK_BYTES as u32 + 1) as usize;
            HostMsg::MapInit {
                width: rng.next_u32() as u16,
                height: rng.next_u32() as u16,
                resolution: f(rng),
                origin_x: f(rng),
                origin_y: f(rng),
                chunk: rng.below(9) as u16,
                chunks: rng.below(9) as u16,
                cells: &buf[..n],
            }
        }
        2 => HostMsg::SetTarget {
            class: rng.next_u32() as u8,
        },
        3 => HostMsg::Config {
            temperature: f(rng),
            tau: f(rng),
            eta: f(rng),
            lambda: f(rng),
            method: rng.below(4) as u8,
            seed: ((rng.next_u32() as u64) << 32) | rng.next_u32() as u64,
            weights_crc: rng.next_u32(),
        },
        4 => {
            let n = rng.below(4) as usize * DETECTION_BYTES;
            HostMsg::Observation {
                seq: rng.next_u32() as u16,
                x: f(rng),
                y: f(rng),
                yaw: f(rng),
                detections: &buf[..n],
                staged: rng.below(3) as u8,
            }
        }
        5 => HostMsg::QueryStats,
        6 => {
            let n = rng.below(STAGE_CHUNK as u32 + 1) as usize;
            HostMsg::Detections {
                seq: rng.next_u32() as u16,
                count: rng.below(17) as u8,
                offset: rng.next_u32() as u16,
                bytes: &buf[..n],
            }
        }
        _ => HostMsg::Reset,
    }
}

#[test]
fn a_million_random_and_mutated_frames() {
    let mut rng = Rng::new(2024);
    let mut dec = Box::new(FrameDecoder::<MAX_FRAME>::new());
    let mut content = vec![0u8; 4 * DETECTION_BYTES];
    let mut scratch = vec![0u8; MAX_PAYLOAD];
    let mut frame = vec![0u8; MAX_FRAME + 1];
    let (mut clean_ok, mut dropped, mut frames) = (0u64, 0u64, 0u64);
    while frames < 1_000_000 {
        let msg = random_msg(&mut rng, &mut content);
        let n = encode_frame(&msg, &mut scratch, &mut frame).unwrap();
        // Compare payload bytes (random floats include NaN, which is != itself).
        let mut expect_buf = vec![0u8; MAX_PAYLOAD];
        let expect = postcard::to_slice(&msg, &mut expect_buf).unwrap().to_vec();
        let mutation = rng.below(8);
        let mut bytes: Vec<u8> = frame[..n].to_vec();
        match mutation {
            0..=2 => {} // clean
            3 => {
                // 1-3 bit flips anywhere but the delimiter.
                for _ in 0..=rng.below(3) {
                    let i = rng.below(n as u32 - 1) as usize;
                    bytes[i] ^= 1 << rng.below(8);
                }
            }
            4 => {
                // Truncated, then a delimiter.
                let cut = rng.below(n as u32 - 1) as usize;
                bytes.truncate(cut);
                bytes.push(0);
            }
            5 => {
                // Garbage between frames (ended by a delimiter; it may
                // contain more): the garbage is dropped, the frame recovered.
                let mut g: Vec<u8> = (0..rng.below(40)).map(|_| rng.next_u32() as u8).collect();
                g.push(0);
                bytes.splice(0..0, g);
            }
            6 => {
                // Pure random bytes, then a delimiter.
                bytes = (0..rng.below(600)).map(|_| rng.next_u32() as u8).collect();
                bytes.push(0);
            }
            _ => {
                // Oversize: more than the buffer before a delimiter.
                bytes = vec![0x55; MAX_FRAME + 10];
                bytes.push(0);
            }
        }
        let mut accepted = Vec::new();
        for &b in &bytes {
            if let Some(r) = dec.push(b) {
                match r {
                    Ok(()) => {
                        let m = decode_host(dec.payload());
                        accepted.push(m.map(|_| dec.payload() == expect.as_slice()));
                    }
                    Err(e) => {
                        dropped += 1;
                        if mutation == 7 {
                            assert_eq!(e, FrameError::Oversize);
                        }
                    }
                }
            }
        }
        match mutation {
            0..=2 | 5 => {
                // The clean frame (possibly after garbage) decodes to itself.
                assert_eq!(accepted.last(), Some(&Ok(true)), "mutation {mutation}");
                clean_ok += 1;
            }
            _ => {
                // A corrupted frame is never accepted as some other message.
                assert!(
                    accepted.iter().all(|a| *a != Ok(false)),
                    "mutation {mutation} accepted a wrong message"
                );
            }
        }
        frames += 1;
    }
    assert!(
        clean_ok > 400_000 && dropped > 300_000,
        "{clean_ok} {dropped}"
    );
}
