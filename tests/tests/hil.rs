//! The firmware decides exactly like the in-process core: every primitive and
//! every `Found` cell, for all four methods, over the wire protocol. First
//! with the firmware application linked into the test over a simulated link
//! (also with 1% byte faults), then in QEMU's netduinoplus2 (the release
//! firmware ELF; this test builds it if it is missing).

use objsearch_core::policy::Method;
use objsearch_core::searcher::Step;
use objsearch_core::Pose;
use objsearch_sim::brain::{Brain, BrainError, Faults, InProcess, LinkBrain, Qemu, MAX_FAULT_RATE};
use objsearch_sim::episode::{run_episode_on, EpisodeConfig, EpisodeResult, TraceStep};
use objsearch_sim::eval::{episode_seed, start_poses};
use objsearch_sim::qnet::{int8_from_bytes, HostNet};
use objsearch_sim::world::{apartment, office, World};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn config(world: &str) -> EpisodeConfig {
    let mut c = EpisodeConfig::default();
    c.search.perception.temperature = 1.573;
    let bytes = std::fs::read(root().join(format!("weights/{world}.bin"))).unwrap();
    c.net = HostNet::Int8(Arc::new(int8_from_bytes(bytes).unwrap()));
    c
}

/// `(start, seed)` of the first `n` protocol episodes.
fn episodes(w: &World, n: usize, cfg: &EpisodeConfig) -> Vec<(Pose, u64)> {
    start_poses(w, w.eval_target, n, 2024, cfg)
        .unwrap()
        .into_iter()
        .enumerate()
        .map(|(i, s)| (s, episode_seed(2024, 0, i)))
        .collect()
}

fn run(
    w: &World,
    m: Method,
    (start, seed): (Pose, u64),
    cfg: &EpisodeConfig,
    remote: Option<&mut dyn Brain>,
) -> (Vec<Step>, EpisodeResult) {
    let mut trace: Vec<TraceStep> = Vec::new();
    let remote = remote.map(|r| Box::new(r) as Box<dyn Brain>);
    let (r, err) = run_episode_on(
        w,
        m,
        w.eval_target,
        start,
        seed,
        cfg,
        remote,
        Some(&mut trace),
    );
    assert!(err.is_none(), "{} {m:?}: {err:?}", w.name);
    (trace.into_iter().map(|t| t.step).collect(), r)
}

/// Compare `remote` against native on `n` episodes per method; returns the
/// number of steps compared.
fn parity(w: &World, n: usize, methods: &[Method], remote: &mut dyn Brain) -> usize {
    let cfg = config(&w.name);
    let mut steps = 0;
    for &m in methods {
        for (i, ep) in episodes(w, n, &cfg).into_iter().enumerate() {
            let (native, rn) = run(w, m, ep, &cfg, None);
            let (fw, rf) = run(w, m, ep, &cfg, Some(&mut *remote));
            assert_eq!(
                native.len(),
                fw.len(),
                "{} {m:?} episode {i}: lengths",
                w.name
            );
            for (k, (a, b)) in native.iter().zip(&fw).enumerate() {
                assert_eq!(a, b, "{} {m:?} episode {i} step {k}", w.name);
            }
            assert_eq!(rn.outcome, rf.outcome);
            assert_eq!(rn.primitives, rf.primitives);
            assert_eq!(rn.found_cell, rf.found_cell);
            assert_eq!(rn.distance.to_bits(), rf.distance.to_bits());
            // Counted on the MCU (cumulative `Stats.decisions`, per episode).
            assert_eq!(rn.decisions, rf.decisions, "{} {m:?} episode {i}", w.name);
            steps += native.len();
        }
    }
    steps
}

