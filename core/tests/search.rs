//! Searcher behaviour on toy maps with a minimal simulator: collisions keep the
//! robot centre in free cells, and the target yields a strong detection when
//! the core's visibility says its cell is seen.

use objsearch_core::map::cluster::ClusterConfig;
use objsearch_core::map::cluster::ClusterId;
use objsearch_core::map::grid::CellId;
use objsearch_core::motion::{apply, Primitive};
use objsearch_core::perception::classes::NUM_COCO;
use objsearch_core::perception::visibility::for_each_visible;
use objsearch_core::policy::{Bbums, BbumsWeights, Context, Normalisation, Pcss, Policy, Rws};
use objsearch_core::searcher::{SearchConfig, Searcher, Step};
use objsearch_core::util::rng::Rng;
use objsearch_core::{words_for, CellState, ClassMap, Detection, Evidence, Grid, Pose};

const N: usize = 400;
const W: usize = words_for(N);
const C: usize = 200;
const M: usize = 64;
type G = Grid<N, W>;

const TV: u8 = 62;
const LAPTOP: u8 = 63;

fn classes() -> ClassMap<2> {
    ClassMap::new([TV, LAPTOP]).unwrap()
}

/// 20 x 12: two rooms joined by a door, a table in the right room.
fn world() -> G {
    let mut g = G::new(20, 12, 0.3, (0.0, 0.0)).unwrap();
    for c in 0..20 {
        g.set(c, 0, CellState::Occupied).unwrap();
        g.set(c, 11, CellState::Occupied).unwrap();
    }
    for r in 0..12 {
        g.set(0, r, CellState::Occupied).unwrap();
        g.set(19, r, CellState::Occupied).unwrap();
        if !(5..=6).contains(&r) {
            g.set(9, r, CellState::Occupied).unwrap();
        }
    }
    g.set(15, 8, CellState::Occupied).unwrap();
    g.derive(None).unwrap();
    g
}

fn step_world(g: &G, pose: &Pose, p: Primitive) -> Pose {
    let next = apply(pose, p, &SearchConfig::default().motion);
    match g.cell_at(next.x, next.y) {
        Some(c) if g.is_free(c) => next,
        _ => *pose,
    }
}

fn detect(g: &G, pose: &Pose, target: usize, class: u8) -> Vec<Detection> {
    let cfg = SearchConfig::default();
    let mut seen = false;
    for_each_visible(g.view(), &cfg.perception.camera, pose, |c, _| {
        seen |= c == target
    });
    if !seen {
        return vec![];
    }
    let (x, y) = g.center(target);
    match cfg.perception.camera.world_to_pixel(pose, (x, y, 0.8)) {
        Some((u, v, depth)) => {
            let mut logits = [0.0f32; NUM_COCO];
            logits[class as usize] = 12.0;
            vec![Detection {
                u,
                v,
                depth,
                logits,
            }]
        }
        None => vec![],
    }
}

fn start() -> Pose {
    let g = world();
    let (x, y) = g.center(g.index(2, 2).unwrap());
    Pose {
        x,
        y,
        yaw: std::f32::consts::PI,
    }
}

fn run<P: Policy<2>>(
    policy: P,
    target_class: u8,
    seed: u64,
) -> (Step, Vec<Primitive>, Searcher<P, 2, N, W, C, M>) {
    run_with(policy, target_class, seed, true)
}

fn run_with<P: Policy<2>>(
    policy: P,
    target_class: u8,
    seed: u64,
    look_around: bool,
) -> (Step, Vec<Primitive>, Searcher<P, 2, N, W, C, M>) {
    let g = world();
    let target = g.index(15, 8).unwrap();
    let mut s = Searcher::<P, 2, N, W, C, M>::new(g.clone(), classes(), policy);
    let cfg = SearchConfig {
        target: TV,
        look_around,
        ..SearchConfig::default()
    };
    s.reset(cfg, seed, Some(start())).unwrap();
    let mut pose = start();
    let mut prims = vec![];
    loop {
        let dets = detect(&g, &pose, target, target_class);
        match s.step(pose, &dets).unwrap() {
            Step::Act(p) => {
                prims.push(p);
                pose = step_world(&g, &pose, p);
            }
            other => return (other, prims, s),
        }
    }
}

