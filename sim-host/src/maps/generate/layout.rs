//! A plan's layout: the footprint (sometimes an L), rooms by recursive
//! splits (a corridor first on large plans), and doors along a random
//! spanning tree of the rooms plus some loops (see the `generate` module
//! docs).

use super::config::{GenConfig, MIN_ROOM};
use super::kinds::{room_kind, RoomKind};
use objsearch_core::util::rng::Rng;
use objsearch_core::CellState;
use std::collections::HashSet;

/// An inclusive rectangle of cells.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    /// Left column.
    pub x0: usize,
    /// Bottom row.
    pub y0: usize,
    /// Right column.
    pub x1: usize,
    /// Top row.
    pub y1: usize,
}

impl Rect {
    /// Width, cells.
    pub(super) fn w(&self) -> usize {
        self.x1 + 1 - self.x0
    }
    /// Height, cells.
    pub(super) fn h(&self) -> usize {
        self.y1 + 1 - self.y0
    }
}

/// A room: its rectangle (its free cells are those of the rectangle that are
/// free and labelled with it) and kind.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Room {
    /// Bounds.
    pub rect: Rect,
    /// Kind.
    pub kind: RoomKind,
}

/// A plan being built.
pub(super) struct Plan {
    /// Width, cells.
    pub(super) w: usize,
    /// Height, cells.
    pub(super) h: usize,
    /// Cell states, row-major, row 0 at the bottom.
    pub(super) cells: Vec<CellState>,
    /// Room label of each free cell (`usize::MAX`: none).
    pub(super) label: Vec<usize>,
    /// Rooms.
    pub(super) rooms: Vec<Room>,
    /// Furniture cells.
    pub(super) furniture: Vec<usize>,
    /// Door cells.
    pub(super) doors: Vec<usize>,
}

/// The label of a cell in no room.
pub(super) const NONE: usize = usize::MAX;

impl Plan {
    /// Footprint, rooms and doors.
    pub(super) fn draw(rng: &mut Rng, cfg: &GenConfig) -> Plan {
        let span = (cfg.max_side - cfg.min_side + 1) as u32;
        let w = cfg.min_side + rng.below(span) as usize;
        let mut h = cfg.min_side + rng.below(span) as usize;
        h = h.clamp((w / 2).max(cfg.min_side), (2 * w).min(cfg.max_side));
        let mut inside = vec![false; w * h];
        for y in 1..h - 1 {
            for x in 1..w - 1 {
                inside[y * w + x] = true;
            }
        }
        // An L-shape: a corner cut away.
        if w >= 30 && h >= 30 && rng.unit() < 0.35 {
            let (cw, ch) = (
                w / 3 + rng.below((w / 6) as u32) as usize,
                h / 3 + rng.below((h / 6) as u32) as usize,
            );
            let (right, top) = (rng.below(2) == 1, rng.below(2) == 1);
            for y in 0..ch {
                for x in 0..cw {
                    let (x, y) = (
                        if right { w - 1 - x } else { x },
                        if top { h - 1 - y } else { y },
                    );
                    inside[y * w + x] = false;
                }
            }
        }
        let mut cells = vec![CellState::Unknown; w * h];
        for y in 0..h {
            for x in 0..w {
                if !inside[y * w + x] {
                    continue;
                }
                let edge = neighbours8(w, h, x, y).any(|j| !inside[j])
                    || x == 0
                    || y == 0
                    || x == w - 1
                    || y == h - 1;
                cells[y * w + x] = if edge {
                    CellState::Occupied
                } else {
                    CellState::Free
                };
            }
        }
        let mut plan = Plan {
            w,
            h,
            cells,
            label: vec![NONE; w * h],
            rooms: Vec::new(),
            furniture: Vec::new(),
            doors: Vec::new(),
        };
        let interior = Rect {
            x0: 2,
            y0: 2,
            x1: w - 3,
            y1: h - 3,
        };
        let corridor = interior.w().max(interior.h()) >= 36 && rng.unit() < 0.7;
        plan.split(interior, corridor, rng);
        // Label the free cells by room, and drop rooms with no free cell.
        let rooms = std::mem::take(&mut plan.rooms);
        for room in rooms {
            let id = plan.rooms.len();
            let mut any = false;
            for y in room.rect.y0..=room.rect.y1 {
                for x in room.rect.x0..=room.rect.x1 {
                    if plan.cells[y * w + x] == CellState::Free {
                        plan.label[y * w + x] = id;
                        any = true;
                    }
                }
            }
            if any {
                plan.rooms.push(room);
            }
        }
        plan.open_doors(rng);
        plan
    }

