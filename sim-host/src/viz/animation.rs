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
//!
//! Memory does not grow with the episode: the methods' episodes run in
//! lockstep ([`stream`]), each [`Column`] holding only its current shot, and
//! every composed frame goes to the encoder ([`FrameSink`]) at once. One
//! frame is at most [`MAX_FRAME_PX`] pixels ([`check_cell_px`]).

use crate::episode::Episode;
use crate::viz::render::{picture, Canvas, MIN_CELL_PX};
use crate::viz::text::{draw_lines, TextError};
use objsearch_core::policy::AnyPolicy;
use objsearch_core::searcher::Step;
use std::path::PathBuf;

/// Caption lines under each method's panels.
pub const CAPTION_LINES: usize = 3;
/// Caption text height, pixels.
pub const CAPTION_PX: u32 = 13;
/// Gap between methods, pixels.
pub const GAP: usize = 8;
/// Height of the caption strip under the panels, pixels.
pub const STRIP_PX: usize = CAPTION_LINES * (CAPTION_PX as usize + 2) + 6;
/// Most pixels one composed frame may have (16 Mpx: 48 MB of RGB), so that
/// the frame, the encoder's copy of the previous one and the columns' shots
/// stay within a few hundred MB.
pub const MAX_FRAME_PX: u64 = 16_000_000;
/// Widest and tallest frame, pixels (GIF stores sizes in 16 bits).
pub const MAX_SIDE_PX: u64 = u16::MAX as u64;

/// One captured step of one episode.
#[derive(Clone, Debug)]
pub struct Shot {
    /// Frames advanced so far.
    pub step: usize,
    /// The two panels.
    pub image: Canvas,
    /// The caption ([`CAPTION_LINES`] lines).
    pub caption: Vec<String>,
    /// The caption drawn on its strip ([`STRIP_PX`] high, as wide as `image`).
    pub strip: Canvas,
}

/// Why a replay could not be written.
#[derive(Debug, thiserror::Error)]
pub enum AnimationError {
    /// Text could not be drawn.
    #[error(transparent)]
    Text(#[from] TextError),
    /// The file could not be written.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The system's reason.
        error: std::io::Error,
    },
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
    /// A frame over [`MAX_FRAME_PX`] or [`MAX_SIDE_PX`].
    #[error("--cell-px {cell_px}: a frame of {w} x {h} px is over the {limit}; {fits}")]
    TooLarge {
        /// The pixels per cell asked for.
        cell_px: u64,
        /// Width.
        w: u128,
        /// Height.
        h: u128,
        /// Which limit ("16 Mpx limit", ...).
        limit: String,
        /// The largest value that fits, as advice.
        fits: String,
    },
    /// The episodes produced another number of frames than counted before
    /// (an APNG declares its frame count first).
    #[error("the replay has {got} frames, {expected} were counted before (the episodes are not deterministic)")]
    FrameCount {
        /// Counted by [`count_frames`].
        expected: usize,
        /// Streamed.
        got: usize,
    },
}

/// The size (`w`, `h`) of a frame of `methods` columns of a `gw` x `gh`
/// grid at `cell_px` pixels per cell. In `u128`: no product of `u64` pixels
/// and `u16` cells overflows it.
pub fn frame_size(methods: usize, gw: usize, gh: usize, cell_px: u64) -> (u128, u128) {
    let (m, px) = (methods as u128, cell_px as u128);
    let w = m * (2 * gw as u128 + 1) * px + GAP as u128 * m.saturating_sub(1);
    let h = gh as u128 * px + STRIP_PX as u128;
    (w, h)
}

/// Which limit a frame of `w` x `h` pixels is over, if any.
fn over_limit(w: u128, h: u128) -> Option<String> {
    // Saturating: each side can reach about 2^105 (`frame_size`).
    if w.saturating_mul(h) > MAX_FRAME_PX as u128 {
        Some(format!("{} Mpx limit", MAX_FRAME_PX / 1_000_000))
    } else if w > MAX_SIDE_PX as u128 || h > MAX_SIDE_PX as u128 {
        Some(format!("{MAX_SIDE_PX} px a side limit"))
    } else {
        None
    }
}

