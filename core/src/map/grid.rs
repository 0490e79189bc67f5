//! The occupancy grid `M` (Sec. III, IV-A) and the sets derived from it.
//!
//! Cells are indexed row-major, `index = row * width + col`, with column `col`
//! along world `x` and row `row` along world `y` (ROS `map_server` convention:
//! row 0 is at the map origin). Occupancy is two bit sets (occupied, unknown);
//! a cell in neither is free.
//!
//! Derived sets, recomputed by [`Grid::derive`]:
//! - **reachable** `F`: the 4-connected component of free cells containing the
//!   start cell (or the largest component). 4-connectivity matches the planner,
//!   which allows a diagonal step only when both orthogonal neighbours are free,
//!   so every cell of `F` can be reached and no other free cell can.
//! - **candidates**: occupied or unknown cells 8-adjacent to a cell of `F`.
//!   The paper puts objects in non-navigable cells (Sec. III); only those that
//!   touch reachable space can ever be seen, so only they carry a belief.

use crate::map::bitset::{BitSet, Bits};
use crate::util::crc::Crc32;
use crate::words_for;

/// Largest grid capacity: cells are indexed by `u16` (0 to 65 535).
pub const MAX_CELLS: usize = 1 << 16;

/// A cell index into the grid (`row * width + col`), as stored in compact
/// per-cell tables.
pub type Cell = u16;

/// A grid cell, by index (`row * width + col`), where a cell is named in the
/// searcher's and the policies' results (a goal, a found object). A newtype so
/// that a cell cannot be confused with a cluster ([`crate::map::cluster::ClusterId`]).
/// It serialises as its `u16`.
#[derive(
    Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Debug, serde::Serialize, serde::Deserialize,
)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct CellId(pub u16);

impl CellId {
    /// The index as `usize`.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// Occupancy of one cell.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum CellState {
    /// Navigable.
    Free,
    /// An obstacle: wall or furniture. Objects live here.
    Occupied,
    /// Never observed by the mapper. Treated like an obstacle.
    Unknown,
}

/// Why a grid could not be built or queried.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum GridError {
    /// `width * height` exceeds the compiled cell capacity `N`.
    TooLarge {
        /// Cells asked for.
        cells: u32,
        /// Cells compiled in.
        capacity: u32,
    },
    /// Width or height is zero.
    Empty,
    /// Resolution is not a finite positive number.
    BadResolution,
    /// Origin is not finite.
    BadOrigin,
    /// The bit-set word count `W` does not match `N`.
    CapacityMismatch,
    /// Cell coordinates outside the grid.
    OutOfBounds,
    /// The start cell given to [`Grid::derive`] is not free.
    StartNotFree,
    /// There is no free cell at all.
    NoFreeCell,
    /// The queue given to [`Grid::derive_in`] is shorter than the grid.
    QueueTooSmall,
}

impl core::fmt::Display for GridError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            GridError::TooLarge { cells, capacity } => write!(
                f,
                "the map has {cells} cells; the compiled capacity is {capacity}"
            ),
            GridError::Empty => f.write_str("width or height is zero"),
            GridError::BadResolution => f.write_str("resolution is not a finite positive number"),
            GridError::BadOrigin => f.write_str("origin is not finite"),
            GridError::CapacityMismatch => {
                f.write_str("the bit-set word count W is not words_for(N)")
            }
            GridError::OutOfBounds => f.write_str("cell coordinates outside the grid"),
            GridError::StartNotFree => f.write_str("the start cell is not free"),
            GridError::NoFreeCell => f.write_str("the map has no free cell"),
            GridError::QueueTooSmall => {
                f.write_str("the flood-fill queue is shorter than the grid")
            }
        }
    }
}

impl core::error::Error for GridError {}

/// Default grid resolution, metres per cell (Sec. IV-A: 0.30 m).
pub const DEFAULT_RESOLUTION: f32 = 0.30;

