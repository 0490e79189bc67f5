//! Training is deterministic for a seed, whatever the thread count, and its
//! checkpoints resume.

use objsearch_sim::episode::EpisodeConfig;
use objsearch_sim::train::{train, Checkpoint, TrainConfig};
use objsearch_sim::world::office;

fn cfg() -> TrainConfig {
    TrainConfig {
        episodes: 8,
        batch: 8,
        warmup: 16,
        buffer: 200,
        collect: 4,
        train_every: 4,
        checkpoint_every: 4,
        ..Default::default()
    }
}

fn run(threads: usize, resume: Option<Checkpoint>, episodes: usize) -> Checkpoint {
    let w = office();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let mut base = EpisodeConfig::default();
    base.search.perception.temperature = 1.6;
    let c = TrainConfig { episodes, ..cfg() };
    pool.install(|| train(&w, &c, &base, resume, &mut |_| Ok(()), &mut |_| {}).unwrap())
}

#[test]
fn same_seed_same_weights_for_any_thread_count() {
    let a = run(1, None, 8);
    let b = run(2, None, 8);
    assert!(a.steps > 0, "no training step was taken");
    assert_eq!(a.online, b.online);
    assert_eq!(a.curve, b.curve);
    // The weights moved away from the initialisation.
    assert_ne!(
        a.online,
        objsearch_sim::qnet::FloatNet::new(objsearch_core::nn::Variant::Paper, 1)
    );
}

#[test]
fn a_checkpoint_resumes_and_refuses_another_world() {
    let half = run(2, None, 4);
    assert_eq!(half.episode, 4);
    let full = run(2, Some(half.clone()), 8);
    assert_eq!(full.episode, 8);
    assert!(full.steps >= half.steps);
    let mut wrong = half;
    wrong.world = "apartment".into();
    let w = office();
    let e = train(
        &w,
        &cfg(),
        &EpisodeConfig::default(),
        Some(wrong),
        &mut |_| Ok(()),
        &mut |_| {},
    )
    .unwrap_err();
    assert!(e.contains("apartment"), "{e}");
}