#[test]
fn pcss_finds_the_target_on_the_right_cell() {
    let (out, prims, s) = run(Pcss, TV, 1);
    let target = CellId(world().index(15, 8).unwrap() as u16);
    match out {
        Step::Found { cell, confidence } => {
            assert_eq!(cell, target);
            assert!(confidence >= 0.8);
        }
        other => panic!(
            "expected Found, got {other:?} after {} primitives",
            prims.len()
        ),
    }
    // The target is not in view from the start: the searcher had to move.
    let g = world();
    assert!(detect(&g, &start(), g.index(15, 8).unwrap(), TV).is_empty());
    assert!(s.counters().decisions >= 1);
    assert!(prims.contains(&Primitive::MoveForward));
    assert!(s.counters().distance > 0.2, "{}", s.counters().distance);
}

#[test]
fn bbums_finds_the_target_too() {
    let (out, _, _) = run(Bbums::<M>::default(), TV, 1);
    assert!(matches!(out, Step::Found { .. }), "{out:?}");
}

#[test]
fn look_around_turns_goal_policies_in_place_and_leaves_rws_alone() {
    // Nothing to find (laptop object, tv target): the runs go to the horizon.
    let (_, on, s_on) = run_with(Pcss, LAPTOP, 3, true);
    let (_, off, s_off) = run_with(Pcss, LAPTOP, 3, false);
    assert_ne!(on, off, "look-around changes a goal policy's primitives");
    let turns = |p: &[Primitive]| p.iter().filter(|&&q| q != Primitive::MoveForward).count();
    assert!(
        turns(&on) > turns(&off),
        "{} vs {}",
        turns(&on),
        turns(&off)
    );
    // Looking round observes more of the candidate cells.
    let observed =
        |b: &objsearch_core::Belief<2, W, C>| b.iter().filter(|(_, d)| d.entropy() < 0.99).count();
    assert!(observed(s_on.belief()) >= observed(s_off.belief()));
    // RWS has no goals, so nothing to look around at.
    let (_, a, _) = run_with(Rws, LAPTOP, 3, true);
    let (_, b, _) = run_with(Rws, LAPTOP, 3, false);
    assert_eq!(a, b);
}

#[test]
fn horizon_is_respected() {
    // The object is a laptop, the target a tv: nothing is ever found.
    let (out, prims, s) = run(Pcss, LAPTOP, 3);
    assert_eq!(out, Step::GaveUp);
    let f = s.grid().reachable_count();
    assert_eq!(s.horizon(), (0.75 * f as f32) as u32);
    assert_eq!(prims.len() as u32, s.horizon());
    assert_eq!(s.counters().primitives, s.horizon());
    assert!(s.counters().fused > 0, "the laptop was seen and fused");
}

#[test]
fn same_seed_same_primitives() {
    let (_, a, _) = run(Rws, LAPTOP, 7);
    let (_, b, _) = run(Rws, LAPTOP, 7);
    let (_, c, _) = run(Rws, LAPTOP, 8);
    assert_eq!(a, b);
    assert_ne!(a, c);
    let (_, a, _) = run(Bbums::<M>::default(), LAPTOP, 7);
    let (_, b, _) = run(Bbums::<M>::default(), LAPTOP, 7);
    assert_eq!(a, b);
}