/// An occupancy grid with room for `N` cells; `W` must be [`words_for`]`(N)`
/// (or use a preset type such as [`crate::presets::OfficeGrid`]).
///
/// ```
/// use objsearch_core::{words_for, CellState, Grid};
/// let mut g = Grid::<64, { words_for(64) }>::new(8, 6, 0.30, (0.0, 0.0))?;
/// for c in 0..8 {
///     g.set(c, 0, CellState::Occupied)?; // a wall along the bottom
/// }
/// g.derive(None)?; // reachable free cells F and the candidate cells
/// assert_eq!(g.reachable_count(), 8 * 5);
/// assert!(g.is_candidate(g.index(3, 0).unwrap()));
/// // Algorithms take the capacity-free view.
/// assert_eq!(g.view().cell_at(0.45, 0.45), g.index(1, 1));
/// # Ok::<(), objsearch_core::GridError>(())
/// ```
#[derive(Clone, Debug)]
pub struct Grid<const N: usize, const W: usize> {
    width: u16,
    height: u16,
    resolution: f32,
    origin_x: f32,
    origin_y: f32,
    occupied: BitSet<W>,
    unknown: BitSet<W>,
    reachable: BitSet<W>,
    candidate: BitSet<W>,
}

/// 8-neighbourhood offsets, in a fixed order (E, N, W, S, NE, NW, SW, SE).
pub const NEIGHBOURS8: [(i32, i32); 8] = [
    (1, 0),
    (0, 1),
    (-1, 0),
    (0, -1),
    (1, 1),
    (-1, 1),
    (-1, -1),
    (1, -1),
];

impl<const N: usize, const W: usize> Grid<N, W> {
    /// A `width` × `height` grid, every cell free, with the given resolution
    /// (metres per cell) and the world position of the corner of cell (0, 0).
    pub const fn new(
        width: u16,
        height: u16,
        resolution: f32,
        origin: (f32, f32),
    ) -> Result<Self, GridError> {
        if let Err(e) = Self::check(width, height, resolution, origin) {
            return Err(e);
        }
        Ok(Self {
            width,
            height,
            resolution,
            origin_x: origin.0,
            origin_y: origin.1,
            occupied: BitSet::new(),
            unknown: BitSet::new(),
            reachable: BitSet::new(),
            candidate: BitSet::new(),
        })
    }

