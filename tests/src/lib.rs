//! Shared helpers for the end-to-end tests in `tests/tests/`: the map
//! fixtures the project draws itself ([`fixtures`]), the third-party map
//! folders named by environment variables, and the one place the tests call
//! the ROS map loader.

pub mod encode;
pub mod fixtures;

use objsearch_core::policy::Method;
use objsearch_sim::episode::EpisodeConfig;
use objsearch_sim::eval::{evaluate, EvalSpec, MethodResult, MethodSpec};
use objsearch_sim::maps::rosmap::{load_fine, load_world, FineMap};
use objsearch_sim::world::World;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A folder of third-party ROS maps, named by an environment variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapSet {
    /// `OBJSEARCH_MAPS`: the five building maps (`../shared/maps` in CI).
    Shared,
    /// `OBJSEARCH_MAPS_LARGE`: the larger floors (`../shared/maps-large` in CI).
    Large,
}

impl MapSet {
    /// The environment variable naming the folder.
    pub fn var(self) -> &'static str {
        match self {
            MapSet::Shared => "OBJSEARCH_MAPS",
            MapSet::Large => "OBJSEARCH_MAPS_LARGE",
        }
    }
}

/// The map YAML files (`<dir>/<map>/*.yaml`, sorted) of a third-party set,
/// or `None` when its variable is unset or empty: the test then prints that
/// it was skipped and passes. Panics if the variable names a folder that is
/// missing or holds no map, so a CI run that sets it cannot pass without
/// its data.
pub fn third_party_maps(set: MapSet, test: &str) -> Option<Vec<PathBuf>> {
    let var = set.var();
    let Some(dir) = std::env::var_os(var).filter(|v| !v.is_empty()) else {
        skipped(
            test,
            &format!("{var} is not set (it names the folder of those maps)"),
        );
        return None;
    };
    let dir = PathBuf::from(dir);
    let entries = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{var} = {}: cannot read the folder: {e}", dir.display()));
    let mut out = Vec::new();
    for e in entries.flatten() {
        if e.path().is_dir() {
            for f in std::fs::read_dir(e.path()).into_iter().flatten().flatten() {
                let p = f.path();
                if p.extension().is_some_and(|x| x == "yaml") {
                    out.push(p);
                }
            }
        }
    }
    out.sort();
    assert!(
        !out.is_empty(),
        "{var} = {}: no <map>/*.yaml in it",
        dir.display()
    );
    Some(out)
}

/// Say on the terminal that `test` was skipped and why. Written to stderr
/// directly, past the test harness's output capture, so it shows in a
/// normal `cargo test` run.
pub fn skipped(test: &str, why: &str) {
    let _ = writeln!(std::io::stderr(), "skipped: {test}: {why}");
}

/// Load a ROS map as a world with objects from `object_seed`; panics with the
/// loader's message. (The tests' only call of `load_world`.)
pub fn load_map(yaml: &Path, object_seed: u64) -> World {
    try_load_map(yaml, object_seed).unwrap_or_else(|e| panic!("{e}"))
}

/// Load a ROS map as a world; the loader's error as text.
pub fn try_load_map(yaml: &Path, object_seed: u64) -> Result<World, String> {
    load_world(yaml, object_seed).map_err(|e| e.to_string())
}

/// Load a ROS map at its native resolution; panics with the loader's message.
/// (The tests' only call of `load_fine`.)
pub fn load_map_pixels(yaml: &Path) -> FineMap {
    load_fine(yaml).unwrap_or_else(|e| panic!("{e}"))
}

/// A short evaluation on one world: `episodes` episodes of PCSS and of BBUMS
/// for its evaluation target, from `seed`; one result per method.
pub fn short_eval(world: World, episodes: usize, seed: u64) -> Vec<MethodResult> {
    let t = world.eval_target;
    let worlds = vec![(world, t)];
    let spec = EvalSpec {
        worlds: &worlds,
        methods: &[
            MethodSpec::plain(Method::Pcss),
            MethodSpec::plain(Method::Bbums),
        ],
        episodes,
        seed,
        cfg: EpisodeConfig::default(),
        brain: Default::default(),
    };
    let mut r = evaluate(&spec, &|| {}).unwrap_or_else(|e| panic!("{e}"));
    r.worlds.remove(0).methods
}
