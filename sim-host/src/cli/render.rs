//! `objsearch render`: a step of a protocol episode as a PNG.

use super::common::{EpisodeArgs, EpisodeSetup, Force};
use crate::episode::Episode;
use crate::viz::render::render_png;
use anyhow::bail;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct RenderArgs {
    #[command(flatten)]
    ep: EpisodeArgs,
    /// Step to render, 0 to the episode's length (default: the last); a step
    /// after the episode's end is refused.
    #[arg(long, allow_negative_numbers = true)]
    step: Option<usize>,
    /// The PNG (an existing file is refused without --force).
    #[arg(long, default_value = "out/render.png")]
    out: PathBuf,
    #[command(flatten)]
    force: Force,
}

/// Bytes a render needs free, about (a PNG of a large map is a few MB).
pub const RENDER_NEED: u64 = 4 << 20;

pub fn run(a: RenderArgs) -> anyhow::Result<()> {
    let mut outputs = a.force.outputs();
    let out = outputs.file("--out", &a.out, RENDER_NEED)?;
    let EpisodeSetup {
        world: w,
        target: t,
        method: m,
        start,
        seed,
        cfg,
    } = a.ep.setup()?;
    let mut ep = Episode::new(&w, m, t, start, seed, &cfg);
    let mut n = 0;
    while !ep.is_done() && a.step.is_none_or(|s| n < s) {
        ep.advance();
        n += 1;
    }
    if let Some(s) = a.step.filter(|&s| s > n) {
        bail!("--step {s}: the episode ends after {n} steps (use 0 to {n})");
    }
    out.write(&render_png(&ep, &a.out)?)?;
    println!("wrote {} (step {n}, {:?})", a.out.display(), ep.last_step);
    Ok(())
}
