//! `objsearch`: the host CLI. Thin over the library: parse, call, print.

use clap::{Parser, Subcommand};
use objsearch_core::policy::Method;
use objsearch_sim::calibrate::{calibrate, Calibration};
use objsearch_sim::episode::{run_episode, Episode, EpisodeConfig, TraceStep};
use objsearch_sim::eval::{
    episode_seed, episodes_csv, evaluate, mcu_table, start_poses, tables, BrainSpec, EvalSpec,
    MethodSpec,
};
use objsearch_sim::qnet::{int8_from_bytes, FloatNet, HostNet};
use objsearch_sim::render::render;
use objsearch_sim::world::World;
use objsearch_sim::{rosmap, TRACKED};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Default calibration file, written by `objsearch calibrate`.
const CALIBRATION: &str = "config/calibration.json";

/// Greedy episodes whose decisions calibrate int8 activation scales.
const CALIBRATION_EPISODES: usize = 200;

#[derive(Parser)]
#[command(
    name = "objsearch",
    about = "Object search with a Dirichlet belief and cluster goals (BBDPS paper), simulated"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(clap::Args, Clone)]
struct Common {
    /// Calibration file with the softmax temperature.
    #[arg(long, default_value = CALIBRATION)]
    calibration: PathBuf,
    /// Target class (COCO name); default: the world's held-out eval target.
    #[arg(long)]
    target: Option<String>,
    /// Seed for objects on ROS maps.
    #[arg(long, default_value_t = 0)]
    object_seed: u64,
}

/// Which episode of the eval protocol to run.
#[derive(clap::Args, Clone)]
struct EpisodeArgs {
    #[arg(long, default_value = "office")]
    world: String,
    /// rws, pcss, bbums, bbdps, bbdps-geodesic5, bbdps-float, …
    #[arg(long, default_value = "bbums")]
    method: String,
    /// Episode index in the eval protocol (start pose and seed).
    #[arg(long, default_value_t = 0)]
    index: usize,
    #[arg(long, default_value_t = 2024)]
    seed: u64,
    #[arg(long, default_value = "weights")]
    weights: PathBuf,
    #[command(flatten)]
    common: Common,
}

/// Everything to start one protocol episode.
struct EpisodeSetup {
    world: World,
    target: u8,
    method: Method,
    start: objsearch_core::Pose,
    seed: u64,
    cfg: EpisodeConfig,
}

fn episode_setup(a: &EpisodeArgs) -> Result<EpisodeSetup, String> {
    let mut cfg = episode_config(&a.common.calibration)?;
    let world = load_world(&a.world, a.common.object_seed)?;
    let target = target_of(&world, &a.common.target)?;
    let worlds = vec![(world, target)];
    let spec = method_spec(&a.method, &worlds, &a.weights)?;
    cfg.net = spec.nets.first().cloned().unwrap_or(HostNet::None);
    let (world, target) = worlds.into_iter().next().ok_or("no world")?;
    let starts = start_poses(&world, target, a.index + 1, a.seed, &cfg)?;
    Ok(EpisodeSetup {
        start: starts[a.index],
        seed: episode_seed(a.seed, 0, a.index),
        world,
        target,
        method: spec.method,
        cfg,
    })
}

