//! The map fixtures in `tests/fixtures/maps/` (drawn by
//! `objsearch_tests::fixtures`): the committed files are what the generator
//! draws; every pixel of every encoding and setting loads in the state
//! `map_server` gives it; the 0.30 m search grid keeps walls, rooms, doors
//! and pockets; thresholds and `negate` move pixels between states; and a
//! short search finds objects. No third-party data needed.

use objsearch_core::CellState;
use objsearch_sim::world::World;
use objsearch_tests::fixtures::{self, landmark, Fixture, Paint, Yaml, FIXTURES, ORIGIN};
use objsearch_tests::{load_map, load_map_pixels, short_eval};
use std::collections::BTreeSet;
use std::path::Path;

use CellState::{Free, Occupied, Unknown};

/// Rug states under each YAML of the `thresholds` fixture, by grey level
/// (p = (255 - v)/255: 70 -> 0.725, 100 -> 0.608, 215 -> 0.157, 235 -> 0.078).
const RUG_STATES: [(&str, [(u8, CellState); 4]); 3] = [
    // occupied_thresh 0.65, free_thresh 0.196 (the defaults).
    (
        "default.yaml",
        [(70, Occupied), (100, Unknown), (215, Free), (235, Free)],
    ),
    // 0.55 / 0.1: 100 becomes occupied, 215 unknown.
    (
        "tight.yaml",
        [(70, Occupied), (100, Occupied), (215, Unknown), (235, Free)],
    ),
    // 0.75 / 0.07: 70 and 235 drop to unknown.
    (
        "high.yaml",
        [
            (70, Unknown),
            (100, Unknown),
            (215, Unknown),
            (235, Unknown),
        ],
    ),
];

fn rug_state(yaml: &str, level: u8) -> CellState {
    let (_, states) = RUG_STATES
        .iter()
        .find(|(y, _)| *y == yaml)
        .unwrap_or_else(|| panic!("no rug states for {yaml}"));
    states.iter().find(|(l, _)| *l == level).unwrap().1
}

/// The state `map_server` gives a pixel drawn as `p` in fixture `name`, read
/// through `yaml`.
fn expected(name: &str, yaml: &str, p: Paint) -> CellState {
    match (name, yaml, p) {
        // negate 0 on the inverted image: white walls are free; the
        // near-black floor (1) and dark unknown grey (50, p = 0.80) occupied.
        ("negate-p2", "negate0.yaml", Paint::Wall | Paint::Furniture) => Free,
        ("negate-p2", "negate0.yaml", _) => Occupied,
        // Trinary mode averages alpha into the grey: brown furniture
        // (90, 40, 10, 255) -> 98.75, p = 0.61: unknown; opaque 205 grey
        // -> 217.5, p = 0.15: free.
        ("scale-rgba-png", "trinary.yaml", Paint::Furniture) => Unknown,
        ("scale-rgba-png", "trinary.yaml", Paint::Outside) => Free,
        ("thresholds", y, Paint::Rug(level)) => rug_state(y, level),
        (_, _, Paint::Wall | Paint::Furniture) => Occupied,
        (_, _, Paint::Floor) => Free,
        (_, _, Paint::Outside | Paint::Pocket) => Unknown,
        (_, _, Paint::Rug(_)) => panic!("{name} has no rugs"),
    }
}

/// Every (fixture, YAML) pair.
fn all_yamls() -> impl Iterator<Item = (&'static Fixture, &'static Yaml)> {
    FIXTURES
        .iter()
        .flat_map(|f| f.yamls.iter().map(move |y| (f, y)))
}

/// The search-grid state at a landmark.
fn state_at(w: &World, name: &str) -> CellState {
    let (x, y) = landmark(name);
    let cell = w
        .grid
        // Landmarks are in the map's frame; the grid works in map-local metres.
        .cell_at((x - w.map_origin[0]) as f32, (y - w.map_origin[1]) as f32)
        .unwrap_or_else(|| panic!("{}: landmark {name} is off the grid", w.name));
    w.grid.state(cell)
}

/// Relative paths of all files under `dir`.
fn files_under(dir: &Path, prefix: &str, out: &mut BTreeSet<String>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let name = format!("{prefix}{}", e.file_name().to_string_lossy());
        if e.path().is_dir() {
            files_under(&e.path(), &format!("{name}/"), out);
        } else {
            out.insert(name);
        }
    }
}

