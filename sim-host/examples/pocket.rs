//! Diagnose one protocol episode on a ROS map: where the target is, its
//! strong viewpoints, which clusters hold them at each level, whether their
//! centroid sees the target, and what the robot saw of it.
//! `cargo run --release -p objsearch-sim --example pocket -- MAP.yaml METHOD INDEX [SEED] [OBJSEED]`
use objsearch_core::perception::visibility::for_each_visible;
use objsearch_core::policy::Method;
use objsearch_sim::episode::{Episode, EpisodeConfig};
use objsearch_sim::eval::{episode_seed, start_poses};
use objsearch_sim::maps::rosmap::{load_world_with, MapOptions};
use objsearch_sim::world::calibrate::Calibration;
use objsearch_sim::world::sensor::{sample_visibility, strong_viewpoints};
use std::path::Path;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let yaml = &a[1];
    let method = Method::from_name(&a[2]).unwrap();
    let index: usize = a[3].parse().unwrap();
    let seed: u64 = a.get(4).map_or(2024, |s| s.parse().unwrap());
    let oseed: u64 = a.get(5).map_or(0, |s| s.parse().unwrap());
    let world = load_world_with(
        Path::new(yaml),
        &MapOptions {
            object_seed: oseed,
            resolution: 0.30,
        },
    )
    .unwrap();
    let mut cfg = EpisodeConfig::default();
    if let Some(c) = Calibration::load(Path::new("config/calibration.json")).unwrap() {
        cfg.search.perception.temperature = c.temperature;
    }
    if let Ok(g) = std::env::var("GOALS") {
        cfg.search.border.goals = g.parse().unwrap();
    }
    if let Ok(n) = std::env::var("EPISODES") {
        let n: usize = n.parse().unwrap();
        let target = world.eval_target;
        let starts = start_poses(&world, target, n, seed, &cfg).unwrap();
        let ok = (0..n)
            .filter(|&e| {
                objsearch_sim::episode::run_episode(
                    &world,
                    method,
                    target,
                    starts[e],
                    episode_seed(seed, 0, e),
                    &cfg,
                    None,
                )
                .success()
            })
            .count();
        println!(
            "{} {} goals {} SR {:.2}",
            yaml,
            a[2],
            cfg.search.border.goals,
            ok as f32 / n as f32
        );
        return;
    }
    let target = world.eval_target;
    let t = world.target(target).unwrap().cell;
    let g = &world.grid;
    let (tx, ty) = g.center(t);
    let strong = strong_viewpoints(&world, t, 3.0, 0.8);
    println!(
        "target cell {:?} |F| {} strong viewpoints {}: {:?}",
        g.coords(t),
        g.reachable_count(),
        strong.len(),
        strong.iter().map(|&c| g.coords(c)).collect::<Vec<_>>()
    );
    let starts = start_poses(&world, target, index + 1, seed, &cfg).unwrap();
    let start = starts[index];
    println!(
        "start {:?}",
        g.cell_at(start.x, start.y).map(|c| g.coords(c))
    );
    let mut ep = Episode::new(
        &world,
        method,
        target,
        start,
        episode_seed(seed, 0, index),
        &cfg,
    );
    let mut level = u8::MAX;
    let mut in_view = 0;
    let mut strong_in_view = 0;
    let mut best_vis = 0.0f32;
    let mut min_d = f32::INFINITY;
    let mut step = 0;
    let mut last_goal = None;
    while !ep.is_done() {
        let s = &ep.brain.searcher;
        let cl = s.clusters();
        if cl.level() != level {
            level = cl.level();
            println!("step {step}: level {level}, {} clusters", cl.len());
            let mut ms: Vec<u16> = strong.iter().map(|&c| cl.label(c)).collect();
            ms.sort();
            ms.dedup();
            for m in ms {
                let n = strong.iter().filter(|&&c| cl.label(c) == m).count();
                let size = (0..g.len()).filter(|&c| cl.label(c) == m).count();
                let c = cl.centroid(m as usize).unwrap();
                let (cx, cy) = g.center(c);
                let d = ((cx - tx).powi(2) + (cy - ty).powi(2)).sqrt();
                println!(
                    "  cluster {m} ({size} cells) holds {n} strong vps; centroid {:?} d {:.2} m vis {:.1} strong {}",
                    g.coords(c),
                    d,
                    sample_visibility(&world, (cx, cy), t),
                    strong.contains(&c)
                );
            }
        }
        let goal = s.goal();
        if goal != last_goal {
            if let Some(pg) = last_goal {
                let m = pg.cluster.0;
                let mut unseen = Vec::new();
                for c in 0..g.len() {
                    if !g.is_candidate(c) || s.belief().entropy(c) <= 0.99 {
                        continue;
                    }
                    let (cc, cr) = g.coords(c);
                    let touches = objsearch_core::map::grid::NEIGHBOURS8
                        .iter()
                        .any(|(dc, dr)| {
                            g.index(cc + dc, cr + dr).is_some_and(|j| cl.label(j) == m)
                        });
                    if touches {
                        unseen.push((cc, cr));
                    }
                }
                println!(
                    "    left cluster {m}: {} unseen border cands {:?}",
                    unseen.len(),
                    &unseen[..unseen.len().min(12)]
                );
            }
            if let Some(gl) = goal {
                let (cx, cy) = g.center(gl.cell.index());
                println!(
                    "  step {step}: goal cluster {} at {:?} ({:.1} m from target, vis {:.1})",
                    gl.cluster.0,
                    g.coords(gl.cell.index()),
                    ((cx - tx).powi(2) + (cy - ty).powi(2)).sqrt(),
                    sample_visibility(&world, (cx, cy), t)
                );
            }
            last_goal = goal;
        }
        let pose = ep.pose;
        let mut seen = false;
        for_each_visible(g.view(), &cfg.search.perception.camera, &pose, |c, _| {
            if c == t {
                seen = true;
            }
        });
        let d = ((pose.x - tx).powi(2) + (pose.y - ty).powi(2)).sqrt();
        min_d = min_d.min(d);
        if seen {
            in_view += 1;
            let v = sample_visibility(&world, (pose.x, pose.y), t);
            best_vis = best_vis.max(v);
            if d <= 3.0 && v >= 0.8 {
                strong_in_view += 1;
            }
        }
        if std::env::var("STOP")
            .ok()
            .and_then(|v| v.parse::<usize>().ok())
            == Some(step)
        {
            let cc = g.cell_at(pose.x, pose.y).unwrap();
            println!(
                "STOP at {:?} pose ({:.2},{:.2}) yaw {:.0}",
                g.coords(cc),
                pose.x / 0.3,
                pose.y / 0.3,
                pose.yaw.to_degrees()
            );
            for c in 0..g.len() {
                if !g.is_candidate(c) {
                    continue;
                }
                let (x, y) = g.center(c);
                let d = ((x - pose.x).powi(2) + (y - pose.y).powi(2)).sqrt();
                if d > 2.5 {
                    continue;
                }
                let mut vis = false;
                for q in 0..8 {
                    let p2 = objsearch_core::Pose {
                        yaw: pose.yaw + q as f32 * 0.785,
                        ..pose
                    };
                    for_each_visible(g.view(), &cfg.search.perception.camera, &p2, |j, _| {
                        if j == c {
                            vis = true;
                        }
                    });
                }
                let (tc, tr) = g.coords(c);
                let los = objsearch_core::perception::visibility::line_of_sight(
                    g.view(),
                    pose.x / 0.3,
                    pose.y / 0.3,
                    tc,
                    tr,
                );
                let (cc0, cr0) = g.coords(cc);
                let l5: Vec<bool> = [
                    (0.0, 0.0),
                    (0.35, 0.0),
                    (-0.35, 0.0),
                    (0.0, 0.35),
                    (0.0, -0.35),
                ]
                .iter()
                .map(|(ox, oy)| {
                    objsearch_core::perception::visibility::line_of_sight(
                        g.view(),
                        cc0 as f32 + 0.5 + ox,
                        cr0 as f32 + 0.5 + oy,
                        tc,
                        tr,
                    )
                })
                .collect();
                println!("   cand {:?} d {d:.2} H {:.3} visible-any-yaw {vis} los {los} state {:?} l5 {l5:?}", (tc, tr), s.belief().entropy(c), g.state(c));
            }
        }
        ep.advance();
        for det in &ep.last_frame {
            if det.truth == Some(target) {
                println!("  step {step}: target detected at d {d:.2}");
            }
        }
        step += 1;
    }
    let s = &ep.brain.searcher;
    println!(
        "result {:?} after {} prims; target in view {in_view} steps ({strong_in_view} strong), best vis {best_vis:.1}, min dist {min_d:.2} m; target H {:.3} p {:.3}",
        ep.result().outcome,
        ep.primitives(),
        s.belief().entropy(t),
        s.belief().posterior(t, s.target_index())
    );
}