#[test]
fn firmware_in_process_decides_like_native() {
    for w in [office(), apartment()] {
        let mut brain = LinkBrain::new(InProcess::new(None).unwrap());
        let steps = parity(&w, 3, &Method::ALL, &mut brain);
        assert!(steps > 200, "{steps}");
        assert_eq!(brain.resends, 0);
        let s = brain.link.stats();
        assert_eq!(s.steps as usize, steps);
        assert_eq!(s.dropped_frames, 0);
    }
}

#[test]
fn one_percent_byte_faults_change_no_outcome() {
    let w = office();
    let faults = Faults {
        flip: 0.01,
        drop: 0.01,
        seed: 7,
    };
    let mut brain = LinkBrain::new(InProcess::new(Some(faults)).unwrap());
    brain.chunked = true;
    let mut steps = parity(&w, 2, &Method::ALL, &mut brain);
    // The apartment's map takes 9 chunks (the office's 3).
    steps += parity(&apartment(), 1, &Method::ALL, &mut brain);
    assert!(steps > 100, "{steps}");
    // Observations are 1-5 KiB, so most frames of any size see a fault.
    assert!(brain.link.faulted > 1000, "{}", brain.link.faulted);
    assert!(brain.resends > 100, "{}", brain.resends);
    let s = brain.link.stats();
    assert!(s.dropped_frames > 0 && s.retries > 0, "{s:?}");
}

/// Some episodes decide at all (RWS never does), so the decision comparison
/// in [`parity`] compares something.
#[test]
fn the_mcu_counts_decisions_per_episode() {
    let w = office();
    let cfg = config("office");
    let mut brain = LinkBrain::new(InProcess::new(None).unwrap());
    let mut per_episode = Vec::new();
    for ep in episodes(&w, 3, &cfg) {
        per_episode.push(
            run(&w, Method::Pcss, ep, &cfg, Some(&mut brain))
                .1
                .decisions,
        );
    }
    assert!(per_episode.iter().all(|&d| d > 0), "{per_episode:?}");
    // Per episode, not cumulative: they sum to the MCU's total.
    assert_eq!(
        per_episode.iter().sum::<u32>(),
        brain.link.stats().decisions
    );
}

/// The highest accepted fault rate finishes (the attempts grow with the
/// rate), and a higher one is refused up front with the reason.
#[test]
fn fault_rates_up_to_the_limit_finish_and_above_are_refused() {
    let faults = Faults::symmetric(MAX_FAULT_RATE, 3).unwrap();
    assert!(faults.attempts() > 1000, "{}", faults.attempts());
    let mut brain = LinkBrain::new(InProcess::new(Some(faults)).unwrap());
    brain.chunked = true;
    let steps = parity(&office(), 1, &[Method::Pcss, Method::Bbdps], &mut brain);
    assert!(
        steps > 10 && brain.resends > 100,
        "{steps} {}",
        brain.resends
    );
    assert_eq!(Faults::symmetric(0.0, 3).unwrap().attempts(), 200);
    for bad in [0.021, 0.3, -0.1, f32::NAN] {
        let e = Faults::symmetric(bad, 3).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("outside [0, 0.02]"), "{bad}: {msg}");
    }
}

#[test]
fn firmware_refuses_bbdps_without_its_weights() {
    let w = office();
    let mut cfg = config("office");
    let mut brain = LinkBrain::new(InProcess::new(None).unwrap());
    // A network the firmware does not carry: its CRC matches no blob.
    let mut bytes = std::fs::read(root().join("weights/office.bin")).unwrap();
    let body = bytes.len() - 4;
    bytes[10] ^= 0x01;
    let crc = objsearch_core::util::crc::crc32(&bytes[..body]);
    bytes[body..].copy_from_slice(&crc.to_le_bytes());
    if let Ok(n) = int8_from_bytes(bytes) {
        cfg.net = HostNet::Int8(Arc::new(n));
    }
    let ep = episodes(&w, 1, &cfg)[0];
    let remote = Box::new(&mut brain as &mut dyn Brain) as Box<dyn Brain>;
    let (r, err) = run_episode_on(
        &w,
        Method::Bbdps,
        w.eval_target,
        ep.0,
        ep.1,
        &cfg,
        Some(remote),
        None,
    );
    assert_eq!(r.outcome, objsearch_sim::episode::Outcome::Error);
    let err = err.unwrap();
    assert!(matches!(err, BrainError::Mcu(10)), "{err:?}"); // ErrorCode::NoWeights
    assert_eq!(
        err.to_string(),
        "the MCU answered: no valid weights with that CRC on the MCU (error code 10)"
    );
}

