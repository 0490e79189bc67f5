//! A plan's files: the `map_server` YAML and PGM, the objects file and a
//! PNG preview.

use super::config::GenError;
use super::floor::Floor;
use super::kinds::RoomKind;
use crate::io::files;
use crate::io::png::write_png;
use crate::maps::objects::objects_path;
use objsearch_core::perception::classes::coco_id;
use objsearch_core::CellState;
use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// What [`write()`] wrote.
#[derive(Clone, Debug)]
pub struct Written {
    /// The YAML.
    pub yaml: PathBuf,
    /// The preview.
    pub png: PathBuf,
}

/// The name of the plan of `seed` (its files' stem).
pub fn floor_name(seed: u64) -> String {
    format!("gen-{seed}")
}

/// The files [`write()`] writes for the plan of `seed`: PGM, objects, PNG
/// preview and, last, the YAML that names the PGM.
pub fn file_names(seed: u64) -> [String; 4] {
    let stem = floor_name(seed);
    ["pgm", "objects.json", "png", "yaml"].map(|ext| format!("{stem}.{ext}"))
}

/// Write `floor` into `dir`: PGM, objects JSON, a PNG preview and the YAML,
/// each through a temporary file and a rename, the YAML last, so that a map
/// a loader can see is complete even if a later write fails.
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
    files::write_atomic(&pgm, img)?;
    let objects = objects_path(&yaml);
    let json = files::to_json(&objects, &floor.objects)?;
    files::write_atomic(&objects, json)?;
    let png = dir.join(format!("{stem}.png"));
    preview(floor, &png)?;
    let text = format!(
        "image: {stem}.pgm\nresolution: {}\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n",
        floor.resolution
    );
    files::write_atomic(&yaml, text)?;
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
