//! Procedural floor plans (beyond the paper, whose policy is trained per
//! environment): ROS `map_server` maps with their objects, deterministic per
//! seed, for training one network on many maps and testing it on others.
//!
//! A plan, in the order it is built ([`generate`]):
//! 1. **Footprint**: a `W × H` grid (`W`, `H` drawn from
//!    [`GenConfig::min_side`]`..=`[`GenConfig::max_side`], aspect ≤ 2) at
//!    0.30 m, a one-cell unknown margin, sometimes an L-shape (a corner cut
//!    away and left unknown); the outer wall is every inside cell next to
//!    the outside.
//! 2. **Rooms** by recursive splits (binary space partitioning): a rectangle
//!    is split by a one-cell wall across its longer side while it is larger
//!    than a room drawn for it (5–30 m²) and both halves keep
//!    [`MIN_ROOM`] cells; on large plans the first split is a **corridor**
//!    (3–4 cells wide, two walls) instead.
//! 3. **Doors** (2–3 cells, 0.6–0.9 m): a random spanning tree over the rooms
//!    that share a wall (so every room is reachable), plus a door for a
//!    quarter of the other neighbouring pairs (loops, as real floors have).
//! 4. **Furniture**: occupied blobs of 1–2 × 2–4 cells, mostly against walls,
//!    some free-standing; **ragged walls** (one-cell bumps, holes to unknown
//!    and thickening of the outer wall, as SLAM maps have); small **unknown
//!    pockets** inside rooms. Every one of these is kept only if all free
//!    cells stay connected.
//! 5. **Objects**: each room has a kind (bathroom, bedroom, living room,
//!    kitchen, office, meeting room, corridor, storage) drawn by its size, and
//!    each kind a table of COCO class weights ([`class_weights`]). The six
//!    tracked classes get one instance each, in a room drawn by those
//!    weights, on an object site (an occupied cell next to the room's free
//!    space; furniture three times as likely as wall) with at least
//!    [`crate::maps::rosmap::MIN_VIEWPOINTS`] strong viewpoints, like the ROS map
//!    loader's targets; every room gets 1–6 distractors of untracked classes.
//!    The evaluation target is the tv (as on the ROS maps); all six tracked
//!    classes are training targets.
//!
//! Output ([`write`]): `gen-<seed>.yaml` + `.pgm` (free 254, occupied 0,
//! unknown 205, `trinary`), `gen-<seed>.objects.json`
//! ([`crate::maps::rosmap::ObjectsFile`], which the map loader reads beside a
//! YAML) and a `gen-<seed>.png` preview. `--world generated:SEED` builds the
//! same world in memory ([`world`]).

use crate::io::files::{self, FileError};
use crate::io::png::{write_png, PngError};
use crate::maps::rosmap::{
    self, FineMap, MapError, MapMeta, Mode, ObjectSpec, ObjectsFile, MIN_VIEWPOINTS,
    VIEW_MIN_VISIBILITY, VIEW_RANGE,
};
use crate::world::World;
use objsearch_core::perception::classes::{coco_id, COCO_CLASSES};
use objsearch_core::util::rng::Rng;
use objsearch_core::CellState;
use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// Smallest room side, cells (1.2 m at 0.30 m).
pub const MIN_ROOM: usize = 4;
/// Attempts per seed before giving up (a plan is redrawn when its objects
/// do not fit).
pub const ATTEMPTS: u64 = 16;
/// RNG stream of the generator (attempt `a` uses `GEN_STREAM + a`).
const GEN_STREAM: u64 = 0x6e_f100_0000;

/// Generator parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GenConfig {
    /// Smallest side, cells. Default 15.
    pub min_side: usize,
    /// Largest side, cells. Default 128.
    pub max_side: usize,
    /// Cell size, metres. Default 0.30 (the paper's grid).
    pub resolution: f64,
}

impl Default for GenConfig {
    fn default() -> Self {
        Self {
            min_side: 15,
            max_side: 128,
            resolution: 0.30,
        }
    }
}

