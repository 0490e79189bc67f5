//! Training is deterministic for a seed, whatever the thread count, and its
//! checkpoints resume; the decision-level environment plays BBDPS's episodes
//! exactly and pays the paper's reward.

use objsearch_core::nn::Variant;
use objsearch_core::policy::Method;
use objsearch_core::util::rng::Rng;
use objsearch_sim::episode::env::{EnvConfig, EnvError, SearchEnv, Start};
use objsearch_sim::episode::{run_episode, EpisodeConfig, Outcome};
use objsearch_sim::learn::train::{
    act, rollout, train, Checkpoint, CheckpointError, TrainConfig, TrainError,
};
use objsearch_sim::net::qnet::{FloatNet, HostNet};
use objsearch_sim::world::{office, World};
use std::sync::Arc;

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

fn base() -> EpisodeConfig {
    let mut base = EpisodeConfig::default();
    base.search.perception.temperature = 1.6;
    base
}

fn no_save(_: &Checkpoint) -> Result<(), String> {
    Ok(())
}

fn run(threads: usize, resume: Option<Checkpoint>, episodes: usize) -> Checkpoint {
    let w = office();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let c = TrainConfig { episodes, ..cfg() };
    pool.install(|| train(&w, &c, &base(), resume, &mut no_save, &mut |_| {}).unwrap())
}

#[test]
fn the_target_syncs_on_the_decision_clock_whatever_train_every_is() {
    // Acting at ε = 1 makes the episodes independent of the network, so both
    // runs collect the same decisions; only the gradient steps differ.
    let w = office();
    let go = |train_every: usize| {
        let c = TrainConfig {
            episodes: 12,
            eps_start: 1.0,
            eps_end: 1.0,
            target_update: 10,
            train_every,
            ..cfg()
        };
        train(&w, &c, &base(), None, &mut no_save, &mut |_| {}).unwrap()
    };
    let (a, b) = (go(2), go(8));
    assert_eq!(a.transitions, b.transitions);
    assert!(a.steps > 2 * b.steps, "steps {} vs {}", a.steps, b.steps);
    assert_eq!(a.syncs, b.syncs);
    // At most one sync per collected batch of 4 episodes, at least one per
    // 10 decisions' worth of batches that crossed a multiple.
    assert!(a.syncs >= 1 && a.syncs <= 3, "syncs {}", a.syncs);
    assert_ne!(a.target, FloatNet::new(Variant::Paper, 1));
}

#[test]
fn training_accepts_a_generated_floor_plan() {
    use objsearch_sim::maps::generate::{self, GenConfig};
    let w = generate::world(
        4,
        &GenConfig {
            max_side: 30,
            ..GenConfig::default()
        },
    )
    .unwrap();
    assert_eq!(w.training_targets.len(), 6);
    // A small plan has short episodes: more of them to pass the warm-up.
    let c = TrainConfig {
        episodes: 24,
        ..cfg()
    };
    let ck = train(&w, &c, &base(), None, &mut no_save, &mut |_| {}).unwrap();
    assert!(ck.steps > 0 && ck.transitions > 0, "{} steps", ck.steps);
    assert_eq!(ck.world, w.name);
}

#[test]
fn sync_counts_the_multiples_crossed() {
    use objsearch_sim::learn::train::syncs_due;
    assert_eq!(syncs_due(0, 9, 10), 0);
    assert_eq!(syncs_due(9, 10, 10), 1);
    assert_eq!(syncs_due(10, 19, 10), 0);
    assert_eq!(syncs_due(5, 31, 10), 3);
    assert_eq!(syncs_due(5, 5, 0), 0);
}

#[test]
fn same_seed_same_weights_for_any_thread_count() {
    let a = run(1, None, 8);
    let b = run(2, None, 8);
    assert!(a.steps > 0, "no training step was taken");
    assert_eq!(a.online, b.online);
    assert_eq!(a.target, b.target);
    assert_eq!(a.curve, b.curve);
    // The weights moved away from the initialisation.
    assert_ne!(a.online, FloatNet::new(Variant::Paper, 1));
}

