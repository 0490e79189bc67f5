//! `objsearch episode`: one protocol episode, its trace on stdout.

use super::common::{EpisodeArgs, EpisodeSetup};
use crate::episode::{run_episode, TraceStep};
use objsearch_core::COCO_CLASSES;

#[derive(clap::Args)]
pub struct EpisodeCmdArgs {
    #[command(flatten)]
    ep: EpisodeArgs,
}

pub fn run(a: EpisodeCmdArgs) -> anyhow::Result<()> {
    let EpisodeSetup {
        world: w,
        target: t,
        method: m,
        start,
        seed,
        cfg,
    } = EpisodeSetup::new(&a.ep)?;
    let mut trace: Vec<TraceStep> = Vec::new();
    let r = run_episode(&w, m, t, start, seed, &cfg, Some(&mut trace));
    for (i, s) in trace.iter().enumerate() {
        let dets: Vec<String> = s
            .detections
            .iter()
            .map(|d| match d.truth {
                Some(c) => COCO_CLASSES[c as usize].to_string(),
                None => "false-positive".into(),
            })
            .collect();
        println!(
            "{i:4} x={:6.2} y={:6.2} yaw={:6.1}° goal={:?} dets=[{}] -> {:?}",
            // In the map's frame (the search runs in grid-local metres).
            s.pose.x as f64 + w.map_origin[0],
            s.pose.y as f64 + w.map_origin[1],
            s.pose.yaw.to_degrees(),
            s.goal.map(|g| (g.cluster.0, w.grid.coords(g.cell.index()))),
            dets.join(", "),
            s.step
        );
    }
    println!(
        "{:?}: {} primitives, {:.2} m, {} decisions, SPL {:.3}",
        r.outcome, r.primitives, r.distance, r.decisions, r.spl
    );
    Ok(())
}
