//! Map fixtures the project draws itself, so that the map tests need no
//! third-party data: one three-room floor plan (12 x 9 m, walls with doors,
//! furniture, unobserved pockets, unknown space around the building) written
//! as ROS `map_server` maps in every encoding the loader reads: binary P5 PGM
//! at 8 and 16 bits, ASCII P2 PGM, grey and RGBA PNG, in `trinary`, `scale`
//! and `raw` modes, with `negate` 0 and 1, and with grey "rugs" whose state
//! depends on `occupied_thresh` / `free_thresh`.
//!
//! The files are committed in `tests/fixtures/maps/`; `cargo xtask fixtures`
//! redraws them (the `write-fixtures` example), and the test
//! `tests/tests/fixture_maps.rs` checks that the committed bytes are what this
//! generator draws and that every pixel loads in the state it was drawn as.

use crate::encode::{pgm_p2, pgm_p5, pgm_p5_16, png, PngColour};

/// Width of the drawn area in metres (the building plus unknown space).
pub const PLAN_WIDTH: f64 = 13.0;
/// Height of the drawn area in metres.
pub const PLAN_HEIGHT: f64 = 10.0;
/// World position of the image's lower-left corner (the YAML `origin`).
pub const ORIGIN: [f64; 2] = [-3.0, -2.0];

/// What the plan has at a point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Paint {
    /// Outside the building: never observed.
    Outside,
    /// A wall.
    Wall,
    /// A piece of furniture (table, bed, shelf, armchair, ...).
    Furniture,
    /// Observed floor.
    Floor,
    /// Inside the building but never observed (a closet, a sensor shadow).
    Pocket,
    /// A floor patch drawn in this grey level (0-255, 255 white); only in the
    /// threshold fixture.
    Rug(u8),
}

/// An axis-aligned rectangle `[x0, x1] x [y0, y1]` or a disc, in plan metres
/// (the image's lower-left corner is (0, 0)).
#[derive(Clone, Copy, Debug)]
enum Shape {
    Rect(f64, f64, f64, f64),
    Disc(f64, f64, f64),
}

impl Shape {
    fn contains(self, x: f64, y: f64) -> bool {
        match self {
            Shape::Rect(x0, y0, x1, y1) => (x0..=x1).contains(&x) && (y0..=y1).contains(&y),
            Shape::Disc(cx, cy, r) => (x - cx).powi(2) + (y - cy).powi(2) <= r * r,
        }
    }
}

/// The building's outline.
const BUILDING: Shape = Shape::Rect(0.5, 0.5, 12.5, 9.5);
/// Walls 0.15 m thick: the outline's ring, a west/east partition and a
/// north/south one in the east half.
const WALLS: [Shape; 6] = [
    Shape::Rect(0.5, 0.5, 12.5, 0.65),
    Shape::Rect(0.5, 9.35, 12.5, 9.5),
    Shape::Rect(0.5, 0.5, 0.65, 9.5),
    Shape::Rect(12.35, 0.5, 12.5, 9.5),
    Shape::Rect(6.5, 0.5, 6.65, 9.5),
    Shape::Rect(6.5, 5.0, 12.5, 5.15),
];
/// Door gaps cut out of the walls (1 m wide).
const DOORS: [Shape; 3] = [
    Shape::Rect(6.4, 2.0, 6.75, 3.0),
    Shape::Rect(6.4, 6.5, 6.75, 7.5),
    Shape::Rect(9.0, 4.9, 10.0, 5.25),
];
/// Table, armchair, sofa (west room); desk, plant, bed (south-east room);
/// shelf (north-east room).
const FURNITURE: [Shape; 7] = [
    Shape::Rect(2.0, 6.0, 3.5, 7.0),
    Shape::Disc(4.5, 2.0, 0.4),
    Shape::Rect(0.65, 7.5, 1.5, 9.0),
    Shape::Rect(7.2, 3.6, 8.7, 4.4),
    Shape::Disc(9.0, 2.5, 0.35),
    Shape::Rect(10.0, 1.0, 12.0, 2.6),
    Shape::Rect(11.6, 6.0, 12.35, 8.5),
];
/// A closet in the north-east room and a sensor shadow in the west room.
const POCKETS: [Shape; 2] = [Shape::Rect(7.0, 8.0, 8.2, 9.35), Shape::Disc(4.0, 8.3, 0.6)];
/// Grey 1 m rugs: (shape, grey level). Levels 70, 100, 215 and 235 are
/// p = 0.725, 0.608, 0.157 and 0.078 in `map_server`'s `p = (255 - v)/255`.
const RUGS: [(Shape, u8); 4] = [
    (Shape::Rect(1.2, 2.5, 2.2, 3.5), 70),
    (Shape::Rect(4.0, 4.5, 5.0, 5.5), 100),
    (Shape::Rect(8.0, 6.3, 9.0, 7.3), 215),
    (Shape::Rect(10.0, 3.2, 11.0, 4.2), 235),
];

