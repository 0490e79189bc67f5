//! Criterion benchmarks: the full default eval is timed by the documented
//! command in the README (timings: `docs/results/eval.md`, "Speed"); here, one episode per method and world.

use criterion::{criterion_group, criterion_main, Criterion};
use objsearch_core::policy::Method;
use objsearch_sim::episode::{run_episode, EpisodeConfig};
use objsearch_sim::eval::{episode_seed, start_poses};
use objsearch_sim::world::{apartment, office};

fn episodes(c: &mut Criterion) {
    let cfg = EpisodeConfig::default();
    for w in [office(), apartment()] {
        let starts = start_poses(&w, w.eval_target, 4, 1, &cfg).unwrap();
        for m in [Method::Rws, Method::Pcss, Method::Bbums] {
            c.bench_function(&format!("episode/{}/{}", w.name, m.name()), |b| {
                b.iter(|| {
                    for (i, s) in starts.iter().enumerate() {
                        run_episode(&w, m, w.eval_target, *s, episode_seed(1, 0, i), &cfg, None);
                    }
                })
            });
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = episodes
}
criterion_main!(benches);
