//! `objsearch`: the host CLI. Thin over the library: parse, call, print.

use clap::{Parser, Subcommand};
use objsearch_core::policy::Method;
use objsearch_sim::calibrate::{calibrate, Calibration};
use objsearch_sim::episode::{run_episode, Episode, EpisodeConfig, TraceStep};
use objsearch_sim::eval::{episode_seed, episodes_csv, evaluate, start_poses, tables, EvalSpec};
use objsearch_sim::render::render;
use objsearch_sim::world::World;
use objsearch_sim::{rosmap, TRACKED};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Default calibration file, written by `objsearch calibrate`.
const CALIBRATION: &str = "config/calibration.json";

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
        #[command(flatten)]
        common: Common,
    },
    /// Run one episode and print its trace.
    Episode {
        #[arg(long, default_value = "office")]
        world: String,
        #[arg(long, default_value = "bbums")]
        method: String,
        /// Episode index in the eval protocol (start pose and seed).
        #[arg(long, default_value_t = 0)]
        index: usize,
        #[arg(long, default_value_t = 2024)]
        seed: u64,
        #[command(flatten)]
        common: Common,
    },
    /// Render a step of an episode to PNG.
    Render {
        #[arg(long, default_value = "office")]
        world: String,
        #[arg(long, default_value = "bbums")]
        method: String,
        #[arg(long, default_value_t = 0)]
        index: usize,
        #[arg(long, default_value_t = 2024)]
        seed: u64,
        /// Step to render (default: the last).
        #[arg(long)]
        step: Option<usize>,
        #[arg(long, default_value = "out/render.png")]
        out: PathBuf,
        #[command(flatten)]
        common: Common,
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

fn target_of(w: &World, name: &Option<String>) -> Result<u8, String> {
    let Some(n) = name else {
        return Ok(w.eval_target);
    };
    let id = objsearch_core::classes::coco_id(n)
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

fn parse_method(s: &str) -> Result<Method, String> {
    Method::from_name(s)
        .ok_or_else(|| format!("unknown method {s:?}: use rws, pcss, bbums or bbdps"))
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.cmd {
        Cmd::Eval {
            worlds,
            methods,
            episodes,
            seed,
            out,
            common,
        } => {
            let cfg = episode_config(&common.calibration)?;
            let names = if worlds.is_empty() {
                vec!["office".into(), "apartment".into()]
            } else {
                worlds
            };
            let mut ws = Vec::new();
            for n in &names {
                let w = load_world(n, common.object_seed)?;
                let t = target_of(&w, &common.target)?;
                ws.push((w, t));
            }
            let methods: Vec<Method> = if methods.is_empty() {
                // BBDPS joins once trained weights exist (issue 5).
                vec![Method::Rws, Method::Pcss, Method::Bbums]
            } else {
                methods
                    .iter()
                    .map(|m| parse_method(m))
                    .collect::<Result<_, _>>()?
            };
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
            std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
            let json = serde_json::to_string_pretty(&r).map_err(|e| e.to_string())?;
            std::fs::write(out.join("results.json"), json)
                .map_err(|e| format!("{}: {e}", out.display()))?;
            std::fs::write(out.join("episodes.csv"), episodes_csv(&r, &ws))
                .map_err(|e| format!("{}: {e}", out.display()))?;
            eprintln!("wrote {}/results.json and episodes.csv", out.display());
            Ok(())
        }
        Cmd::Episode {
            world,
            method,
            index,
            seed,
            common,
        } => {
            let cfg = episode_config(&common.calibration)?;
            let w = load_world(&world, common.object_seed)?;
            let t = target_of(&w, &common.target)?;
            let m = parse_method(&method)?;
            let starts = start_poses(&w, t, index + 1, seed, &cfg)?;
            let mut trace: Vec<TraceStep> = Vec::new();
            let r = run_episode(
                &w,
                m,
                t,
                starts[index],
                episode_seed(seed, 0, index),
                &cfg,
                Some(&mut trace),
            );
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
        Cmd::Render {
            world,
            method,
            index,
            seed,
            step,
            out,
            common,
        } => {
            let cfg = episode_config(&common.calibration)?;
            let w = load_world(&world, common.object_seed)?;
            let t = target_of(&w, &common.target)?;
            let m = parse_method(&method)?;
            let starts = start_poses(&w, t, index + 1, seed, &cfg)?;
            let mut ep = Episode::new(&w, m, t, starts[index], episode_seed(seed, 0, index), &cfg);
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
