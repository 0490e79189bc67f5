//! PNG pictures of one step of an episode: two panels side by side.
//!
//! Left: the map (free white, walls dark grey, unknown light grey), free cells
//! tinted by cluster, candidate cells coloured by the target-class posterior
//! (light blue at 0, purple at the prior `1/(K+1)`, then red to yellow at the
//! map's maximum), the trajectory (blue), centroids (admissible: green squares,
//! visited: hollow grey), the current goal (green ring), this frame's
//! detections at their fused cells (yellow rings), the target (magenta
//! outline) and the robot (red, with a heading tick).
//! Right: the normalised entropy `H` of candidate cells (black 0 → white 1).

use crate::episode::Episode;
// Re-exported for the callers that name it here (`eval::plots`).
use crate::io::png::PngError;
use crate::io::png::{encode_png, write_png};
use objsearch_core::perception::observation::locate;
use std::path::Path;

/// Pixels per cell of `objsearch render`.
pub const CELL_PX: usize = 12;

/// Fewest pixels per cell a picture is drawn with (the marks need room).
pub const MIN_CELL_PX: usize = 4;

/// An RGB picture, row-major from the top-left.
#[derive(Clone, Debug, PartialEq)]
pub struct Canvas {
    /// Width, pixels.
    pub w: usize,
    /// Height, pixels.
    pub h: usize,
    /// Pixels.
    pub px: Vec<[u8; 3]>,
}

impl Canvas {
    /// A white picture. Callers bound the size first (a replay frame by
    /// [`crate::viz::animation::check_cell_px`]; a render is at most
    /// `3 · MAX_CELLS · CELL_PX²` pixels); an overflowing size panics here
    /// rather than wrapping to a small buffer.
    pub fn new(w: usize, h: usize) -> Self {
        let n = w
            .checked_mul(h)
            .unwrap_or_else(|| panic!("a canvas of {w} x {h} pixels"));
        Self {
            w,
            h,
            px: vec![[255, 255, 255]; n],
        }
    }
    /// Copy `other` with its top-left corner at (`x0`, `y0`), clipped.
    pub fn blit(&mut self, other: &Canvas, x0: usize, y0: usize) {
        for y in 0..other.h.min(self.h.saturating_sub(y0)) {
            let n = other.w.min(self.w.saturating_sub(x0));
            let (a, b) = ((y0 + y) * self.w + x0, y * other.w);
            self.px[a..a + n].copy_from_slice(&other.px[b..b + n]);
        }
    }
    /// The pixels as RGB bytes.
    pub fn rgb(&self) -> Vec<u8> {
        self.px.iter().flatten().copied().collect()
    }
    fn set(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
            self.px[y as usize * self.w + x as usize] = c;
        }
    }
    /// Fill a rectangle (clipped).
    pub fn rect(&mut self, x0: i64, y0: i64, w: i64, h: i64, c: [u8; 3]) {
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                self.set(x, y, c);
            }
        }
    }
    fn frame(&mut self, x0: i64, y0: i64, w: i64, h: i64, t: i64, c: [u8; 3]) {
        self.rect(x0, y0, w, t, c);
        self.rect(x0, y0 + h - t, w, t, c);
        self.rect(x0, y0, t, h, c);
        self.rect(x0 + w - t, y0, t, h, c);
    }
    fn line(&mut self, a: (f64, f64), b: (f64, f64), c: [u8; 3]) {
        let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()) as usize).max(1);
        for i in 0..=n {
            let t = i as f64 / n as f64;
            let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
            self.rect(x as i64 - 1, y as i64 - 1, 2, 2, c);
        }
    }
    fn ring(&mut self, cx: f64, cy: f64, r: f64, c: [u8; 3]) {
        for k in 0..64 {
            let a = k as f64 / 64.0 * std::f64::consts::TAU;
            self.rect(
                (cx + r * a.cos()) as i64 - 1,
                (cy + r * a.sin()) as i64 - 1,
                2,
                2,
                c,
            );
        }
    }
}

fn heat(t: f32) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0);
    if t < 0.5 {
        let u = t * 2.0;
        [
            (40.0 + 200.0 * u) as u8,
            (40.0 * (1.0 - u)) as u8,
            (140.0 * (1.0 - u)) as u8,
        ]
    } else {
        let u = (t - 0.5) * 2.0;
        [240, (230.0 * u) as u8, 0]
    }
}

