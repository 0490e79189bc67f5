//! `objsearch replay`: protocol episodes as an animated GIF (or a lossless
//! APNG), one column per method of the same start.
//!
//! The frames are streamed: the episodes run in lockstep and each composed
//! frame is encoded at once ([`crate::viz::animation::stream`]), so memory
//! is one frame and a shot per method however long the episodes are. An
//! APNG declares its frame count first: the episodes are run once without
//! drawing to count their shots ([`count_shots`]; they are deterministic
//! functions of their set-up), then again to draw them.

use super::common::{Common, EpisodeSetup, Force, MethodArg, WeightsArg};
use crate::episode::Episode;
use crate::io::output::OutFile;
use crate::viz::animation::{check_cell_px, count_shots, frame_dims, stream, Column};
use crate::viz::encode::{ApngSink, GifSink};
use crate::viz::record::{Rate, Recording, DEFAULT_GRID_EVERY, MAX_GRID_EVERY};
use crate::viz::render::MIN_CELL_PX;
use anyhow::bail;
use std::path::PathBuf;

/// Most steps between kept shots (`--every`).
pub const MAX_EVERY: i64 = 100_000;
/// Shortest and longest frame delay, milliseconds (GIF counts hundredths of
/// a second; one minute is more than anyone watches a frame).
pub const DELAY_MS: std::ops::RangeInclusive<i64> = 10..=60_000;

/// Bytes a replay or a recording needs free, about: its size is only known
/// once the episodes have run, so the claim checks for a modest 16 MiB (a
/// full disk later still leaves no partial file: the output is committed
/// only when complete).
pub const RECORD_NEED: u64 = 16 << 20;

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

/// `--record-every N`: how often a recording writes its large messages.
#[derive(clap::Args, Clone, Copy)]
pub struct RecordRate {
    /// Steps between the recording's belief grids (and trajectory, at least
    /// every 10): 1 writes them every step (large: some GB on a big map).
    #[arg(long, default_value_t = DEFAULT_GRID_EVERY as u32, allow_negative_numbers = true,
          value_parser = clap::value_parser!(u32).range(1..=MAX_GRID_EVERY as i64))]
    pub record_every: u32,
}

impl RecordRate {
    /// The recording's rate.
    pub fn rate(&self) -> Rate {
        Rate {
            grid_every: self.record_every as usize,
        }
    }
}

#[derive(clap::Args)]
pub struct ReplayArgs {
    #[arg(long, default_value = "office")]
    pub world: String,
    /// Method (repeatable: one column each, the same start); default bbums.
    #[arg(long = "method", value_enum)]
    pub methods: Vec<MethodArg>,
    /// Episode index in the eval protocol (start pose and seed).
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    pub index: usize,
    #[arg(long, default_value_t = 2024, allow_negative_numbers = true)]
    pub seed: u64,
    #[command(flatten)]
    pub weights: WeightsArg,
    /// Keep every N-th step (and the last), 1 to 100000.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true,
          value_parser = clap::value_parser!(u32).range(1..=MAX_EVERY))]
    pub every: u32,
    /// Pixels per grid cell: at least 4, at most what keeps one frame within
    /// 16 Mpx (the refusal names the largest for the map).
    #[arg(long, default_value_t = 6, allow_negative_numbers = true)]
    pub cell_px: u64,
    /// Milliseconds per frame, 10 to 60000.
    #[arg(long, default_value_t = 100, allow_negative_numbers = true,
          value_parser = clap::value_parser!(u32).range(DELAY_MS))]
    pub delay_ms: u32,
    /// File format (default: apng for a .png or .apng file, else gif).
    #[arg(long, value_enum)]
    pub format: Option<FormatArg>,
    /// The replay (an existing file is refused without --force).
    #[arg(long, default_value = "out/replay.gif")]
    pub out: PathBuf,
    /// Also record the episodes as an MCAP file for Foxglove (not the same
    /// file as --out).
    #[arg(long)]
    pub record: Option<PathBuf>,
    #[command(flatten)]
    pub rate: RecordRate,
    #[command(flatten)]
    pub force: Force,
    #[command(flatten)]
    pub common: Common,
}

/// Each method's protocol episode `a.index` (default method: BBUMS).
fn setups(a: &ReplayArgs) -> anyhow::Result<Vec<(MethodArg, EpisodeSetup)>> {
    let methods = if a.methods.is_empty() {
        vec![MethodArg::Bbums]
    } else {
        a.methods.clone()
    };
    a.weights.check_used(&methods)?;
    let (opts, store) = (a.common.options(), a.weights.store());
    methods
        .into_iter()
        .map(|m| {
            let s = EpisodeSetup::new(&opts, &a.world, m, a.index, a.seed, &store)?;
            Ok((m, s))
        })
        .collect()
}

