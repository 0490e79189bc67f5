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
//!    [`crate::maps::placement::MIN_VIEWPOINTS`] strong viewpoints, like the
//!    ROS map loader's targets (both are placed by
//!    [`crate::maps::placement::place`]); every room gets 1–6 distractors of
//!    untracked classes. The evaluation target is the tv (as on the ROS
//!    maps); all six tracked classes are training targets.
//!
//! Output ([`write()`]): `gen-<seed>.yaml` + `.pgm` (free 254, occupied 0,
//! unknown 205, `trinary`), `gen-<seed>.objects.json`
//! ([`crate::maps::objects::ObjectsFile`], which the map loader reads beside a
//! YAML) and a `gen-<seed>.png` preview. `--world generated:SEED` builds the
//! same world in memory ([`world`]).
//!
//! The parts, one module each: `layout` (footprint, rooms, doors),
//! `furniture` (furniture, ragged walls, unknown pockets), `kinds` (room
//! kinds and their classes), `objects` (step 5), `files` (the files
//! written and the preview).

mod config;
mod files;
mod floor;
mod furniture;
mod kinds;
mod layout;
mod objects;

pub use config::{GenConfig, GenError, ATTEMPTS, MIN_ROOM};
pub use files::{file_names, floor_name, preview, write, Written};
pub use floor::Floor;
pub use kinds::{class_weights, RoomKind};
pub use layout::{Rect, Room};

use crate::maps::objects as objects_file;
use crate::maps::resample;
use crate::world::World;
use floor::fine_map;
use layout::Plan;
use objsearch_core::util::rng::Rng;
use std::path::PathBuf;

/// RNG stream of the generator (attempt `a` uses `GEN_STREAM + a`).
const GEN_STREAM: u64 = objsearch_core::util::streams::FLOOR_PLAN;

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
        if let Some(objects) = objects::place(&plan, &mut rng, cfg)? {
            return Ok(Floor {
                name: files::floor_name(seed),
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
    let resampled = resample::resample(&fine, floor.resolution as f32 as f64, &path)?;
    Ok(objects_file::world_with_objects(
        resampled,
        &floor.objects,
        &path,
        path.display().to_string(),
        floor.name.clone(),
    )?)
}