/// The largest pixels per cell whose frame fits the limits, or `None` if
/// not even [`MIN_CELL_PX`] does.
pub fn max_cell_px(methods: usize, gw: usize, gh: usize) -> Option<u64> {
    let fits = |px: u64| {
        let (w, h) = frame_size(methods, gw, gh, px);
        over_limit(w, h).is_none()
    };
    if !fits(MIN_CELL_PX as u64) {
        return None;
    }
    // The frame grows with px: bisect between a fitting and a failing value.
    let (mut lo, mut hi) = (MIN_CELL_PX as u64, MAX_SIDE_PX + 1);
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if fits(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(lo)
}

/// `cell_px` as a `usize` if a frame of `methods` columns of a `gw` x `gh`
/// grid fits the limits at it; else the error names the largest that fits.
pub fn check_cell_px(
    methods: usize,
    gw: usize,
    gh: usize,
    cell_px: u64,
) -> Result<usize, AnimationError> {
    let (w, h) = frame_size(methods, gw, gh, cell_px);
    let Some(limit) = over_limit(w, h) else {
        // Within MAX_SIDE_PX, so it fits any usize.
        return Ok(cell_px as usize);
    };
    let with = if methods > 1 {
        format!(" with {methods} methods")
    } else {
        String::new()
    };
    let fits = match max_cell_px(methods, gw, gh) {
        Some(k) => format!("at most {k} for this map{with}"),
        None => format!("this map is too large for a replay{with}"),
    };
    Err(AnimationError::TooLarge {
        cell_px,
        w,
        h,
        limit,
        fits,
    })
}

/// One method's episode being replayed: the episode and its current shot.
pub struct Column<'w> {
    ep: Episode<'w>,
    method: String,
    cell_px: usize,
    every: usize,
    shot: Shot,
    ended: bool,
}

impl<'w> Column<'w> {
    /// The column of `ep` (at its start) under `method`'s name, keeping every
    /// `every`-th step, drawn at `cell_px` pixels per cell.
    pub fn new(
        ep: Episode<'w>,
        method: &str,
        every: usize,
        cell_px: usize,
    ) -> Result<Self, AnimationError> {
        let shot = shot(&ep, method, 0, None, cell_px)?;
        Ok(Self {
            ep,
            method: method.to_string(),
            cell_px,
            every: every.max(1),
            shot,
            ended: false,
        })
    }

    /// The current shot.
    pub fn shot(&self) -> &Shot {
        &self.shot
    }

    /// Advance to the next kept shot; `false` (the shot unchanged) once the
    /// episode has ended.
    pub fn advance(&mut self) -> Result<bool, AnimationError> {
        if self.ended {
            return Ok(false);
        }
        match next_kept(&mut self.ep, self.shot.step, self.every) {
            Some((step, answer)) => {
                self.shot = shot(&self.ep, &self.method, step, Some(answer), self.cell_px)?;
                Ok(true)
            }
            None => {
                self.ended = true;
                Ok(false)
            }
        }
    }
}

/// Advance `ep` from step `step` to the next kept one (a multiple of
/// `every`, or the last), returning it and its answer; `None` if it had
/// ended (or stopped) with no step left to keep.
fn next_kept(ep: &mut Episode, mut step: usize, every: usize) -> Option<(usize, Step)> {
    while !ep.is_done() {
        let answer = ep.advance()?;
        step += 1;
        if step.is_multiple_of(every) || ep.is_done() {
            return Some((step, answer));
        }
    }
    None
}

/// The shots `ep` has from its start, keeping every `every`-th step and the
/// last, without drawing any: an APNG declares its frame count before its
/// first frame, and an episode is a function of its set-up, so a replay
/// counts on a copy first.
pub fn count_shots(ep: &mut Episode, every: usize) -> usize {
    let (mut shots, mut step) = (1, 0);
    while let Some((s, _)) = next_kept(ep, step, every.max(1)) {
        shots += 1;
        step = s;
    }
    shots
}