/// Why a plan could not be made or written.
#[derive(Debug, thiserror::Error)]
pub enum GenError {
    /// The configuration is impossible.
    #[error("generator: {0}")]
    Config(String),
    /// No attempt placed every target.
    #[error("seed {seed}: no plan of {ATTEMPTS} attempts could place every target")]
    Attempts {
        /// The seed.
        seed: u64,
    },
    /// The plan did not load as a map.
    #[error(transparent)]
    Map(#[from] MapError),
    /// Writing failed.
    #[error(transparent)]
    File(#[from] FileError),
    /// The preview could not be written.
    #[error(transparent)]
    Png(#[from] PngError),
}

/// Room kinds; each has its own object frequencies ([`class_weights`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RoomKind {
    /// Toilet, sink.
    Bathroom,
    /// Bed, teddy bear.
    Bedroom,
    /// Couch, tv.
    Living,
    /// Refrigerator, cups.
    Kitchen,
    /// Laptops, keyboards.
    Office,
    /// Tv, chairs, table.
    Meeting,
    /// Long and narrow: plants, little else.
    Corridor,
    /// Books, boxes.
    Storage,
}

/// COCO class weights of a room kind: how likely an object of each class
/// is in such a room (tracked classes and distractors alike).
pub fn class_weights(kind: RoomKind) -> &'static [(&'static str, u32)] {
    match kind {
        RoomKind::Bathroom => &[
            ("toilet", 10),
            ("sink", 6),
            ("bottle", 3),
            ("potted plant", 1),
            ("cup", 1),
        ],
        RoomKind::Bedroom => &[
            ("bed", 8),
            ("teddy bear", 5),
            ("laptop", 3),
            ("tv", 2),
            ("book", 4),
            ("clock", 2),
            ("chair", 2),
            ("potted plant", 1),
            ("backpack", 2),
        ],
        RoomKind::Living => &[
            ("couch", 8),
            ("tv", 6),
            ("potted plant", 4),
            ("remote", 3),
            ("book", 3),
            ("vase", 3),
            ("clock", 2),
            ("chair", 3),
            ("laptop", 1),
            ("teddy bear", 1),
        ],
        RoomKind::Kitchen => &[
            ("refrigerator", 5),
            ("microwave", 4),
            ("oven", 3),
            ("sink", 4),
            ("cup", 5),
            ("bottle", 4),
            ("dining table", 3),
            ("chair", 3),
            ("potted plant", 1),
            ("tv", 1),
        ],
        RoomKind::Office => &[
            ("laptop", 6),
            ("keyboard", 5),
            ("mouse", 4),
            ("chair", 5),
            ("book", 3),
            ("cup", 3),
            ("tv", 2),
            ("potted plant", 2),
            ("cell phone", 2),
            ("clock", 1),
        ],
        RoomKind::Meeting => &[
            ("tv", 5),
            ("chair", 6),
            ("dining table", 3),
            ("laptop", 3),
            ("cup", 3),
            ("potted plant", 2),
            ("bottle", 2),
            ("clock", 1),
        ],
        RoomKind::Corridor => &[
            ("potted plant", 3),
            ("clock", 1),
            ("umbrella", 1),
            ("backpack", 1),
            ("chair", 1),
        ],
        RoomKind::Storage => &[
            ("book", 3),
            ("bottle", 2),
            ("backpack", 2),
            ("umbrella", 2),
            ("teddy bear", 1),
            ("vase", 1),
        ],
    }
}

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
    fn w(&self) -> usize {
        self.x1 + 1 - self.x0
    }
    fn h(&self) -> usize {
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

/// A generated floor plan.
#[derive(Clone, Debug)]
pub struct Floor {
    /// `gen-<seed>`.
    pub name: String,
    /// The seed.
    pub seed: u64,
    /// Width, cells.
    pub width: usize,
    /// Height, cells.
    pub height: usize,
    /// Cell size, metres.
    pub resolution: f64,
    /// Cell states, row-major, row 0 at the bottom (the map frame's y up).
    pub cells: Vec<CellState>,
    /// Rooms.
    pub rooms: Vec<Room>,
    /// Furniture cells (occupied blobs, for the preview).
    pub furniture: Vec<usize>,
    /// Objects in the map frame (origin at the plan's corner).
    pub objects: ObjectsFile,
}

/// The plan of `seed` (deterministic): the first of [`ATTEMPTS`] attempts
/// whose targets all fit.
pub fn generate(seed: u64, cfg: &GenConfig) -> Result<Floor, GenError> {
    if cfg.min_side < 15 || cfg.max_side < cfg.min_side || cfg.max_side > 200 {
        return Err(GenError::Config(format!(
            "sides {}..{} must satisfy 15 <= min <= max <= 200",
            cfg.min_side, cfg.max_side
        )));
    }
    if !(0.05..=1.0).contains(&cfg.resolution) {
        return Err(GenError::Config(format!(
            "resolution {} is not in 0.05..1 m",
            cfg.resolution
        )));
    }
    for attempt in 0..ATTEMPTS {
        let mut rng = Rng::with_stream(seed, GEN_STREAM + attempt);
        let mut plan = Plan::draw(&mut rng, cfg);
        plan.furnish(&mut rng);
        if let Some(objects) = plan.place_objects(&mut rng, cfg)? {
            return Ok(Floor {
                name: format!("gen-{seed}"),
                seed,
                width: plan.w,
                height: plan.h,
                resolution: cfg.resolution,
                cells: plan.cells,
                rooms: plan.rooms,
                furniture: plan.furniture,
                objects,
            });
        }
    }
    Err(GenError::Attempts { seed })
}

/// The world of `generated:<seed>`: the plan of [`generate`], loaded as the
/// written files would be (the same resampling, the same objects).
pub fn world(seed: u64, cfg: &GenConfig) -> Result<World, GenError> {
    let floor = generate(seed, cfg)?;
    floor_world(&floor)
}

/// A floor as a world, named `generated:<seed>` (weights name `gen-<seed>`).
pub fn floor_world(floor: &Floor) -> Result<World, GenError> {
    let fine = fine_map(floor);
    let path = PathBuf::from(format!("generated:{}", floor.seed));
    let resampled = rosmap::resample(&fine, floor.resolution as f32 as f64, &path)?;
    Ok(rosmap::world_with_objects(
        resampled,
        &floor.objects,
        &path,
        path.display().to_string(),
        floor.name.clone(),
    )?)
}

/// The plan as the map loader's fine map.
fn fine_map(floor: &Floor) -> FineMap {
    FineMap {
        meta: meta(floor, PathBuf::from(format!("{}.pgm", floor.name))),
        width: floor.width,
        height: floor.height,
        cells: floor.cells.clone(),
    }
}

fn meta(floor: &Floor, image: PathBuf) -> MapMeta {
    MapMeta {
        image,
        image_line: Some(1),
        resolution: floor.resolution,
        origin: [0.0, 0.0, 0.0],
        negate: false,
        occupied_thresh: 0.65,
        free_thresh: 0.196,
        mode: Mode::Trinary,
    }
}

/// What [`write`] wrote.
#[derive(Clone, Debug)]
pub struct Written {
    /// The YAML.
    pub yaml: PathBuf,
    /// The preview.
    pub png: PathBuf,
}

/// Write `floor` into `dir`: YAML, PGM, objects JSON and a PNG preview.
pub fn write(floor: &Floor, dir: &Path) -> Result<Written, GenError> {
    files::create_dir_all(dir)?;
    let stem = &floor.name;
    let yaml = dir.join(format!("{stem}.yaml"));
    let pgm = dir.join(format!("{stem}.pgm"));
    let mut img = format!(
        "P5\n# objsearch generate, seed {}\n{} {}\n255\n",
        floor.seed, floor.width, floor.height
    )
    .into_bytes();
    for y in (0..floor.height).rev() {
        for x in 0..floor.width {
            img.push(match floor.cells[y * floor.width + x] {
                CellState::Free => 254,
                CellState::Occupied => 0,
                CellState::Unknown => 205,
            });
        }
    }
    files::write(&pgm, img)?;
    let text = format!(
        "image: {stem}.pgm\nresolution: {}\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n",
        floor.resolution
    );
    files::write(&yaml, text)?;
    let objects = rosmap::objects_path(&yaml);
    let json = files::to_json(&objects, &floor.objects)?;
    files::write(&objects, json)?;
    let png = dir.join(format!("{stem}.png"));
    preview(floor, &png)?;
    Ok(Written { yaml, png })
}

/// A preview: free white (tinted by room kind), walls black, furniture
/// brown, unknown grey; targets red, the evaluation target magenta,
/// distractors blue; 6 pixels per cell.
pub fn preview(floor: &Floor, path: &Path) -> Result<(), GenError> {
    const S: usize = 6;
    let (w, h) = (floor.width, floor.height);
    let mut px = vec![[150u8, 150, 150]; w * S * h * S];
    let furniture: HashSet<usize> = floor.furniture.iter().copied().collect();
    let mut colour = vec![[150u8, 150, 150]; w * h];
    for (i, c) in colour.iter_mut().enumerate() {
        *c = match floor.cells[i] {
            CellState::Free => [255, 255, 255],
            CellState::Occupied if furniture.contains(&i) => [150, 100, 50],
            CellState::Occupied => [20, 20, 20],
            CellState::Unknown => [150, 150, 150],
        };
    }
    for room in &floor.rooms {
        let tint = match room.kind {
            RoomKind::Bathroom => [225, 245, 255],
            RoomKind::Bedroom => [255, 240, 245],
            RoomKind::Living => [255, 250, 225],
            RoomKind::Kitchen => [235, 255, 235],
            RoomKind::Office => [240, 240, 255],
            RoomKind::Meeting => [250, 235, 255],
            RoomKind::Corridor => [245, 245, 245],
            RoomKind::Storage => [240, 235, 225],
        };
        for y in room.rect.y0..=room.rect.y1 {
            for x in room.rect.x0..=room.rect.x1 {
                if floor.cells[y * w + x] == CellState::Free {
                    colour[y * w + x] = tint;
                }
            }
        }
    }
    let eval = coco_id(&floor.objects.eval_target);
    for o in &floor.objects.objects {
        let (x, y) = (
            (o.x / floor.resolution) as usize,
            (o.y / floor.resolution) as usize,
        );
        if x < w && y < h {
            let id = coco_id(&o.class);
            colour[y * w + x] = if id == eval {
                [230, 0, 230]
            } else if id.is_some_and(|c| crate::TRACKED.contains(&c)) {
                [230, 30, 30]
            } else {
                [40, 90, 230]
            };
        }
    }
    for y in 0..h {
        for x in 0..w {
            let c = colour[y * w + x];
            let top = h - 1 - y;
            for dy in 0..S {
                for dx in 0..S {
                    px[(top * S + dy) * w * S + x * S + dx] = c;
                }
            }
        }
    }
    write_png(path, w * S, h * S, &px)?;
    Ok(())
}

/// A plan being built.
struct Plan {
    w: usize,
    h: usize,
    cells: Vec<CellState>,
    /// Room label of each free cell (`usize::MAX`: none).
    label: Vec<usize>,
    rooms: Vec<Room>,
    furniture: Vec<usize>,
    doors: Vec<usize>,
}

/// The label of a cell in no room.
const NONE: usize = usize::MAX;

impl Plan {
    /// Footprint, rooms and doors.
    fn draw(rng: &mut Rng, cfg: &GenConfig) -> Plan {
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
            let kind = room_kind(r, rng);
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
    fn connected(&self) -> bool {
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
    fn near_door(&self, i: usize, d: usize) -> bool {
        let (x, y) = (i % self.w, i / self.w);
        self.doors.iter().any(|&j| {
            let (a, b) = (j % self.w, j / self.w);
            x.abs_diff(a) <= d && y.abs_diff(b) <= d
        })
    }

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
    fn furnish(&mut self, rng: &mut Rng) {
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

    /// Objects on the finished plan, checked against the world the map
    /// loader would build; `None` if a target found no site with enough
    /// strong viewpoints.
    fn place_objects(
        &self,
        rng: &mut Rng,
        cfg: &GenConfig,
    ) -> Result<Option<ObjectsFile>, GenError> {
        let floor = Floor {
            name: String::new(),
            seed: 0,
            width: self.w,
            height: self.h,
            resolution: cfg.resolution,
            cells: self.cells.clone(),
            rooms: Vec::new(),
            furniture: Vec::new(),
            objects: ObjectsFile {
                eval_target: String::new(),
                training_targets: Vec::new(),
                objects: Vec::new(),
            },
        };
        let path = PathBuf::from("generated");
        let resampled = rosmap::resample(&fine_map(&floor), cfg.resolution as f32 as f64, &path)?;
        let origin = resampled.origin;
        let shell = World {
            name: String::new(),
            weights_name: String::new(),
            map_origin: origin,
            grid: resampled.grid,
            objects: Vec::new(),
            training_targets: Vec::new(),
            eval_target: 62,
        };
        let res = cfg.resolution;
        // The world grid's cell of plan cell i.
        let grid_cell = |i: usize| {
            let (x, y) = (
                ((i % self.w) as f64 + 0.5) * res - origin[0],
                ((i / self.w) as f64 + 0.5) * res - origin[1],
            );
            shell.grid.cell_at(x as f32, y as f32)
        };
        // Object sites per room: occupied cells 4-next to its free cells,
        // furniture weighted 3, walls 1.
        let furniture: HashSet<usize> = self.furniture.iter().copied().collect();
        let mut sites: Vec<Vec<(usize, u32)>> = vec![Vec::new(); self.rooms.len()];
        for i in 0..self.cells.len() {
            if self.cells[i] != CellState::Occupied {
                continue;
            }
            let (x, y) = (i % self.w, i / self.w);
            let mut rooms: Vec<usize> = neighbours4(self.w, self.h, x, y)
                .map(|j| self.label[j])
                .filter(|&l| l != NONE)
                .collect();
            rooms.sort_unstable();
            rooms.dedup();
            for r in rooms {
                if r < self.rooms.len() && grid_cell(i).is_some_and(|c| shell.grid.is_candidate(c))
                {
                    sites[r].push((i, if furniture.contains(&i) { 3 } else { 1 }));
                }
            }
        }
        let mut used: HashSet<usize> = HashSet::new();
        let mut objects = Vec::new();
        let put = |i: usize, class: &str, rng: &mut Rng, objects: &mut Vec<ObjectSpec>| {
            objects.push(ObjectSpec {
                class: class.to_string(),
                x: mm(((i % self.w) as f64 + 0.5) * res),
                y: mm(((i / self.w) as f64 + 0.5) * res),
                z: (0.4 + 0.8 * rng.unit() as f64) as f32,
            });
        };
        // The tracked classes, one each.
        for &t in crate::TRACKED.iter() {
            let name = COCO_CLASSES[t as usize];
            let weights: Vec<u32> = self
                .rooms
                .iter()
                .enumerate()
                .map(|(r, room)| {
                    if sites[r].is_empty() {
                        0
                    } else {
                        1 + 10
                            * class_weights(room.kind)
                                .iter()
                                .find(|c| c.0 == name)
                                .map_or(0, |c| c.1)
                    }
                })
                .collect();
            let mut placed = false;
            for _ in 0..60 {
                let Some(r) = draw(&weights, rng) else { break };
                let sw: Vec<u32> = sites[r]
                    .iter()
                    .map(|s| if used.contains(&s.0) { 0 } else { s.1 })
                    .collect();
                let Some(k) = draw(&sw, rng) else { continue };
                let i = sites[r][k].0;
                let Some(c) = grid_cell(i) else { continue };
                let views = crate::world::sensor::strong_viewpoints(
                    &shell,
                    c,
                    VIEW_RANGE,
                    VIEW_MIN_VISIBILITY,
                )
                .len();
                if views >= MIN_VIEWPOINTS {
                    used.insert(i);
                    put(i, name, rng, &mut objects);
                    placed = true;
                    break;
                }
            }
            if !placed {
                return Ok(None);
            }
        }
        // Distractors: 1–6 per room, from its kind's untracked classes.
        for (r, room) in self.rooms.iter().enumerate() {
            let table: Vec<(&str, u32)> = class_weights(room.kind)
                .iter()
                .copied()
                .filter(|c| coco_id(c.0).is_some_and(|id| !crate::TRACKED.contains(&id)))
                .collect();
            let area = room.rect.w() * room.rect.h();
            let n = (1 + area / 60).min(6);
            for _ in 0..n {
                let Some(c) = draw(&table.iter().map(|c| c.1).collect::<Vec<_>>(), rng) else {
                    break;
                };
                let sw: Vec<u32> = sites[r]
                    .iter()
                    .map(|s| if used.contains(&s.0) { 0 } else { s.1 })
                    .collect();
                let Some(k) = draw(&sw, rng) else { break };
                let i = sites[r][k].0;
                used.insert(i);
                put(i, table[c].0, rng, &mut objects);
            }
        }
        Ok(Some(ObjectsFile {
            eval_target: "tv".into(),
            training_targets: crate::TRACKED
                .iter()
                .map(|&t| COCO_CLASSES[t as usize].to_string())
                .collect(),
            objects,
        }))
    }
}

/// `v` rounded to millimetres (for a readable objects file).
fn mm(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

/// The first coordinate of `r` along the split axis.
fn r_start(r: Rect, vertical: bool) -> usize {
    if vertical {
        r.x0
    } else {
        r.y0
    }
}

/// A room kind drawn by the room's size and shape.
fn room_kind(r: Rect, rng: &mut Rng) -> RoomKind {
    use RoomKind::*;
    let area = r.w() * r.h();
    let (short, long) = (r.w().min(r.h()), r.w().max(r.h()));
    if short <= 4 && long >= 4 * short {
        return Corridor;
    }
    let table: &[(RoomKind, u32)] = if area <= 80 {
        &[(Bathroom, 4), (Storage, 2), (Office, 2), (Bedroom, 2)]
    } else if area <= 250 {
        &[
            (Bedroom, 3),
            (Office, 3),
            (Kitchen, 2),
            (Meeting, 1),
            (Living, 1),
        ]
    } else {
        &[(Living, 7), (Meeting, 5), (Office, 4), (Kitchen, 4)]
    };
    let k = draw(&table.iter().map(|t| t.1).collect::<Vec<_>>(), rng).unwrap_or(0);
    table[k].0
}

/// An index drawn with probability proportional to `weights` (`None` if
/// they sum to 0).
fn draw(weights: &[u32], rng: &mut Rng) -> Option<usize> {
    let total: u64 = weights.iter().map(|&w| w as u64).sum();
    if total == 0 || total > u32::MAX as u64 {
        return None;
    }
    let mut r = rng.below(total as u32) as u64;
    for (i, &w) in weights.iter().enumerate() {
        if r < w as u64 {
            return Some(i);
        }
        r -= w as u64;
    }
    None
}

fn neighbours4(w: usize, h: usize, x: usize, y: usize) -> impl Iterator<Item = usize> {
    let (x, y) = (x as i64, y as i64);
    [(1, 0), (-1, 0), (0, 1), (0, -1)]
        .into_iter()
        .map(move |(dx, dy)| (x + dx, y + dy))
        .filter(move |&(a, b)| a >= 0 && b >= 0 && (a as usize) < w && (b as usize) < h)
        .map(move |(a, b)| b as usize * w + a as usize)
}

fn neighbours8(w: usize, h: usize, x: usize, y: usize) -> impl Iterator<Item = usize> {
    let (x, y) = (x as i64, y as i64);
    (-1..=1i64)
        .flat_map(|dy| (-1..=1i64).map(move |dx| (dx, dy)))
        .filter(|&d| d != (0, 0))
        .map(move |(dx, dy)| (x + dx, y + dy))
        .filter(move |&(a, b)| a >= 0 && b >= 0 && (a as usize) < w && (b as usize) < h)
        .map(move |(a, b)| b as usize * w + a as usize)
}