/// Named points of the plan, in plan metres, each well inside its feature
/// and inside one 0.30 m search cell (the search grid starts one cell before
/// the building, at plan (0.2, 0.2)).
pub const LANDMARKS: [(&str, f64, f64); 11] = [
    ("outer wall", 0.575, 4.55),
    ("west room floor", 3.05, 4.05),
    ("door", 6.575, 2.45),
    ("table", 2.75, 6.55),
    ("closet", 7.55, 8.65),
    ("shadow", 4.05, 8.25),
    ("outside", 0.35, 0.35),
    ("rug 70", 1.75, 3.05),
    ("rug 100", 4.55, 4.95),
    ("rug 215", 8.45, 6.75),
    ("rug 235", 10.55, 3.7),
];

/// The floor plan, with or without rugs.
#[derive(Clone, Copy, Debug, Default)]
pub struct Plan {
    /// Draw the grey rugs (the threshold fixture only).
    pub rugs: bool,
}

impl Plan {
    /// What is at plan point (`x`, `y`).
    pub fn paint(&self, x: f64, y: f64) -> Paint {
        let any = |shapes: &[Shape]| shapes.iter().any(|s| s.contains(x, y));
        if !BUILDING.contains(x, y) {
            Paint::Outside
        } else if any(&WALLS) && !any(&DOORS) {
            Paint::Wall
        } else if any(&FURNITURE) {
            Paint::Furniture
        } else if any(&POCKETS) {
            Paint::Pocket
        } else if let Some(&(_, level)) = RUGS.iter().find(|(s, _)| self.rugs && s.contains(x, y)) {
            Paint::Rug(level)
        } else {
            Paint::Floor
        }
    }

    /// What is at pixel column `i`, row `j` counted from the bottom, at
    /// `resolution` metres a pixel (the pixel's centre decides).
    pub fn paint_pixel(&self, i: usize, j: usize, resolution: f64) -> Paint {
        self.paint((i as f64 + 0.5) * resolution, (j as f64 + 0.5) * resolution)
    }
}

/// A landmark's world position (plan position + [`ORIGIN`]).
pub fn landmark(name: &str) -> (f64, f64) {
    let &(_, x, y) = LANDMARKS
        .iter()
        .find(|l| l.0 == name)
        .unwrap_or_else(|| panic!("no landmark {name:?}"));
    (x + ORIGIN[0], y + ORIGIN[1])
}

/// How the image file is encoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Binary PGM, 8 bits.
    P5,
    /// Binary PGM, 16 bits (maxval 65535).
    P5Wide,
    /// ASCII PGM, 8 bits.
    P2,
    /// 8-bit grey PNG.
    PngGrey,
    /// 8-bit RGBA PNG.
    PngRgba,
}

/// One YAML file of a fixture.
#[derive(Clone, Copy, Debug)]
pub struct Yaml {
    /// File name in the fixture's folder.
    pub file: &'static str,
    /// The mode / negate / threshold lines (the rest is common).
    pub settings: &'static str,
    /// Whether it is meant to load as a searchable world (some variants
    /// exist only to show a setting flipping pixel states).
    pub world: bool,
}

/// One fixture folder: an image and the YAML files that read it.
#[derive(Clone, Copy, Debug)]
pub struct Fixture {
    /// Folder name under `tests/fixtures/maps/`.
    pub name: &'static str,
    /// What it covers (the YAML's first comment and the README).
    pub about: &'static str,
    /// Metres per pixel.
    pub resolution: f64,
    /// Image encoding.
    pub format: Format,
    /// Image file name.
    pub image: &'static str,
    /// Draw the rugs.
    pub rugs: bool,
    /// Sample values of each paint (the first 1 or 4 are used).
    pub palette: fn(Paint) -> [u16; 4],
    /// The YAML files.
    pub yamls: &'static [Yaml],
}

/// map_server's usual 8-bit trinary levels: black, near-white, 205 grey.
fn trinary(p: Paint) -> [u16; 4] {
    let v = match p {
        Paint::Wall | Paint::Furniture => 0,
        Paint::Floor => 254,
        Paint::Outside | Paint::Pocket => 205,
        Paint::Rug(level) => level as u16,
    };
    [v, 0, 0, 0]
}

