//! ROS `map_server` maps: YAML + PGM or PNG, loaded with `map_server`'s
//! semantics (ROS 1 `map_server/image_loader`, ROS 2 `nav2_map_server`), then
//! resampled to the 0.30 m search grid and cropped to the building. This
//! module is the loader; it composes the parts, each in its own module:
//!
//! - [`super::yaml`]: the YAML subset (fields, defaults, limits);
//! - [`super::image`]: PGM and PNG decoding, told by the first bytes;
//! - [`super::occupancy`]: one pixel's free / occupied / unknown state;
//! - [`super::resample`]: resampling to the search's cell size and cropping;
//! - [`super::objects`]: the `<stem>.objects.json` file beside the YAML;
//! - [`super::placement`]: seeded objects when there is no such file;
//! - [`super::naming`]: the weights name of a map.
//!
//! The YAML may be at most [`MAX_YAML_BYTES`] and the image
//! [`MAX_IMAGE_BYTES`] bytes; only regular files are read. Their items are
//! re-exported here, the paths callers have always used.

pub use super::error::MapError;
pub use super::image::{decode_image, decode_pgm, decode_png, Image, MAX_PIXELS};
pub use super::naming::weights_name;
pub use super::objects::{objects_path, world_with_objects, ObjectSpec, ObjectsFile};
pub use super::occupancy::classify;
pub use super::placement::{MIN_VIEWPOINTS, VIEW_MIN_VISIBILITY, VIEW_RANGE};
pub use super::resample::{resample, FineMap, Resampled, COARSER};
pub use super::yaml::{parse_yaml, MapMeta, Mode, MAX_ORIGIN, MAX_RESOLUTION, MIN_RESOLUTION};

use super::error::{err, reason};
use super::objects::read_objects;
use super::placement::world_with_seeded_objects;
use crate::io::files;
use crate::world::World;
use objsearch_core::map::grid::DEFAULT_RESOLUTION;
use objsearch_core::CellState;
use std::path::Path;

/// Largest map YAML read, in bytes.
pub const MAX_YAML_BYTES: u64 = 1 << 20;
/// Largest map image read, in bytes (a 16-bit PGM of [`MAX_PIXELS`]).
pub const MAX_IMAGE_BYTES: u64 = 2 * MAX_PIXELS as u64 + 4096;

/// Finest `--resolution` accepted for the search grid, metres: below the
/// robot's 0.30 m diameter a cell no longer holds the robot, and the
/// camera's footprint model assumes cells of tens of centimetres.
pub const MIN_GRID_RESOLUTION: f64 = 0.10;
/// Coarsest `--resolution` accepted, metres.
pub const MAX_GRID_RESOLUTION: f64 = 2.0;

/// How a ROS map becomes a world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapOptions {
    /// Seed of the generated objects.
    pub object_seed: u64,
    /// Search-grid resolution, metres (default 0.30, the paper's; used as
    /// the `f32` the grid stores).
    pub resolution: f64,
}

impl Default for MapOptions {
    fn default() -> Self {
        Self {
            object_seed: 0,
            resolution: DEFAULT_RESOLUTION as f64,
        }
    }
}

/// Load a ROS map as a world, with objects placed by a seeded generator: one
/// instance of each of the office's targets (potted plant, laptop, teddy bear,
/// tv; tv is the evaluation target) and eight distractors of untracked
/// classes, on distinct occupied candidate cells (unknown ones if too few).
/// Targets go only on cells with at least [`MIN_VIEWPOINTS`] strong
/// viewpoints: reachable cells within [`VIEW_RANGE`] that see at least
/// [`VIEW_MIN_VISIBILITY`] of the detector's occlusion samples (why: see
/// [`super::placement`]).
pub fn load_world(yaml: &Path, object_seed: u64) -> Result<World, MapError> {
    load_world_with(
        yaml,
        &MapOptions {
            object_seed,
            ..MapOptions::default()
        },
    )
}

/// [`load_world`] with a search-grid resolution of choice. A file
/// `<stem>.objects.json` beside the YAML (as `objsearch generate` writes)
/// gives the objects; without one they are placed by `opts.object_seed`.
pub fn load_world_with(yaml: &Path, opts: &MapOptions) -> Result<World, MapError> {
    let cell = grid_cell(yaml, opts)?;
    let fine = load_fine(yaml)?;
    let objects_path = objects_path(yaml);
    let objects = read_objects(&objects_path)?;
    let resampled = resample(&fine, cell, yaml)?;
    // Named by its path, so that a map in a folder called `office` is never
    // taken for (nor given the weights of) the built-in office.
    let name = yaml.display().to_string();
    match objects {
        Some(file) => world_with_objects(resampled, &file, &objects_path, name, weights_name(yaml)),
        None => {
            world_with_seeded_objects(resampled, opts.object_seed, yaml, name, weights_name(yaml))
        }
    }
}

