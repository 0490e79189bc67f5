//! The evaluation harness end to end: calibration, determinism across thread
//! counts, and the baselines' ordering on a small office eval.

use objsearch_core::policy::Method;
use objsearch_sim::episode::EpisodeConfig;
use objsearch_sim::eval::{evaluate, EvalResult, EvalSpec, MethodSpec};
use objsearch_sim::world::calibrate::calibrate;
use objsearch_sim::world::sensor::SensorConfig;
use objsearch_sim::world::{apartment, office};

#[test]
fn calibration_recovers_the_hidden_temperature() {
    for hidden in [1.6f32, 2.5] {
        let sensor = SensorConfig {
            true_temperature: hidden,
            ..SensorConfig::default()
        };
        let c = calibrate(&[office(), apartment()], &sensor, 2500, 11).unwrap();
        assert!(
            (c.temperature - hidden).abs() < 0.1 * hidden,
            "fitted {} for hidden {hidden}",
            c.temperature
        );
        assert!(c.ece_after < c.ece_before, "{c:?}");
        assert!(c.nll_after <= c.nll_before);
    }
}

fn run(threads: usize, episodes: usize, methods: &[Method]) -> EvalResult {
    let worlds = vec![(office(), 62u8)];
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let mut cfg = EpisodeConfig::default();
    cfg.search.perception.temperature = 1.6;
    let methods: Vec<MethodSpec> = methods.iter().map(|&m| MethodSpec::plain(m)).collect();
    pool.install(|| {
        let spec = EvalSpec {
            worlds: &worlds,
            methods: &methods,
            episodes,
            seed: 5,
            cfg,
            brain: Default::default(),
        };
        evaluate(&spec, &|| {}).unwrap()
    })
}

fn strip(mut r: EvalResult) -> EvalResult {
    for (_, _, _, e) in r.episodes.iter_mut() {
        e.wall = 0.0;
    }
    for w in r.worlds.iter_mut() {
        for m in w.methods.iter_mut() {
            m.wall_time_s = 0.0;
        }
    }
    r
}

#[test]
fn results_do_not_depend_on_thread_count() {
    let methods = [Method::Rws, Method::Pcss, Method::Bbums];
    let a = strip(run(1, 8, &methods));
    let b = strip(run(2, 8, &methods));
    let c = strip(run(3, 8, &methods));
    assert_eq!(a, b);
    assert_eq!(a, c);
    assert_eq!(a.episodes.len(), 24);
}

#[test]
fn belief_and_sweep_beat_random_walk_in_the_office() {
    let r = run(2, 30, &[Method::Rws, Method::Pcss, Method::Bbums]);
    let sr = |name: &str| {
        r.worlds[0]
            .methods
            .iter()
            .find(|m| m.method == name)
            .unwrap()
            .sr
    };
    assert!(
        sr("pcss") > sr("rws") + 0.2,
        "pcss {} rws {}",
        sr("pcss"),
        sr("rws")
    );
    assert!(
        sr("bbums") > sr("rws") + 0.2,
        "bbums {} rws {}",
        sr("bbums"),
        sr("rws")
    );
    // Joint-success bookkeeping is consistent.
    let joint = r.worlds[0].methods[0].joint.episodes;
    assert!(r.worlds[0]
        .methods
        .iter()
        .all(|m| m.joint.episodes == joint && m.successes >= joint));
}