/// The trinary levels inverted, for `negate: 1`.
fn negated(p: Paint) -> [u16; 4] {
    [255 - trinary(p)[0], 0, 0, 0]
}

/// 16-bit levels (scaled to 8 bits by the loader: 3000 -> 12, 65000 -> 253,
/// 52685 -> 205).
fn wide(p: Paint) -> [u16; 4] {
    let v = match p {
        Paint::Wall => 0,
        Paint::Furniture => 3000,
        Paint::Floor => 65000,
        Paint::Outside | Paint::Pocket | Paint::Rug(_) => 52685,
    };
    [v, 0, 0, 0]
}

/// `raw` occupancy values: 100 and 70 occupied, 0 free, 40 between the
/// thresholds, 255 (-1) unknown.
fn raw(p: Paint) -> [u16; 4] {
    let v = match p {
        Paint::Wall => 100,
        Paint::Furniture => 70,
        Paint::Floor => 0,
        Paint::Pocket | Paint::Rug(_) => 40,
        Paint::Outside => 255,
    };
    [v, 0, 0, 0]
}

/// RGBA: black walls, brown furniture, white floor, transparent white
/// pockets, opaque 205 grey outside.
fn rgba(p: Paint) -> [u16; 4] {
    match p {
        Paint::Wall => [0, 0, 0, 255],
        Paint::Furniture => [90, 40, 10, 255],
        Paint::Floor => [254, 254, 254, 255],
        Paint::Pocket | Paint::Rug(_) => [255, 255, 255, 0],
        Paint::Outside => [205, 205, 205, 255],
    }
}

/// Every fixture.
pub const FIXTURES: [Fixture; 6] = [
    Fixture {
        name: "trinary-p5",
        about: "binary P5 PGM, 0.05 m/px, mode trinary, negate 0, thresholds as map_saver writes them",
        resolution: 0.05,
        format: Format::P5,
        image: "map.pgm",
        rugs: false,
        palette: trinary,
        yamls: &[Yaml {
            file: "map.yaml",
            settings: "mode: trinary\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            world: true,
        }],
    },
    Fixture {
        name: "negate-p2",
        about: "ASCII P2 PGM, 0.10 m/px, drawn inverted: negate 1 reads it as drawn, negate 0 flips it",
        resolution: 0.1,
        format: Format::P2,
        image: "map.pgm",
        rugs: false,
        palette: negated,
        yamls: &[
            Yaml {
                file: "map.yaml",
                settings: "negate: 1\n",
                world: true,
            },
            Yaml {
                file: "negate0.yaml",
                settings: "negate: 0\n",
                world: false,
            },
        ],
    },
    Fixture {
        name: "p5-16bit",
        about: "binary P5 PGM with 16-bit samples (maxval 65535), 0.10 m/px, no mode or thresholds (the defaults)",
        resolution: 0.1,
        format: Format::P5Wide,
        image: "map.pgm",
        rugs: false,
        palette: wide,
        yamls: &[Yaml {
            file: "map.yaml",
            settings: "",
            world: true,
        }],
    },
    Fixture {
        name: "raw-png",
        about: "grey PNG, 0.05 m/px, mode raw: pixel values are occupancy 0-100, 255 unknown",
        resolution: 0.05,
        format: Format::PngGrey,
        image: "map.png",
        rugs: false,
        palette: raw,
        yamls: &[Yaml {
            file: "map.yaml",
            settings: "mode: raw\n",
            world: true,
        }],
    },
    Fixture {
        name: "scale-rgba-png",
        about: "RGBA PNG, 0.10 m/px, mode scale (transparent pixels unknown); the same image in trinary mode averages alpha in",
        resolution: 0.1,
        format: Format::PngRgba,
        image: "map.png",
        rugs: false,
        palette: rgba,
        yamls: &[
            Yaml {
                file: "map.yaml",
                settings: "mode: scale\n",
                world: true,
            },
            Yaml {
                file: "trinary.yaml",
                settings: "mode: trinary\n",
                world: false,
            },
        ],
    },
    Fixture {
        name: "thresholds",
        about: "binary P5 PGM, 0.10 m/px, with grey rugs (levels 70, 100, 215, 235) read under three threshold pairs",
        resolution: 0.1,
        format: Format::P5,
        image: "map.pgm",
        rugs: true,
        palette: trinary,
        yamls: &[
            Yaml {
                file: "default.yaml",
                settings: "",
                world: true,
            },
            Yaml {
                file: "tight.yaml",
                settings: "occupied_thresh: 0.55\nfree_thresh: 0.1\n",
                world: true,
            },
            Yaml {
                file: "high.yaml",
                settings: "occupied_thresh: 0.75\nfree_thresh: 0.07\n",
                world: true,
            },
        ],
    },
];