#[test]
fn rws_ignores_the_belief() {
    // Feed the same poses with and without (non-target) detections.
    let g = world();
    let target = g.index(15, 8).unwrap();
    let cfg = SearchConfig {
        target: TV,
        ..SearchConfig::default()
    };
    let mut a = Searcher::<Rws, 2, N, W, C, M>::new(g.clone(), classes(), Rws);
    let mut b = Searcher::<Rws, 2, N, W, C, M>::new(g.clone(), classes(), Rws);
    a.reset(cfg, 5, None).unwrap();
    b.reset(cfg, 5, None).unwrap();
    let mut rng = Rng::new(99);
    let mut pose = start();
    for _ in 0..100 {
        let dets = detect(&g, &pose, target, LAPTOP);
        let sa = a.step(pose, &dets).unwrap();
        let sb = b.step(pose, &[]).unwrap();
        assert_eq!(sa, sb);
        pose = step_world(&g, &pose, Primitive::ALL[rng.below(3) as usize]);
    }
    assert!(
        a.belief()
            .iter()
            .zip(b.belief().iter())
            .any(|(x, y)| x.1 != y.1),
        "beliefs differ"
    );
}

#[test]
fn pcss_visits_every_centroid_before_refining() {
    let g = world();
    let mut s = Searcher::<Pcss, 2, N, W, C, M>::new(g.clone(), classes(), Pcss);
    let cfg = SearchConfig {
        target: TV,
        cluster: ClusterConfig {
            k0: 4,
            ..ClusterConfig::DEFAULT
        },
        horizon_factor: 3.0,
        ..SearchConfig::default()
    };
    s.reset(cfg, 0, Some(start())).unwrap();
    let level0: Vec<usize> = (0..s.clusters().len())
        .map(|m| s.clusters().centroid(m).unwrap())
        .collect();
    assert_eq!(level0.len(), 4);
    let mut stood = std::collections::BTreeSet::new();
    let mut pose = start();
    loop {
        let cell = g.cell_at(pose.x, pose.y).unwrap();
        stood.insert(cell);
        match s.step(pose, &[]).unwrap() {
            Step::Act(p) => pose = step_world(&g, &pose, p),
            other => panic!("{other:?}"),
        }
        if s.clusters().level() == 1 {
            break;
        }
    }
    stood.insert(g.cell_at(pose.x, pose.y).unwrap());
    assert_eq!(s.counters().abandoned, 0);
    for c in level0 {
        assert!(
            stood.contains(&c),
            "centroid {c} not visited before refinement"
        );
    }
    assert_eq!(s.clusters().len(), 8);
}

