//! Print example frames of the wire protocol (used in docs/design/protocol.md):
//! `cargo run -p objsearch-core --example frames`.
use objsearch_core::wire::*;

fn show<M: serde::Serialize + core::fmt::Debug>(m: &M) {
    let mut scratch = [0u8; 512];
    let mut frame = [0u8; 600];
    let n = encode_frame(m, &mut scratch, &mut frame).unwrap();
    let p = postcard::to_slice(m, &mut [0u8; 512]).unwrap().to_vec();
    let hex = |b: &[u8]| {
        b.iter()
            .map(|x| format!("{x:02x}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    println!(
        "{m:?}\n  postcard: {}\n  frame:    {}\n",
        hex(&p),
        hex(&frame[..n])
    );
}

fn main() {
    show(&HostMsg::Hello {
        version: PROTOCOL_VERSION,
    });
    show(&HostMsg::SetTarget { class: 63 });
    show(&HostMsg::Config {
        temperature: 1.573,
        tau: 0.8,
        eta: 0.1,
        lambda: 0.25,
        method: 3,
        seed: 7,
        weights_crc: 0x1234_5678,
    });
    show(&HostMsg::MapInit {
        width: 4,
        height: 2,
        resolution: 0.3,
        origin_x: 0.0,
        origin_y: 0.0,
        chunk: 0,
        chunks: 1,
        cells: &[0b0101_0101, 0b0100_0001],
    });
    show(&HostMsg::Observation {
        seq: 1,
        x: 1.05,
        y: 2.25,
        yaw: 0.0,
        detections: &[],
        staged: 0,
    });
    show(&HostMsg::Detections {
        seq: 2,
        count: 1,
        offset: 64,
        bytes: &[0x00, 0x00, 0x80, 0x3f],
    });
    show(&HostMsg::Reset);
    show(&HostMsg::QueryStats);
    show(&McuMsg::Ready);
    show(&McuMsg::Primitive(0));
    show(&McuMsg::Found {
        cell: 513,
        confidence: 0.93,
    });
    show(&McuMsg::GaveUp);
    show(&McuMsg::Stats(Stats {
        steps: 10,
        step_total: 1_000_000,
        step_max: 120_000,
        decisions: 2,
        decision_total: 6_000_000,
        decision_max: 3_500_000,
        dqn_max: 3_000_000,
        stack_used: 4096,
        dropped_frames: 0,
        retries: 0,
    }));
    show(&McuMsg::Error(ErrorCode::BadCrc as u8));
}