#[test]
fn a_checkpoint_resumes_and_refuses_another_world() {
    let mut saved = Vec::new();
    let half = {
        let w = office();
        let c = TrainConfig {
            episodes: 4,
            ..cfg()
        };
        let mut save = |ck: &Checkpoint| -> Result<(), String> {
            saved.push(ck.episode);
            Ok(())
        };
        train(&w, &c, &base(), None, &mut save, &mut |_| {}).unwrap()
    };
    assert_eq!(saved, vec![4]);
    assert_eq!(half.episode, 4);
    // Through its JSON file, as `objsearch train --resume` reads it, also
    // with a batch before warm-up (no loss: `null`).
    let json = |c: &Checkpoint| serde_json::to_string(c).unwrap();
    let mut early = half.clone();
    early.curve[0].4 = None;
    assert_eq!(
        serde_json::from_str::<Checkpoint>(&json(&early)).unwrap(),
        early
    );
    let parsed: Checkpoint = serde_json::from_str(&json(&half)).unwrap();
    assert_eq!(parsed, half);
    let full = run(2, Some(parsed), 8);
    assert_eq!(full.episode, 8);
    assert!(full.steps >= half.steps);
    assert_eq!(full.curve[..half.curve.len()], half.curve[..]);
    let mut wrong = half;
    wrong.world = "apartment".into();
    let e = train(
        &office(),
        &cfg(),
        &EpisodeConfig::default(),
        Some(wrong),
        &mut no_save,
        &mut |_| {},
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            TrainError::Checkpoint {
                path: None,
                error: CheckpointError::World { .. }
            }
        ),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "the resumed checkpoint: field `world`: \"apartment\", this run trains \"office\""
    );
}

/// A checkpoint file in a fresh temporary directory.
fn write_checkpoint(name: &str, ck: &Checkpoint) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("objsearch-s4-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("checkpoint.json");
    std::fs::write(&path, serde_json::to_string(ck).unwrap()).unwrap();
    path
}

/// A default run (warm-up 1000 transitions) saves a curve whose losses are
/// all `null` (no training step yet); that file resumes.
#[test]
fn a_default_short_run_resumes_from_its_file() {
    let w = office();
    let c = TrainConfig {
        episodes: 4,
        ..TrainConfig::default()
    };
    let first = train(&w, &c, &base(), None, &mut no_save, &mut |_| {}).unwrap();
    assert_eq!(first.steps, 0);
    assert!(
        first.curve.iter().all(|p| p.4.is_none()),
        "{:?}",
        first.curve
    );
    let path = write_checkpoint("default", &first);
    assert!(std::fs::read_to_string(&path).unwrap().contains("null"));
    let read = Checkpoint::read(&path).unwrap();
    assert_eq!(read, first);
    let more = TrainConfig { episodes: 8, ..c };
    let resumed = train(&w, &more, &base(), Some(read), &mut no_save, &mut |_| {}).unwrap();
    assert_eq!(resumed.episode, 8);
    assert_eq!(resumed.curve[..first.curve.len()], first.curve[..]);
}

/// A damaged checkpoint (a short layer, 5 channels where 4 are expected,
/// an empty Adam state) is refused at load, naming the file and the field,
/// and also by `train` itself: nothing panics.
#[test]
fn a_damaged_checkpoint_is_refused_naming_the_field() {
    let w = office();
    let c = TrainConfig {
        episodes: 4,
        ..cfg()
    };
    let good = train(&w, &c, &base(), None, &mut no_save, &mut |_| {}).unwrap();
    let mut short = good.clone();
    short.online.w[3].truncate(100);
    let mut five = good.clone();
    five.target = FloatNet::new(Variant::Geodesic, 1);
    let mut five_online = good.clone();
    five_online.online = FloatNet::new(Variant::Geodesic, 1);
    let mut empty_adam = good.clone();
    empty_adam.adam.m.clear();
    empty_adam.adam.v.clear();
    let mut short_adam = good.clone();
    short_adam.adam.v[2].pop();
    let cases = [
        (
            "short",
            short,
            "online network: layer 3: w has 100 values, not",
        ),
        (
            "five",
            five,
            "target network has 5 channels, config.channels is 4",
        ),
        ("five-online", five_online, "online network has 5 channels"),
        ("adam", empty_adam, "adam.m: 0 arrays, expected 16"),
        ("adam-short", short_adam, "adam.v[2]:"),
    ];
    for (name, ck, words) in cases {
        let path = write_checkpoint(name, &ck);
        let e = Checkpoint::read(&path).unwrap_err();
        assert!(matches!(e, TrainError::Checkpoint { .. }), "{name}: {e:?}");
        let msg = e.to_string();
        assert!(msg.contains("checkpoint.json: "), "{name}: {msg}");
        assert!(msg.contains(words), "{name}: {msg}");
        let e = train(&w, &cfg(), &base(), Some(ck), &mut no_save, &mut |_| {}).unwrap_err();
        assert!(e.to_string().contains(words), "{name}: {e}");
    }
    assert_eq!(good.check(), Ok(()));
    // A number beyond f32's range loads as infinity and would save as
    // `null`, which no resume reads (found by the fuzzer): refused by field.
    let text = serde_json::to_string(&good).unwrap().replacen(
        "\"curve\":[",
        "\"curve\":[[9,0.5,1e39,0.5,null],",
        1,
    );
    let path = write_checkpoint("huge", &good);
    std::fs::write(&path, text).unwrap();
    let e = Checkpoint::read(&path).unwrap_err();
    assert!(
        e.to_string()
            .contains("field `curve[0]`: not a finite number"),
        "{e}"
    );
    let mut nan = good;
    nan.online.b[7][0] = f32::NAN;
    assert!(matches!(
        nan.check(),
        Err(CheckpointError::Net {
            field: "online",
            ..
        })
    ));
}