    /// The checks of [`Grid::new`] and [`Grid::renew`].
    const fn check(
        width: u16,
        height: u16,
        resolution: f32,
        origin: (f32, f32),
    ) -> Result<(), GridError> {
        // Cells are named by `u16` indices: at most 65 536 of them.
        if W != words_for(N) || N > MAX_CELLS {
            return Err(GridError::CapacityMismatch);
        }
        if width == 0 || height == 0 {
            return Err(GridError::Empty);
        }
        let cells = width as u32 * height as u32;
        if cells as usize > N {
            return Err(GridError::TooLarge {
                cells,
                capacity: N as u32,
            });
        }
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(GridError::BadResolution);
        }
        if !(origin.0.is_finite() && origin.1.is_finite()) {
            return Err(GridError::BadOrigin);
        }
        Ok(())
    }

    /// [`Grid::new`] in place: the same checks, then every cell free and
    /// nothing derived. On an error the grid is unchanged. For a board
    /// that cannot afford a second `Grid` on its stack (`Grid::new` and
    /// its `Result` are one temporary each).
    pub fn renew(
        &mut self,
        width: u16,
        height: u16,
        resolution: f32,
        origin: (f32, f32),
    ) -> Result<(), GridError> {
        Self::check(width, height, resolution, origin)?;
        (self.width, self.height, self.resolution) = (width, height, resolution);
        (self.origin_x, self.origin_y) = origin;
        self.occupied.clear();
        self.unknown.clear();
        self.reachable.clear();
        self.candidate.clear();
        Ok(())
    }

    /// The map digest ([`GridRef::digest`]).
    pub fn digest(&self) -> u32 {
        self.view().digest()
    }

    /// A borrowed, capacity-free view for the algorithms that read the grid.
    pub fn view(&self) -> GridRef<'_> {
        GridRef {
            width: self.width,
            height: self.height,
            resolution: self.resolution,
            origin_x: self.origin_x,
            origin_y: self.origin_y,
            occupied: self.occupied.bits(),
            unknown: self.unknown.bits(),
            reachable: self.reachable.bits(),
            candidate: self.candidate.bits(),
        }
    }

    /// Width in cells.
    pub fn width(&self) -> u16 {
        self.width
    }
    /// Height in cells.
    pub fn height(&self) -> u16 {
        self.height
    }
    /// Number of cells, `width * height`.
    pub fn len(&self) -> usize {
        self.view().len()
    }
    /// Always false: a grid has at least one cell.
    pub fn is_empty(&self) -> bool {
        false
    }
    /// Metres per cell.
    pub fn resolution(&self) -> f32 {
        self.resolution
    }
    /// World position of the outer corner of cell (0, 0).
    pub fn origin(&self) -> (f32, f32) {
        (self.origin_x, self.origin_y)
    }
    /// See [`GridRef::index`].
    pub fn index(&self, col: i32, row: i32) -> Option<usize> {
        self.view().index(col, row)
    }
    /// See [`GridRef::coords`].
    pub fn coords(&self, cell: usize) -> (i32, i32) {
        self.view().coords(cell)
    }
    /// See [`GridRef::cell_at`].
    pub fn cell_at(&self, x: f32, y: f32) -> Option<usize> {
        self.view().cell_at(x, y)
    }
    /// See [`GridRef::center`].
    pub fn center(&self, cell: usize) -> (f32, f32) {
        self.view().center(cell)
    }
    /// See [`GridRef::state`].
    pub fn state(&self, i: usize) -> CellState {
        self.view().state(i)
    }
    /// See [`GridRef::is_free`].
    pub fn is_free(&self, i: usize) -> bool {
        self.view().is_free(i)
    }
    /// See [`GridRef::is_free_at`].
    pub fn is_free_at(&self, col: i32, row: i32) -> bool {
        self.view().is_free_at(col, row)
    }
    /// See [`GridRef::is_reachable`].
    pub fn is_reachable(&self, i: usize) -> bool {
        self.reachable.get(i)
    }
    /// See [`GridRef::is_candidate`].
    pub fn is_candidate(&self, i: usize) -> bool {
        self.candidate.get(i)
    }
    /// The reachable free set `F`.
    pub fn reachable(&self) -> Bits<'_> {
        self.reachable.bits()
    }
    /// The candidate cells.
    pub fn candidates(&self) -> Bits<'_> {
        self.candidate.bits()
    }
    /// `|F|` (see [`GridRef::reachable_count`]).
    pub fn reachable_count(&self) -> usize {
        self.reachable.count()
    }

    /// Set a cell's occupancy. Call [`Grid::derive`] afterwards.
    pub fn set(&mut self, col: i32, row: i32, state: CellState) -> Result<(), GridError> {
        let i = self.index(col, row).ok_or(GridError::OutOfBounds)?;
        self.set_index(i, state);
        Ok(())
    }

    /// Set a cell's occupancy by index; ignored out of range.
    pub fn set_index(&mut self, i: usize, state: CellState) {
        if i >= self.len() {
            return;
        }
        self.occupied.set(i, state == CellState::Occupied);
        self.unknown.set(i, state == CellState::Unknown);
    }

    /// Recompute the reachable set and the candidates.
    ///
    /// `start`: the component of this free cell, or the largest free component
    /// if `None` (ties: the one containing the lowest cell index).
    pub fn derive(&mut self, start: Option<usize>) -> Result<(), GridError> {
        let mut queue = [0u16; N];
        self.derive_in(start, &mut queue)
    }

    /// [`Grid::derive`] with a caller's flood-fill queue (at least one
    /// `u16` per grid cell): on a board, storage that is free at this
    /// moment (the searcher lends the planner's links), where `derive`
    /// would put `2 N` bytes on the stack.
    pub fn derive_in(&mut self, start: Option<usize>, queue: &mut [u16]) -> Result<(), GridError> {
        let len = self.len();
        if queue.len() < len {
            return Err(GridError::QueueTooSmall);
        }
        let seed = match start {
            Some(s) => {
                if !self.is_free(s) {
                    return Err(GridError::StartNotFree);
                }
                s
            }
            None => {
                // `reachable` is rebuilt below: here it marks the cells seen.
                let mut seen = core::mem::take(&mut self.reachable);
                seen.clear();
                let mut best: Option<(usize, usize)> = None;
                for i in 0..len {
                    if self.is_free(i) && !seen.get(i) {
                        let size = self.flood(i, &mut seen, queue);
                        if best.is_none_or(|(_, s)| size > s) {
                            best = Some((i, size));
                        }
                    }
                }
                best.ok_or(GridError::NoFreeCell)?.0
            }
        };
        let mut reach = core::mem::take(&mut self.reachable);
        reach.clear();
        self.flood(seed, &mut reach, queue);
        self.reachable = reach;
        self.candidate.clear();
        for i in self.reachable.iter() {
            let (c, r) = self.coords(i);
            for (dc, dr) in NEIGHBOURS8 {
                if let Some(j) = self.index(c + dc, r + dr) {
                    if !self.is_free(j) {
                        self.candidate.set(j, true);
                    }
                }
            }
        }
        Ok(())
    }

    /// 4-connected flood fill of free cells from `seed` into `mark`; returns
    /// the component size. `queue` needs room for every cell.
    fn flood(&self, seed: usize, mark: &mut BitSet<W>, queue: &mut [u16]) -> usize {
        let (mut head, mut tail) = (0usize, 0usize);
        mark.set(seed, true);
        queue[tail] = seed as u16;
        tail += 1;
        while head < tail {
            let i = queue[head] as usize;
            head += 1;
            let (c, r) = self.coords(i);
            for (dc, dr) in [(1, 0), (0, 1), (-1, 0), (0, -1)] {
                if let Some(j) = self.index(c + dc, r + dr) {
                    if self.is_free(j) && !mark.get(j) && tail < queue.len() {
                        mark.set(j, true);
                        queue[tail] = j as u16;
                        tail += 1;
                    }
                }
            }
        }
        tail
    }
}

