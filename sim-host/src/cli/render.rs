//! `objsearch render`: a step of a protocol episode as a PNG.

use super::common::{EpisodeArgs, EpisodeSetup};
use crate::episode::Episode;
use crate::io::files;
use crate::viz::render::render;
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
    #[arg(long, default_value = "out/render.png")]
    out: PathBuf,
}

pub fn run(a: RenderArgs) -> anyhow::Result<()> {
    let EpisodeSetup {
        world: w,
        target: t,
        method: m,
        start,
        seed,
        cfg,
    } = a.ep.setup()?;
    files::check_writable_file(&a.out)?;
    let mut ep = Episode::new(&w, m, t, start, seed, &cfg);
    let mut n = 0;
    while !ep.is_done() && a.step.is_none_or(|s| n < s) {
        ep.advance();
        n += 1;
    }
    if let Some(s) = a.step.filter(|&s| s > n) {
        bail!("--step {s}: the episode ends after {n} steps (use 0 to {n})");
    }
    files::create_parent(&a.out)?;
    render(&ep, &a.out)?;
    println!("wrote {} (step {n}, {:?})", a.out.display(), ep.last_step);
    Ok(())
}
