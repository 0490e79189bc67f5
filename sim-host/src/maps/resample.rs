//! Resampling a map to the search's cell size (0.30 m, the paper's grid, by
//! default), cropped to the building.
//!
//! **Resampling.** Each coarse cell collects the pixels whose centres fall
//! in it. Any occupied pixel makes it occupied (a wall must not vanish).
//! Otherwise it is free if at least half its pixels are free, else unknown
//! (SLAM maps leave scattered unknown pixels inside rooms; a cell that is
//! mostly unobserved is not trusted as floor). A cell with no pixel centre
//! (maps coarser than the cell) takes the pixel under its centre.
//!
//! **Cropping.** The grid is the bounding box of all known (free or occupied)
//! pixels, plus one unknown cell of margin, aligned to the pixel grid.

use super::error::{err, MapError};
use super::yaml::MapMeta;
use crate::{HostGrid, HOST_CELLS};
use objsearch_core::{CellState, Grid};
use std::path::Path;

/// A loaded map at its native resolution: states with row 0 at the bottom.
#[derive(Clone, Debug)]
pub struct FineMap {
    /// Metadata.
    pub meta: MapMeta,
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Pixel states, row-major from the bottom row.
    pub cells: Vec<CellState>,
}

/// A map resampled to the search grid.
#[derive(Clone, Debug)]
pub struct Resampled {
    /// The grid, in map-local metres: its corner is at (0, 0).
    pub grid: HostGrid,
    /// Where the grid's corner is in the map's frame (the YAML's `origin`
    /// frame), metres, kept in `f64` for output.
    pub origin: [f64; 2],
}

/// Grid resolutions suggested when a map is over capacity, metres: the
/// finest one coarser than asked that fits.
pub const COARSER: [f64; 10] = [0.1, 0.15, 0.2, 0.3, 0.45, 0.6, 0.9, 1.2, 1.5, 2.0];

/// The inclusive pixel box of a map's known pixels.
#[derive(Clone, Copy, Debug)]
struct Known {
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
}

/// The box of the known (free or occupied) pixels, if there is one.
fn known_box(fine: &FineMap) -> Option<Known> {
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0usize, 0usize);
    for j in 0..fine.height {
        for i in 0..fine.width {
            if fine.cells[j * fine.width + i] != CellState::Unknown {
                x0 = x0.min(i);
                y0 = y0.min(j);
                x1 = x1.max(i);
                y1 = y1.max(j);
            }
        }
    }
    (x0 != usize::MAX).then_some(Known { x0, y0, x1, y1 })
}

/// The grid's size in cells for a building of `ext_x × ext_y` metres at
/// `cell` metres, plus a margin cell each side; an error naming a coarser
/// resolution that fits when it is over the compiled capacity.
fn grid_size(ext_x: f64, ext_y: f64, cell: f64, yaml: &Path) -> Result<(usize, usize), MapError> {
    let w = (ext_x / cell).ceil() as usize + 2;
    let h = (ext_y / cell).ceil() as usize + 2;
    if w > u16::MAX as usize || h > u16::MAX as usize || w * h > HOST_CELLS {
        let hint = COARSER
            .iter()
            .find(|&&r| {
                // As `load_world_with` will resample: at the f32 value.
                let r = r as f32 as f64;
                let (cw, ch) = ((ext_x / r).ceil() + 2.0, (ext_y / r).ceil() + 2.0);
                r > cell && cw * ch <= HOST_CELLS as f64
            })
            .map(|r| format!("; try --resolution {r}"))
            .unwrap_or_default();
        return Err(err(
            yaml,
            None,
            Some("image"),
            format!(
                "map has {} cells ({w} x {h} at {cell:.2} m: the building is {ext_x:.1} x {ext_y:.1} m), \
                 more than the compiled capacity of {HOST_CELLS} cells{hint}",
                w * h
            ),
        ));
    }
    Ok((w, h))
}

/// The coarse grid being filled: its size, cell and corner in the map frame.
struct Coarse {
    w: usize,
    h: usize,
    cell: f64,
    /// World position of the grid's corner.
    corner: [f64; 2],
}

impl Coarse {
    /// Per coarse cell, its known box's pixels whose centres fall in it,
    /// counted as `[occupied, free, unknown]`.
    fn count(&self, fine: &FineMap, known: Known) -> Vec<[u32; 3]> {
        let (res, [gx, gy], cell) = (fine.meta.resolution, self.corner, self.cell);
        let mut counts = vec![[0u32; 3]; self.w * self.h];
        for j in known.y0..=known.y1 {
            for i in known.x0..=known.x1 {
                let x = fine.meta.origin[0] + (i as f64 + 0.5) * res - gx;
                let y = fine.meta.origin[1] + (j as f64 + 0.5) * res - gy;
                let (c, r) = ((x / cell).floor() as usize, (y / cell).floor() as usize);
                if c < self.w && r < self.h {
                    let k = match fine.cells[j * fine.width + i] {
                        CellState::Occupied => 0,
                        CellState::Free => 1,
                        CellState::Unknown => 2,
                    };
                    counts[r * self.w + c][k] += 1;
                }
            }
        }
        counts
    }

