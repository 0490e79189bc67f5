//! `memory-budget.md` gives these sizes as formulas; this test holds the
//! formulas to the compiler's `size_of`.

use core::mem::size_of;
use objsearch_core::belief::Belief;
use objsearch_core::map::cluster::Clusters;
use objsearch_core::map::grid::Grid;
use objsearch_core::map::planner::{DistanceField, Planner};
use objsearch_core::policy::{AnyPolicy, NoNetwork, Pcss};
use objsearch_core::presets::*;
use objsearch_core::searcher::Searcher;

/// Grid: four bit sets (occupied, unknown, reachable, candidate) + header.
const fn grid_bytes(w: usize) -> usize {
    4 * 4 * w + 16
}
/// Belief: the slot index (a membership bit per cell, a u16 rank per word),
/// cell per slot (u16), β per slot, length.
const fn belief_bytes(w: usize, c: usize, k: usize) -> usize {
    (4 * w + 2 * w + 2 * c + 4 * (k + 1) * c + 2).next_multiple_of(4)
}
/// Clusters: two label planes (u8 per cell: the current level's and the
/// next level's, built ahead), centroid (u16) and visited flag per cluster,
/// and the level build's per-cluster state: centre (2 × i32), coordinate
/// sums and count (3 × u32), sort order and place in it (2 × u16), the
/// distance to the nearest other centre (u32, Elkan's bound). Plus a header
/// (count, level, flags, config, the build's cursor, region and sums) of
/// less than [`CLUSTER_HEADER`] bytes.
const fn cluster_bytes(n: usize, m: usize) -> usize {
    2 * n + (2 + 1) * m + (8 + 12 + 2 + 2 + 4) * m
}
const CLUSTER_HEADER: usize = 128;
/// Planner: traversable bits, the bucket queue's next and previous links
/// (u16) per cell, plus a 9-byte header (size, inflation); the allowed
/// moves are derived, not stored. The distance field is the caller's
/// ([`field_bytes`]).
const fn planner_bytes(n: usize, w: usize) -> usize {
    (4 * w + 2 * n + 2 * n + 9).next_multiple_of(4)
}
/// A distance field: one u32 per cell, its source (`Option<usize>`) and the
/// largest exact distance (u32).
const fn field_bytes(n: usize) -> usize {
    (4 * n + 16 + 4).next_multiple_of(8)
}

fn check<const N: usize, const W: usize, const C: usize>(name: &str) {
    let g = size_of::<Grid<N, W>>();
    let b = size_of::<Belief<K, W, C>>();
    let cl = size_of::<Clusters<N, M>>();
    let p = size_of::<Planner<N, W>>();
    let s = size_of::<Searcher<Pcss, K, N, W, C, M>>();
    let any = size_of::<AnyPolicy<NoNetwork, M>>();
    println!("{name}: grid {g}, belief {b}, clusters {cl}, planner {p}, searcher(PCSS) {s}, AnyPolicy {any}");
    assert_eq!(g, grid_bytes(W), "grid");
    assert_eq!(b, belief_bytes(W, C, K), "belief");
    assert!(
        cl >= cluster_bytes(N, M) && cl < cluster_bytes(N, M) + CLUSTER_HEADER,
        "clusters {cl} vs {}",
        cluster_bytes(N, M)
    );
    assert_eq!(p, planner_bytes(N, W), "planner");
    assert_eq!(size_of::<DistanceField<N>>(), field_bytes(N), "field");
    // Searcher = parts + its one distance field + centroid distances (4 M)
    // + config and counters (< 512 B).
    let parts = g + b + cl + p + field_bytes(N) + 4 * M;
    assert!(
        s >= parts && s < parts + 512,
        "searcher {s} vs parts {parts}"
    );
}

#[test]
fn office_sizes_match_the_budget() {
    check::<OFFICE_CELLS, OFFICE_WORDS, OFFICE_CANDIDATES>("office");
}

#[test]
fn apartment_sizes_match_the_budget() {
    check::<APARTMENT_CELLS, APARTMENT_WORDS, APARTMENT_CANDIDATES>("apartment");
}
