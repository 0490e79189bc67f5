//! The session's phases (`App::phase`) as the protocol drives them: setup
//! in any order, the episode started by the first observation, ended by
//! `GaveUp`, and dropped by `Reset`, a new setup or a refused map.

use objsearch_core::wire::{ErrorCode, HostMsg, McuMsg, PROTOCOL_VERSION};
use objsearch_firmware::{App, Phase, Platform};

/// A 4 × 4 room: walls around a 2 × 2 free square. `bad`: one cell in the
/// invalid state 3, so the map is refused.
fn room(bad: bool) -> [u8; 4] {
    let mut cells = [0u8; 4];
    for i in 0..16 {
        let (c, r) = (i % 4, i / 4);
        if c == 0 || r == 0 || c == 3 || r == 3 {
            cells[i / 4] |= 1 << (2 * (i % 4));
        }
    }
    if bad {
        cells[1] |= 0b11 << 2; // cell 5, inside the room
    }
    cells
}

fn map(cells: &[u8]) -> HostMsg<'_> {
    HostMsg::MapInit {
        width: 4,
        height: 4,
        resolution: 0.3,
        origin_x: 0.0,
        origin_y: 0.0,
        chunk: 0,
        chunks: 1,
        cells,
    }
}

const CONFIG: HostMsg<'static> = HostMsg::Config {
    temperature: 1.5,
    tau: 0.8,
    eta: 0.1,
    lambda: 0.25,
    method: 1,
    seed: 7,
    weights_crc: 0,
};

const TARGET: HostMsg<'static> = HostMsg::SetTarget { class: 62 };

fn obs(seq: u16, x: f32) -> HostMsg<'static> {
    HostMsg::Observation {
        seq,
        x,
        y: 0.45,
        yaw: 0.0,
        detections: &[],
        staged: 0,
    }
}

fn err(code: ErrorCode) -> McuMsg {
    McuMsg::Error(code as u8)
}

#[test]
fn phases_follow_the_protocol() {
    let mut app = Box::new(App::new(Platform::NONE));
    let hello = HostMsg::Hello {
        version: PROTOCOL_VERSION,
    };
    let (good, bad) = (room(false), room(true));
    assert_eq!(app.phase(), Phase::Idle);
    assert_eq!(app.handle(&obs(1, 0.45)), err(ErrorCode::NotReady));
    // Setup in any order: idle until all three are in place.
    for m in [&hello, &CONFIG, &map(&good)] {
        assert_eq!(app.handle(m), McuMsg::Ready);
        assert_eq!(app.phase(), Phase::Idle);
    }
    assert_eq!(app.handle(&TARGET), McuMsg::Ready);
    assert_eq!(app.phase(), Phase::Configured);
    // A start pose in a wall starts nothing.
    assert_eq!(app.handle(&obs(1, 0.1)), err(ErrorCode::BadObservation));
    assert_eq!(app.phase(), Phase::Configured);
    let first = app.handle(&obs(2, 0.45));
    assert!(matches!(first, McuMsg::Primitive(_)), "{first:?}");
    assert_eq!(app.phase(), Phase::Running);
    assert!(app.in_episode());
    // Reset drops the episode and its cache: seq 2 is a new first step.
    assert_eq!(app.handle(&HostMsg::Reset), McuMsg::Ready);
    assert_eq!(app.phase(), Phase::Configured);
    assert_eq!(app.handle(&obs(2, 0.45)), first);
    assert_eq!(app.stats().steps, 2);
    assert_eq!(app.stats().retries, 0);
    // The horizon is 0.75 × 4 reachable cells: the robot gives up.
    let mut seq = 3;
    let last = loop {
        let r = app.handle(&obs(seq, 0.45));
        if !matches!(r, McuMsg::Primitive(_)) {
            break r;
        }
        assert!(seq < 20, "no end after {seq} steps");
        seq += 1;
    };
    assert_eq!(last, McuMsg::GaveUp);
    assert_eq!(app.phase(), Phase::Finished);
    assert!(!app.in_episode());
    assert_eq!(app.handle(&obs(seq, 0.45)), McuMsg::GaveUp); // a resend
    assert_eq!(app.stats().retries, 1);
    assert_eq!(app.handle(&obs(seq + 1, 0.45)), err(ErrorCode::Finished));
    assert_eq!(app.phase(), Phase::Finished);
    // A new target ends the episode too; a new observation starts one.
    assert_eq!(app.handle(&TARGET), McuMsg::Ready);
    assert_eq!(app.phase(), Phase::Configured);
    assert_eq!(app.handle(&obs(seq, 0.45)), first);
    assert_eq!(app.phase(), Phase::Running);
    // A refused map leaves the session idle until a good one arrives.
    assert_eq!(app.handle(&map(&bad)), err(ErrorCode::BadMap));
    assert_eq!(app.phase(), Phase::Idle);
    assert_eq!(app.handle(&obs(seq + 1, 0.45)), err(ErrorCode::NotReady));
    assert_eq!(app.handle(&map(&good)), McuMsg::Ready);
    assert_eq!(app.phase(), Phase::Configured);
    // Hello clears the setup: a map alone is not enough.
    assert_eq!(app.handle(&hello), McuMsg::Ready);
    assert_eq!(app.handle(&map(&good)), McuMsg::Ready);
    assert_eq!(app.phase(), Phase::Idle);
}