/// Build the release firmware into `target_dir` with `features` (a no-op
/// when it is up to date) and return its ELF.
fn build_firmware(target_dir: &Path, features: &[&str]) -> PathBuf {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut build = std::process::Command::new(cargo);
    build
        .current_dir(root())
        .args(["build", "-p", "objsearch-firmware", "--release"])
        .args(["--target", "thumbv7em-none-eabihf"])
        .arg("--target-dir")
        .arg(target_dir);
    if !features.is_empty() {
        build.arg("--features").arg(features.join(","));
    }
    let st = build
        .status()
        .expect("running cargo build for the firmware");
    assert!(st.success(), "firmware build failed");
    target_dir.join("thumbv7em-none-eabihf/release/objsearch-firmware")
}

/// The default release firmware ELF (the one `--brain qemu` runs).
fn firmware_elf() -> PathBuf {
    build_firmware(&root().join("target"), &[])
}

#[test]
fn qemu_firmware_decides_like_native() {
    let elf = firmware_elf();
    let log = std::env::temp_dir().join(format!("objsearch-hil-{}.log", std::process::id()));
    let qemu = Qemu::start(&elf, &log, Duration::from_secs(60)).unwrap();
    let mut brain = LinkBrain::new(qemu);
    let t0 = std::time::Instant::now();
    let mut steps = 0;
    for w in [office(), apartment()] {
        steps += parity(&w, 1, &Method::ALL, &mut brain);
    }
    let s = brain.stats().unwrap();
    eprintln!(
        "{steps} steps in {:.1} s; {s:?}",
        t0.elapsed().as_secs_f64()
    );
    // For scripts/memory-budget.sh (the stack high-water mark) and the README.
    let json = serde_json::json!({
        "steps": s.steps,
        "step_mean": s.step_total / s.steps.max(1) as u64,
        "step_max": s.step_max,
        "decisions": s.decisions,
        "decision_mean": s.decision_total / s.decisions.max(1) as u64,
        "decision_max": s.decision_max,
        "dqn_max": s.dqn_max,
        "stack_used": s.stack_used,
    })
    .to_string();
    std::fs::write(root().join("target/hil-stats.json"), json).unwrap();
    assert_eq!(s.steps as usize, steps);
    assert_eq!(brain.resends, 0);
    assert!(
        s.step_max > 0 && s.decision_max > 0 && s.dqn_max > 0,
        "{s:?}"
    );
    assert!(s.stack_used > 0);
    let exited = brain.link.stop();
    assert!(
        exited.is_none(),
        "QEMU exited by itself: {exited:?} (see {})",
        log.display()
    );
}

#[test]
fn a_panic_is_logged_and_exits_qemu_with_status_1() {
    // Its own target directory: the parity test runs the default ELF.
    let elf = build_firmware(&root().join("target/panic-test"), &["boot-panic-test"]);
    let mut child = objsearch_sim::brain::qemu_command(&elf)
        .args(["-serial", "null", "-serial", "null"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("qemu-system-arm");
    let t0 = std::time::Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("QEMU did not exit within 60 s after the panic");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(status.code(), Some(1), "{status:?}");
    // Something was logged (defmt frames over semihosting) before the exit.
    let mut out = Vec::new();
    std::io::Read::read_to_end(&mut child.stdout.take().unwrap(), &mut out).unwrap();
    assert!(out.len() > 20, "{} bytes of log", out.len());
}
