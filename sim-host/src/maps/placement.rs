//! Object placement: the one rule by which objects are put on a map, used
//! by the ROS map loader (seeded objects on a map without an objects file,
//! [`world_with_seeded_objects`]) and by the floor-plan generator
//! (`maps::generate`).
//!
//! [`place`] puts objects one at a time, in the order asked. For each it
//! draws sites from a [`Sites`] until one qualifies: an object of a tracked
//! class (a possible target) only on a cell with at least [`MIN_VIEWPOINTS`]
//! strong viewpoints ([`crate::world::sensor::strong_viewpoints`]: reachable
//! cells within [`VIEW_RANGE`] that see at least [`VIEW_MIN_VISIBILITY`] of
//! the detector's occlusion samples), any other object on the first site
//! drawn; then it draws the object's height. (Counting every cell with a
//! line of sight to the centre, as before, let a target sit on the face of
//! a shelf seen only at grazing angles: on aws_small_warehouse the tv had 35
//! such cells but 4 from which it can be declared, and every method found it
//! in at most 26% of episodes.)
//!
//! The two users differ in where the sites come from, and keep their own
//! rules so that every map and seed keeps its objects:
//! - **ROS maps** ([`world_with_seeded_objects`]): occupied candidate cells
//!   (every candidate if fewer than 12) drawn without replacement, a drawn
//!   cell used up whether or not the object went there; the placement fails
//!   when no cell is left.
//! - **Generated plans** (`generate::objects`): a room drawn by its kind's
//!   class weights, then a free site in it, furniture weighted over walls;
//!   a target has 60 tries, a distractor one.
//!
//! They also differ in the arithmetic of the height `0.4 + 0.8·u` (`u`
//! uniform in [0, 1)): `f32` on ROS maps, `f64` rounded once to `f32` for
//! generated plans, which differ in the last bit for about a fifth of the
//! draws; each keeps its own ([`Sites::height`]). The viewpoint range is
//! [`VIEW_RANGE`] capped at the default camera's range (5 m), 3 m for both.

use super::error::{err, MapError};
use super::resample::Resampled;
use crate::world::{Object, World};
use crate::HostGrid;
use objsearch_core::perception::classes::{coco, coco_id};
use objsearch_core::util::rng::Rng;
use objsearch_core::{Camera, CellState};
use std::path::Path;

/// Fewest strong viewpoints ([`crate::world::sensor::strong_viewpoints`]) a
/// generated target's cell must have.
pub const MIN_VIEWPOINTS: usize = 12;
/// Range of a strong viewpoint, metres.
pub const VIEW_RANGE: f32 = 3.0;
/// Visible fraction of the object's samples a strong viewpoint sees.
pub const VIEW_MIN_VISIBILITY: f32 = 0.8;

/// What a [`Sites`] offers for one try.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Draw<S> {
    /// Try an object of COCO class `class` on `site`.
    Try {
        /// The class.
        class: u8,
        /// The site.
        site: S,
    },
    /// Nothing to try this time; the try still counts.
    Again,
    /// Give this object up and go on with the next.
    Skip,
    /// Give the placement up.
    Fail,
}

/// Where a placement's sites come from.
pub trait Sites {
    /// A site, as its user names it.
    type Site: Copy;
    /// One object asked for.
    type Request;
    /// Try number `attempt` (from 0) for `request`.
    fn draw(&mut self, request: &Self::Request, attempt: usize, rng: &mut Rng) -> Draw<Self::Site>;
    /// The grid cell of `site`, for the viewpoint check (`None`: no cell,
    /// so no target goes there).
    fn cell(&self, site: Self::Site) -> Option<usize>;
    /// An object now stands on `site`.
    fn take(&mut self, _site: Self::Site) {}
    /// The height of an object's centre above the floor, metres, from `u`
    /// uniform in [0, 1).
    fn height(&self, u: f32) -> f32;
}

/// A placed object.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placed<S> {
    /// COCO class.
    pub class: u8,
    /// Its site.
    pub site: S,
    /// Height of its centre, metres.
    pub z: f32,
}

/// A placement that failed: the index of the request that found no site.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Unplaced {
    /// Index into the requests.
    pub request: usize,
}