#[test]
fn committed_fixtures_are_what_the_generator_draws() {
    let dir = fixtures::dir();
    let drawn = fixtures::files();
    let redraw = "redraw with `cargo xtask fixtures` and commit tests/fixtures/maps/";
    for (rel, bytes) in &drawn {
        let on_disk = std::fs::read(dir.join(rel))
            .unwrap_or_else(|e| panic!("tests/fixtures/maps/{rel}: {e}; {redraw}"));
        assert!(
            on_disk == *bytes,
            "tests/fixtures/maps/{rel} differs from the generator's; {redraw}"
        );
    }
    let mut present = BTreeSet::new();
    files_under(&dir, "", &mut present);
    let expected: BTreeSet<String> = drawn.into_iter().map(|(rel, _)| rel).collect();
    assert_eq!(present, expected, "files in tests/fixtures/maps/; {redraw}");
}

#[test]
fn every_pixel_loads_in_the_state_it_was_drawn_as() {
    for (f, y) in all_yamls() {
        let path = fixtures::yaml_path(f.name, y.file);
        let fine = load_map_pixels(&path);
        let (w, h) = f.size();
        assert_eq!((fine.width, fine.height), (w, h), "{}", path.display());
        assert_eq!(fine.meta.resolution, f.resolution);
        assert_eq!(&fine.meta.origin[..2], &ORIGIN[..]);
        let plan = f.plan();
        let mut wrong = Vec::new();
        let mut seen = BTreeSet::new();
        for j in 0..h {
            for i in 0..w {
                let paint = plan.paint_pixel(i, j, f.resolution);
                let want = expected(f.name, y.file, paint);
                let got = fine.cells[j * w + i];
                seen.insert(format!("{paint:?}"));
                if got != want {
                    wrong.push((i, j, paint, got, want));
                }
            }
        }
        assert!(
            wrong.is_empty(),
            "{}: {} pixels wrong, e.g. (col, row from bottom, drawn, loaded, expected) {:?}",
            path.display(),
            wrong.len(),
            &wrong[..wrong.len().min(5)]
        );
        // Every kind of paint is present, so each rule above was exercised.
        let kinds = if f.rugs { 9 } else { 5 };
        assert_eq!(seen.len(), kinds, "{}: {seen:?}", path.display());
    }
}

#[test]
fn the_search_grid_keeps_walls_rooms_doors_and_pockets() {
    for (f, y) in all_yamls().filter(|(_, y)| y.world) {
        let w = load_map(&fixtures::yaml_path(f.name, y.file), 0);
        let g = &w.grid;
        let at = |n: &str| state_at(&w, n);
        let what = format!("{}/{}", f.name, y.file);
        assert_eq!(g.resolution(), 0.30, "{what}");
        // The 12 x 9 m building is 40 x 30 cells, plus a margin cell each side,
        // which starts one cell before the building (plan (0.5, 0.5)).
        assert_eq!((g.width(), g.height()), (42, 32), "{what}");
        assert_eq!(g.origin(), (0.0, 0.0), "{what}: map-local metres");
        let [ox, oy] = w.map_origin;
        assert!(
            (ox - (ORIGIN[0] + 0.2)).abs() < 1e-6 && (oy - (ORIGIN[1] + 0.2)).abs() < 1e-6,
            "{what}: origin {ox}, {oy}"
        );
        assert_eq!(at("outer wall"), Occupied, "{what}");
        assert_eq!(at("table"), Occupied, "{what}");
        assert_eq!(at("west room floor"), Free, "{what}");
        assert_eq!(at("door"), Free, "{what}");
        assert_eq!(at("closet"), Unknown, "{what}");
        assert_eq!(at("shadow"), Unknown, "{what}");
        assert_eq!(at("outside"), Unknown, "{what}");
        // The three rooms are one component through the doors.
        let [mx, my] = w.map_origin;
        let local = |x: f64, y: f64| g.cell_at((x - mx) as f32, (y - my) as f32);
        let cell = |n: &str| {
            let (x, y) = landmark(n);
            local(x, y).unwrap()
        };
        assert!(
            g.is_reachable(cell("west room floor")) && g.is_reachable(cell("door")),
            "{what}"
        );
        let south_east = local(9.5 + ORIGIN[0], 3.05 + ORIGIN[1]).unwrap();
        let north_east = local(9.5 + ORIGIN[0], 8.05 + ORIGIN[1]).unwrap();
        assert!(
            g.is_reachable(south_east) && g.is_reachable(north_east),
            "{what}"
        );
        assert!(g.reachable_count() > 800, "{what}: {}", g.reachable_count());
    }
}

