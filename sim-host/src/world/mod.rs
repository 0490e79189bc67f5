//! Worlds: an occupancy grid, the objects in it, and the search targets.
//!
//! The built-in worlds are analogs of the paper's two Habitat scenes
//! (Sec. IV-A) at 0.30 m per cell, drawn as text (`src/worlds/*.txt`, top line
//! = north = highest row):
//! - `office`: 33 × 20 cells = 9.9 × 6.0 m (paper: 9.76 × 5.95 m): an open-plan
//!   desk area, a meeting room, a lounge and a kitchenette;
//! - `apartment`: 46 × 46 cells = 13.8 × 13.8 m (paper: 13.78 × 13.60 m): two
//!   bedrooms, kitchen with dining table, study, bathroom, hall, living room and
//!   a utility room.
//!
//! Legend: `#` wall, `.` free floor, `T` table / desk / counter / shelf, `B`
//! bed, `S` sofa, `K` kitchen or bathroom fixture, `C` toilet, `P` plant pot
//! (all occupied), space = unknown.
//!
//! Targets follow the paper (Sec. IV-C): one instance of each, at fixed places.

pub mod calibrate;
pub mod sensor;

use crate::{HostGrid, TRACKED};
use objsearch_core::map::grid::GridError;
use objsearch_core::nn::format::TrainedFor;
use objsearch_core::perception::classes::coco_id;
use objsearch_core::{CellState, Grid};

/// An object: a COCO class at a candidate cell, at a height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Object {
    /// COCO id.
    pub class: u8,
    /// Grid cell (occupied or unknown, next to free space).
    pub cell: usize,
    /// Height of the object's centre above the floor, metres.
    pub z: f32,
}

/// A world to search.
#[derive(Clone, Debug)]
pub struct World {
    /// Name (`office`, `apartment`, or the ROS map's YAML path).
    pub name: String,
    /// The name its BBDPS weights are stored and recorded under
    /// (`objsearch_core::nn::WeightsName`, `TrainedFor::world`): a built-in
    /// world's name, or `map-<stem>` for a ROS map, so that no map is ever
    /// taken for a built-in world.
    pub weights_name: String,
    /// Where the grid's corner (its local (0, 0)) is in the map's own frame,
    /// metres: (0, 0) for a built-in world, the ROS map's cropped origin
    /// otherwise. The search works in grid-local metres; output adds this.
    pub map_origin: [f64; 2],
    /// The grid, with `F` and candidates derived.
    pub grid: HostGrid,
    /// Every object, targets and distractors.
    pub objects: Vec<Object>,
    /// Training target classes (COCO ids).
    pub training_targets: Vec<u8>,
    /// Held-out evaluation target class.
    pub eval_target: u8,
}

/// Why a world could not be built: the world, and where in its drawing or
/// object list the fault is.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WorldError {
    /// A drawing line is not as wide as the first.
    #[error("{world}: line {line} has a different width")]
    Width {
        /// World name.
        world: String,
        /// 1-based drawing line.
        line: usize,
    },
    /// A character outside the legend.
    #[error("{world}: line {line}, column {column}: unknown map character {ch:?}")]
    Character {
        /// World name.
        world: String,
        /// 1-based drawing line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The character.
        ch: char,
    },
    /// The core refused the grid (size, or no navigable space).
    #[error("{world}: grid: {error:?}")]
    Grid {
        /// World name.
        world: String,
        /// The core's reason.
        error: GridError,
    },
    /// A class name that is not a COCO class.
    #[error("{world}: unknown class {class:?}")]
    UnknownClass {
        /// World name.
        world: String,
        /// The name given.
        class: String,
    },
    /// An object placed outside the drawing.
    #[error("{world}: object {class} at line {line}, column {column} is off the map")]
    OffMap {
        /// World name.
        world: String,
        /// Object class name.
        class: String,
        /// 0-based drawing line.
        line: usize,
        /// 0-based column.
        column: usize,
    },
    /// An object not on a candidate cell (occupied or unknown next to free space).
    #[error("{world}: object {class} at line {line}, column {column} is not on a candidate cell")]
    NotCandidate {
        /// World name.
        world: String,
        /// Object class name.
        class: String,
        /// 0-based drawing line.
        line: usize,
        /// 0-based column.
        column: usize,
    },
    /// A training or evaluation target that the searcher does not track.
    #[error("{world}: target class {class} is not tracked")]
    NotTracked {
        /// World name.
        world: String,
        /// COCO id.
        class: u8,
    },
    /// A target class with zero or several instances.
    #[error("{world}: target class {class} needs exactly one instance")]
    NotUnique {
        /// World name.
        world: String,
        /// COCO id.
        class: u8,
    },
}