    /// Split `r` recursively (a corridor first when `corridor`), pushing
    /// leaf rooms.
    fn split(&mut self, r: Rect, corridor: bool, rng: &mut Rng) {
        let vertical = r.w() >= r.h();
        let len = if vertical { r.w() } else { r.h() };
        if corridor {
            let cw = 3 + rng.below(2) as usize;
            if len >= 2 * MIN_ROOM + cw + 2 {
                // Walls at a and a + cw + 1; the corridor between them.
                let a = r_start(r, vertical)
                    + MIN_ROOM
                    + rng.below((len - 2 * MIN_ROOM - cw - 1) as u32) as usize;
                let b = a + cw + 1;
                self.wall(r, vertical, a);
                self.wall(r, vertical, b);
                let (lo, mid, hi) = if vertical {
                    (
                        Rect { x1: a - 1, ..r },
                        Rect {
                            x0: a + 1,
                            x1: b - 1,
                            ..r
                        },
                        Rect { x0: b + 1, ..r },
                    )
                } else {
                    (
                        Rect { y1: a - 1, ..r },
                        Rect {
                            y0: a + 1,
                            y1: b - 1,
                            ..r
                        },
                        Rect { y0: b + 1, ..r },
                    )
                };
                self.rooms.push(Room {
                    rect: mid,
                    kind: RoomKind::Corridor,
                });
                self.split(lo, false, rng);
                self.split(hi, false, rng);
                return;
            }
        }
        let area = r.w() * r.h();
        let room_area = 55 + rng.below(280) as usize;
        if len < 2 * MIN_ROOM + 1 || area <= room_area {
            let kind = room_kind(r.w(), r.h(), rng);
            self.rooms.push(Room { rect: r, kind });
            return;
        }
        let at = r_start(r, vertical) + MIN_ROOM + rng.below((len - 2 * MIN_ROOM) as u32) as usize;
        self.wall(r, vertical, at);
        let (lo, hi) = if vertical {
            (Rect { x1: at - 1, ..r }, Rect { x0: at + 1, ..r })
        } else {
            (Rect { y1: at - 1, ..r }, Rect { y0: at + 1, ..r })
        };
        self.split(lo, false, rng);
        self.split(hi, false, rng);
    }

    /// A one-cell wall across `r` at column (`vertical`) or row `at`, on
    /// free cells only.
    fn wall(&mut self, r: Rect, vertical: bool, at: usize) {
        let cells: Vec<usize> = if vertical {
            (r.y0..=r.y1).map(|y| y * self.w + at).collect()
        } else {
            (r.x0..=r.x1).map(|x| at * self.w + x).collect()
        };
        for i in cells {
            if self.cells[i] == CellState::Free {
                self.cells[i] = CellState::Occupied;
            }
        }
    }

    /// Door sites: wall cells with free cells of two different rooms on
    /// opposite sides, with that pair of rooms (smaller first) and whether
    /// the wall runs vertically.
    fn door_sites(&self) -> Vec<(usize, (usize, usize), bool)> {
        let (w, h) = (self.w, self.h);
        let mut out = Vec::new();
        for y in 1..h - 1 {
            for x in 1..w - 1 {
                let i = y * w + x;
                if self.cells[i] != CellState::Occupied {
                    continue;
                }
                for (a, b, vertical) in [(i - 1, i + 1, true), (i - w, i + w, false)] {
                    let (la, lb) = (self.label[a], self.label[b]);
                    if la != NONE && lb != NONE && la != lb {
                        out.push((i, (la.min(lb), la.max(lb)), vertical));
                    }
                }
            }
        }
        out
    }

