//! Animated replays of protocol episodes (`objsearch replay`): the render's
//! two panels ([`crate::viz::render::picture`]) at every step, with a caption
//! strip, one column per method of the same start, as an animated GIF or a
//! lossless animated PNG (APNG).
//!
//! A replay is the eval episode itself: the same start pose and seed
//! ([`crate::eval::setup::EpisodeSetup`]), advanced one frame at a time. Shot
//! `k` shows the state after `k` frames (shot 0 the start, before any
//! observation), so an episode of `n` frames (`primitives + 1`: the last
//! frame ends it) has `n + 1` shots; `every` keeps shots `0, every, 2 every,
//! ...` and always the last. Side by side, a shorter episode holds its last
//! shot until the longest ends.

use crate::episode::Episode;
use crate::io::files::FileError;
use crate::viz::render::{picture, Canvas};
use crate::viz::text::{draw_lines, TextError};
use objsearch_core::policy::AnyPolicy;
use objsearch_core::searcher::Step;
use std::path::{Path, PathBuf};

/// Caption lines under each method's panels.
pub const CAPTION_LINES: usize = 3;
/// Caption text height, pixels.
pub const CAPTION_PX: u32 = 13;
/// Gap between methods, pixels.
const GAP: usize = 8;

/// One captured step of one episode.
#[derive(Clone, Debug)]
pub struct Shot {
    /// Frames advanced so far.
    pub step: usize,
    /// The two panels.
    pub image: Canvas,
    /// The caption ([`CAPTION_LINES`] lines).
    pub caption: Vec<String>,
}