impl World {
    /// What a network trained on this world alone records: its weights name
    /// and its map digest.
    pub fn trained_for(&self) -> TrainedFor<'_> {
        TrainedFor {
            world: &self.weights_name,
            map_digest: Some(self.grid.digest()),
        }
    }

    /// The object of class `class`, if there is exactly one.
    pub fn target(&self, class: u8) -> Option<&Object> {
        let mut it = self.objects.iter().filter(|o| o.class == class);
        let first = it.next()?;
        if it.next().is_some() {
            None
        } else {
            Some(first)
        }
    }

    /// A built-in world by name.
    pub fn builtin(name: &str) -> Option<World> {
        match name {
            "office" => Some(office()),
            "apartment" => Some(apartment()),
            _ => None,
        }
    }

    /// Build from a text drawing and objects given as `(class, line, column,
    /// height)` with line 0 at the top of the drawing.
    pub fn from_text(
        name: &str,
        text: &str,
        objects: &[(&str, usize, usize, f32)],
        training: &[&str],
        eval: &str,
    ) -> Result<World, WorldError> {
        let grid = parse_drawing(name, text)?;
        let objects = place_objects(name, &grid, objects)?;
        let training_targets = training
            .iter()
            .map(|t| class_id(name, t))
            .collect::<Result<Vec<_>, _>>()?;
        let w = World {
            name: name.to_string(),
            weights_name: name.to_string(),
            map_origin: [0.0, 0.0],
            grid,
            objects,
            training_targets,
            eval_target: class_id(name, eval)?,
        };
        for &class in w.training_targets.iter().chain([&w.eval_target]) {
            let world = name.to_string();
            if !TRACKED.contains(&class) {
                return Err(WorldError::NotTracked { world, class });
            }
            if w.target(class).is_none() {
                return Err(WorldError::NotUnique { world, class });
            }
        }
        Ok(w)
    }
}

/// The COCO id of `class`, or an error naming the world.
fn class_id(world: &str, class: &str) -> Result<u8, WorldError> {
    coco_id(class).ok_or_else(|| WorldError::UnknownClass {
        world: world.to_string(),
        class: class.to_string(),
    })
}

/// The grid of a text drawing (see the module docs' legend), derived.
fn parse_drawing(name: &str, text: &str) -> Result<HostGrid, WorldError> {
    let grid_err = |error| WorldError::Grid {
        world: name.to_string(),
        error,
    };
    let lines: Vec<&str> = text.lines().filter(|l| !l.is_empty()).collect();
    let height = lines.len();
    let width = lines.first().map_or(0, |l| l.chars().count());
    if let Some((i, _)) = lines
        .iter()
        .enumerate()
        .find(|(_, l)| l.chars().count() != width)
    {
        return Err(WorldError::Width {
            world: name.to_string(),
            line: i + 1,
        });
    }
    let mut grid: HostGrid =
        Grid::new(width as u16, height as u16, 0.30, (0.0, 0.0)).map_err(grid_err)?;
    for (line, l) in lines.iter().enumerate() {
        let row = (height - 1 - line) as i32;
        for (col, ch) in l.chars().enumerate() {
            let s = match ch {
                '.' => CellState::Free,
                ' ' => CellState::Unknown,
                '#' | 'T' | 'B' | 'S' | 'K' | 'C' | 'P' => CellState::Occupied,
                ch => {
                    return Err(WorldError::Character {
                        world: name.to_string(),
                        line: line + 1,
                        column: col + 1,
                        ch,
                    })
                }
            };
            grid.set(col as i32, row, s).map_err(grid_err)?;
        }
    }
    grid.derive(None).map_err(grid_err)?;
    Ok(grid)
}

/// Objects given as `(class, line, column, height)` (line 0 at the top), each
/// checked to be on a candidate cell.
fn place_objects(
    name: &str,
    grid: &HostGrid,
    objects: &[(&str, usize, usize, f32)],
) -> Result<Vec<Object>, WorldError> {
    let height = grid.height() as usize;
    let mut out = Vec::new();
    for &(class, line, column, z) in objects {
        let id = class_id(name, class)?;
        let off_map = || WorldError::OffMap {
            world: name.to_string(),
            class: class.to_string(),
            line,
            column,
        };
        let row = height.checked_sub(1 + line).ok_or_else(off_map)?;
        let cell = grid.index(column as i32, row as i32).ok_or_else(off_map)?;
        if !grid.is_candidate(cell) {
            return Err(WorldError::NotCandidate {
                world: name.to_string(),
                class: class.to_string(),
                line,
                column,
            });
        }
        out.push(Object { class: id, cell, z });
    }
    Ok(out)
}

