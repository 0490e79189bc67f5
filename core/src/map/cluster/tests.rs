//! The cluster layer's properties: the level build is the plain k-means
//! whatever the division of its work, covers `F`, and refines as the
//! paper's schedule says.

use super::kmeans::{dist2, fixed, mean};
use super::*;
use crate::map::grid::CellState;
use crate::map::grid::Grid;
use proptest::prelude::*;

type G = Grid<400, 13>;

fn grid(walls: &[bool]) -> G {
    let mut g = G::new(20, 20, 0.3, (0.0, 0.0)).unwrap();
    for (i, &w) in walls.iter().enumerate() {
        if w {
            g.set_index(i, CellState::Occupied);
        }
    }
    g.derive(None).unwrap();
    g
}

/// The level build written plainly, for the tests: every pass over all
/// of `F` and every centre compared (no tiles, no bounds, no walk).
/// Labels per cell and centroids (first `k` of the returned count).
fn reference_level(g: GridRef<'_>, k: usize, max_iterations: u8) -> ([u8; 400], [u16; 64], usize) {
    let p = |i: usize| fixed(g.coords(i));
    let (mut sx, mut sy, mut f) = (0i64, 0i64, 0i64);
    for i in g.reachable().iter() {
        let (c, r) = g.coords(i);
        sx += c as i64;
        sy += r as i64;
        f += 1;
    }
    let m = ((sx * 16 / f + 8) as i32, (sy * 16 / f + 8) as i32);
    let mut first = (0usize, u32::MAX);
    for i in g.reachable().iter() {
        if dist2(p(i), m) < first.1 {
            first = (i, dist2(p(i), m));
        }
    }
    let mut centers = [(0i32, 0i32); 64];
    centers[0] = p(first.0);
    let mut n = 1;
    let mut label = [NONE8; 400];
    while n < k {
        let mut far = (first.0, 0u32);
        let s = n - 1;
        for i in g.reachable().iter() {
            if s == 0 || dist2(p(i), centers[s]) < dist2(p(i), centers[label[i] as usize]) {
                label[i] = s as u8;
            }
            let d = dist2(p(i), centers[label[i] as usize]);
            if d > far.1 {
                far = (i, d);
            }
        }
        centers[n] = p(far.0);
        n += 1;
    }
    for t in 0..max_iterations.max(1) {
        let mut changed = t == 0;
        let mut sums = [(0u32, 0u32, 0u32); 64];
        for i in g.reachable().iter() {
            let mut best = (u32::MAX, 0usize);
            for (j, &c) in centers[..n].iter().enumerate() {
                if dist2(p(i), c) < best.0 {
                    best = (dist2(p(i), c), j);
                }
            }
            changed |= label[i] != best.1 as u8;
            label[i] = best.1 as u8;
            let (c, r) = g.coords(i);
            sums[best.1].0 += c as u32;
            sums[best.1].1 += r as u32;
            sums[best.1].2 += 1;
        }
        let mut renumber = [0u8; 64];
        let mut kept = 0;
        for j in 0..n {
            if sums[j].2 > 0 {
                renumber[j] = kept as u8;
                centers[kept] = mean(sums[j]);
                kept += 1;
            }
        }
        if kept != n {
            n = kept;
            for i in g.reachable().iter() {
                label[i] = renumber[label[i] as usize];
            }
        } else if !changed {
            break;
        }
    }
    let mut snap = [(0usize, u32::MAX); 64];
    for i in g.reachable().iter() {
        let j = label[i] as usize;
        if dist2(p(i), centers[j]) < snap[j].1 {
            snap[j] = (i, dist2(p(i), centers[j]));
        }
    }
    let mut centroids = [0u16; 64];
    for j in 0..n {
        centroids[j] = snap[j].0 as u16;
    }
    (label, centroids, n)
}