#[test]
fn a_failing_save_stops_training_with_its_reason() {
    let mut save = |_: &Checkpoint| -> Result<(), String> { Err("disk full".into()) };
    let c = TrainConfig {
        episodes: 4,
        ..cfg()
    };
    let e = train(&office(), &c, &base(), None, &mut save, &mut |_| {}).unwrap_err();
    assert!(e.to_string().contains("disk full"), "{e}");
}

fn env(w: &World) -> SearchEnv {
    let cfg = EnvConfig {
        episode: base(),
        ..EnvConfig::default()
    };
    SearchEnv::new(Arc::new(w.clone()), cfg)
}

/// The environment played greedily with a network is BBDPS with that
/// network: the same primitives, outcome and declared cell.
#[test]
fn a_greedy_rollout_is_the_bbdps_episode() {
    let w = office();
    let net = FloatNet::new(Variant::Paper, 5);
    let mut cfg = base();
    cfg.net = HostNet::Float(Arc::new(net.clone()));
    let mut env = env(&w);
    for seed in 0..3 {
        let start = Start::draw(&w, seed).unwrap();
        let first = env.reset_to(start).unwrap();
        let r = rollout(&mut env, first, &net, 0.0, &mut Rng::new(1)).unwrap();
        let native = run_episode(
            &w,
            Method::Bbdps,
            start.target,
            start.pose,
            start.seed,
            &cfg,
            None,
        );
        assert_eq!(r.result.outcome, native.outcome, "seed {seed}");
        assert_eq!(r.result.primitives, native.primitives, "seed {seed}");
        assert_eq!(r.result.found_cell, native.found_cell, "seed {seed}");
        assert_eq!(r.transitions.len() as u32, native.decisions, "seed {seed}");
    }
}

/// `r_t = −0.01 · n_prim + 1_succ` summed over an episode, with an ε-greedy
/// agent; only the last transition is terminal.
#[test]
fn rewards_pay_for_primitives_and_success() {
    let w = office();
    let net = FloatNet::new(Variant::Paper, 2);
    let mut env = env(&w);
    let first = env.reset(11).unwrap();
    let r = rollout(&mut env, first, &net, 0.5, &mut Rng::new(3)).unwrap();
    assert!(r.transitions.len() > 1, "{}", r.transitions.len());
    let bonus = if r.result.outcome == Outcome::Success {
        1.0
    } else {
        0.0
    };
    let expected = -0.01 * r.result.primitives as f32 + bonus;
    assert!((r.ret - expected).abs() < 1e-3, "{} vs {expected}", r.ret);
    let (last, rest) = r.transitions.split_last().unwrap();
    assert!(last.next.is_none());
    for (t, u) in rest.iter().zip(&r.transitions[1..]) {
        assert!(t.reward <= 0.0);
        assert_eq!(t.next.as_deref(), Some(&*u.state));
    }
    for t in &r.transitions {
        assert_eq!(t.state.tensor.len(), 4 * w.grid.len());
        assert!(t.state.admissible.contains(&t.action));
    }
}

#[test]
fn steps_need_a_decision_and_an_admissible_goal() {
    let w = office();
    let mut env = env(&w);
    assert_eq!(env.step(0), Err(EnvError::NoDecision));
    let s = env.reset(4).unwrap().expect("a first decision");
    let bad = (0..w.grid.len() as u16)
        .find(|c| !s.admissible.contains(c))
        .unwrap();
    assert!(matches!(
        env.step(bad),
        Err(EnvError::Inadmissible { goal, .. }) if goal == bad
    ));
    // The decision is still pending; a reset abandons it.
    let net = FloatNet::new(Variant::Paper, 2);
    let goal = act(
        &net,
        &s,
        w.grid.width() as usize,
        w.grid.height() as usize,
        0.0,
        &mut Rng::new(1),
    );
    assert!(env.step(goal).is_ok());
    let again = env.reset(4).unwrap().expect("a first decision");
    assert_eq!(again, s, "a reset to the same seed starts the same episode");
}