#[derive(Subcommand)]
enum Cmd {
    /// Run the paper's evaluation protocol and print its tables.
    Eval {
        /// World: office, apartment, or a ROS map YAML (repeatable).
        #[arg(long = "world")]
        worlds: Vec<String>,
        /// Method: rws, pcss, bbums, bbdps (repeatable).
        #[arg(long = "method")]
        methods: Vec<String>,
        /// Episodes per world.
        #[arg(long, default_value_t = 100)]
        episodes: usize,
        /// Seed.
        #[arg(long, default_value_t = 2024)]
        seed: u64,
        /// Output directory for results.json and episodes.csv.
        #[arg(long, default_value = "out/eval")]
        out: PathBuf,
        /// Where BBDPS weights live: `<dir>/<world>.bin` (int8) for `bbdps`,
        /// `<dir>/<world>-geodesic5.bin` for `bbdps-geodesic5`, and
        /// `<dir>/<world>.float.json` for `bbdps-float`.
        #[arg(long, default_value = "weights")]
        weights: PathBuf,
        /// Who decides: `native` (the core in-process), `firmware` (the
        /// firmware app in-process over a simulated serial link) or `qemu`
        /// (the firmware ELF in qemu-system-arm's netduinoplus2).
        #[arg(long, default_value = "native")]
        brain: String,
        /// Firmware ELF for `--brain qemu`.
        #[arg(long, default_value = objsearch_sim::brain::DEFAULT_ELF)]
        elf: PathBuf,
        /// Byte fault rate on the simulated link of `--brain firmware`: each
        /// byte is flipped with this probability and dropped with it.
        #[arg(long, default_value_t = 0.0)]
        link_faults: f32,
        #[command(flatten)]
        common: Common,
    },
    /// Train the BBDPS DQN on a world's training targets and export weights.
    Train {
        #[arg(long, default_value = "office")]
        world: String,
        /// Network variant: paper4 or geodesic5.
        #[arg(long, default_value = "paper4")]
        variant: String,
        /// Episodes (paper: 5000).
        #[arg(long, default_value_t = 5000)]
        episodes: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// New transitions per training step.
        #[arg(long, default_value_t = 8)]
        train_every: usize,
        /// Episodes collected in parallel between training phases.
        #[arg(long, default_value_t = 4)]
        collect: usize,
        #[arg(long, default_value_t = 64)]
        batch: usize,
        #[arg(long, default_value_t = 50_000)]
        buffer: usize,
        #[arg(long, default_value_t = 1000)]
        warmup: usize,
        /// Output directory (checkpoint, curve); default out/train/<world>-<variant>.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Resume from this checkpoint.
        #[arg(long)]
        resume: Option<PathBuf>,
        /// Weights directory to export into.
        #[arg(long, default_value = "weights")]
        weights: PathBuf,
        #[command(flatten)]
        common: Common,
    },
    /// Re-quantise `<weights>/<world>[-geodesic5].float.json` into the `.bin`
    /// next to it (the same calibration as at the end of `train`).
    Export {
        #[arg(long, default_value = "office")]
        world: String,
        #[arg(long, default_value = "paper4")]
        variant: String,
        /// The training seed (the calibration episodes derive from it).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Greedy episodes whose decision states calibrate the activation scales.
        #[arg(long, default_value_t = CALIBRATION_EPISODES)]
        calibration_episodes: usize,
        #[arg(long, default_value = "weights")]
        weights: PathBuf,
        #[command(flatten)]
        common: Common,
    },
    /// Compare the float and int8 networks: Q agreement on sampled decision
    /// states, and eval SR / actions with each.
    QuantCheck {
        /// Worlds (default: office and apartment).
        #[arg(long = "world")]
        worlds: Vec<String>,
        /// Variant: paper4 or geodesic5.
        #[arg(long, default_value = "paper4")]
        variant: String,
        /// Episodes per world for sampling states (120 gives > 1000 states).
        #[arg(long, default_value_t = 120)]
        sample_episodes: usize,
        /// Eval episodes per world for the SR comparison.
        #[arg(long, default_value_t = 100)]
        episodes: usize,
        #[arg(long, default_value_t = 2024)]
        seed: u64,
        #[arg(long, default_value = "weights")]
        weights: PathBuf,
        #[arg(long, default_value = "out/quant-check.json")]
        out: PathBuf,
        #[command(flatten)]
        common: Common,
    },
    /// Run one episode and print its trace.
    Episode {
        #[command(flatten)]
        ep: EpisodeArgs,
    },
    /// Render a step of an episode to PNG.
    Render {
        #[command(flatten)]
        ep: EpisodeArgs,
        /// Step to render (default: the last).
        #[arg(long)]
        step: Option<usize>,
        #[arg(long, default_value = "out/render.png")]
        out: PathBuf,
    },
    /// Fit the softmax temperature on simulated validation detections.
    Calibrate {
        /// Labelled detections to collect.
        #[arg(long, default_value_t = 4000)]
        samples: usize,
        /// Seed of the validation set.
        #[arg(long, default_value_t = 77)]
        seed: u64,
        /// Where to write the result.
        #[arg(long, default_value = CALIBRATION)]
        out: PathBuf,
    },
}

fn load_world(spec: &str, object_seed: u64) -> Result<World, String> {
    if let Some(w) = World::builtin(spec) {
        return Ok(w);
    }
    if spec.ends_with(".yaml") || spec.ends_with(".yml") {
        return rosmap::load_world(Path::new(spec), object_seed).map_err(|e| e.to_string());
    }
    Err(format!(
        "unknown world {spec:?}: use office, apartment or a ROS map .yaml"
    ))
}

