//! Every shared ROS map loads, resamples to 0.30 m, fits the host capacity,
//! has a navigable component and objects, and supports a short search.

use objsearch_core::policy::Method;
use objsearch_sim::episode::EpisodeConfig;
use objsearch_sim::eval::{evaluate, EvalSpec, MethodSpec};
use objsearch_sim::rosmap::load_world;
use objsearch_tests::shared_maps;

#[test]
fn every_shared_map_loads() {
    let maps = shared_maps();
    assert!(maps.len() >= 5, "{maps:?}");
    for yaml in maps {
        let w = load_world(&yaml, 0).unwrap_or_else(|e| panic!("{e}"));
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
        let again = load_world(&yaml, 0).unwrap();
        assert_eq!(again.objects, w.objects);
    }
}

#[test]
fn a_short_eval_runs_on_a_real_map() {
    let yaml = shared_maps()
        .into_iter()
        .find(|p| p.to_string_lossy().contains("mh_amcl_lab"))
        .expect("mh_amcl_lab map");
    let w = load_world(&yaml, 0).unwrap();
    let t = w.eval_target;
    let worlds = vec![(w, t)];
    let spec = EvalSpec {
        worlds: &worlds,
        methods: &[
            MethodSpec::plain(Method::Pcss),
            MethodSpec::plain(Method::Bbums),
        ],
        episodes: 6,
        seed: 3,
        cfg: EpisodeConfig::default(),
        brain: Default::default(),
    };
    let r = evaluate(&spec, &|| {}).unwrap();
    let ms = &r.worlds[0].methods;
    assert_eq!(ms.len(), 2);
    assert!(ms.iter().any(|m| m.successes > 0), "{ms:?}");
}