/// Each board's app reports the capacity it was compiled for, and a map
/// one cell over it is refused (`BadMap`) while one at it is taken, chunk by
/// chunk (the m7's map at capacity needs more than 32 chunks).
#[test]
fn each_board_reports_its_capacity_and_holds_a_map_at_it() {
    use objsearch_core::wire::MAP_CHUNK_BYTES;
    use objsearch_firmware::boards::{f405, m7};
    fn check<A: objsearch_firmware::Handler>(app: &mut A, cap: objsearch_firmware::Capacity) {
        let reply = app.handle(&HostMsg::QueryCapacity);
        assert_eq!(
            reply,
            McuMsg::Capacity {
                cells: cap.cells as u32,
                candidates: cap.candidates as u32,
                clusters: cap.clusters as u16,
                dqn_scratch: cap.dqn_scratch as u32,
            },
            "{}",
            cap.board
        );
        // A square-ish map with all cells unknown (2): `side x side` at
        // capacity, then one row more.
        let side = (cap.cells as f64).sqrt() as usize;
        for (h, fits) in [(cap.cells / side, true), (cap.cells / side + 1, false)] {
            let n = side * h;
            let bytes = vec![0xAAu8; n.div_ceil(4)];
            let chunks = bytes.len().div_ceil(MAP_CHUNK_BYTES);
            let mut last = McuMsg::Ready;
            for (i, c) in bytes.chunks(MAP_CHUNK_BYTES).enumerate() {
                last = app.handle(&HostMsg::MapInit {
                    width: side as u16,
                    height: h as u16,
                    resolution: 0.3,
                    origin_x: 0.0,
                    origin_y: 0.0,
                    chunk: i as u16,
                    chunks: chunks as u16,
                    cells: c,
                });
                if !fits {
                    break;
                }
                assert_eq!(last, McuMsg::Ready, "{} chunk {i} of {chunks}", cap.board);
            }
            let want = if fits {
                McuMsg::Ready
            } else {
                err(ErrorCode::BadMap)
            };
            assert_eq!(last, want, "{}: {side} x {h} = {n} cells", cap.board);
        }
    }
    check(
        &mut *Box::new(f405::App::new(Platform::NONE)),
        f405::CAPACITY,
    );
    check(&mut *Box::new(m7::App::new(Platform::NONE)), m7::CAPACITY);
    assert!(m7::CAPACITY.cells.div_ceil(4).div_ceil(MAP_CHUNK_BYTES) > 32);
}
