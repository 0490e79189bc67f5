//! A plan's objects: the six tracked classes one each, in a room drawn by
//! its kind's class weights ([`class_weights`]), on an object site with
//! enough strong viewpoints; then 1–6 distractors of untracked classes per
//! room. Placed by the map loader's rule ([`crate::maps::placement::place`])
//! on the world the loader would build from the written files.

use super::config::{GenConfig, GenError};
use super::floor::fine_map_of;
use super::kinds::{class_weights, draw};
use super::layout::{neighbours4, Plan, NONE};
use crate::maps::objects::{ObjectSpec, ObjectsFile};
use crate::maps::placement::{self, Draw, Sites};
use crate::maps::resample;
use crate::HostGrid;
use objsearch_core::perception::classes::{coco_id, COCO_CLASSES};
use objsearch_core::util::rng::Rng;
use objsearch_core::CellState;
use std::collections::HashSet;
use std::path::PathBuf;

/// Tries a target has before the plan is given up.
const TARGET_TRIES: usize = 60;

/// One object asked of a plan.
enum Want {
    /// The tracked class, one instance.
    Target(u8),
    /// A distractor in room `r`, of a class drawn by its kind.
    Distractor(usize),
}

/// A plan's object sites: per room, the occupied cells 4-next to its free
/// cells whose world cell is a candidate, furniture weighted 3, walls 1.
struct RoomSites<'a> {
    plan: &'a Plan,
    grid: &'a HostGrid,
    /// Where the world grid's corner is in the plan's frame, metres.
    origin: [f64; 2],
    /// Cell size, metres.
    res: f64,
    /// Per room, its sites and their weights.
    sites: Vec<Vec<(usize, u32)>>,
    /// Sites with an object.
    used: HashSet<usize>,
    /// Rooms that ran out of distractors (no class or no site left): the
    /// rest of their distractors are skipped without a draw.
    done: Vec<bool>,
}

impl<'a> RoomSites<'a> {
    fn new(plan: &'a Plan, grid: &'a HostGrid, origin: [f64; 2], res: f64) -> Self {
        let mut s = RoomSites {
            plan,
            grid,
            origin,
            res,
            sites: vec![Vec::new(); plan.rooms.len()],
            used: HashSet::new(),
            done: vec![false; plan.rooms.len()],
        };
        let furniture: HashSet<usize> = plan.furniture.iter().copied().collect();
        for i in 0..plan.cells.len() {
            if plan.cells[i] != CellState::Occupied {
                continue;
            }
            let (x, y) = (i % plan.w, i / plan.w);
            let mut rooms: Vec<usize> = neighbours4(plan.w, plan.h, x, y)
                .map(|j| plan.label[j])
                .filter(|&l| l != NONE)
                .collect();
            rooms.sort_unstable();
            rooms.dedup();
            for r in rooms {
                if r < plan.rooms.len() && s.cell(i).is_some_and(|c| grid.is_candidate(c)) {
                    s.sites[r].push((i, if furniture.contains(&i) { 3 } else { 1 }));
                }
            }
        }
        s
    }

    /// A free site of room `r`, drawn by weight.
    fn site(&self, r: usize, rng: &mut Rng) -> Option<usize> {
        let sw: Vec<u32> = self.sites[r]
            .iter()
            .map(|s| if self.used.contains(&s.0) { 0 } else { s.1 })
            .collect();
        draw(&sw, rng).map(|k| self.sites[r][k].0)
    }

