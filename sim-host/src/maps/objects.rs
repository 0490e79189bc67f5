//! A map's objects file, `<stem>.objects.json` beside its YAML (as
//! `objsearch generate` writes it): reading it, and the world of a resampled
//! map with its objects, each checked to be a known COCO class on a
//! candidate cell, with one instance of every target.

use super::error::{err, reason, MapError};
use super::resample::Resampled;
use crate::io::files::{self, FileError};
use crate::world::{Object, World};
use objsearch_core::perception::classes::coco_id;
use std::path::{Path, PathBuf};

/// The objects file of a map: `<stem>.objects.json` beside its YAML.
pub fn objects_path(yaml: &Path) -> PathBuf {
    let stem = yaml
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    yaml.with_file_name(format!("{stem}.objects.json"))
}

/// A map's objects, as `objsearch generate` writes them beside the YAML:
/// classes by COCO name, positions in the map's frame (the YAML's
/// `origin` frame), metres.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectsFile {
    /// The held-out evaluation target (a tracked class with one instance).
    pub eval_target: String,
    /// Training targets (tracked classes with one instance each).
    pub training_targets: Vec<String>,
    /// Every object.
    pub objects: Vec<ObjectSpec>,
}

/// One object of an [`ObjectsFile`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// COCO class name.
    pub class: String,
    /// Position in the map frame, metres: inside an occupied or unknown
    /// cell next to free space (a candidate cell).
    pub x: f64,
    /// See `x`.
    pub y: f64,
    /// Height of the object's centre above the floor, metres (0–3).
    pub z: f32,
}

/// The objects file at `path`, if there is one.
pub fn read_objects(path: &Path) -> Result<Option<ObjectsFile>, MapError> {
    if !files::present(path) {
        return Ok(None);
    }
    let file = files::read_json::<ObjectsFile>(path)
        .map_err(|e| err(path, json_line(&e), None, reason(path, &e)))?;
    Ok(Some(file))
}

/// The line of a JSON error, if it is one.
fn json_line(e: &FileError) -> Option<usize> {
    match e {
        FileError::Json { line, .. } => Some(*line),
        _ => None,
    }
}

/// The world of a resampled map with the objects of `file` (read from
/// `path`, named in errors with the object's index and field).
pub fn world_with_objects(
    resampled: Resampled,
    file: &ObjectsFile,
    path: &Path,
    name: String,
    weights_name: String,
) -> Result<World, MapError> {
    let Resampled { grid, origin } = resampled;
    let mut objects = Vec::new();
    for (i, o) in file.objects.iter().enumerate() {
        let field = |f: &str| format!("objects[{i}].{f}");
        let class = coco_id(&o.class).ok_or_else(|| {
            err(
                path,
                None,
                Some(&field("class")),
                format!("unknown COCO class {:?}", o.class),
            )
        })?;
        if !(o.z.is_finite() && (0.0..=3.0).contains(&o.z)) {
            return Err(err(
                path,
                None,
                Some(&field("z")),
                format!("height {} is not in 0..3 m", o.z),
            ));
        }
        let (x, y) = (o.x - origin[0], o.y - origin[1]);
        let cell = (x.is_finite() && y.is_finite())
            .then(|| grid.cell_at(x as f32, y as f32))
            .flatten()
            .filter(|&c| grid.is_candidate(c))
            .ok_or_else(|| {
                err(
                    path,
                    None,
                    Some(&field("x")),
                    format!(
                        "({}, {}) is not on an occupied or unknown cell next to free space",
                        o.x, o.y
                    ),
                )
            })?;
        objects.push(Object {
            class,
            cell,
            z: o.z,
        });
    }
    let target = |field: &str, n: &str| -> Result<u8, MapError> {
        let id = coco_id(n)
            .filter(|id| crate::TRACKED.contains(id))
            .ok_or_else(|| {
                err(
                    path,
                    None,
                    Some(field),
                    format!("{n:?} is not a tracked class"),
                )
            })?;
        let count = objects.iter().filter(|o| o.class == id).count();
        if count != 1 {
            return Err(err(
                path,
                None,
                Some(field),
                format!("{n:?} has {count} instances; a target needs exactly 1"),
            ));
        }
        Ok(id)
    };
    let eval_target = target("eval_target", &file.eval_target)?;
    let mut training_targets = Vec::new();
    for (i, n) in file.training_targets.iter().enumerate() {
        training_targets.push(target(&format!("training_targets[{i}]"), n)?);
    }
    Ok(World {
        name,
        weights_name,
        map_origin: origin,
        grid,
        objects,
        training_targets,
        eval_target,
    })
}