#[test]
fn bbums_readings_weigh_a_high_posterior_cell_as_their_formulas_say() {
    // A symmetric corridor 3 x 20 with the robot in the middle: two clusters,
    // equal distances. Evidence for the target next to the left one. The
    // ratio reading goes there (its entropy term barely differs); min-max
    // makes the entropy difference a full `w_H` = 0.4 against the
    // posterior's `w_p` = 0.1, so it goes to the more uncertain one.
    let mut g = G::new(22, 5, 0.3, (0.0, 0.0)).unwrap();
    for c in 0..22 {
        g.set(c, 0, CellState::Occupied).unwrap();
        g.set(c, 4, CellState::Occupied).unwrap();
    }
    for r in 0..5 {
        g.set(0, r, CellState::Occupied).unwrap();
        g.set(21, r, CellState::Occupied).unwrap();
    }
    g.derive(None).unwrap();
    let mut belief = objsearch_core::Belief::<2, N, C>::new();
    belief.reset(g.view()).unwrap();
    let mut clusters = objsearch_core::map::cluster::Clusters::<N, M>::new();
    clusters
        .build(
            g.view(),
            ClusterConfig {
                k0: 2,
                ..ClusterConfig::DEFAULT
            },
            0,
        )
        .unwrap();
    assert_eq!(clusters.len(), 2);
    let left = (0..2)
        .min_by_key(|&m| g.coords(clusters.centroid(m).unwrap()).0)
        .unwrap();
    let cell = g.index(3, 0).unwrap();
    for _ in 0..3 {
        belief
            .fuse(cell, &Evidence::from_detection(&[0.7, 0.1], 0.2))
            .unwrap();
    }
    let mut distances = [u32::MAX; M];
    distances[0] = 5000;
    distances[1] = 5000;
    let (x, y) = g.center(g.index(10, 2).unwrap());
    let field = objsearch_core::map::planner::DistanceField::<N>::new();
    let ctx = Context {
        grid: g.view(),
        belief: belief.view(),
        clusters: clusters.view(),
        centroid_distance: &distances,
        robot_field: field.view(),
        pose: Pose { x, y, yaw: 0.0 },
        robot_cell: CellId(g.index(10, 2).unwrap() as u16),
        target: 0,
        epsilon: 0.0,
    };
    let mut u = [0.0f32; M];
    Bbums::<M>::new(BbumsWeights::RATIO).utilities(&ctx, &mut u);
    assert!(u[left] > u[1 - left], "{u:?}");
    let mut rng = Rng::new(0);
    assert_eq!(
        Bbums::<M>::new(BbumsWeights::RATIO).choose(&ctx, &mut rng),
        objsearch_core::policy::Choice::Goal(ClusterId(left as u16))
    );
    assert_eq!(
        Bbums::<M>::default().choose(&ctx, &mut rng),
        objsearch_core::policy::Choice::Goal(ClusterId(1 - left as u16))
    );
    // The two readings, term by term. Equal distances: min-max gives both
    // 0 (so `w_d (1 − 0)`), ratio gives both 1 (so 0).
    let right = 1 - left;
    let mut b = Bbums::<M>::new(BbumsWeights::RATIO);
    b.utilities(&ctx, &mut u);
    let sums: Vec<(f32, f32)> = (0..2)
        .map(|m| {
            let (h, p, _) = b.summary(m).unwrap();
            (h, p)
        })
        .collect();
    let h = |m: usize| sums[m].0;
    let p = |m: usize| sums[m].1;
    let p_hi = p(left).max(p(right));
    for m in [left, right] {
        let want = 0.4 * h(m) + 0.1 * p(m) / p_hi;
        assert!((u[m] - want).abs() < 1e-6, "ratio {m}: {} vs {want}", u[m]);
    }
    let mut b = Bbums::<M>::new(BbumsWeights::DEFAULT);
    assert_eq!(b.weights.normalisation, Normalisation::MinMax);
    b.utilities(&ctx, &mut u);
    for (m, o) in [(left, right), (right, left)] {
        let top = |f: &dyn Fn(usize) -> f32| if f(m) > f(o) { 1.0 } else { 0.0 };
        let want = 0.5 + 0.4 * top(&h) + 0.1 * top(&p);
        assert!(
            (u[m] - want).abs() < 1e-6,
            "min-max {m}: {} vs {want}",
            u[m]
        );
    }
}

/// 26 x 14: one room with a dead-end corridor (rows 5–6, columns 5–21,
/// between two long blocks, open only to the west), the tv at its east
/// end. No centroid lies in the corridor, and from its mouth the tv is
/// beyond the camera's 5 m: a pocket.
fn pocket_world() -> G {
    let mut g = G::new(26, 14, 0.3, (0.0, 0.0)).unwrap();
    for c in 0..26 {
        g.set(c, 0, CellState::Occupied).unwrap();
        g.set(c, 13, CellState::Occupied).unwrap();
    }
    for r in 0..14 {
        g.set(0, r, CellState::Occupied).unwrap();
        g.set(25, r, CellState::Occupied).unwrap();
    }
    for c in 5..=22 {
        g.set(c, 4, CellState::Occupied).unwrap();
        g.set(c, 7, CellState::Occupied).unwrap();
    }
    g.set(22, 5, CellState::Occupied).unwrap();
    g.set(22, 6, CellState::Occupied).unwrap();
    g.derive(None).unwrap();
    g
}