proptest! {
    /// The level build (tiled farthest-point seeding, Elkan's bound,
    /// the outward centre search, any division of the work) is the plain
    /// k-means of [`reference_level`], on grids of any shape.
    #[test]
    fn levels_are_the_plain_kmeans(
        (w, walls) in (1u16..=40).prop_flat_map(|w| {
            (Just(w), proptest::collection::vec(proptest::bool::weighted(0.25), (400 / w as usize) * w as usize))
        }),
        level in 0u8..6,
        budget in prop_oneof![Just(u32::MAX), 1u32..500],
    ) {
        let h = walls.len() as u16 / w;
        let mut g = G::new(w, h, 0.3, (0.0, 0.0)).unwrap();
        for (i, &x) in walls.iter().enumerate() {
            if x {
                g.set_index(i, CellState::Occupied);
            }
        }
        prop_assume!(g.derive(None).is_ok());
        let cfg = ClusterConfig { max_iterations: 6, ..ClusterConfig::DEFAULT };
        let mut a = Clusters::<400, 64>::new();
        if budget == u32::MAX {
            a.build(g.view(), cfg, level).unwrap();
        } else {
            // Level 0 now, then each finer level in pieces of `budget`.
            // A head start at the build too (`at_reset`).
            let ahead = ClusterConfig { ahead: Some(AheadBudget { per_step: 1, per_decision: 1, at_reset: 7 * budget }), ..cfg };
            a.build(g.view(), ahead, 0).unwrap();
            while a.level() < level && !a.is_last_level() {
                while !a.work_ahead(g.view(), budget) {}
                for m in 0..a.len() {
                    a.mark_visited(m);
                }
                a.refine_if_exhausted(g.view()).unwrap();
            }
        }
        let k = (8usize << a.level()).min(g.reachable_count()).min(64);
        let (label, centroids, count) = reference_level(g.view(), k, 6);
        let n = g.len();
        prop_assert_eq!(&a.plane[a.cur][..n], &label[..n]);
        prop_assert_eq!(&a.centroid[..a.len()], &centroids[..count]);
    }
}

proptest! {
    /// Deterministic, covers F exactly, centroids are members, and k is right.
    #[test]
    fn covers_f_and_is_deterministic(walls in proptest::collection::vec(proptest::bool::weighted(0.2), 400), level in 0u8..6) {
        let g = grid(&walls);
        let mut a = Clusters::<400, 64>::new();
        let mut b = Clusters::<400, 64>::new();
        a.build(g.view(), ClusterConfig::default(), level).unwrap();
        b.build(g.view(), ClusterConfig::default(), level).unwrap();
        prop_assert_eq!(&a.plane[a.cur][..], &b.plane[b.cur][..]);
        prop_assert_eq!(&a.centroid[..a.len()], &b.centroid[..b.len()]);
        let f = g.reachable_count();
        let want = (8usize << level).min(f).min(64);
        prop_assert!(a.len() <= want && !a.is_empty());
        for i in 0..400 {
            prop_assert_eq!(g.is_reachable(i), a.label(i) != NO_CLUSTER);
            if g.is_reachable(i) { prop_assert!((a.label(i) as usize) < a.len()); }
        }
        for m in 0..a.len() {
            let c = a.centroid(m).unwrap();
            prop_assert!(g.is_reachable(c));
            prop_assert_eq!(a.label(c) as usize, m);
        }
    }
}

proptest! {
    /// A level built ahead, in any division of the work (budgets of a
    /// few units to thousands, between any visits), is the level built
    /// in one call: same labels, same centroids, at every level.
    #[test]
    fn work_ahead_builds_the_same_levels(
        walls in proptest::collection::vec(proptest::bool::weighted(0.2), 400),
        budgets in proptest::collection::vec(1u32..3000, 1..40),
        k0 in 1u16..6,
    ) {
        let g = grid(&walls);
        let base = ClusterConfig { k0, max_clusters: 40, ..ClusterConfig::DEFAULT };
        let ahead = ClusterConfig {
            ahead: Some(AheadBudget { per_step: 1, per_decision: 1, at_reset: 0 }),
            ..base
        };
        let mut a = Clusters::<400, 64>::new();
        let mut b = Clusters::<400, 64>::new();
        a.build(g.view(), base, 0).unwrap();
        b.build(g.view(), ahead, 0).unwrap();
        for round in 0..6 {
            for cell in 0..400 {
                prop_assert_eq!(a.label(cell), b.label(cell));
            }
            prop_assert_eq!(&a.centroid[..a.len()], &b.centroid[..b.len()]);
            prop_assert_eq!((a.level(), a.is_last_level()), (b.level(), b.is_last_level()));
            // Some work ahead, in pieces; on odd rounds not enough, so
            // the refinement finishes the build (and counts it late).
            let pieces = if round % 2 == 0 { budgets.len() } else { 1 };
            let mut ready = false;
            for &w in budgets.iter().take(pieces) {
                ready = b.work_ahead(g.view(), w);
            }
            for m in 0..a.len() {
                a.mark_visited(m);
                b.mark_visited(m);
            }
            let late = b.late_refinements();
            a.refine_if_exhausted(g.view()).unwrap();
            b.refine_if_exhausted(g.view()).unwrap();
            if ready {
                prop_assert_eq!(b.late_refinements(), late);
            }
            prop_assert_eq!(a.late_refinements(), 0);
        }
    }
}