fn shot(
    ep: &Episode,
    method: &str,
    step: usize,
    answer: Option<Step>,
    cell_px: usize,
) -> Result<Shot, AnimationError> {
    let image = picture(ep, cell_px);
    let caption = caption(ep, method, step, answer);
    let mut strip = Canvas::new(image.w, STRIP_PX);
    strip.rect(0, 0, image.w as i64, STRIP_PX as i64, [245, 245, 245]);
    draw_lines(&mut strip, 4, 4, &caption, CAPTION_PX, [20, 20, 20])?;
    Ok(Shot {
        step,
        image,
        caption,
        strip,
    })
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

/// Where composed frames go, one at a time (an encoder, or a test's counter).
pub trait FrameSink {
    /// Take the next frame (every frame has the first one's size).
    fn frame(&mut self, cv: &Canvas) -> Result<(), AnimationError>;
}

/// The size of the frames of `columns`, side by side with their strips.
fn layout(columns: &[Column]) -> Result<(usize, usize), AnimationError> {
    if columns.is_empty() {
        return Err(AnimationError::Empty);
    }
    let images = columns.iter().map(|c| &c.shot.image);
    let w = images.clone().map(|i| i.w).sum::<usize>() + GAP * (columns.len() - 1);
    let h = images.map(|i| i.h).max().unwrap_or(0) + STRIP_PX;
    Ok((w, h))
}

/// Draw each column's current shot into `cv`, side by side, the caption
/// strip under the panels.
fn compose_into(cv: &mut Canvas, columns: &[Column]) {
    cv.px.fill([255, 255, 255]);
    let mut x = 0;
    for c in columns {
        let s = &c.shot;
        cv.blit(&s.image, x, 0);
        cv.blit(&s.strip, x, s.image.h);
        x += s.image.w + GAP;
    }
}

/// Play `columns` in lockstep into `sink`: frame `f` shows each column's
/// shot `f` (or its last, once its episode has ended), until every episode
/// has ended. Holds one frame and each column's current shot, whatever the
/// episodes' length; returns the frames written.
pub fn stream(columns: &mut [Column], sink: &mut dyn FrameSink) -> Result<usize, AnimationError> {
    let (w, h) = layout(columns)?;
    let mut cv = Canvas::new(w, h);
    let mut frames = 0;
    loop {
        compose_into(&mut cv, columns);
        sink.frame(&cv)?;
        frames += 1;
        let mut moved = false;
        for c in columns.iter_mut() {
            moved |= c.advance()?;
        }
        if !moved {
            return Ok(frames);
        }
    }
}

/// The frame size [`stream`] gives `columns`.
pub fn frame_dims(columns: &[Column]) -> Result<(usize, usize), AnimationError> {
    layout(columns)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cell_px_limit_is_the_largest_that_fits() {
        // The 33 x 20 office, one method: 67 px-columns of cells, 20 rows.
        let k = max_cell_px(1, 33, 20).unwrap();
        let (w, h) = frame_size(1, 33, 20, k);
        assert!(w * h <= MAX_FRAME_PX as u128 && w <= MAX_SIDE_PX as u128);
        let (w1, h1) = frame_size(1, 33, 20, k + 1);
        assert!(over_limit(w1, h1).is_some());
        assert_eq!(check_cell_px(1, 33, 20, k).unwrap(), k as usize);
        let e = check_cell_px(1, 33, 20, 1000).unwrap_err().to_string();
        assert_eq!(
            e,
            format!(
                "--cell-px 1000: a frame of 67000 x {} px is over the 16 Mpx limit; at most {k} for this map",
                20_000 + STRIP_PX
            )
        );
        // Two methods halve the room; the message says so.
        let k2 = max_cell_px(2, 33, 20).unwrap();
        assert!(k2 < k);
        let e = check_cell_px(2, 33, 20, k2 + 1).unwrap_err().to_string();
        assert!(
            e.ends_with(&format!("at most {k2} for this map with 2 methods")),
            "{e}"
        );
    }

    #[test]
    fn huge_cell_px_does_not_overflow() {
        let e = check_cell_px(3, 33, 20, u64::MAX).unwrap_err().to_string();
        assert!(
            e.starts_with("--cell-px 18446744073709551615: a frame of "),
            "{e}"
        );
        assert!(
            e.contains("16 Mpx limit; at most 61 for this map with 3 methods"),
            "{e}"
        );
        // A long corridor is within the pixels but not the GIF's sides.
        let e = check_cell_px(1, 9_000, 2, 4).unwrap_err().to_string();
        assert!(
            e.contains("72004 x 59 px is over the 65535 px a side limit"),
            "{e}"
        );
        // A strip of cells too long for any frame, even at the minimum.
        let e = check_cell_px(1, 65_535, 1, 4).unwrap_err().to_string();
        assert!(e.ends_with("this map is too large for a replay"), "{e}");
        assert_eq!(max_cell_px(1, 65_535, 1), None);
    }
}
