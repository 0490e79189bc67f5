//! Furnishing a plan: furniture blobs (mostly against walls), ragged walls
//! and unknown pockets, each kept only if all free cells stay connected.

use super::kinds::RoomKind;
use super::layout::{neighbours4, Plan};
use objsearch_core::util::rng::Rng;
use objsearch_core::CellState;

impl Plan {
    /// Set `cells` to `state` if they are all free, off the doors' fronts,
    /// and the free space stays connected; else leave the plan as it was.
    fn try_fill(&mut self, cells: &[usize], state: CellState) -> bool {
        if cells
            .iter()
            .any(|&i| self.cells[i] != CellState::Free || self.near_door(i, 1))
        {
            return false;
        }
        for &i in cells {
            self.cells[i] = state;
        }
        if self.connected() {
            return true;
        }
        for &i in cells {
            self.cells[i] = CellState::Free;
        }
        false
    }

    /// Furniture, ragged walls and unknown pockets.
    pub(super) fn furnish(&mut self, rng: &mut Rng) {
        let w = self.w;
        for r in 0..self.rooms.len() {
            let room = self.rooms[r];
            let rect = room.rect;
            let area = rect.w() * rect.h();
            let blobs = if room.kind == RoomKind::Corridor {
                area / 60
            } else {
                1 + area / 30
            };
            for _ in 0..blobs {
                let (mut a, mut b) = (1 + rng.below(2) as usize, 2 + rng.below(3) as usize);
                if rng.below(2) == 0 {
                    std::mem::swap(&mut a, &mut b);
                }
                if a + 2 > rect.w() || b + 2 > rect.h() {
                    continue;
                }
                // Against a wall (70%) or free-standing.
                let (x, y) = if rng.unit() < 0.7 {
                    match rng.below(4) {
                        0 => (
                            rect.x0,
                            rect.y0 + rng.below((rect.h() - b + 1) as u32) as usize,
                        ),
                        1 => (
                            rect.x1 + 1 - a,
                            rect.y0 + rng.below((rect.h() - b + 1) as u32) as usize,
                        ),
                        2 => (
                            rect.x0 + rng.below((rect.w() - a + 1) as u32) as usize,
                            rect.y0,
                        ),
                        _ => (
                            rect.x0 + rng.below((rect.w() - a + 1) as u32) as usize,
                            rect.y1 + 1 - b,
                        ),
                    }
                } else {
                    (
                        rect.x0 + 1 + rng.below((rect.w() - a - 1) as u32) as usize,
                        rect.y0 + 1 + rng.below((rect.h() - b - 1) as u32) as usize,
                    )
                };
                let cells: Vec<usize> = (y..y + b)
                    .flat_map(|yy| (x..x + a).map(move |xx| yy * w + xx))
                    .collect();
                if cells.iter().all(|&i| self.label[i] == r)
                    && self.try_fill(&cells, CellState::Occupied)
                {
                    self.furniture.extend(cells);
                }
            }
            // An unknown pocket (never scanned: under a table, behind glass).
            if rng.unit() < 0.25 && rect.w() >= 6 && rect.h() >= 6 {
                let (a, b) = (2 + rng.below(2) as usize, 2 + rng.below(3) as usize);
                let x = rect.x0 + 1 + rng.below((rect.w() - a - 1) as u32) as usize;
                let y = rect.y0 + 1 + rng.below((rect.h() - b - 1) as u32) as usize;
                let cells: Vec<usize> = (y..y + b)
                    .flat_map(|yy| (x..x + a).map(move |xx| yy * w + xx))
                    .collect();
                if cells.iter().all(|&i| self.label[i] == r) {
                    self.try_fill(&cells, CellState::Unknown);
                }
            }
        }
        // Ragged walls: bumps into rooms, holes and thickening outside.
        let walls: Vec<usize> = (0..self.cells.len())
            .filter(|&i| self.cells[i] == CellState::Occupied)
            .collect();
        for i in walls {
            let (x, y) = (i % w, i / w);
            let free: Vec<usize> = neighbours4(w, self.h, x, y)
                .filter(|&j| self.cells[j] == CellState::Free)
                .collect();
            let outside: Vec<usize> = neighbours4(w, self.h, x, y)
                .filter(|&j| self.cells[j] == CellState::Unknown)
                .collect();
            let u = rng.unit();
            if !free.is_empty() && u < 0.03 {
                let j = free[rng.below(free.len() as u32) as usize];
                self.try_fill(&[j], CellState::Occupied);
            } else if !outside.is_empty() && u < 0.10 {
                let j = outside[rng.below(outside.len() as u32) as usize];
                self.cells[j] = CellState::Occupied;
            } else if !outside.is_empty() && !free.is_empty() && u < 0.12 && !self.near_door(i, 2) {
                // A hole to unknown in the outer wall: the free cell behind
                // it now borders unknown, as behind a window in SLAM maps.
                self.cells[i] = CellState::Unknown;
            }
        }
    }
}
