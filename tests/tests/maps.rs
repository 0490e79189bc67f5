//! The third-party ROS maps, when their folders are named: `OBJSEARCH_MAPS`
//! (CI: `../shared/maps`) loads, resamples to 0.30 m, fits the host capacity,
//! has a navigable component and objects, and supports a short search;
//! `OBJSEARCH_MAPS_LARGE` (CI: `../shared/maps-large`) loads at its native
//! resolution. Without a variable its tests print that they were skipped;
//! the maps the project draws itself are tested in `fixture_maps.rs`.

use objsearch_core::CellState;
use objsearch_tests::{load_map, load_map_pixels, short_eval, third_party_maps, MapSet};

#[test]
fn every_shared_map_loads() {
    let Some(maps) = third_party_maps(MapSet::Shared, "every_shared_map_loads") else {
        return;
    };
    assert!(maps.len() >= 5, "{maps:?}");
    for yaml in maps {
        let w = load_map(&yaml, 0);
        let g = &w.grid;
        assert_eq!(g.resolution(), 0.30);
        assert!(g.len() <= objsearch_sim::HOST_CELLS);
        let f = g.reachable_count();
        assert!(f > 150, "{}: only {f} reachable cells", w.name);
        assert!(g.candidates().count() > 50, "{}", w.name);
        // The building extent from SOURCES.md is 10-19 m a side: 30-70 cells.
        assert!(
            (25..=70).contains(&g.width()) && (25..=70).contains(&g.height()),
            "{}: {}x{}",
            w.name,
            g.width(),
            g.height()
        );
        assert!(w.target(w.eval_target).is_some());
        for o in &w.objects {
            assert!(g.is_candidate(o.cell));
        }
        // Same seed, same objects.
        let again = load_map(&yaml, 0);
        assert_eq!(again.objects, w.objects);
    }
}

#[test]
fn a_short_eval_runs_on_a_real_map() {
    let Some(maps) = third_party_maps(MapSet::Shared, "a_short_eval_runs_on_a_real_map") else {
        return;
    };
    let yaml = maps
        .into_iter()
        .find(|p| p.to_string_lossy().contains("mh_amcl_lab"))
        .expect("mh_amcl_lab map");
    let ms = short_eval(load_map(&yaml, 0), 6, 3);
    assert_eq!(ms.len(), 2);
    assert!(ms.iter().any(|m| m.successes > 0), "{ms:?}");
}

/// Image size and metres per pixel of each large map, from
/// `maps-large/SOURCES.md`.
const LARGE: [(&str, usize, usize, f64); 4] = [
    ("nav2_warehouse", 1006, 1674, 0.03),
    ("nav2_depot", 604, 307, 0.05),
    ("aws_small_warehouse", 286, 423, 0.05),
    ("willow_full", 540, 587, 0.1),
];

#[test]
fn every_large_map_loads_at_native_resolution() {
    let Some(maps) = third_party_maps(MapSet::Large, "every_large_map_loads_at_native_resolution")
    else {
        return;
    };
    for &(name, w, h, res) in &LARGE {
        let yaml = maps
            .iter()
            .find(|p| {
                p.parent()
                    .and_then(|d| d.file_name())
                    .is_some_and(|d| d == name)
            })
            .unwrap_or_else(|| panic!("no {name}/*.yaml among {maps:?}"));
        let fine = load_map_pixels(yaml);
        assert_eq!((fine.width, fine.height), (w, h), "{name}");
        assert_eq!(fine.meta.resolution, res, "{name}");
        let count = |s: CellState| fine.cells.iter().filter(|&&c| c == s).count();
        let (free, occ) = (count(CellState::Free), count(CellState::Occupied));
        // Real floors: a good share of free pixels, walls a smaller one.
        assert!(
            free * 10 > w * h && occ * 100 > w * h && occ < free,
            "{name}: {free} free, {occ} occupied of {}",
            w * h
        );
    }
}

#[test]
fn every_large_map_loads_at_0_30_m_and_searches() {
    let Some(maps) = third_party_maps(
        MapSet::Large,
        "every_large_map_loads_at_0_30_m_and_searches",
    ) else {
        return;
    };
    // Grid sizes at 0.30 m, from `maps-large/SOURCES.md` (cropped to the
    // known area, plus a margin cell each side), all within the host capacity.
    for yaml in &maps {
        let w = load_map(yaml, 0);
        let g = &w.grid;
        assert_eq!(g.resolution(), 0.30);
        assert!(g.len() <= objsearch_sim::HOST_CELLS);
        assert!(
            g.reachable_count() > 500,
            "{}: {}",
            w.name,
            g.reachable_count()
        );
        assert_eq!(g.origin(), (0.0, 0.0), "map-local metres");
    }
    let willow = maps
        .iter()
        .find(|p| p.to_string_lossy().contains("willow"))
        .expect("willow_full");
    let w = load_map(willow, 0);
    assert!(w.grid.len() > 30_000 && w.grid.reachable_count() > 10_000);
    // The warehouse whose tv nobody found (issue 11): now placed where it can
    // be declared from, and looked around for, both methods find it.
    let yaml = maps
        .iter()
        .find(|p| p.to_string_lossy().contains("aws_small_warehouse"))
        .expect("aws_small_warehouse");
    let ms = short_eval(load_map(yaml, 0), 6, 2024);
    for m in &ms {
        assert!(m.successes >= 4, "{m:?}");
    }
}