#[test]
fn thresholds_move_grey_rugs_between_states() {
    let f = FIXTURES.iter().find(|f| f.name == "thresholds").unwrap();
    for (yaml, states) in &RUG_STATES {
        let w = load_map(&fixtures::yaml_path(f.name, yaml), 0);
        for &(level, want) in states {
            assert_eq!(
                state_at(&w, &format!("rug {level}")),
                want,
                "{yaml}: rug {level}"
            );
        }
    }
    // Each rug changes state under some YAML: the thresholds are read.
    for k in 0..4 {
        let first = RUG_STATES[0].1[k].1;
        assert!(RUG_STATES.iter().any(|(_, s)| s[k].1 != first), "rug {k}");
    }
}

#[test]
fn negate_flips_walls_and_floor() {
    let pixel = |yaml: &str, name: &str| {
        let fine = load_map_pixels(&fixtures::yaml_path("negate-p2", yaml));
        let (x, y) = landmark(name);
        let i = ((x - ORIGIN[0]) / fine.meta.resolution) as usize;
        let j = ((y - ORIGIN[1]) / fine.meta.resolution) as usize;
        fine.cells[j * fine.width + i]
    };
    assert_eq!(pixel("map.yaml", "outer wall"), Occupied);
    assert_eq!(pixel("map.yaml", "west room floor"), Free);
    assert_eq!(pixel("map.yaml", "closet"), Unknown);
    assert_eq!(pixel("negate0.yaml", "outer wall"), Free);
    assert_eq!(pixel("negate0.yaml", "west room floor"), Occupied);
}

#[test]
fn every_encoding_of_the_plan_gives_the_same_search_grid() {
    // Same resolution, same plan: identical grids whatever the format, mode
    // or negate. (0.05 and 0.10 m images resample differently at edges.)
    for group in [
        &["trinary-p5", "raw-png"][..],
        &["negate-p2", "p5-16bit", "scale-rgba-png"][..],
    ] {
        let grids: Vec<_> = group
            .iter()
            .map(|n| load_map(&fixtures::yaml_path(n, "map.yaml"), 0).grid)
            .collect();
        for (n, g) in group.iter().zip(&grids).skip(1) {
            let states =
                |g: &objsearch_sim::HostGrid| (0..g.len()).map(|i| g.state(i)).collect::<Vec<_>>();
            assert_eq!(states(g), states(&grids[0]), "{n} vs {}", group[0]);
            assert_eq!(g.reachable_count(), grids[0].reachable_count(), "{n}");
        }
    }
}

#[test]
fn objects_are_placed_on_candidates_by_seed() {
    let yaml = fixtures::yaml_path("trinary-p5", "map.yaml");
    let w = load_map(&yaml, 0);
    assert_eq!(w.objects.len(), 12);
    assert!(w.target(w.eval_target).is_some());
    for o in &w.objects {
        assert!(w.grid.is_candidate(o.cell), "{o:?}");
    }
    let cells: BTreeSet<usize> = w.objects.iter().map(|o| o.cell).collect();
    assert_eq!(cells.len(), 12, "objects share cells");
    assert_eq!(load_map(&yaml, 0).objects, w.objects);
    assert_ne!(load_map(&yaml, 1).objects, w.objects);
}

#[test]
fn a_short_eval_finds_objects_on_a_fixture_map() {
    let w = load_map(&fixtures::yaml_path("trinary-p5", "map.yaml"), 0);
    let ms = short_eval(w, 6, 3);
    assert_eq!(ms.len(), 2);
    for m in &ms {
        assert_eq!(m.episodes, 6, "{m:?}");
    }
    assert!(ms.iter().all(|m| m.successes > 0), "{ms:?}");
}