#[test]
fn refinement_splits_each_cluster_within_the_cap() {
    // Walls in a ring pattern so that clusters have uneven sizes.
    let walls: [bool; 400] = core::array::from_fn(|i| i % 7 == 3 && i % 20 != 0);
    let g = grid(&walls);
    for cap in [5u16, 12, 32] {
        let mut cl = Clusters::<400, 32>::new();
        let cfg = ClusterConfig {
            k0: 3,
            max_clusters: cap,
            refinement: Refinement::Split,
            ..ClusterConfig::DEFAULT
        };
        cl.build(g.view(), cfg, 0).unwrap();
        let mut last = cl.len();
        for _ in 0..6 {
            let before: [u16; 400] = core::array::from_fn(|i| cl.label(i));
            let centroids: heapless::Vec<usize, 32> =
                (0..cl.len()).filter_map(|m| cl.centroid(m)).collect();
            for m in 0..cl.len() {
                cl.mark_visited(m);
            }
            cl.refine_if_exhausted(g.view()).unwrap();
            if cl.len() == last {
                // The last level resets instead: same clusters.
                assert!(cl.is_last_level());
                assert_eq!(cl.admissible_count(), cl.len());
                continue;
            }
            // k doubles (up to the cap), and every new cluster lies
            // inside one cluster of the level before: cells keep their
            // parent, so a label maps to exactly one old label.
            assert_eq!(cl.len(), (2 * last).min(cap as usize));
            let mut parent = [NO_CLUSTER; 32];
            for i in 0..400 {
                let (old, new) = (before[i], cl.label(i));
                assert_eq!(old == NO_CLUSTER, new == NO_CLUSTER);
                if new != NO_CLUSTER {
                    let p = &mut parent[new as usize];
                    assert!(
                        *p == NO_CLUSTER || *p == old,
                        "cluster {new} spans two parents"
                    );
                    *p = old;
                }
            }
            // Every centroid is a member of its own cluster.
            for m in 0..cl.len() {
                assert_eq!(cl.label(cl.centroid(m).unwrap()) as usize, m);
            }
            let _ = centroids;
            last = cl.len();
        }
        assert!(cl.len() <= cap as usize);
    }
}

#[test]
fn refinement_doubles_and_last_level_resets() {
    let g = grid(&[false; 400]);
    let mut cl = Clusters::<400, 32>::new();
    cl.build(
        g.view(),
        ClusterConfig {
            k0: 4,
            ..ClusterConfig::DEFAULT
        },
        0,
    )
    .unwrap();
    assert_eq!(cl.len(), 4);
    let mut sizes = heapless::Vec::<usize, 8>::new();
    for _ in 0..6 {
        for m in 0..cl.len() {
            assert!(!cl.refine_if_exhausted(g.view()).unwrap());
            cl.mark_visited(m);
        }
        assert!(cl.refine_if_exhausted(g.view()).unwrap());
        sizes.push(cl.len()).unwrap();
    }
    assert_eq!(sizes.as_slice(), &[8, 16, 32, 32, 32, 32]);
    assert!(cl.is_last_level());
    assert_eq!(cl.admissible_count(), 32);
}