/// PCSS on [`pocket_world`] from its north-east corner, with `border`
/// viewpoints per reached goal: the outcome and the primitives used.
fn pocket_run(border: u8) -> (Step, u32) {
    let g = pocket_world();
    let target = g.index(22, 5).unwrap();
    let mut s = Searcher::<Pcss, 2, N, W, C, M>::new(g.clone(), classes(), Pcss);
    let mut cfg = SearchConfig {
        target: TV,
        ..SearchConfig::default()
    };
    cfg.border.goals = border;
    let (x, y) = g.center(g.index(23, 11).unwrap());
    let mut pose = Pose { x, y, yaw: 0.0 };
    s.reset(cfg, 5, Some(pose)).unwrap();
    loop {
        let dets = detect(&g, &pose, target, TV);
        match s.step(pose, &dets).unwrap() {
            Step::Act(p) => pose = step_world(&g, &pose, p),
            other => return (other, s.counters().primitives),
        }
    }
}

#[test]
fn border_viewpoints_look_into_a_pocket_the_centroids_do_not_see() {
    let (without, n0) = pocket_run(0);
    let (with, n1) = pocket_run(3);
    println!("without {without:?} after {n0}, with {with:?} after {n1}");
    assert!(matches!(with, Step::Found { .. }), "{with:?} after {n1}");
    assert_eq!(without, Step::GaveUp, "after {n0}");
}

/// A deferred run answered with PCSS's own rule (the nearest selectable
/// centroid, lowest index on ties): the decisions handed out, their
/// selectable clusters, and the primitives.
fn run_deferred(target_class: u8, seed: u64) -> (Step, Vec<Primitive>, u32) {
    use objsearch_core::policy::{Choice, Deferred};
    let g = world();
    let target = g.index(15, 8).unwrap();
    let mut s = Searcher::<Deferred, 2, N, W, C, M>::new(g.clone(), classes(), Deferred);
    let cfg = SearchConfig {
        target: TV,
        ..SearchConfig::default()
    };
    s.reset(cfg, seed, Some(start())).unwrap();
    let (mut pose, mut prims, mut handed) = (start(), vec![], 0);
    loop {
        let dets = detect(&g, &pose, target, target_class);
        let mut step = s.step(pose, &dets).unwrap();
        while step == Step::Decide {
            handed += 1;
            // Nothing else may happen while a decision is pending.
            assert_eq!(
                s.step(pose, &dets),
                Err(objsearch_core::SearchError::Deciding)
            );
            let ctx = s.decision().expect("a pending decision has a context");
            let nearest = ctx
                .selectable_clusters()
                .min_by_key(|&m| (ctx.centroid_distance[m], m))
                .expect("a decision is handed out only with something selectable");
            let refused = (0..ctx.clusters.len()).find(|&m| !ctx.selectable(m));
            if let Some(m) = refused {
                let bad = Choice::Goal(ClusterId(m as u16));
                assert_eq!(
                    s.choose(bad),
                    Err(objsearch_core::SearchError::NotSelectable)
                );
                assert!(s.decision().is_some(), "still pending after a refusal");
            }
            step = s.choose(Choice::Goal(ClusterId(nearest as u16))).unwrap();
        }
        assert_eq!(
            s.choose(Choice::Nothing),
            Err(objsearch_core::SearchError::NoDecision)
        );
        match step {
            Step::Act(p) => {
                prims.push(p);
                pose = step_world(&g, &pose, p);
            }
            other => return (other, prims, handed),
        }
    }
}

#[test]
fn a_deferring_policy_hands_out_every_decision_and_replays_pcss_exactly() {
    for (class, seed) in [(TV, 1), (LAPTOP, 3), (LAPTOP, 7)] {
        let (end, prims, s) = run(Pcss, class, seed);
        let (d_end, d_prims, handed) = run_deferred(class, seed);
        assert_eq!(d_end, end, "class {class} seed {seed}");
        assert_eq!(d_prims, prims, "class {class} seed {seed}");
        // One hand-out per decision PCSS made.
        assert_eq!(handed, s.counters().decisions, "class {class} seed {seed}");
        assert!(handed >= 1);
    }
}