/// The search grid's cell size for `opts`, checked (the grid holds its
/// resolution as `f32`: resample at exactly that).
fn grid_cell(yaml: &Path, opts: &MapOptions) -> Result<f64, MapError> {
    let cell = opts.resolution as f32 as f64;
    if !(MIN_GRID_RESOLUTION..=MAX_GRID_RESOLUTION).contains(&cell) {
        return Err(err(
            yaml,
            None,
            None,
            format!(
                "--resolution {}: the search grid's cells must be {MIN_GRID_RESOLUTION} to {MAX_GRID_RESOLUTION} m",
                opts.resolution
            ),
        ));
    }
    Ok(cell)
}

/// Load the YAML and its image.
pub fn load_fine(yaml: &Path) -> Result<FineMap, MapError> {
    let text = files::read_text_capped(yaml, MAX_YAML_BYTES).map_err(|e| {
        err(
            yaml,
            None,
            None,
            format!("cannot read: {}", reason(yaml, &e)),
        )
    })?;
    let meta = parse_yaml(yaml, &text)?;
    let bytes = files::read_capped(&meta.image, MAX_IMAGE_BYTES).map_err(|e| {
        err(
            yaml,
            meta.image_line,
            Some("image"),
            format!(
                "cannot read {}: {}",
                crate::io::echo(&meta.image.display().to_string()),
                reason(&meta.image, &e)
            ),
        )
    })?;
    let img = decode_image(&meta.image, &bytes)?;
    let mut cells = vec![CellState::Unknown; img.width * img.height];
    for j in 0..img.height {
        for i in 0..img.width {
            let o = (j * img.width + i) * img.channels;
            let s = classify(&img.data[o..o + img.channels], &meta);
            cells[(img.height - 1 - j) * img.width + i] = s;
        }
    }
    Ok(FineMap {
        meta,
        width: img.width,
        height: img.height,
        cells,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn write_map(dir: &Path, img: &[u8], w: usize, h: usize, yaml_extra: &str) -> PathBuf {
        std::fs::create_dir_all(dir).unwrap();
        let mut pgm = format!("P5\n{w} {h}\n255\n").into_bytes();
        pgm.extend_from_slice(img);
        std::fs::write(dir.join("m.pgm"), pgm).unwrap();
        let y = dir.join("m.yaml");
        std::fs::write(
            &y,
            format!("image: m.pgm\nresolution: 0.05\norigin: [-1.0, -2.0, 0.0]\n{yaml_extra}"),
        )
        .unwrap();
        y
    }

    #[test]
    fn missing_image_and_too_large_are_errors() {
        let dir = std::env::temp_dir().join(format!("objsearch-rosmap-big-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let y = dir.join("m.yaml");
        std::fs::write(
            &y,
            "image: nothere.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n",
        )
        .unwrap();
        let e = load_fine(&y).unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (Some(1), Some("image")));
        // 1800 x 1800 px of free space = 90 m square: 302 x 302 cells at
        // 0.30 m, above capacity; it fits at 0.45 m, which the error suggests.
        let y = write_map(&dir, &vec![254u8; 1800 * 1800], 1800, 1800, "");
        let e = load_world(&y, 0).unwrap_err();
        assert!(
            e.message
                .contains("map has 91204 cells (302 x 302 at 0.30 m")
                && e.message
                    .contains("capacity of 65536 cells; try --resolution 0.45"),
            "{e}"
        );
        assert_eq!(e.field.as_deref(), Some("image"));
        let coarse = MapOptions {
            resolution: 0.45,
            ..MapOptions::default()
        };
        let w = load_world_with(&y, &coarse).unwrap();
        // 90 m / 0.45 m (as f32, 0.44999998) rounds up to 201, plus margins.
        assert_eq!((w.grid.width(), w.grid.height()), (203, 203));
        assert!((w.grid.resolution() - 0.45).abs() < 1e-6);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn png_loads_like_pgm() {
        let dir = std::env::temp_dir().join(format!("objsearch-rosmap-png-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (w, h) = (40usize, 30usize);
        let mut img = vec![254u8; w * h];
        for j in 0..h {
            for i in 0..w {
                if i == 0 || j == 0 || i == w - 1 || j == h - 1 {
                    img[j * w + i] = 0;
                }
            }
        }
        let f = std::fs::File::create(dir.join("m.png")).unwrap();
        let mut enc = png::Encoder::new(f, w as u32, h as u32);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::Eight);
        enc.write_header().unwrap().write_image_data(&img).unwrap();
        std::fs::write(
            dir.join("m.yaml"),
            "image: m.png\nresolution: 0.05\norigin: [0, 0, 0]\nmode: trinary\n",
        )
        .unwrap();
        let fine = load_fine(&dir.join("m.yaml")).unwrap();
        assert_eq!((fine.width, fine.height), (w, h));
        assert_eq!(fine.cells[0], CellState::Occupied);
        assert_eq!(fine.cells[w + 1], CellState::Free);
        std::fs::remove_dir_all(&dir).ok();
    }
}
