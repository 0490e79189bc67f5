//! Work units of each cluster level's k-means on the ROS maps given (the
//! "The level build's cost" numbers in `docs/results/clusters.md`):
//! `cargo run --release -p objsearch-sim --example levels -- ../shared/maps-large/willow_full/willow-full.yaml`.
//! Level 0 is built as a reset builds it; each finer level is then built
//! ahead in pieces of 1 000 units, so a count is exact to 1 000.
use objsearch_core::map::cluster::{AheadBudget, ClusterConfig, Clusters};

fn main() {
    for a in std::env::args().skip(1) {
        let w = match objsearch_sim::maps::rosmap::load_world(std::path::Path::new(&a), 0) {
            Ok(w) => w,
            Err(e) => {
                eprintln!("{e}");
                continue;
            }
        };
        let g = w.grid.view();
        let cfg = ClusterConfig {
            ahead: Some(AheadBudget {
                per_step: 0,
                per_decision: 0,
                at_reset: 0,
            }),
            ..ClusterConfig::DEFAULT
        };
        let mut cl: Box<Clusters<{ objsearch_sim::HOST_CELLS }, 128>> = Box::new(Clusters::new());
        if let Err(e) = cl.build(g, cfg, 0) {
            eprintln!("{}: {e}", w.name);
            continue;
        }
        let mut total = 0u64;
        while !cl.is_last_level() {
            const PIECE: u32 = 1000;
            let mut units = 0u64;
            while !cl.work_ahead(g, PIECE) {
                units += PIECE as u64;
            }
            for m in 0..cl.len() {
                cl.mark_visited(m);
            }
            if cl.refine_if_exhausted(g).is_err() {
                break;
            }
            total += units;
            println!(
                "{}: |F| = {}, level {}, k = {}: {} units",
                w.name,
                g.reachable_count(),
                cl.level(),
                cl.len(),
                units
            );
        }
        println!("{}: levels 1 and up: {total} units", w.name);
    }
}
