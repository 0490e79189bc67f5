//! Criterion: one step (the perception half: visibility, evidence, fusion)
//! and one decision (the action half that chooses a goal: the robot's field,
//! the policy, the goal's field) on the 46 × 46 apartment and on a
//! 182 × 198 floor the size of willow_full (drawn here: rooms of 16 × 16
//! cells with doors, so that the bench needs no third-party map).
//!
//! `cargo bench -p objsearch-sim --bench search`

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use objsearch_core::policy::Method;
use objsearch_core::{CellState, Grid, Pose};
use objsearch_sim::brain::Native;
use objsearch_sim::episode::EpisodeConfig;
use objsearch_sim::net::qnet::HostNet;
use objsearch_sim::world::{apartment, World};

/// A `w × h` floor of 16 × 16-cell rooms with 2-cell doors in every wall.
fn rooms(w: u16, h: u16) -> World {
    let mut g = Grid::new(w, h, 0.30, (0.0, 0.0)).expect("within the host capacity");
    for r in 0..h as i32 {
        for c in 0..w as i32 {
            let border = c == 0 || r == 0 || c == w as i32 - 1 || r == h as i32 - 1;
            let door = (7..9).contains(&(c % 16)) || (7..9).contains(&(r % 16));
            let wall = (c % 16 == 0 || r % 16 == 0) && !door;
            if border || wall {
                g.set(c, r, CellState::Occupied).expect("on the grid");
            }
        }
    }
    g.derive(None).expect("free space");
    World {
        name: format!("rooms-{w}x{h}"),
        weights_name: format!("rooms-{w}x{h}"),
        map_origin: [0.0, 0.0],
        grid: g,
        objects: Vec::new(),
        training_targets: Vec::new(),
        eval_target: 62,
    }
}

/// The centre of the first reachable cell.
fn start(w: &World) -> Pose {
    let c = (0..w.grid.len())
        .find(|&c| w.grid.is_reachable(c))
        .expect("a reachable cell");
    let (x, y) = w.grid.center(c);
    Pose { x, y, yaw: 0.0 }
}

fn search(c: &mut Criterion) {
    let cfg = EpisodeConfig::default();
    for w in [apartment(), rooms(182, 198)] {
        let pose = start(&w);
        let label = format!("{}x{}", w.grid.width(), w.grid.height());
        for m in [Method::Pcss, Method::Bbums] {
            let mut n = Native::new(&w, m, HostNet::None);
            n.searcher
                .reset(cfg.search, 1, Some(pose))
                .expect("a valid start");
            let fresh = n.searcher.clone();
            c.bench_function(&format!("step/{label}/{}", m.name()), |b| {
                b.iter(|| n.searcher.observe(pose, &[]).expect("a valid frame"))
            });
            // The first action after a reset chooses a goal.
            c.bench_function(&format!("decision/{label}/{}", m.name()), |b| {
                b.iter_batched_ref(
                    || {
                        let mut s = fresh.clone();
                        s.observe(pose, &[]).expect("a valid frame");
                        s
                    },
                    |s| s.act(pose).expect("an action"),
                    BatchSize::LargeInput,
                )
            });
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = search
}
criterion_main!(benches);