/// Diverging colours around the prior: below it (evidence against) from light
/// blue at 0 to purple at the prior; above it red to yellow at the map's max.
fn posterior_colour(p: f32, prior: f32, pmax: f32) -> [u8; 3] {
    if p <= prior {
        let t = (p / prior).clamp(0.0, 1.0);
        let mix = |a: f32, b: f32| (a + (b - a) * t) as u8;
        [mix(175.0, 110.0), mix(210.0, 60.0), mix(255.0, 170.0)]
    } else if pmax > prior {
        let t = 0.5 + 0.5 * ((p - prior) / (pmax - prior)).clamp(0.0, 1.0);
        heat(t)
    } else {
        heat(0.5)
    }
}

fn tint(label: u16) -> [u8; 3] {
    let h = (label as u32).wrapping_mul(2654435761);
    [
        200 + (h & 0x37) as u8,
        200 + ((h >> 8) & 0x37) as u8,
        200 + ((h >> 16) & 0x37) as u8,
    ]
}

/// The episode's current state at [`CELL_PX`] as PNG bytes (`path` is
/// named in errors; the caller writes the file through its claimed output).
pub fn render_png(ep: &Episode, path: &Path) -> Result<Vec<u8>, RenderError> {
    let cv = picture(ep, CELL_PX);
    encode_png(path, cv.w, cv.h, &cv.px)
}

/// The size of [`picture`]'s two panels of a `gw` x `gh` grid at `px`
/// pixels per cell (a cell's gap between them), `None` on overflow.
pub fn picture_size(gw: usize, gh: usize, px: usize) -> Option<(usize, usize)> {
    let w = gw.checked_mul(2)?.checked_add(1)?.checked_mul(px)?;
    Some((w, gh.checked_mul(px)?))
}

/// The episode's current state as the two panels, `cell_px` pixels per cell
/// (at least [`MIN_CELL_PX`]; the marks scale with it). The caller bounds
/// `cell_px` (see [`Canvas::new`]).
pub fn picture(ep: &Episode, cell_px: usize) -> Canvas {
    let px = cell_px.max(MIN_CELL_PX);
    let g = ep.brain.searcher.grid();
    let (gw, gh) = (g.width() as usize, g.height() as usize);
    let (w, h) = picture_size(gw, gh, px)
        .unwrap_or_else(|| panic!("a picture of {gw} x {gh} cells at {px} px"));
    let mut cv = Canvas::new(w, h);
    paint_cells(&mut cv, ep, px);
    paint_marks(&mut cv, ep, px);
    cv
}

/// Top-left pixel of `cell` in the panel starting at `x_off`.
fn cell_box(g: &crate::HostGrid, cell: usize, x_off: usize, px: usize) -> (i64, i64) {
    let (c, r) = g.coords(cell);
    let gh = g.height() as usize;
    (
        (c as usize * px + x_off) as i64,
        ((gh - 1 - r as usize) * px) as i64,
    )
}

/// Both panels' cell colours: map, clusters and posterior on the left,
/// entropy on the right.
fn paint_cells(cv: &mut Canvas, ep: &Episode, px: usize) {
    let g = ep.brain.searcher.grid();
    let panel = g.width() as usize * px;
    let belief = ep.brain.searcher.belief();
    let k = ep.brain.searcher.target_index();
    let prior = 1.0 / (crate::K as f32 + 1.0);
    let pmax = belief
        .iter()
        .map(|(_, b)| b.posterior(k))
        .fold(prior, f32::max);
    let clusters = ep.brain.searcher.clusters();
    for cell in 0..g.len() {
        let (x0, y0) = cell_box(g, cell, 0, px);
        let left = if let Some(b) = belief.at(cell) {
            posterior_colour(b.posterior(k), prior, pmax)
        } else {
            match g.state(cell) {
                objsearch_core::CellState::Free => {
                    let l = clusters.label(cell);
                    if l == objsearch_core::map::cluster::NO_CLUSTER {
                        [255, 255, 255]
                    } else {
                        tint(l)
                    }
                }
                objsearch_core::CellState::Occupied => [60, 60, 60],
                objsearch_core::CellState::Unknown => [160, 160, 160],
            }
        };
        cv.rect(x0, y0, px as i64, px as i64, left);
        let right = match belief.at(cell) {
            Some(b) => {
                let v = (b.entropy() * 255.0) as u8;
                [v, v, v]
            }
            None if g.is_free(cell) => [200, 220, 255],
            None => [90, 60, 60],
        };
        cv.rect(x0 + (panel + px) as i64, y0, px as i64, px as i64, right);
    }
}