/// A borrowed, capacity-free view of a [`Grid`]: what every algorithm that
/// reads the map takes (as smoltcp's sockets take slices), so that only the
/// storage carries the compiled capacity.
#[derive(Clone, Copy, Debug)]
pub struct GridRef<'a> {
    width: u16,
    height: u16,
    resolution: f32,
    origin_x: f32,
    origin_y: f32,
    occupied: Bits<'a>,
    unknown: Bits<'a>,
    reachable: Bits<'a>,
    candidate: Bits<'a>,
}

impl<'a> GridRef<'a> {
    /// Width in cells.
    pub fn width(&self) -> u16 {
        self.width
    }
    /// Height in cells.
    pub fn height(&self) -> u16 {
        self.height
    }
    /// Number of cells, `width * height`.
    pub fn len(&self) -> usize {
        self.width as usize * self.height as usize
    }
    /// Always false: a grid has at least one cell.
    pub fn is_empty(&self) -> bool {
        false
    }
    /// Metres per cell.
    pub fn resolution(&self) -> f32 {
        self.resolution
    }
    /// World position of the outer corner of cell (0, 0).
    pub fn origin(&self) -> (f32, f32) {
        (self.origin_x, self.origin_y)
    }

    /// Cell index of (`col`, `row`), or `None` outside the grid.
    #[inline]
    pub fn index(&self, col: i32, row: i32) -> Option<usize> {
        if col < 0 || row < 0 || col >= self.width as i32 || row >= self.height as i32 {
            None
        } else {
            Some(row as usize * self.width as usize + col as usize)
        }
    }

    /// (`col`, `row`) of a cell index.
    #[inline]
    pub fn coords(&self, cell: usize) -> (i32, i32) {
        let w = self.width as usize;
        ((cell % w) as i32, (cell / w) as i32)
    }

    /// The cell containing world point (`x`, `y`), or `None` off the map or for
    /// a non-finite point.
    pub fn cell_at(&self, x: f32, y: f32) -> Option<usize> {
        if !(x.is_finite() && y.is_finite()) {
            return None;
        }
        let c = libm::floorf((x - self.origin_x) / self.resolution);
        let r = libm::floorf((y - self.origin_y) / self.resolution);
        if !(c >= 0.0 && r >= 0.0 && c < self.width as f32 && r < self.height as f32) {
            return None;
        }
        self.index(c as i32, r as i32)
    }

    /// World position of a cell's centre.
    pub fn center(&self, cell: usize) -> (f32, f32) {
        let (c, r) = self.coords(cell);
        (
            self.origin_x + (c as f32 + 0.5) * self.resolution,
            self.origin_y + (r as f32 + 0.5) * self.resolution,
        )
    }

    /// Occupancy of a cell; `Unknown` out of range.
    #[inline]
    pub fn state(&self, i: usize) -> CellState {
        if i >= self.len() || self.unknown.get(i) {
            CellState::Unknown
        } else if self.occupied.get(i) {
            CellState::Occupied
        } else {
            CellState::Free
        }
    }

    /// The map digest: CRC-32 of the width and height (`u16` LE), the
    /// resolution (`f32` LE bits) and one byte per cell in index order (0
    /// free, 1 occupied, 2 unknown). The origin is left out, so that moving
    /// a map (re-origining it) keeps its digest. A weights file records the
    /// digest of the map it was trained on ([`crate::nn::format::TrainedFor`]),
    /// so that a network is never silently run on another map.
    pub fn digest(&self) -> u32 {
        let mut c = Crc32::new();
        c.update(&self.width.to_le_bytes());
        c.update(&self.height.to_le_bytes());
        c.update(&self.resolution.to_bits().to_le_bytes());
        let mut chunk = [0u8; 64];
        let mut i = 0;
        while i < self.len() {
            let n = (self.len() - i).min(chunk.len());
            for (k, b) in chunk[..n].iter_mut().enumerate() {
                *b = match self.state(i + k) {
                    CellState::Free => 0,
                    CellState::Occupied => 1,
                    CellState::Unknown => 2,
                };
            }
            c.update(&chunk[..n]);
            i += n;
        }
        c.finish()
    }