/// The named worlds (default: office and apartment), each with its target.
fn load_worlds(names: Vec<String>, common: &Common) -> Result<Vec<(World, u8)>, String> {
    let names = if names.is_empty() {
        vec!["office".into(), "apartment".into()]
    } else {
        names
    };
    let mut ws = Vec::new();
    for n in &names {
        let w = load_world(n, common.object_seed)?;
        let t = target_of(&w, &common.target)?;
        ws.push((w, t));
    }
    Ok(ws)
}

fn target_of(w: &World, name: &Option<String>) -> Result<u8, String> {
    let Some(n) = name else {
        return Ok(w.eval_target);
    };
    let id = objsearch_core::perception::classes::coco_id(n)
        .ok_or_else(|| format!("--target: unknown COCO class {n:?}"))?;
    if !TRACKED.contains(&id) {
        return Err(format!("--target: {n:?} is not a tracked class"));
    }
    if w.target(id).is_none() {
        return Err(format!("--target: {} has no single {n:?}", w.name));
    }
    Ok(id)
}

fn episode_config(calibration: &Path) -> Result<EpisodeConfig, String> {
    let mut cfg = EpisodeConfig::default();
    match std::fs::read_to_string(calibration) {
        Ok(text) => {
            let c: Calibration = serde_json::from_str(&text)
                .map_err(|e| format!("{}:{}: {}", calibration.display(), e.line(), e))?;
            if !(c.temperature.is_finite() && c.temperature > 0.0) {
                return Err(format!(
                    "{}: field `temperature`: must be > 0",
                    calibration.display()
                ));
            }
            cfg.search.perception.temperature = c.temperature;
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            eprintln!(
                "warning: {} not found; using T = 1 (run `objsearch calibrate`)",
                calibration.display()
            );
        }
        Err(e) => return Err(format!("{}: {e}", calibration.display())),
    }
    Ok(cfg)
}

fn brain_spec(name: &str, elf: PathBuf, faults: f32, out: &Path) -> Result<BrainSpec, String> {
    if !(0.0..0.5).contains(&faults) {
        return Err(format!("--link-faults {faults}: must be in [0, 0.5)"));
    }
    match name {
        "native" => Ok(BrainSpec::Native),
        "firmware" => Ok(BrainSpec::Firmware((faults > 0.0).then_some(
            objsearch_sim::brain::Faults {
                flip: faults,
                drop: faults,
                seed: 1,
            },
        ))),
        "qemu" => {
            std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
            Ok(BrainSpec::Qemu {
                elf,
                log: out.join("qemu.log"),
            })
        }
        other => Err(format!("--brain {other:?}: use native, firmware or qemu")),
    }
}

fn variant_of(name: &str) -> Result<objsearch_core::nn::Variant, String> {
    match name {
        "paper4" => Ok(objsearch_core::nn::Variant::Paper),
        "geodesic5" => Ok(objsearch_core::nn::Variant::Geodesic),
        other => Err(format!(
            "unknown variant {other:?}: use paper4 or geodesic5"
        )),
    }
}

/// Weights file name stem for a world and variant.
fn stem(world: &str, v: objsearch_core::nn::Variant) -> String {
    match v {
        objsearch_core::nn::Variant::Paper => world.to_string(),
        objsearch_core::nn::Variant::Geodesic => format!("{world}-geodesic5"),
    }
}

fn load_int8(path: &Path) -> Result<HostNet, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let net = int8_from_bytes(bytes).map_err(|e| format!("{}: refused: {e}", path.display()))?;
    Ok(HostNet::Int8(std::sync::Arc::new(net)))
}

fn load_float(path: &Path) -> Result<FloatNet, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let net: FloatNet =
        serde_json::from_str(&text).map_err(|e| format!("{}:{}: {e}", path.display(), e.line()))?;
    net.validate()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(net)
}