/// Why a replay could not be written.
#[derive(Debug, thiserror::Error)]
pub enum AnimationError {
    /// Text could not be drawn.
    #[error(transparent)]
    Text(#[from] TextError),
    /// The file could not be written.
    #[error(transparent)]
    File(#[from] FileError),
    /// The GIF encoder failed.
    #[error("{}: GIF: {reason}", path.display())]
    Gif {
        /// The file.
        path: PathBuf,
        /// The encoder's reason.
        reason: String,
    },
    /// The PNG encoder failed.
    #[error("{}: APNG: {reason}", path.display())]
    Png {
        /// The file.
        path: PathBuf,
        /// The encoder's reason.
        reason: String,
    },
    /// Nothing to write.
    #[error("a replay needs at least one method and one shot")]
    Empty,
    /// A picture wider or taller than the formats allow (65 535 pixels).
    #[error("the replay would be {w} x {h} pixels; use a smaller --cell-px or fewer methods")]
    TooLarge {
        /// Width.
        w: usize,
        /// Height.
        h: usize,
    },
}

/// Run `ep` to its end, keeping every `every`-th shot (and the last), each
/// drawn at `cell_px` pixels per cell and captioned with `method`'s name.
pub fn record(ep: &mut Episode, method: &str, every: usize, cell_px: usize) -> Vec<Shot> {
    let every = every.max(1);
    let mut shots = vec![shot(ep, method, 0, None, cell_px)];
    let mut step = 0usize;
    while !ep.is_done() {
        let Some(answer) = ep.advance() else { break };
        step += 1;
        if step.is_multiple_of(every) || ep.is_done() {
            shots.push(shot(ep, method, step, Some(answer), cell_px));
        }
    }
    shots
}

fn shot(ep: &Episode, method: &str, step: usize, answer: Option<Step>, cell_px: usize) -> Shot {
    Shot {
        step,
        image: picture(ep, cell_px),
        caption: caption(ep, method, step, answer),
    }
}

/// The caption: method, step, primitive and detections; the goal; for BBDPS
/// its three highest Q values at the last decision.
fn caption(ep: &Episode, method: &str, step: usize, answer: Option<Step>) -> Vec<String> {
    let g = ep.brain.searcher.grid();
    let at = |cell: usize| {
        let (c, r) = g.coords(cell);
        format!("({c},{r})")
    };
    let what = match answer {
        None => "start".to_string(),
        Some(Step::Act(p)) => format!("{p:?}"),
        Some(Step::Found { cell, confidence }) => {
            format!("Found {} p={confidence:.2}", at(cell.index()))
        }
        Some(Step::GaveUp) => "GaveUp (horizon)".to_string(),
        Some(Step::Decide) => "deciding".to_string(),
    };
    let goal = match ep.brain.searcher.goal() {
        Some(goal) => format!(
            "goal {} (cluster {})",
            at(goal.cell.index()),
            goal.cluster.0
        ),
        None => "goal -".to_string(),
    };
    let decisions = ep.brain.searcher.counters().decisions;
    let third = match ep.brain.searcher.policy() {
        AnyPolicy::Bbdps(b) => {
            let mut q: Vec<(usize, f32)> = b.q_values().collect();
            q.sort_by(|a, b| b.1.total_cmp(&a.1));
            let top: Vec<String> = q
                .iter()
                .take(3)
                .map(|&(c, v)| format!("{} {v:.3}", at(c)))
                .collect();
            format!(
                "top Q: {}",
                if top.is_empty() {
                    "-".into()
                } else {
                    top.join("  ")
                }
            )
        }
        _ => String::new(),
    };
    vec![
        format!(
            "{method}  step {step}  {what}  detections {}",
            ep.last_frame.len()
        ),
        format!("{goal}  decisions {decisions}"),
        third,
    ]
}

/// Lay the methods' shots side by side, frame by frame: frame `f` shows
/// each method's shot `f` (or its last), with its caption below.
pub fn compose(columns: &[Vec<Shot>]) -> Result<Vec<Canvas>, AnimationError> {
    let frames = columns.iter().map(Vec::len).max().unwrap_or(0);
    if columns.is_empty() || frames == 0 || columns.iter().any(Vec::is_empty) {
        return Err(AnimationError::Empty);
    }
    let strip = CAPTION_LINES * (CAPTION_PX as usize + 2) + 6;
    let widths: Vec<usize> = columns.iter().map(|c| c[0].image.w).collect();
    let w = widths.iter().sum::<usize>() + GAP * (columns.len() - 1);
    let h = columns.iter().map(|c| c[0].image.h).max().unwrap_or(0) + strip;
    if w > u16::MAX as usize || h > u16::MAX as usize {
        return Err(AnimationError::TooLarge { w, h });
    }
    let mut out = Vec::with_capacity(frames);
    for f in 0..frames {
        let mut cv = Canvas::new(w, h);
        let mut x = 0;
        for (col, cw) in columns.iter().zip(&widths) {
            let s = &col[f.min(col.len() - 1)];
            cv.blit(&s.image, x, 0);
            cv.rect(
                x as i64,
                s.image.h as i64,
                *cw as i64,
                strip as i64,
                [245, 245, 245],
            );
            draw_lines(
                &mut cv,
                x as i32 + 4,
                s.image.h as i32 + 4,
                &s.caption,
                CAPTION_PX,
                [20, 20, 20],
            )?;
            x += cw + GAP;
        }
        out.push(cv);
    }
    Ok(out)
}

/// Write `frames` (all the same size) as an animated GIF, `delay_ms` per
/// frame, looping. After the first, a frame stores only the rectangle that
/// changed (kept over the previous one), each with its own 256-colour
/// palette: most of a search's picture is still between steps.
pub fn write_gif(path: &Path, frames: &[Canvas], delay_ms: u32) -> Result<(), AnimationError> {
    let first = frames.first().ok_or(AnimationError::Empty)?;
    let gif_err = |reason: String| AnimationError::Gif {
        path: path.to_path_buf(),
        reason,
    };
    let file = std::fs::File::create(path).map_err(|e| FileError::io(path, e))?;
    let mut enc = gif::Encoder::new(
        std::io::BufWriter::new(file),
        first.w as u16,
        first.h as u16,
        &[],
    )
    .map_err(|e| gif_err(e.to_string()))?;
    enc.set_repeat(gif::Repeat::Infinite)
        .map_err(|e| gif_err(e.to_string()))?;
    let mut prev: Option<&Canvas> = None;
    for cv in frames {
        // The changed rectangle (a 1-pixel one if nothing changed).
        let (x0, y0, x1, y1) = match prev {
            None => (0, 0, cv.w, cv.h),
            Some(p) => changed(p, cv).unwrap_or((0, 0, 1, 1)),
        };
        let mut rgb = Vec::with_capacity((x1 - x0) * (y1 - y0) * 3);
        for y in y0..y1 {
            rgb.extend(cv.px[y * cv.w + x0..y * cv.w + x1].iter().flatten());
        }
        let mut frame = gif::Frame::from_rgb_speed((x1 - x0) as u16, (y1 - y0) as u16, &rgb, 10);
        frame.left = x0 as u16;
        frame.top = y0 as u16;
        frame.dispose = gif::DisposalMethod::Keep;
        frame.delay = (delay_ms / 10).clamp(1, u16::MAX as u32) as u16;
        enc.write_frame(&frame)
            .map_err(|e| gif_err(e.to_string()))?;
        prev = Some(cv);
    }
    Ok(())
}

/// The bounding box `(x0, y0, x1, y1)` (exclusive ends) of the pixels that
/// differ between two pictures of one size, or `None` if none do.
fn changed(a: &Canvas, b: &Canvas) -> Option<(usize, usize, usize, usize)> {
    let (mut x0, mut y0, mut x1, mut y1) = (b.w, b.h, 0, 0);
    for y in 0..b.h {
        for x in 0..b.w {
            if a.px[y * b.w + x] != b.px[y * b.w + x] {
                x0 = x0.min(x);
                y0 = y0.min(y);
                x1 = x1.max(x + 1);
                y1 = y1.max(y + 1);
            }
        }
    }
    (x1 > x0).then_some((x0, y0, x1, y1))
}

/// Write `frames` as a lossless animated PNG (APNG), `delay_ms` per frame.
pub fn write_apng(path: &Path, frames: &[Canvas], delay_ms: u32) -> Result<(), AnimationError> {
    let first = frames.first().ok_or(AnimationError::Empty)?;
    let png_err = |e: png::EncodingError| AnimationError::Png {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    let file = std::fs::File::create(path).map_err(|e| FileError::io(path, e))?;
    let mut enc = png::Encoder::new(
        std::io::BufWriter::new(file),
        first.w as u32,
        first.h as u32,
    );
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_animated(frames.len() as u32, 0).map_err(png_err)?;
    enc.set_frame_delay(delay_ms.min(u16::MAX as u32) as u16, 1000)
        .map_err(png_err)?;
    let mut wr = enc.write_header().map_err(png_err)?;
    for cv in frames {
        wr.write_image_data(&cv.rgb()).map_err(png_err)?;
    }
    wr.finish().map_err(png_err)
}
