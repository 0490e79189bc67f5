//! The firmware decides exactly like the in-process core: every primitive and
//! every `Found` cell, for all four methods, over the wire protocol. First
//! with the firmware application linked into the test over a simulated link
//! (also with 1% byte faults), then in QEMU on both boards: the f405's ELF
//! in `netduinoplus2` (office and apartment) and the m7's in `mps2-an500`
//! (a generated floor plan larger than the f405 holds, so every clone tests
//! both boards; with `OBJSEARCH_MAPS_LARGE` also willow_full in process);
//! this test builds the release ELFs if they are missing. A map larger than
//! a board holds is refused in words.

use objsearch_core::policy::Method;
use objsearch_core::searcher::Step;
use objsearch_core::Pose;
use objsearch_sim::brain::boards::{Board, Quantity};
use objsearch_sim::brain::{Brain, BrainError, Faults, InProcess, LinkBrain, Qemu, MAX_FAULT_RATE};
use objsearch_sim::episode::{run_episode_on, EpisodeConfig, EpisodeResult, TraceStep};
use objsearch_sim::eval::{
    episode_seed, evaluate, start_poses, BrainSpec, EvalError, EvalSpec, MethodSpec,
};
use objsearch_sim::maps::generate::{self, GenConfig};
use objsearch_sim::net::qnet::{int8_from_bytes, HostNet};
use objsearch_sim::net::store::WeightsStore;
use objsearch_sim::world::{apartment, office, World};
use objsearch_tests::{load_map, third_party_maps, MapSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The eval configuration for `world`, with its committed int8 network when
/// `weights/` has one (the built-in worlds; not the ROS maps).
fn config(world: &World) -> EpisodeConfig {
    let mut c = EpisodeConfig::default();
    c.search.perception.temperature = 1.573;
    let store = WeightsStore::new(root().join("weights"));
    if store.has_int8(world, objsearch_core::nn::Variant::Paper) {
        let path = root().join(format!("weights/{}.bin", world.weights_name));
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        c.net = HostNet::Int8(Arc::new(int8_from_bytes(bytes).unwrap()));
    }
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
    let cfg = config(w);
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
    let cfg = config(&w);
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
    let mut cfg = config(&w);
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

/// Build the release firmware into `target_dir` with the default features
/// off and `features` on (a no-op when it is up to date) and return its ELF.
fn build_firmware(target_dir: &Path, features: &[&str]) -> PathBuf {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut build = std::process::Command::new(cargo);
    build
        .current_dir(root())
        .args(["build", "-p", "objsearch-firmware", "--release"])
        .args(["--target", "thumbv7em-none-eabihf", "--no-default-features"])
        .arg("--target-dir")
        .arg(target_dir)
        .arg("--features")
        .arg(features.join(","));
    let st = build
        .status()
        .expect("running cargo build for the firmware");
    assert!(st.success(), "firmware build failed");
    target_dir.join("thumbv7em-none-eabihf/release/objsearch-firmware")
}

/// A board's release firmware ELF, where `--brain qemu --board <board>` runs
/// it (`Board::default_elf`: the f405's in `target/`, the m7's in
/// `target/m7/`).
fn firmware_elf(board: Board) -> PathBuf {
    let target = root().join("target");
    let dir = match board.target_subdir() {
        Some(sub) => target.join(sub),
        None => target.clone(),
    };
    let elf = build_firmware(&dir, &board.features().split(',').collect::<Vec<_>>());
    assert_eq!(elf, board.elf_in(&target));
    elf
}

/// Parity in QEMU on `board` over `runs` (world, methods, episodes each);
/// writes the firmware's measurements to `target/hil-stats-<board>.json`
/// (the stack high-water mark for `scripts/memory-budget.sh`, the
/// instruction counts in docs/results/firmware-instructions.md).
fn qemu_parity(board: Board, runs: &[(World, Vec<Method>)]) {
    let elf = firmware_elf(board);
    let log =
        std::env::temp_dir().join(format!("objsearch-hil-{board}-{}.log", std::process::id()));
    let qemu = Qemu::start(board, &elf, &log, Duration::from_secs(60)).unwrap();
    let mut brain = LinkBrain::for_board(qemu, board);
    // The MCU reports the capacity it was compiled for: the board's.
    let cap = brain.capacity().unwrap();
    assert_eq!(
        (cap.cells, cap.candidates, cap.clusters, cap.dqn_scratch),
        {
            let c = board.capacity();
            (c.cells, c.candidates, c.clusters, c.dqn_scratch)
        },
        "{board}"
    );
    let t0 = std::time::Instant::now();
    let mut steps = 0;
    for (w, methods) in runs {
        steps += parity(w, 1, methods, &mut brain);
    }
    let s = brain.stats().unwrap();
    eprintln!(
        "{board}: {steps} steps in {:.1} s; {s:?}",
        t0.elapsed().as_secs_f64()
    );
    let json = serde_json::json!({
        "board": board.name(),
        "worlds": runs.iter().map(|(w, _)| w.name.clone()).collect::<Vec<_>>(),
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
    std::fs::write(root().join(format!("target/hil-stats-{board}.json")), json).unwrap();
    assert_eq!(s.steps as usize, steps);
    assert_eq!(brain.resends, 0);
    let bbdps = runs.iter().any(|(_, ms)| ms.contains(&Method::Bbdps));
    assert!(
        s.step_max > 0 && s.decision_max > 0 && (s.dqn_max > 0) == bbdps,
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

/// The f405 in `netduinoplus2`: one episode per method on the office and the
/// apartment, all four methods.
#[test]
fn qemu_firmware_decides_like_native_on_f405() {
    qemu_parity(
        Board::F405,
        &[
            (office(), Method::ALL.to_vec()),
            (apartment(), Method::ALL.to_vec()),
        ],
    );
}

/// A `maps-large` floor by folder name.
fn large_map(test: &str, folder: &str) -> Option<World> {
    let maps = third_party_maps(MapSet::Large, test)?;
    let yaml = maps
        .iter()
        .find(|p| p.parent().and_then(|d| d.file_name()) == Some(std::ffi::OsStr::new(folder)))
        .unwrap_or_else(|| panic!("OBJSEARCH_MAPS_LARGE has {folder}/"));
    Some(load_map(yaml, 0))
}

/// Seed of [`m7_floor`]: of the first sixteen seeds with sides 70 to 80,
/// one whose first protocol episodes of PCSS and BBUMS are short (132 and
/// 62 steps; RWS takes 1 418), which keeps the QEMU run near a minute.
const M7_FLOOR_SEED: u64 = 6;

/// The m7's map on every clone: `generated:6` with sides of 70 to 80
/// cells (76 x 82 = 6 232), more than the f405's 64 x 64 = 4 096 and within
/// the m7's 200 x 200, so it is the m7 (never the f405) that these tests
/// exercise; from the project's own generator, no third-party map needed.
fn m7_floor() -> World {
    let gen = GenConfig {
        min_side: 70,
        max_side: 80,
        ..GenConfig::default()
    };
    let w = generate::world(M7_FLOOR_SEED, &gen).unwrap();
    let cells = w.grid.width() as usize * w.grid.height() as usize;
    assert!(
        cells > Board::F405.capacity().cells && cells <= Board::M7.capacity().cells,
        "{} has {cells} cells",
        w.name
    );
    w
}

/// The m7's application in process (the firmware library on the host, the
/// same code the MCU runs) on [`m7_floor`] (PCSS and BBUMS) and, with
/// `OBJSEARCH_MAPS_LARGE`, on willow_full, 182 x 198 cells (BBUMS): two
/// episodes each, the same outcomes, primitives and found cells as native
/// (the `eval --brain firmware --board m7` command of
/// docs/guide/firmware.md).
#[test]
fn m7_in_process_decides_like_native_on_willow_full() {
    let mut brain = LinkBrain::for_board(InProcess::on(Board::M7, None).unwrap(), Board::M7);
    let steps = parity(&m7_floor(), 2, &[Method::Pcss, Method::Bbums], &mut brain);
    assert!(steps > 200, "{steps}");
    assert_eq!(brain.resends, 0);
    let Some(w) = large_map(
        "m7_in_process_decides_like_native_on_willow_full",
        "willow_full",
    ) else {
        return;
    };
    let cells = w.grid.width() as usize * w.grid.height() as usize;
    assert!(
        cells > 36_000 && cells <= Board::M7.capacity().cells,
        "{cells}"
    );
    let steps = parity(&w, 2, &[Method::Bbums], &mut brain);
    assert!(steps > 1000, "{steps}");
    assert_eq!(brain.resends, 0);
}

/// The m7 in `mps2-an500`: one episode of PCSS and of BBUMS on
/// [`m7_floor`], more cells than the f405 holds. RWS is left out (its
/// first episode there is 1 418 steps, most of a QEMU run's time; the f405
/// runs it), and BBDPS too: the firmware carries only the built-in worlds'
/// networks, none for a generated map.
#[test]
fn qemu_firmware_decides_like_native_on_m7() {
    qemu_parity(
        Board::M7,
        &[(m7_floor(), vec![Method::Pcss, Method::Bbums])],
    );
}

/// A world of `w x h` cells (a walled hall with a tv on the north wall), to
/// exceed a board's capacity without third-party maps.
fn hall(w: usize, h: usize) -> World {
    let mut text = String::new();
    for r in 0..h {
        for c in 0..w {
            let wall = r == 0 || c == 0 || r == h - 1 || c == w - 1;
            text.push(if wall { '#' } else { '.' });
        }
        text.push('\n');
    }
    World::from_text("hall", &text, &[("tv", 0, w / 2, 1.2)], &["tv"], "tv").unwrap()
}

/// `eval --brain firmware --board f405` on a map larger than the f405 holds
/// stops before any episode with the sizes in words, not an MCU error code;
/// the m7 runs the same map. The MCU itself refuses it the same way when a
/// host skips the check (`LinkBrain` asks `QueryCapacity` first).
#[test]
fn a_map_larger_than_the_board_is_refused_in_words() {
    let big = hall(80, 60);
    let worlds = vec![(big.clone(), big.eval_target)];
    let methods = [MethodSpec::plain(Method::Pcss)];
    let spec = |board| EvalSpec {
        worlds: &worlds,
        methods: &methods,
        episodes: 1,
        seed: 2024,
        cfg: config(&big),
        brain: BrainSpec::Firmware {
            board,
            faults: None,
        },
    };
    let e = evaluate(&spec(Board::F405), &|| {}).unwrap_err();
    assert!(
        matches!(e, EvalError::TooLarge(ref c) if c.quantity == Quantity::Cells),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "map hall has 4800 cells; board f405 holds 4096"
    );
    let r = evaluate(&spec(Board::M7), &|| {}).unwrap();
    assert_eq!(r.worlds[0].methods[0].episodes, 1);

    // Straight to the in-process f405 firmware, past the host's check.
    let mut brain = LinkBrain::for_board(InProcess::on(Board::F405, None).unwrap(), Board::F405);
    let cfg = config(&big);
    let ep = episodes(&big, 1, &cfg)[0];
    let remote = Box::new(&mut brain as &mut dyn Brain) as Box<dyn Brain>;
    let (_, err) = run_episode_on(
        &big,
        Method::Pcss,
        big.eval_target,
        ep.0,
        ep.1,
        &cfg,
        Some(remote),
        None,
    );
    let err = err.expect("the f405 cannot hold 4800 cells");
    assert!(matches!(err, BrainError::TooLarge(_)), "{err:?}");
    assert_eq!(
        err.to_string(),
        "map hall has 4800 cells; board f405 holds 4096"
    );
}

#[test]
fn a_panic_is_logged_and_exits_qemu_with_status_1() {
    // Its own target directory: the parity test runs the default ELF.
    let elf = build_firmware(
        &root().join("target/panic-test"),
        &["board-f405", "semihosting", "boot-panic-test"],
    );
    let mut child = objsearch_sim::brain::qemu_command(Board::F405, &elf)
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