/// Place one object per request on the grid of a map whose corner is at
/// `origin` in the map frame (see the module docs).
pub fn place<S: Sites>(
    grid: &HostGrid,
    origin: [f64; 2],
    requests: &[S::Request],
    sites: &mut S,
    rng: &mut Rng,
) -> Result<Vec<Placed<S::Site>>, Unplaced> {
    // The map without objects, for the viewpoint check.
    let shell = World {
        name: String::new(),
        weights_name: String::new(),
        map_origin: origin,
        grid: grid.clone(),
        objects: Vec::new(),
        training_targets: Vec::new(),
        eval_target: coco::EVAL_TARGET,
    };
    let range = VIEW_RANGE.min(Camera::default().max_range);
    let seen = |cell: usize| {
        crate::world::sensor::strong_viewpoints(&shell, cell, range, VIEW_MIN_VISIBILITY).len()
            >= MIN_VIEWPOINTS
    };
    let mut placed = Vec::new();
    'requests: for (k, request) in requests.iter().enumerate() {
        for attempt in 0.. {
            let (class, site) = match sites.draw(request, attempt, rng) {
                Draw::Try { class, site } => (class, site),
                Draw::Again => continue,
                Draw::Skip => continue 'requests,
                Draw::Fail => return Err(Unplaced { request: k }),
            };
            if crate::TRACKED.contains(&class) && !sites.cell(site).is_some_and(seen) {
                continue;
            }
            sites.take(site);
            let z = sites.height(rng.unit());
            placed.push(Placed { class, site, z });
            continue 'requests;
        }
    }
    Ok(placed)
}

/// The classes of a ROS map's seeded objects, in the order placed: the
/// office's targets (tv is the evaluation target) and eight distractors of
/// untracked classes.
const SEEDED_CLASSES: [&str; 12] = [
    "potted plant",
    "laptop",
    "teddy bear",
    "tv",
    "chair",
    "cup",
    "book",
    "bottle",
    "clock",
    "vase",
    "keyboard",
    "bed",
];

/// RNG stream of the seeded objects.
const SEEDED_STREAM: u64 = objsearch_core::util::streams::OBJECT_PLACEMENT;

/// A ROS map's sites: its cells in an order drawn as it goes (a partial
/// Fisher–Yates shuffle on the seeded RNG), each drawn once.
struct ShuffledCells {
    cells: Vec<usize>,
    /// Cells before this one have been drawn.
    next: usize,
}

impl Sites for ShuffledCells {
    type Site = usize;
    type Request = u8;

    fn draw(&mut self, &class: &u8, _attempt: usize, rng: &mut Rng) -> Draw<usize> {
        let i = self.next;
        if i >= self.cells.len() {
            return Draw::Fail;
        }
        let j = i + rng.below((self.cells.len() - i) as u32) as usize;
        self.cells.swap(i, j);
        self.next += 1;
        Draw::Try {
            class,
            site: self.cells[i],
        }
    }

    fn cell(&self, site: usize) -> Option<usize> {
        Some(site)
    }

    fn height(&self, u: f32) -> f32 {
        0.4 + 0.8 * u
    }
}

/// The world of a resampled map with objects placed by `object_seed`: one
/// instance of each of the office's targets (potted plant, laptop, teddy
/// bear, tv; tv is the evaluation target) and eight distractors of
/// untracked classes, on distinct occupied candidate cells (any candidate
/// cells if fewer than 12 are occupied), targets only where they can be
/// declared from (see the module docs and `rosmap::load_world`).
pub fn world_with_seeded_objects(
    resampled: Resampled,
    object_seed: u64,
    yaml: &Path,
    name: String,
    weights_name: String,
) -> Result<World, MapError> {
    let Resampled { grid, origin } = resampled;
    let mut cells: Vec<usize> = grid
        .candidates()
        .iter()
        .filter(|&c| grid.state(c) == CellState::Occupied)
        .collect();
    if cells.len() < 12 {
        cells = grid.candidates().iter().collect();
    }
    if cells.len() < 12 {
        return Err(err(
            yaml,
            None,
            Some("image"),
            format!("only {} candidate cells; need 12 for objects", cells.len()),
        ));
    }
    let mut classes = Vec::new();
    for name in SEEDED_CLASSES {
        classes.push(
            coco_id(name).ok_or_else(|| err(yaml, None, None, format!("unknown class {name}")))?,
        );
    }
    let mut rng = Rng::with_stream(object_seed, SEEDED_STREAM);
    let mut sites = ShuffledCells { cells, next: 0 };
    let placed = place(&grid, origin, &classes, &mut sites, &mut rng).map_err(|u| {
        err(
            yaml,
            None,
            Some("image"),
            format!("no cell left to place a {}", SEEDED_CLASSES[u.request]),
        )
    })?;
    let objects = placed
        .into_iter()
        .map(|p| Object {
            class: p.class,
            cell: p.site,
            z: p.z,
        })
        .collect();
    Ok(World {
        name,
        weights_name,
        map_origin: origin,
        grid,
        objects,
        training_targets: coco::TRAINING_TARGETS.to_vec(),
        eval_target: coco::EVAL_TARGET,
    })
}
