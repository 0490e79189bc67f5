//! Which cells a pass of the level build visits: a rectangle of the grid
//! walked a bit-set word at a time ([`region_cells`]), and the tiles of the
//! farthest-point seeding ([`Tiles`]), which let a seeding pass after the
//! first revisit only the cells near the new seed.

use crate::map::bitset::Bits;

/// A pass's columns `x0..x1` and rows `y0..y1`.
pub(super) type Region = (u16, u16, u16, u16);

/// The cells of `F` (`bits`) in `region` of a `w`-wide grid, at or after
/// cell `from`, in index order, with their column and row (known from the
/// row walked, so no division per cell).
pub(super) fn region_cells(
    bits: Bits<'_>,
    w: usize,
    region: Region,
    from: usize,
) -> RegionCells<'_> {
    let w = w.max(1);
    RegionCells {
        words: bits.0,
        w,
        x0: region.0 as usize,
        x1: region.1 as usize,
        y1: region.3 as usize,
        row: from / w,
        at: from,
    }
}

/// The iterator of [`region_cells`]: a word of the bit set at a time,
/// row by row (a few instructions per cell; the passes of a level build
/// are most of its cost).
pub(super) struct RegionCells<'a> {
    words: &'a [u32],
    w: usize,
    x0: usize,
    x1: usize,
    y1: usize,
    /// The row being walked and the next cell index to look at.
    row: usize,
    at: usize,
}

impl Iterator for RegionCells<'_> {
    type Item = (usize, i32, i32);

    fn next(&mut self) -> Option<Self::Item> {
        while self.row < self.y1 {
            let start = self.row * self.w;
            let end = start + self.x1;
            self.at = self.at.max(start + self.x0);
            while self.at < end {
                let word = self.words.get(self.at / 32).copied().unwrap_or(0) >> (self.at % 32);
                if word == 0 {
                    self.at = (self.at / 32 + 1) * 32;
                    continue;
                }
                let i = self.at + word.trailing_zeros() as usize;
                if i >= end {
                    break;
                }
                self.at = i + 1;
                return Some((i, (i - start) as i32, self.row as i32));
            }
            self.row += 1;
        }
        None
    }
}

/// The grid cut into at most `⌊√M⌋²` equal tiles, for the farthest-point
/// seeding: each tile keeps its farthest cell from the seeds (in the
/// seeding phase's per-tile array, `⌊√M⌋² ≤ M` entries). A new seed at
/// squared distance `D²` from the others can only take cells nearer than
/// `D` to it, so a seeding pass after the first revisits only the tiles
/// meeting that box and rescans the tiles' maxima for the next seed: about
/// `4 |F| / k` cells instead of `|F|` once `k` is large, with the same
/// seeds.
#[derive(Clone, Copy)]
pub(super) struct Tiles {
    /// Tiles per side.
    side: usize,
    /// Tile width and height in cells.
    tw: usize,
    th: usize,
    w: usize,
    h: usize,
}

impl Tiles {
    pub(super) fn new(w: usize, h: usize, m: usize) -> Self {
        let side = m.isqrt().max(1);
        Self {
            side,
            tw: w.div_ceil(side).max(1),
            th: h.div_ceil(side).max(1),
            w,
            h,
        }
    }

    pub(super) fn count(&self) -> usize {
        self.side * self.side
    }

    /// The tile of cell (`c`, `r`).
    pub(super) fn of(&self, c: usize, r: usize) -> usize {
        (r / self.th) * self.side + c / self.tw
    }

    /// The tiles meeting the box of half-side `√d2` (1/16-cell fixed
    /// point, rounded out) around `p`, as a region of whole tiles.
    pub(super) fn around(&self, p: (i32, i32), d2: u32) -> Region {
        let reach = d2.isqrt() as i64 + 1;
        let span = |p: i32, n: usize, t: usize| {
            // Cell `c`'s centre is at 16 c + 8.
            let lo = ((p as i64 - reach - 8).div_euclid(16)).clamp(0, n as i64 - 1) as usize;
            let hi = ((p as i64 + reach - 8).div_euclid(16) + 1).clamp(0, n as i64 - 1) as usize;
            ((lo / t * t) as u16, ((hi / t + 1) * t).min(n) as u16)
        };
        let (x0, x1) = span(p.0, self.w, self.tw);
        let (y0, y1) = span(p.1, self.h, self.th);
        (x0, x1, y0, y1)
    }

    /// Forget the farthest cells (`far`, per tile) of the tiles in `region`.
    pub(super) fn reset(&self, (x0, x1, y0, y1): Region, far: &mut [(u32, u32)]) {
        if x0 >= x1 || y0 >= y1 {
            return;
        }
        let (tx0, tx1) = (x0 as usize / self.tw, (x1 as usize - 1) / self.tw);
        let (ty0, ty1) = (y0 as usize / self.th, (y1 as usize - 1) / self.th);
        for ty in ty0..=ty1 {
            for tx in tx0..=tx1 {
                far[ty * self.side + tx] = FORGOTTEN;
            }
        }
    }
}

/// A tile's farthest cell before the pass has seen any of its cells
/// (`(cell, squared distance)`; distance 0 never wins the next seed).
pub(super) const FORGOTTEN: (u32, u32) = (u32::MAX, 0);