    /// The state of coarse cell (`c`, `r`) from its pixel counts (see the
    /// module docs).
    fn state(&self, fine: &FineMap, c: usize, r: usize, [o, f, u]: [u32; 3]) -> CellState {
        let (res, [gx, gy], cell) = (fine.meta.resolution, self.corner, self.cell);
        if o + f + u == 0 {
            // No pixel centre inside: take the pixel under the cell centre.
            let x = gx + (c as f64 + 0.5) * cell - fine.meta.origin[0];
            let y = gy + (r as f64 + 0.5) * cell - fine.meta.origin[1];
            let (i, j) = ((x / res).floor(), (y / res).floor());
            if i >= 0.0 && j >= 0.0 && (i as usize) < fine.width && (j as usize) < fine.height {
                fine.cells[j as usize * fine.width + i as usize]
            } else {
                CellState::Unknown
            }
        } else if o > 0 {
            CellState::Occupied
        } else if 2 * f >= f + u {
            CellState::Free
        } else {
            CellState::Unknown
        }
    }
}

/// Resample to `cell` metres and crop to the known area (see module docs).
///
/// **Re-origin.** The grid works in map-local metres, with its corner at
/// (0, 0), and the map-frame position of that corner is returned beside it:
/// an `f32` holds positions to about 1e-7 of their magnitude, so a map whose
/// origin is far from 0 (UTM-referenced maps have origins near [5e5, 5e6])
/// would round every move to 0.5 m in map coordinates.
pub fn resample(fine: &FineMap, cell: f64, yaml: &Path) -> Result<Resampled, MapError> {
    let res = fine.meta.resolution;
    let known = known_box(fine).ok_or_else(|| {
        err(
            yaml,
            None,
            Some("image"),
            "the map has no known (free or occupied) pixel",
        )
    })?;
    let ext_x = (known.x1 + 1 - known.x0) as f64 * res;
    let ext_y = (known.y1 + 1 - known.y0) as f64 * res;
    let (w, h) = grid_size(ext_x, ext_y, cell, yaml)?;
    // World position of the coarse grid's corner: one cell before the first known pixel.
    let gx = fine.meta.origin[0] + known.x0 as f64 * res - cell;
    let gy = fine.meta.origin[1] + known.y0 as f64 * res - cell;
    let coarse = Coarse {
        w,
        h,
        cell,
        corner: [gx, gy],
    };
    let counts = coarse.count(fine, known);
    let mut grid: HostGrid = Grid::new(w as u16, h as u16, cell as f32, (0.0, 0.0))
        .map_err(|e| err(yaml, None, Some("resolution"), e.to_string()))?;
    for r in 0..h {
        for c in 0..w {
            grid.set_index(r * w + c, coarse.state(fine, c, r, counts[r * w + c]));
        }
    }
    grid.derive(None).map_err(|e| {
        err(
            yaml,
            None,
            Some("image"),
            format!("no navigable space after resampling: {e}"),
        )
    })?;
    Ok(Resampled {
        grid,
        origin: [gx, gy],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::maps::yaml::Mode;
    use std::path::PathBuf;

    #[test]
    fn resample_any_occupied_pixel_wins_and_crops() {
        // 60 x 60 px (3 x 3 m) of unknown, with a 36 x 36 px room: walls 1 px thick.
        let (w, h) = (60, 60);
        let mut cells = vec![CellState::Unknown; w * h];
        for j in 12..48 {
            for i in 12..48 {
                cells[j * w + i] = if i == 12 || i == 47 || j == 12 || j == 47 {
                    CellState::Occupied
                } else {
                    CellState::Free
                };
            }
        }
        let meta = MapMeta {
            image: PathBuf::from("m.pgm"),
            image_line: Some(1),
            resolution: 0.05,
            origin: [-1.0, -2.0, 0.0],
            negate: false,
            occupied_thresh: 0.65,
            free_thresh: 0.196,
            mode: Mode::Trinary,
        };
        let fine = FineMap {
            meta,
            width: w,
            height: h,
            cells,
        };
        let Resampled { grid: g, origin } = resample(&fine, 0.3, Path::new("m.yaml")).unwrap();
        // 36 px = 1.8 m = 6 cells, plus a margin cell each side.
        assert_eq!((g.width(), g.height()), (8, 8));
        // The 1-px wall makes the whole ring of cells occupied; inside is free.
        let free = (0..g.len()).filter(|&i| g.is_free(i)).count();
        assert_eq!(free, 16);
        assert_eq!(g.reachable_count(), 16);
        // The grid works in map-local metres; the map-frame corner is kept.
        assert_eq!(g.origin(), (0.0, 0.0));
        let [ox, oy] = origin;
        assert!(
            (ox - (-1.0 + 12.0 * 0.05 - 0.3)).abs() < 1e-9
                && (oy - (-2.0 + 12.0 * 0.05 - 0.3)).abs() < 1e-9
        );
    }
}