/// Centroids, trajectory, goal, detections, target and robot.
fn paint_marks(cv: &mut Canvas, ep: &Episode, px: usize) {
    let g = ep.brain.searcher.grid();
    let gh = g.height() as usize;
    let panel = g.width() as usize * px;
    // Mark sizes in twelfths of a cell (the 12-pixel originals).
    let u = |twelfths: i64| (twelfths * px as i64 / 12).max(1);
    let uf = |twelfths: f64| twelfths * px as f64 / 12.0;
    let to_px = |x: f32, y: f32| -> (f64, f64) {
        let (ox, oy) = g.origin();
        let fx = (x - ox) / g.resolution() * px as f32;
        let fy = (y - oy) / g.resolution() * px as f32;
        (fx as f64, (gh * px) as f64 - fy as f64)
    };
    let clusters = ep.brain.searcher.clusters();
    for m in 0..clusters.len() {
        let Some(c) = clusters.centroid(m) else {
            continue;
        };
        let (x, y) = cell_box(g, c, 0, px);
        if clusters.is_admissible(m) {
            cv.rect(x + u(3), y + u(3), u(6), u(6), [0, 160, 0]);
        } else {
            cv.frame(x + u(3), y + u(3), u(6), u(6), 1, [120, 120, 120]);
        }
    }
    for w in ep.trajectory.windows(2) {
        let (a, b) = (to_px(w[0].x, w[0].y), to_px(w[1].x, w[1].y));
        cv.line(a, b, [30, 80, 230]);
    }
    if let Some(goal) = ep.brain.searcher.goal() {
        let (x, y) = cell_box(g, goal.cell.index(), 0, px);
        cv.ring(x as f64 + uf(6.0), y as f64 + uf(6.0), uf(9.0), [0, 200, 0]);
    }
    let pose = ep.trajectory.last().copied().unwrap_or(ep.pose);
    for d in &ep.last_frame {
        if let Ok(cell) = locate(g.view(), &ep.search.perception, &pose, &d.detection) {
            let (x, y) = cell_box(g, cell, 0, px);
            cv.ring(
                x as f64 + uf(6.0),
                y as f64 + uf(6.0),
                uf(7.0),
                [255, 220, 0],
            );
        }
    }
    if let Some(t) = ep.world.target(ep.search.target) {
        for off in [0, panel + px] {
            let (x, y) = cell_box(g, t.cell, off, px);
            cv.frame(x, y, px as i64, px as i64, u(2), [230, 0, 230]);
        }
    }
    let (rx, ry) = to_px(pose.x, pose.y);
    cv.rect(rx as i64 - u(3), ry as i64 - u(3), u(7), u(7), [220, 0, 0]);
    cv.line(
        (rx, ry),
        (
            rx + uf(10.0) * pose.yaw.cos() as f64,
            ry - uf(10.0) * pose.yaw.sin() as f64,
        ),
        [220, 0, 0],
    );
}

/// Why a picture was not written: the PNG file's error ([`PngError`]).
pub type RenderError = PngError;

/// Write a simple line plot (for training curves): `series` of y values over
/// x = index, each in its colour, scaled to the joint range.
pub fn plot_png(
    path: &Path,
    series: &[(&[f64], [u8; 3])],
    w: usize,
    h: usize,
) -> Result<(), RenderError> {
    let mut cv = Canvas::new(w, h);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut n = 1;
    for (s, _) in series {
        n = n.max(s.len());
        for &v in s.iter() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        hi = lo + 1.0;
    }
    cv.frame(0, 0, w as i64, h as i64, 1, [0, 0, 0]);
    for (s, c) in series {
        let pts: Vec<(f64, f64)> = s
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                (
                    10.0 + i as f64 / n.max(2) as f64 * (w as f64 - 20.0),
                    h as f64 - 10.0 - (v - lo) / (hi - lo) * (h as f64 - 20.0),
                )
            })
            .collect();
        for p in pts.windows(2) {
            cv.line(p[0], p[1], *c);
        }
    }
    write_png(path, w, h, &cv.px)
}
