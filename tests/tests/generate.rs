//! `objsearch generate`'s floor plans: deterministic per seed, within the
//! size range, every free cell reachable, every tracked class once on a
//! candidate cell; the written files load as the same world as
//! `generated:SEED`; eval and training accept them; a damaged objects file
//! is refused with the object and field named.

use objsearch_core::CellState;
use objsearch_sim::maps::generate::{self, GenConfig};
use objsearch_sim::maps::rosmap::{self, MapOptions};
use objsearch_sim::world::World;
use objsearch_tests::short_eval;
use std::path::PathBuf;

const SEEDS: [u64; 5] = [0, 1, 2, 3, 4];

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn same_world(a: &World, b: &World) {
    assert_eq!(a.grid.digest(), b.grid.digest(), "{} vs {}", a.name, b.name);
    assert_eq!(a.objects.len(), b.objects.len());
    for (x, y) in a.objects.iter().zip(&b.objects) {
        assert_eq!((x.class, x.cell), (y.class, y.cell));
        assert!((x.z - y.z).abs() < 1e-6);
    }
    assert_eq!(a.eval_target, b.eval_target);
    assert_eq!(a.training_targets, b.training_targets);
}

#[test]
fn plans_are_deterministic_connected_and_hold_every_target_once() {
    let cfg = GenConfig::default();
    let mut digests = Vec::new();
    for seed in SEEDS {
        let f = generate::generate(seed, &cfg).unwrap();
        let g = generate::generate(seed, &cfg).unwrap();
        assert_eq!(f.cells, g.cells, "seed {seed}");
        assert_eq!(f.objects, g.objects, "seed {seed}");
        assert!((15..=128).contains(&f.width) && (15..=128).contains(&f.height));
        let w = generate::floor_world(&f).unwrap();
        // Every free cell is reachable from every other.
        let free = (0..w.grid.len()).filter(|&i| w.grid.is_free(i)).count();
        assert_eq!(w.grid.reachable_count(), free, "seed {seed}");
        assert!(free >= 100, "seed {seed}: {free} free cells");
        for &t in objsearch_sim::TRACKED.iter() {
            let o = w
                .target(t)
                .unwrap_or_else(|| panic!("seed {seed}: class {t} not exactly once"));
            assert!(w.grid.is_candidate(o.cell));
        }
        assert_eq!(w.eval_target, 62);
        // Furniture, walls and unknown all occur; rooms have doors.
        let count = |s: CellState| f.cells.iter().filter(|&&c| c == s).count();
        assert!(count(CellState::Occupied) > 0 && count(CellState::Unknown) > 0);
        assert!(
            f.rooms.len() >= 2 || f.width * f.height < 900,
            "seed {seed}: {} rooms",
            f.rooms.len()
        );
        assert!(
            w.objects.len() > objsearch_sim::TRACKED.len(),
            "seed {seed}: no distractors"
        );
        digests.push(w.grid.digest());
    }
    digests.sort_unstable();
    digests.dedup();
    assert_eq!(digests.len(), SEEDS.len(), "two seeds drew the same map");
}

#[test]
fn written_files_load_as_the_generated_world_and_search() {
    let dir = scratch("generate-files");
    let cfg = GenConfig {
        max_side: 60,
        ..GenConfig::default()
    };
    for seed in [3u64, 11] {
        let f = generate::generate(seed, &cfg).unwrap();
        let written = generate::write(&f, &dir).unwrap();
        assert!(written.png.exists());
        let loaded = rosmap::load_world_with(&written.yaml, &MapOptions::default()).unwrap();
        same_world(&loaded, &generate::floor_world(&f).unwrap());
        // A short protocol eval runs and finds the tv sometimes.
        let ms = short_eval(loaded, 6, 1);
        assert!(ms.iter().any(|m| m.successes > 0), "seed {seed}: {ms:?}");
    }
}

#[test]
fn a_damaged_objects_file_is_refused_naming_the_object() {
    let dir = scratch("generate-bad");
    let f = generate::generate(
        5,
        &GenConfig {
            max_side: 40,
            ..GenConfig::default()
        },
    )
    .unwrap();
    let written = generate::write(&f, &dir).unwrap();
    let objects = rosmap::objects_path(&written.yaml);
    let text = std::fs::read_to_string(&objects).unwrap();
    let cases = [
        (text.replace("\"tv\"", "\"tvv\""), "objects["),
        (
            text.replacen("\"x\":", "\"_x\":1,\"x\":", 1),
            "unknown field",
        ),
        (
            text.replacen("\"eval_target\":\"tv\"", "\"eval_target\":\"chair\"", 1),
            "eval_target",
        ),
    ];
    for (bad, want) in cases {
        std::fs::write(&objects, &bad).unwrap();
        let e = rosmap::load_world_with(&written.yaml, &MapOptions::default()).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(want) && msg.contains("objects.json"), "{msg}");
    }
}