fn episode(s: &EpisodeSetup) -> Episode<'_> {
    Episode::new(&s.world, s.method, s.target, s.start, s.seed, &s.cfg)
}

/// `a.cell_px` if one frame of these methods' columns fits the limits.
fn cell_px(a: &ReplayArgs, all: &[(MethodArg, EpisodeSetup)]) -> anyhow::Result<usize> {
    let Some((_, first)) = all.first() else {
        bail!("no method to replay");
    };
    let g = &first.world.grid;
    let (gw, gh) = (g.width() as usize, g.height() as usize);
    Ok(check_cell_px(all.len(), gw, gh, a.cell_px)?)
}

/// Record every method's episode into one MCAP file (topics per method).
fn record_all(all: &[(MethodArg, EpisodeSetup)], rate: Rate, out: &OutFile) -> anyhow::Result<()> {
    let Some((_, first)) = all.first() else {
        bail!("no method to record");
    };
    let mut rec = Recording::new(out.create()?, out.path(), &first.world, rate)?;
    for (m, s) in all {
        rec.run(m.name(), &mut episode(s))?;
    }
    rec.finish()?.commit()?;
    Ok(())
}

/// Stream the replay of `all` into `out`; returns the frames, their size
/// and each method's last step.
fn write_replay(
    a: &ReplayArgs,
    all: &[(MethodArg, EpisodeSetup)],
    format: FormatArg,
    px: usize,
    out: &OutFile,
) -> anyhow::Result<(usize, (usize, usize), Vec<usize>)> {
    let every = a.every as usize;
    // The APNG's frame count, counted on copies of the episodes.
    let count = match format {
        FormatArg::Apng => all
            .iter()
            .map(|(_, s)| count_shots(&mut episode(s), every))
            .max()
            .unwrap_or(0),
        FormatArg::Gif => 0,
    };
    let mut columns = all
        .iter()
        .map(|(m, s)| Column::new(episode(s), m.name(), every, px))
        .collect::<Result<Vec<_>, _>>()?;
    let dims = frame_dims(&columns)?;
    let path = out.path();
    // Dropped on an error: the temporary file goes, the old file stays.
    let mut file = out.create()?;
    let frames = match format {
        FormatArg::Gif => {
            let mut sink = GifSink::new(&mut file, path, dims.0, dims.1, a.delay_ms)?;
            let n = stream(&mut columns, &mut sink)?;
            sink.finish()?;
            n
        }
        FormatArg::Apng => {
            let frames = u32::try_from(count)?;
            let mut sink = ApngSink::new(&mut file, path, dims, frames, a.delay_ms)?;
            let n = stream(&mut columns, &mut sink)?;
            sink.finish()?;
            n
        }
    };
    file.commit()?;
    let steps = columns.iter().map(|c| c.shot().step).collect();
    Ok((frames, dims, steps))
}

pub fn run(a: ReplayArgs) -> anyhow::Result<()> {
    // Claim the outputs before any work (refused: existing without --force,
    // --record the same file as --out, not writable).
    let mut outputs = a.force.outputs();
    let out = outputs.file("--out", &a.out, RECORD_NEED)?;
    let record = match &a.record {
        Some(r) => Some(outputs.file("--record", r, RECORD_NEED)?),
        None => None,
    };
    if a.cell_px < MIN_CELL_PX as u64 {
        bail!("--cell-px {}: at least {MIN_CELL_PX}", a.cell_px);
    }
    // The captions need the font: say so before the episodes run.
    crate::viz::text::ensure_font()?;
    let format = a
        .format
        .unwrap_or_else(|| match a.out.extension().and_then(|e| e.to_str()) {
            Some("png") | Some("apng") => FormatArg::Apng,
            _ => FormatArg::Gif,
        });
    let all = setups(&a)?;
    let px = cell_px(&a, &all)?;
    let (frames, (w, h), steps) = write_replay(&a, &all, format, px, &out)?;
    if let Some(r) = &record {
        record_all(&all, a.rate.rate(), r)?;
        println!("wrote {}", r.path().display());
    }
    let steps: Vec<String> = steps.iter().map(usize::to_string).collect();
    println!(
        "wrote {} ({frames} frames of {w} x {h} px; steps per method: {})",
        a.out.display(),
        steps.join(", ")
    );
    Ok(())
}
