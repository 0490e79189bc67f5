//! `objsearch episode`: one protocol episode, its trace on stdout.

use super::common::{EpisodeArgs, EpisodeSetup, Force};
use super::replay::{RecordRate, RECORD_NEED};
use crate::episode::{run_episode, Episode, TraceStep};
use crate::viz::record::Recording;
use objsearch_core::COCO_CLASSES;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct EpisodeCmdArgs {
    #[command(flatten)]
    ep: EpisodeArgs,
    /// Also record the episode as an MCAP file for Foxglove.
    #[arg(long)]
    record: Option<PathBuf>,
    #[command(flatten)]
    rate: RecordRate,
    #[command(flatten)]
    force: Force,
}

pub fn run(a: EpisodeCmdArgs) -> anyhow::Result<()> {
    let mut outputs = a.force.outputs();
    let record = match &a.record {
        Some(r) => Some(outputs.file("--record", r, RECORD_NEED)?),
        None => None,
    };
    let EpisodeSetup {
        world: w,
        target: t,
        method: m,
        start,
        seed,
        cfg,
    } = a.ep.setup()?;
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
    if let Some(out) = &record {
        // The same episode again (it is a function of its start and seed).
        let mut rec = Recording::new(out.create()?, out.path(), &w, a.rate.rate())?;
        let mut ep = Episode::new(&w, m, t, start, seed, &cfg);
        rec.run(a.ep.method.name(), &mut ep)?;
        rec.finish()?.commit()?;
        println!("wrote {}", out.path().display());
    }
    Ok(())
}
