//! Seeded object placement on a ROS map that has no objects file.

use super::error::{err, MapError};
use super::resample::Resampled;
use crate::world::{Object, World};
use objsearch_core::perception::classes::coco_id;
use objsearch_core::util::rng::Rng;
use objsearch_core::CellState;
use std::path::Path;

/// Fewest strong viewpoints ([`crate::world::sensor::strong_viewpoints`]) a
/// generated target's cell must have.
pub const MIN_VIEWPOINTS: usize = 12;
/// Range of a strong viewpoint, metres.
pub const VIEW_RANGE: f32 = 3.0;
/// Visible fraction of the object's samples a strong viewpoint sees.
pub const VIEW_MIN_VISIBILITY: f32 = 0.8;

/// The world of a resampled map with objects placed by `object_seed` (see
/// [`crate::maps::rosmap::load_world`]).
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
    let mut rng = Rng::with_stream(object_seed, 0x0b1e);
    let classes = [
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
    let mut objects = Vec::new();
    let shell = World {
        name: String::new(),
        weights_name: String::new(),
        map_origin: origin,
        grid: grid.clone(),
        objects: Vec::new(),
        training_targets: vec![],
        eval_target: 62,
    };
    let camera = objsearch_core::Camera::default();
    let mut i = 0;
    for name in classes.iter() {
        let class =
            coco_id(name).ok_or_else(|| err(yaml, None, None, format!("unknown class {name}")))?;
        let is_target = crate::TRACKED.contains(&class);
        // Draw cells until one qualifies (bounded by the cells left).
        loop {
            if i >= cells.len() {
                return Err(err(
                    yaml,
                    None,
                    Some("image"),
                    format!("no cell left to place a {name}"),
                ));
            }
            let j = i + rng.below((cells.len() - i) as u32) as usize;
            cells.swap(i, j);
            let cell = cells[i];
            i += 1;
            if !is_target
                || crate::world::sensor::strong_viewpoints(
                    &shell,
                    cell,
                    VIEW_RANGE.min(camera.max_range),
                    VIEW_MIN_VISIBILITY,
                )
                .len()
                    >= MIN_VIEWPOINTS
            {
                let z = 0.4 + 0.8 * rng.unit();
                objects.push(Object { class, cell, z });
                break;
            }
        }
    }
    Ok(World {
        name,
        weights_name,
        map_origin: origin,
        grid,
        objects,
        training_targets: vec![58, 63, 77],
        eval_target: 62,
    })
}