    /// Whether a cell is free.
    #[inline]
    pub fn is_free(&self, i: usize) -> bool {
        i < self.len() && !self.occupied.get(i) && !self.unknown.get(i)
    }

    /// Whether (`col`, `row`) is inside the grid and free.
    #[inline]
    pub fn is_free_at(&self, col: i32, row: i32) -> bool {
        self.index(col, row).is_some_and(|i| self.is_free(i))
    }

    /// Whether a cell is in the reachable free set `F`.
    #[inline]
    pub fn is_reachable(&self, i: usize) -> bool {
        self.reachable.get(i)
    }

    /// Whether a cell is a candidate (may hold an object).
    #[inline]
    pub fn is_candidate(&self, i: usize) -> bool {
        self.candidate.get(i)
    }

    /// The reachable free set `F`.
    pub fn reachable(&self) -> Bits<'a> {
        self.reachable
    }

    /// The candidate cells.
    pub fn candidates(&self) -> Bits<'a> {
        self.candidate
    }

    /// `|F|`, the number of reachable free cells (`N` in the paper's horizon
    /// `T = 0.75 N`).
    pub fn reachable_count(&self) -> usize {
        self.reachable.count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    type G = Grid<64, 2>;

    fn room() -> G {
        // 8 x 6, wall ring, plus an isolated free pocket at (6,4) behind a wall.
        let mut g = G::new(8, 6, 0.3, (0.0, 0.0)).unwrap();
        for c in 0..8 {
            g.set(c, 0, CellState::Occupied).unwrap();
            g.set(c, 5, CellState::Occupied).unwrap();
        }
        for r in 0..6 {
            g.set(0, r, CellState::Occupied).unwrap();
            g.set(7, r, CellState::Occupied).unwrap();
            g.set(5, r, CellState::Occupied).unwrap();
        }
        g.set(6, 4, CellState::Free).unwrap();
        g.set(6, 1, CellState::Unknown).unwrap();
        g
    }

    #[test]
    fn reachable_and_candidates() {
        let mut g = room();
        g.derive(None).unwrap();
        // Inside: cols 1..=4, rows 1..=4 = 16 cells; pocket col 6 rows 2..=4 = 3 cells.
        assert_eq!(g.reachable_count(), 16);
        assert!(!g.is_reachable(g.index(6, 4).unwrap()));
        // Candidates: the ring around the 4x4 block = 6*6 - 16 = 20.
        assert_eq!(g.candidates().count(), 20);
        assert!(g.is_candidate(g.index(5, 3).unwrap()));
        assert!(!g.is_candidate(g.index(7, 3).unwrap()));
        g.derive(Some(g.index(6, 3).unwrap())).unwrap();
        assert_eq!(g.reachable_count(), 3);
        assert_eq!(g.derive(Some(0)), Err(GridError::StartNotFree));
    }

    #[test]
    fn bad_construction() {
        assert_eq!(
            G::new(9, 8, 0.3, (0.0, 0.0)).unwrap_err(),
            GridError::TooLarge {
                cells: 72,
                capacity: 64
            }
        );
        assert_eq!(G::new(0, 8, 0.3, (0.0, 0.0)).unwrap_err(), GridError::Empty);
        assert_eq!(
            G::new(2, 2, f32::NAN, (0.0, 0.0)).unwrap_err(),
            GridError::BadResolution
        );
        assert_eq!(
            Grid::<64, 3>::new(2, 2, 0.3, (0.0, 0.0)).unwrap_err(),
            GridError::CapacityMismatch
        );
    }

    #[test]
    fn world_cell_roundtrip() {
        let g = G::new(8, 6, 0.3, (-1.0, 2.0)).unwrap();
        let i = g.index(3, 4).unwrap();
        let (x, y) = g.center(i);
        assert_eq!(g.cell_at(x, y), Some(i));
        assert_eq!(g.cell_at(-1.01, 2.1), None);
        assert_eq!(g.cell_at(f32::NAN, 2.1), None);
    }
}