    /// A room for the tracked class `class`, drawn by its kind's weight for
    /// it (rooms with no site excluded).
    fn room_for(&self, class: u8, rng: &mut Rng) -> Option<usize> {
        let name = COCO_CLASSES[class as usize];
        let weights: Vec<u32> = self
            .plan
            .rooms
            .iter()
            .enumerate()
            .map(|(r, room)| {
                if self.sites[r].is_empty() {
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
        draw(&weights, rng)
    }

    /// An untracked class for room `r`, drawn by its kind's weights.
    fn distractor_for(&self, r: usize, rng: &mut Rng) -> Option<u8> {
        let table: Vec<(u8, u32)> = class_weights(self.plan.rooms[r].kind)
            .iter()
            .filter_map(|&(name, w)| coco_id(name).map(|id| (id, w)))
            .filter(|c| !crate::TRACKED.contains(&c.0))
            .collect();
        draw(&table.iter().map(|c| c.1).collect::<Vec<_>>(), rng).map(|k| table[k].0)
    }
}

impl Sites for RoomSites<'_> {
    /// A plan cell.
    type Site = usize;
    type Request = Want;

    fn draw(&mut self, want: &Want, attempt: usize, rng: &mut Rng) -> Draw<usize> {
        match *want {
            Want::Target(class) => {
                if attempt >= TARGET_TRIES {
                    return Draw::Fail;
                }
                let Some(r) = self.room_for(class, rng) else {
                    return Draw::Fail;
                };
                match self.site(r, rng) {
                    Some(site) => Draw::Try { class, site },
                    None => Draw::Again,
                }
            }
            Want::Distractor(r) => {
                if self.done[r] {
                    return Draw::Skip;
                }
                let tried = self
                    .distractor_for(r, rng)
                    .and_then(|class| self.site(r, rng).map(|site| (class, site)));
                match tried {
                    Some((class, site)) => Draw::Try { class, site },
                    None => {
                        self.done[r] = true;
                        Draw::Skip
                    }
                }
            }
        }
    }

    /// The world grid's cell of plan cell `i`.
    fn cell(&self, i: usize) -> Option<usize> {
        let (x, y) = (
            ((i % self.plan.w) as f64 + 0.5) * self.res - self.origin[0],
            ((i / self.plan.w) as f64 + 0.5) * self.res - self.origin[1],
        );
        self.grid.cell_at(x as f32, y as f32)
    }

    fn take(&mut self, i: usize) {
        self.used.insert(i);
    }

    /// In `f64`, rounded once to `f32` (as the generator always has).
    fn height(&self, u: f32) -> f32 {
        (0.4 + 0.8 * u as f64) as f32
    }
}

/// Objects on the finished plan, checked against the world the map loader
/// would build; `None` if a target found no site with enough strong
/// viewpoints.
pub(super) fn place(
    plan: &Plan,
    rng: &mut Rng,
    cfg: &GenConfig,
) -> Result<Option<ObjectsFile>, GenError> {
    let fine = fine_map_of(plan.w, plan.h, cfg.resolution, plan.cells.clone(), ".pgm");
    let path = PathBuf::from("generated");
    let resampled = resample::resample(&fine, cfg.resolution as f32 as f64, &path)?;
    let (grid, origin) = (&resampled.grid, resampled.origin);
    let mut wants: Vec<Want> = crate::TRACKED.iter().map(|&t| Want::Target(t)).collect();
    for (r, room) in plan.rooms.iter().enumerate() {
        let area = room.rect.w() * room.rect.h();
        let n = (1 + area / 60).min(6);
        wants.extend((0..n).map(|_| Want::Distractor(r)));
    }
    let mut sites = RoomSites::new(plan, grid, origin, cfg.resolution);
    let Ok(placed) = placement::place(grid, origin, &wants, &mut sites, rng) else {
        return Ok(None);
    };
    let res = cfg.resolution;
    let objects = placed
        .into_iter()
        .map(|p| ObjectSpec {
            class: COCO_CLASSES[p.class as usize].to_string(),
            x: mm(((p.site % plan.w) as f64 + 0.5) * res),
            y: mm(((p.site / plan.w) as f64 + 0.5) * res),
            z: p.z,
        })
        .collect();
    Ok(Some(ObjectsFile {
        eval_target: "tv".into(),
        training_targets: crate::TRACKED
            .iter()
            .map(|&t| COCO_CLASSES[t as usize].to_string())
            .collect(),
        objects,
    }))
}

/// `v` rounded to millimetres (for a readable objects file).
fn mm(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}
