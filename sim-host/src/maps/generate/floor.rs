//! A finished plan ([`Floor`]) and its cells as the map loader's fine map.

use super::layout::Room;
use crate::maps::objects::ObjectsFile;
use crate::maps::resample::FineMap;
use crate::maps::yaml::{MapMeta, Mode};
use objsearch_core::CellState;
use std::path::PathBuf;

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

/// The plan as the map loader's fine map.
pub(super) fn fine_map(floor: &Floor) -> FineMap {
    fine_map_of(
        floor.width,
        floor.height,
        floor.resolution,
        floor.cells.clone(),
        &format!("{}.pgm", floor.name),
    )
}

/// Cells of a `width × height` plan at `resolution` as the map loader's
/// fine map, its image called `image`.
pub(super) fn fine_map_of(
    width: usize,
    height: usize,
    resolution: f64,
    cells: Vec<CellState>,
    image: &str,
) -> FineMap {
    FineMap {
        meta: meta(resolution, PathBuf::from(image)),
        width,
        height,
        cells,
    }
}

/// The YAML metadata of a plan at `resolution` with image `image`, as
/// `objsearch generate` writes it.
fn meta(resolution: f64, image: PathBuf) -> MapMeta {
    MapMeta {
        image,
        image_line: Some(1),
        resolution,
        origin: [0.0, 0.0, 0.0],
        negate: false,
        occupied_thresh: 0.65,
        free_thresh: 0.196,
        mode: Mode::Trinary,
    }
}