/// `rws`, `pcss`, `bbums`, `bbdps` (int8), `bbdps-geodesic5` (int8),
/// `bbdps-float`, `bbdps-geodesic5-float`.
fn method_spec(name: &str, worlds: &[(World, u8)], dir: &Path) -> Result<MethodSpec, String> {
    if let Some(m) = Method::from_name(name).filter(|m| *m != Method::Bbdps) {
        return Ok(MethodSpec::plain(m));
    }
    let (variant, float) = match name {
        "bbdps" => (objsearch_core::nn::Variant::Paper, false),
        "bbdps-float" => (objsearch_core::nn::Variant::Paper, true),
        "bbdps-geodesic5" => (objsearch_core::nn::Variant::Geodesic, false),
        "bbdps-geodesic5-float" => (objsearch_core::nn::Variant::Geodesic, true),
        other => {
            return Err(format!(
            "unknown method {other:?}: use rws, pcss, bbums, bbdps, bbdps-geodesic5 (or -float)"
        ))
        }
    };
    let mut nets = Vec::new();
    for (w, _) in worlds {
        let s = stem(&w.name, variant);
        nets.push(if float {
            HostNet::Float(std::sync::Arc::new(load_float(
                &dir.join(format!("{s}.float.json")),
            )?))
        } else {
            load_int8(&dir.join(format!("{s}.bin")))?
        });
    }
    Ok(MethodSpec {
        name: name.to_string(),
        method: Method::Bbdps,
        nets,
    })
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.cmd {
        Cmd::Eval {
            worlds,
            methods,
            episodes,
            seed,
            out,
            weights,
            brain,
            elf,
            link_faults,
            common,
        } => {
            let cfg = episode_config(&common.calibration)?;
            let brain = brain_spec(&brain, elf, link_faults, &out)?;
            let ws = load_worlds(worlds, &common)?;
            let names: Vec<String> = if methods.is_empty() {
                let mut v: Vec<String> = ["rws", "pcss", "bbums"]
                    .iter()
                    .map(|s| s.to_string())
                    .collect();
                if ws
                    .iter()
                    .all(|(w, _)| weights.join(format!("{}.bin", w.name)).exists())
                {
                    v.push("bbdps".into());
                } else {
                    eprintln!("note: no {}/<world>.bin for every world; bbdps left out (run `objsearch train`)", weights.display());
                }
                v
            } else {
                methods
            };
            let methods = names
                .iter()
                .map(|n| method_spec(n, &ws, &weights))
                .collect::<Result<Vec<_>, _>>()?;
            if episodes == 0 {
                return Err("--episodes must be at least 1".into());
            }
            let total = (ws.len() * methods.len() * episodes) as u64;
            let bar = indicatif::ProgressBar::new(total);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:40}] {pos}/{len} episodes",
                )
                .map_err(|e| e.to_string())?,
            );
            let t0 = std::time::Instant::now();
            let spec = EvalSpec {
                worlds: &ws,
                methods: &methods,
                episodes,
                seed,
                cfg,
                brain,
            };
            let r = evaluate(&spec, &|| bar.inc(1))?;
            bar.finish_and_clear();
            let wall = t0.elapsed().as_secs_f64();
            println!("{}", tables(&r));
            println!(
                "{} episodes in {wall:.2} s on {} threads (seed {seed}, T = {:.3})",
                total,
                rayon::current_num_threads(),
                r.temperature
            );
            if let Some(m) = &r.mcu {
                println!("\n{}", mcu_table(m));
            }
            std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
            let json = serde_json::to_string_pretty(&r).map_err(|e| e.to_string())?;
            std::fs::write(out.join("results.json"), json)
                .map_err(|e| format!("{}: {e}", out.display()))?;
            std::fs::write(out.join("episodes.csv"), episodes_csv(&r, &ws, &methods))
                .map_err(|e| format!("{}: {e}", out.display()))?;
            eprintln!("wrote {}/results.json and episodes.csv", out.display());
            Ok(())
        }
        Cmd::Train {
            world,
            variant,
            episodes,
            seed,
            train_every,
            collect,
            batch,
            buffer,
            warmup,
            out,
            resume,
            weights,
            common,
        } => {
            let base = episode_config(&common.calibration)?;
            let w = load_world(&world, common.object_seed)?;
            let v = variant_of(&variant)?;
            let cfg = objsearch_sim::train::TrainConfig {
                channels: v.channels(),
                episodes,
                seed,
                train_every,
                collect,
                batch,
                buffer,
                warmup,
                ..Default::default()
            };
            cfg.validate()?;
            let out =
                out.unwrap_or_else(|| PathBuf::from(format!("out/train/{}-{}", w.name, v.name())));
            std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
            let resume = match resume {
                Some(p) => {
                    let text =
                        std::fs::read_to_string(&p).map_err(|e| format!("{}: {e}", p.display()))?;
                    Some(
                        serde_json::from_str(&text)
                            .map_err(|e| format!("{}:{}: {e}", p.display(), e.line()))?,
                    )
                }
                None => None,
            };
            let bar = indicatif::ProgressBar::new(episodes as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:30}] {pos}/{len} ep {msg}",
                )
                .map_err(|e| e.to_string())?,
            );
            let ck_path = out.join("checkpoint.json");
            let mut save = |ck: &objsearch_sim::train::Checkpoint| -> Result<(), String> {
                let tmp = ck_path.with_extension("json.tmp");
                std::fs::write(&tmp, serde_json::to_string(ck).map_err(|e| e.to_string())?)
                    .map_err(|e| format!("{}: {e}", tmp.display()))?;
                std::fs::rename(&tmp, &ck_path).map_err(|e| format!("{}: {e}", ck_path.display()))
            };
            let mut progress = |p: &objsearch_sim::train::Progress| {
                bar.set_position(p.episode as u64);
                bar.set_message(format!(
                    "eps {:.2} return {:+.3} train SR {:.2} steps {}",
                    p.epsilon, p.mean_return, p.success_rate, p.steps
                ));
                if bar.is_hidden() && p.episode % 100 < cfg.collect {
                    eprintln!(
                        "episode {} eps {:.2} return {:+.3} train SR {:.2} steps {}",
                        p.episode, p.epsilon, p.mean_return, p.success_rate, p.steps
                    );
                }
            };
            let ck =
                objsearch_sim::train::train(&w, &cfg, &base, resume, &mut save, &mut progress)?;
            bar.finish();
            let curve_ret: Vec<f64> = ck.curve.iter().map(|c| c.2 as f64).collect();
            let curve_sr: Vec<f64> = ck.curve.iter().map(|c| c.3 as f64).collect();
            objsearch_sim::render::plot_png(
                &out.join("curve.png"),
                &[(&curve_ret, [30, 80, 230]), (&curve_sr, [220, 40, 40])],
                640,
                320,
            )?;
            // int8 calibration on decisions of greedy episodes on the training targets.
            let (bytes, calib) = objsearch_sim::quant::export(
                &w,
                &ck.online,
                CALIBRATION_EPISODES,
                seed ^ 0xca11,
                &base,
            )?;
            std::fs::create_dir_all(&weights).map_err(|e| format!("{}: {e}", weights.display()))?;
            let s = stem(&w.name, v);
            let bin = weights.join(format!("{s}.bin"));
            std::fs::write(&bin, &bytes).map_err(|e| format!("{}: {e}", bin.display()))?;
            let fl = weights.join(format!("{s}.float.json"));
            std::fs::write(
                &fl,
                serde_json::to_string(&ck.online).map_err(|e| e.to_string())?,
            )
            .map_err(|e| format!("{}: {e}", fl.display()))?;
            println!(
                "trained {} ({}) for {} episodes, {} steps in {:.0} s; final train SR {:.2}; wrote {} ({} bytes, {} calibration states) and {}",
                w.name,
                v.name(),
                ck.episode,
                ck.steps,
                ck.wall_s,
                curve_sr.last().copied().unwrap_or(0.0),
                bin.display(),
                bytes.len(),
                calib,
                fl.display()
            );
            Ok(())
        }
        Cmd::QuantCheck {
            worlds,
            variant,
            sample_episodes,
            episodes,
            seed,
            weights,
            out,
            common,
        } => {
            let base = episode_config(&common.calibration)?;
            let v = variant_of(&variant)?;
            let ws = load_worlds(worlds, &common)?;
            let report = objsearch_sim::quant::quant_check(
                &ws,
                v,
                &weights,
                sample_episodes,
                episodes,
                seed,
                &base,
            )?;
            println!("{}", report.table());
            if let Some(parent) = out.parent() {
                std::fs::create_dir_all(parent)
                    .map_err(|e| format!("{}: {e}", parent.display()))?;
            }
            std::fs::write(
                &out,
                serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?,
            )
            .map_err(|e| format!("{}: {e}", out.display()))?;
            eprintln!("wrote {}", out.display());
            Ok(())
        }
        Cmd::Export {
            world,
            variant,
            seed,
            calibration_episodes,
            weights,
            common,
        } => {
            let base = episode_config(&common.calibration)?;
            let w = load_world(&world, common.object_seed)?;
            let v = variant_of(&variant)?;
            let s = stem(&w.name, v);
            let net = load_float(&weights.join(format!("{s}.float.json")))?;
            if net.channels != v.channels() {
                return Err(format!(
                    "{s}.float.json has {} channels, not {}",
                    net.channels,
                    v.channels()
                ));
            }
            let (bytes, calib) =
                objsearch_sim::quant::export(&w, &net, calibration_episodes, seed ^ 0xca11, &base)?;
            let bin = weights.join(format!("{s}.bin"));
            std::fs::write(&bin, &bytes).map_err(|e| format!("{}: {e}", bin.display()))?;
            println!(
                "wrote {} ({} bytes, {calib} calibration states)",
                bin.display(),
                bytes.len()
            );
            Ok(())
        }
        Cmd::Episode { ep } => {
            let EpisodeSetup {
                world: w,
                target: t,
                method: m,
                start,
                seed,
                cfg,
            } = episode_setup(&ep)?;
            let mut trace: Vec<TraceStep> = Vec::new();
            let r = run_episode(&w, m, t, start, seed, &cfg, Some(&mut trace));
            for (i, s) in trace.iter().enumerate() {
                let dets: Vec<String> = s
                    .detections
                    .iter()
                    .map(|d| match d.truth {
                        Some(c) => objsearch_core::COCO_CLASSES[c as usize].to_string(),
                        None => "false-positive".into(),
                    })
                    .collect();
                println!(
                    "{i:4} x={:6.2} y={:6.2} yaw={:6.1}° goal={:?} dets=[{}] -> {:?}",
                    s.pose.x,
                    s.pose.y,
                    s.pose.yaw.to_degrees(),
                    s.goal.map(|(m, c)| (m, w.grid.coords(c as usize))),
                    dets.join(", "),
                    s.step
                );
            }
            println!(
                "{:?}: {} primitives, {:.2} m, {} decisions, SPL {:.3}",
                r.outcome, r.primitives, r.distance, r.decisions, r.spl
            );
            Ok(())
        }
        Cmd::Render { ep, step, out } => {
            let EpisodeSetup {
                world: w,
                target: t,
                method: m,
                start,
                seed,
                cfg,
            } = episode_setup(&ep)?;
            let mut ep = Episode::new(&w, m, t, start, seed, &cfg);
            let mut n = 0;
            while !ep.is_done() && step.is_none_or(|s| n < s) {
                ep.advance();
                n += 1;
            }
            if let Some(parent) = out.parent() {
                std::fs::create_dir_all(parent)
                    .map_err(|e| format!("{}: {e}", parent.display()))?;
            }
            render(&ep, &out)?;
            println!("wrote {} (step {n}, {:?})", out.display(), ep.last_step);
            Ok(())
        }
        Cmd::Calibrate { samples, seed, out } => {
            let worlds = vec![
                objsearch_sim::world::office(),
                objsearch_sim::world::apartment(),
            ];
            let sensor = objsearch_sim::sensor::SensorConfig::default();
            let c = calibrate(&worlds, &sensor, samples, seed)?;
            println!(
                "fitted T = {:.4} on {} detections (seed {seed})\nECE (15 bins): {:.4} at T = 1 -> {:.4} at T = {:.4}\nNLL: {:.4} -> {:.4}",
                c.temperature, c.samples, c.ece_before, c.ece_after, c.temperature, c.nll_before, c.nll_after
            );
            if let Some(parent) = out.parent() {
                std::fs::create_dir_all(parent)
                    .map_err(|e| format!("{}: {e}", parent.display()))?;
            }
            let json = serde_json::to_string_pretty(&c).map_err(|e| e.to_string())?;
            std::fs::write(&out, json + "\n").map_err(|e| format!("{}: {e}", out.display()))?;
            println!("wrote {}", out.display());
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    // Exit quietly when stdout is closed early (`objsearch eval | head`).
    std::panic::set_hook(Box::new(|info| {
        let msg = info.to_string();
        if msg.contains("Broken pipe") {
            std::process::exit(0);
        }
        eprintln!("{msg}");
    }));
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