    /// A random spanning tree of doors over neighbouring rooms, then a door
    /// for a quarter of the other neighbouring pairs.
    fn open_doors(&mut self, rng: &mut Rng) {
        let mut sites = self.door_sites();
        // Shuffle (Fisher–Yates on the seeded RNG).
        for i in (1..sites.len()).rev() {
            let j = rng.below(i as u32 + 1) as usize;
            sites.swap(i, j);
        }
        let mut parent: Vec<usize> = (0..self.rooms.len()).collect();
        fn find(p: &mut [usize], mut a: usize) -> usize {
            while p[a] != a {
                p[a] = p[p[a]];
                a = p[a];
            }
            a
        }
        let mut doored: HashSet<(usize, usize)> = HashSet::new();
        let mut extra: Vec<(usize, (usize, usize), bool)> = Vec::new();
        for &(cell, pair, vertical) in &sites {
            let (ra, rb) = (find(&mut parent, pair.0), find(&mut parent, pair.1));
            if ra != rb {
                parent[ra] = rb;
                doored.insert(pair);
                self.open(cell, pair, vertical);
            } else if !doored.contains(&pair) {
                extra.push((cell, pair, vertical));
            }
        }
        for (cell, pair, vertical) in extra {
            if !doored.contains(&pair) {
                doored.insert(pair);
                if rng.unit() < 0.25 {
                    self.open(cell, pair, vertical);
                }
            }
        }
    }

    /// Open a door of 2–3 cells at `cell` along its wall, over cells that are
    /// door sites of the same pair.
    fn open(&mut self, cell: usize, pair: (usize, usize), vertical: bool) {
        let w = self.w;
        let step = if vertical { w } else { 1 };
        let is_site = |p: &Plan, i: usize| {
            let (a, b) = if vertical {
                (i - 1, i + 1)
            } else {
                (i - w, i + w)
            };
            p.cells[i] == CellState::Occupied && {
                let (la, lb) = (p.label[a], p.label[b]);
                (la.min(lb), la.max(lb)) == pair
            }
        };
        let mut door = vec![cell];
        for k in [1usize, 2] {
            let next = cell + k * step;
            if door.len() < 3 && next < self.cells.len() && is_site(self, next) {
                door.push(next);
            } else {
                break;
            }
        }
        if door.len() < 2 && cell >= step && is_site(self, cell - step) {
            door.push(cell - step);
        }
        for i in door {
            self.cells[i] = CellState::Free;
            self.label[i] = pair.0;
            self.doors.push(i);
        }
    }

    /// Whether every free cell is 4-connected to every other.
    pub(super) fn connected(&self) -> bool {
        let Some(start) = self.cells.iter().position(|&c| c == CellState::Free) else {
            return false;
        };
        let total = self.cells.iter().filter(|&&c| c == CellState::Free).count();
        let mut seen = vec![false; self.cells.len()];
        let mut stack = vec![start];
        seen[start] = true;
        let mut n = 0;
        while let Some(i) = stack.pop() {
            n += 1;
            let (x, y) = (i % self.w, i / self.w);
            for j in neighbours4(self.w, self.h, x, y) {
                if !seen[j] && self.cells[j] == CellState::Free {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
        n == total
    }

    /// Whether `i` is within `d` cells (Chebyshev) of a door.
    pub(super) fn near_door(&self, i: usize, d: usize) -> bool {
        let (x, y) = (i % self.w, i / self.w);
        self.doors.iter().any(|&j| {
            let (a, b) = (j % self.w, j / self.w);
            x.abs_diff(a) <= d && y.abs_diff(b) <= d
        })
    }
}

/// The first coordinate of `r` along the split axis.
fn r_start(r: Rect, vertical: bool) -> usize {
    if vertical {
        r.x0
    } else {
        r.y0
    }
}

/// The 4-neighbours of (`x`, `y`) on a `w × h` plan.
pub(super) fn neighbours4(w: usize, h: usize, x: usize, y: usize) -> impl Iterator<Item = usize> {
    let (x, y) = (x as i64, y as i64);
    [(1, 0), (-1, 0), (0, 1), (0, -1)]
        .into_iter()
        .map(move |(dx, dy)| (x + dx, y + dy))
        .filter(move |&(a, b)| a >= 0 && b >= 0 && (a as usize) < w && (b as usize) < h)
        .map(move |(a, b)| b as usize * w + a as usize)
}

/// The 8-neighbours of (`x`, `y`) on a `w × h` plan.
fn neighbours8(w: usize, h: usize, x: usize, y: usize) -> impl Iterator<Item = usize> {
    let (x, y) = (x as i64, y as i64);
    (-1..=1i64)
        .flat_map(|dy| (-1..=1i64).map(move |dx| (dx, dy)))
        .filter(|&d| d != (0, 0))
        .map(move |(dx, dy)| (x + dx, y + dy))
        .filter(move |&(a, b)| a >= 0 && b >= 0 && (a as usize) < w && (b as usize) < h)
        .map(move |(a, b)| b as usize * w + a as usize)
}
