//! `objsearch replay`: protocol episodes as an animated GIF (or a lossless
//! APNG), one column per method of the same start.

use super::common::{Common, EpisodeSetup, MethodArg, WeightsArg};
use crate::episode::Episode;
use crate::io::files;
use crate::viz::animation::{compose, record, write_apng, write_gif, Shot};
use crate::viz::record::Recording;
use crate::viz::render::MIN_CELL_PX;
use anyhow::bail;
use std::path::PathBuf;

/// The file format of a replay.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FormatArg {
    /// Animated GIF, 256 colours per frame (viewable anywhere).
    #[value(name = "gif")]
    Gif,
    /// Animated PNG, lossless.
    #[value(name = "apng")]
    Apng,
}

#[derive(clap::Args)]
pub struct ReplayArgs {
    #[arg(long, default_value = "office")]
    pub world: String,
    /// Method (repeatable: one column each, the same start); default bbums.
    #[arg(long = "method", value_enum)]
    pub methods: Vec<MethodArg>,
    /// Episode index in the eval protocol (start pose and seed).
    #[arg(long, default_value_t = 0)]
    pub index: usize,
    #[arg(long, default_value_t = 2024)]
    pub seed: u64,
    #[command(flatten)]
    pub weights: WeightsArg,
    /// Keep every N-th step (and the last).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    pub every: u32,
    /// Pixels per grid cell (at least 4).
    #[arg(long, default_value_t = 6)]
    pub cell_px: usize,
    /// Milliseconds per frame.
    #[arg(long, default_value_t = 100)]
    pub delay_ms: u32,
    /// File format (default: apng for a .png or .apng file, else gif).
    #[arg(long, value_enum)]
    pub format: Option<FormatArg>,
    #[arg(long, default_value = "out/replay.gif")]
    pub out: PathBuf,
    /// Also record the episodes (every step) as an MCAP file for Foxglove.
    #[arg(long)]
    pub record: Option<PathBuf>,
    #[command(flatten)]
    pub common: Common,
}

/// Every method's shots of the protocol episode `a.index`.
pub fn shots(a: &ReplayArgs) -> anyhow::Result<Vec<Vec<Shot>>> {
    if a.cell_px < MIN_CELL_PX {
        bail!("--cell-px {}: at least {MIN_CELL_PX}", a.cell_px);
    }
    let mut columns = Vec::new();
    for (m, s) in setups(a)? {
        let mut ep = Episode::new(&s.world, s.method, s.target, s.start, s.seed, &s.cfg);
        columns.push(record(&mut ep, m.name(), a.every as usize, a.cell_px));
    }
    Ok(columns)
}

/// Each method's protocol episode `a.index` (default method: BBUMS).
fn setups(a: &ReplayArgs) -> anyhow::Result<Vec<(MethodArg, EpisodeSetup)>> {
    let methods = if a.methods.is_empty() {
        vec![MethodArg::Bbums]
    } else {
        a.methods.clone()
    };
    let (opts, store) = (a.common.options(), a.weights.store());
    methods
        .into_iter()
        .map(|m| {
            let s = EpisodeSetup::new(&opts, &a.world, m, a.index, a.seed, &store)?;
            Ok((m, s))
        })
        .collect()
}

/// Record every method's episode into one MCAP file (topics per method).
fn record_all(a: &ReplayArgs, path: &std::path::Path) -> anyhow::Result<()> {
    let all = setups(a)?;
    let Some((_, first)) = all.first() else {
        bail!("no method to record");
    };
    let mut rec = Recording::create(path, &first.world)?;
    for (m, s) in &all {
        let mut ep = Episode::new(&s.world, s.method, s.target, s.start, s.seed, &s.cfg);
        rec.run(m.name(), &mut ep)?;
    }
    rec.finish()?;
    Ok(())
}

pub fn run(a: ReplayArgs) -> anyhow::Result<()> {
    files::check_writable_file(&a.out)?;
    if let Some(r) = &a.record {
        files::check_writable_file(r)?;
    }
    // The captions need the font: say so before the episodes run.
    crate::viz::text::ensure_font()?;
    let format = a
        .format
        .unwrap_or_else(|| match a.out.extension().and_then(|e| e.to_str()) {
            Some("png") | Some("apng") => FormatArg::Apng,
            _ => FormatArg::Gif,
        });
    let columns = shots(&a)?;
    let frames = compose(&columns)?;
    files::create_parent(&a.out)?;
    match format {
        FormatArg::Gif => write_gif(&a.out, &frames, a.delay_ms)?,
        FormatArg::Apng => write_apng(&a.out, &frames, a.delay_ms)?,
    }
    if let Some(r) = &a.record {
        files::create_parent(r)?;
        record_all(&a, r)?;
        println!("wrote {}", r.display());
    }
    let steps: Vec<String> = columns
        .iter()
        .map(|c| c.last().map_or(0, |s| s.step).to_string())
        .collect();
    println!(
        "wrote {} ({} frames of {} x {} px; steps per method: {})",
        a.out.display(),
        frames.len(),
        frames[0].w,
        frames[0].h,
        steps.join(", ")
    );
    Ok(())
}