const OFFICE: &str = include_str!("worlds/office.txt");
const APARTMENT: &str = include_str!("worlds/apartment.txt");

/// The office analog (Env. 1). Training targets: potted plant, laptop, teddy
/// bear; held-out target: tv.
pub fn office() -> World {
    let objects = [
        ("tv", 9, 32, 1.2),
        ("laptop", 3, 8, 0.8),
        ("potted plant", 1, 1, 0.5),
        ("teddy bear", 12, 27, 0.5),
        ("chair", 4, 3, 0.5),
        ("keyboard", 4, 13, 0.75),
        ("mouse", 7, 9, 0.75),
        ("cup", 18, 30, 0.95),
        ("refrigerator", 18, 31, 0.9),
        ("book", 18, 2, 0.8),
        ("clock", 0, 10, 2.0),
        ("bottle", 3, 26, 0.8),
        ("vase", 14, 27, 0.8),
        ("cell phone", 13, 3, 0.75),
        ("dining table", 3, 25, 0.7),
        ("couch", 12, 26, 0.45),
    ];
    World::from_text(
        "office",
        OFFICE,
        &objects,
        &["potted plant", "laptop", "teddy bear"],
        "tv",
    )
    .expect("the built-in office is valid")
}

/// The apartment analog (Env. 2). Training targets: potted plant, couch,
/// toilet; held-out target: laptop.
pub fn apartment() -> World {
    let objects = [
        ("laptop", 21, 2, 0.8),
        ("potted plant", 1, 16, 0.6),
        ("couch", 27, 34, 0.45),
        ("toilet", 19, 17, 0.4),
        ("tv", 30, 45, 1.1),
        ("bed", 4, 4, 0.5),
        ("teddy bear", 4, 22, 0.6),
        ("dining table", 4, 35, 0.75),
        ("refrigerator", 1, 42, 0.9),
        ("oven", 1, 40, 0.5),
        ("cup", 2, 43, 0.95),
        ("bowl", 6, 38, 0.8),
        ("sink", 22, 17, 0.85),
        ("chair", 29, 8, 0.5),
        ("book", 38, 6, 1.0),
        ("clock", 13, 0, 2.0),
        ("vase", 11, 19, 0.8),
        ("remote", 20, 38, 0.75),
        ("bottle", 38, 15, 0.9),
    ];
    World::from_text(
        "apartment",
        APARTMENT,
        &objects,
        &["potted plant", "couch", "toilet"],
        "laptop",
    )
    .expect("the built-in apartment is valid")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_have_the_papers_sizes_and_targets() {
        let o = office();
        assert_eq!((o.grid.width(), o.grid.height()), (33, 20));
        let a = apartment();
        assert_eq!((a.grid.width(), a.grid.height()), (46, 46));
        for w in [&o, &a] {
            assert!(w.grid.reachable_count() > 200, "{}", w.name);
            for t in w.training_targets.iter().chain([&w.eval_target]) {
                assert!(w.target(*t).is_some());
            }
        }
        assert_eq!(o.eval_target, 62);
        assert_eq!(a.eval_target, 63);
        // Every free cell is reachable: doors connect all rooms.
        for w in [&o, &a] {
            let free = (0..w.grid.len()).filter(|&i| w.grid.is_free(i)).count();
            assert_eq!(
                free,
                w.grid.reachable_count(),
                "{} has a closed room",
                w.name
            );
        }
    }

    #[test]
    fn bad_text_is_an_error() {
        let e = World::from_text("x", "###\n#x#\n###\n", &[], &[], "tv").unwrap_err();
        assert_eq!(
            e,
            WorldError::Character {
                world: "x".into(),
                line: 2,
                column: 2,
                ch: 'x'
            }
        );
        assert_eq!(
            e.to_string(),
            "x: line 2, column 2: unknown map character 'x'"
        );
        let e = World::from_text("x", "###\n##\n", &[], &[], "tv").unwrap_err();
        assert_eq!(e.to_string(), "x: line 2 has a different width");
    }
}