impl Fixture {
    /// Image size in pixels.
    pub fn size(&self) -> (usize, usize) {
        (
            (PLAN_WIDTH / self.resolution).round() as usize,
            (PLAN_HEIGHT / self.resolution).round() as usize,
        )
    }

    /// The plan this fixture draws.
    pub fn plan(&self) -> Plan {
        Plan { rugs: self.rugs }
    }

    /// The encoded image.
    pub fn image_bytes(&self) -> Vec<u8> {
        let (w, h) = self.size();
        let plan = self.plan();
        let channels = if self.format == Format::PngRgba { 4 } else { 1 };
        let mut samples = Vec::with_capacity(w * h * channels);
        for row in 0..h {
            let j = h - 1 - row; // image rows run from the top
            for i in 0..w {
                let px = (self.palette)(plan.paint_pixel(i, j, self.resolution));
                samples.extend_from_slice(&px[..channels]);
            }
        }
        let bytes = || samples.iter().map(|&s| s as u8).collect::<Vec<u8>>();
        match self.format {
            Format::P5 => pgm_p5(w, h, &bytes()),
            Format::P5Wide => pgm_p5_16(w, h, &samples),
            Format::P2 => pgm_p2(w, h, &bytes()),
            Format::PngGrey => png(w, h, PngColour::Grey, &bytes()),
            Format::PngRgba => png(w, h, PngColour::Rgba, &bytes()),
        }
    }

    /// The text of one of its YAML files.
    pub fn yaml_text(&self, y: &Yaml) -> String {
        format!(
            "# {}: {}.\n# Drawn by objsearch-tests (tests/src/fixtures.rs); redraw with `cargo xtask fixtures`.\n\
             image: {}\nresolution: {}\norigin: [{:.1}, {:.1}, 0.0]\n{}",
            self.name,
            self.about,
            self.image,
            self.resolution,
            ORIGIN[0],
            ORIGIN[1],
            y.settings
        )
    }
}

/// Every file of `tests/fixtures/maps/`: (path relative to it, bytes).
pub fn files() -> Vec<(String, Vec<u8>)> {
    let mut out = vec![("README.md".to_string(), readme().into_bytes())];
    for f in &FIXTURES {
        out.push((format!("{}/{}", f.name, f.image), f.image_bytes()));
        for y in f.yamls {
            out.push((
                format!("{}/{}", f.name, y.file),
                f.yaml_text(y).into_bytes(),
            ));
        }
    }
    out
}

fn readme() -> String {
    let mut s = String::from(
        "# Map fixtures\n\n\
         ROS `map_server` maps drawn by `tests/src/fixtures.rs`: one three-room floor plan \
         (12 x 9 m building in a 13 x 10 m image; walls 0.15 m with 1 m doors, furniture, \
         an unobserved closet and sensor shadow, unknown space around) in every encoding the \
         loader reads. Do not edit: redraw with `cargo xtask fixtures`; \
         `tests/tests/fixture_maps.rs` fails if these bytes differ from the generator's.\n\n\
         | folder | YAML files | covers |\n|---|---|---|\n",
    );
    for f in &FIXTURES {
        let yamls: Vec<&str> = f.yamls.iter().map(|y| y.file).collect();
        s.push_str(&format!(
            "| {} | {} | {} |\n",
            f.name,
            yamls.join(", "),
            f.about
        ));
    }
    s
}

/// Where the committed fixtures live.
pub fn dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/maps")
}

/// The YAML path of fixture `name`, file `yaml`.
pub fn yaml_path(name: &str, yaml: &str) -> std::path::PathBuf {
    dir().join(name).join(yaml)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn landmarks_sit_on_what_their_names_say() {
        let p = Plan { rugs: true };
        let at = |n: &str| {
            let (x, y) = landmark(n);
            p.paint(x - ORIGIN[0], y - ORIGIN[1])
        };
        assert_eq!(at("outer wall"), Paint::Wall);
        assert_eq!(at("west room floor"), Paint::Floor);
        assert_eq!(at("door"), Paint::Floor);
        assert_eq!(at("table"), Paint::Furniture);
        assert_eq!(at("closet"), Paint::Pocket);
        assert_eq!(at("shadow"), Paint::Pocket);
        assert_eq!(at("outside"), Paint::Outside);
        assert_eq!(at("rug 70"), Paint::Rug(70));
        assert_eq!(at("rug 235"), Paint::Rug(235));
        assert_eq!(Plan { rugs: false }.paint(1.75, 3.05), Paint::Floor);
    }
}
