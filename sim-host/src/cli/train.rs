//! `objsearch train`: train the BBDPS DQN on a world's training targets,
//! checkpointing, then export the int8 and float weights to the store.
//!
//! The one call into the training loop is [`train_loop`]; everything around
//! it (configuration, checkpoint files, progress, export) is the CLI's.

use super::common::{
    check_overwrite, episode_config, general_calibration_worlds, load_world, progress_bar, Common,
    VariantArg, CALIBRATION_EPISODES, OUT_WEIGHTS,
};
use crate::episode::EpisodeConfig;
use crate::io::files;
use crate::learn::export::Export;
use crate::learn::quant::calibrate_general;
use crate::learn::train::{self, Checkpoint, Progress, TrainConfig};
use crate::maps::generate::{self, GenConfig};
use crate::net::store::WeightsStore;
use crate::net::store::{GENERAL, GENERAL_TRAINED_FOR};
use crate::viz::render::plot_png;
use crate::world::World;
use objsearch_core::nn::format::TrainedFor;
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(clap::Args)]
pub struct TrainArgs {
    #[arg(long, default_value = "office")]
    world: String,
    /// Network variant.
    #[arg(long, value_enum, default_value_t = VariantArg::Paper4)]
    variant: VariantArg,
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
    /// Start from this float network (`*.float.json`, e.g. the general
    /// network) instead of a random one: fine-tuning.
    #[arg(long, conflicts_with = "resume")]
    init: Option<PathBuf>,
    /// Initial ε (paper: 1.0; lower when fine-tuning with --init).
    #[arg(long, default_value_t = 1.0)]
    eps_start: f32,
    /// Weights directory to export into: by default out/weights, never the
    /// committed weights/ unless named here (with --force if the files exist).
    #[arg(long, default_value = OUT_WEIGHTS)]
    weights: PathBuf,
    /// Overwrite existing weights files in --weights.
    #[arg(long)]
    force: bool,
    /// Train the general network (weights `general.bin`) on generated floor
    /// plans `generated:<map-seed>` .. `generated:<map-seed + maps - 1>`
    /// instead of --world.
    #[arg(long)]
    general: bool,
    /// Generated maps to train the general network on.
    #[arg(long, default_value_t = 64)]
    maps: u64,
    /// Seed of the first generated training map (keep clear of the seeds
    /// used for evaluation).
    #[arg(long, default_value_t = 1000)]
    map_seed: u64,
    /// Largest side of the generated training maps, cells.
    #[arg(long, default_value_t = 64)]
    max_side: usize,
    #[command(flatten)]
    common: Common,
}

impl TrainArgs {
    fn config(&self) -> TrainConfig {
        TrainConfig {
            channels: self.variant.core().channels(),
            episodes: self.episodes,
            seed: self.seed,
            train_every: self.train_every,
            collect: self.collect,
            batch: self.batch,
            buffer: self.buffer,
            warmup: self.warmup,
            eps_start: self.eps_start,
            ..Default::default()
        }
    }
}

/// The training loop on `worlds`, with a checkpoint written to `ck_path`
/// whenever it asks and a progress bar. The only call site of the library's
/// training loop.
fn train_loop(
    worlds: &[Arc<World>],
    name: &str,
    trained_for: TrainedFor<'_>,
    cfg: &TrainConfig,
    base: &EpisodeConfig,
    resume: Option<Checkpoint>,
    ck_path: &Path,
) -> anyhow::Result<Checkpoint> {
    let bar = progress_bar(
        cfg.episodes as u64,
        "{elapsed_precise} [{bar:30}] {pos}/{len} ep, ETA {eta} {msg}",
    )?;
    let mut save = |ck: &Checkpoint| -> Result<(), String> {
        let json = files::to_json(ck_path, ck).map_err(|e| e.to_string())?;
        files::write_atomic(ck_path, json).map_err(|e| e.to_string())?;
        // One line per checkpoint, above the bar on a terminal.
        let last = ck.curve.last().map_or(String::new(), |c| {
            format!(" return {:+.3} train SR {:.2}", c.2, c.3)
        });
        let line = format!(
            "checkpoint {}: episode {} transitions {} gradient steps {} syncs {}{last} ({:.0} s)",
            ck_path.display(),
            ck.episode,
            ck.transitions,
            ck.steps,
            ck.syncs,
            ck.wall_s
        );
        if bar.is_hidden() {
            eprintln!("{line}");
        } else {
            bar.println(line);
        }
        Ok(())
    };
    let mut progress = |p: &Progress| {
        bar.set_position(p.episode as u64);
        bar.set_message(format!(
            "eps {:.2} return {:+.3} train SR {:.2} steps {} syncs {}",
            p.epsilon, p.mean_return, p.success_rate, p.steps, p.syncs
        ));
        if bar.is_hidden() && p.episode % 100 < cfg.collect {
            eprintln!(
                "episode {} eps {:.2} return {:+.3} train SR {:.2} steps {} syncs {}",
                p.episode, p.epsilon, p.mean_return, p.success_rate, p.steps, p.syncs
            );
        }
    };
    let ck = train::train_on(
        worlds,
        name,
        trained_for,
        cfg,
        base,
        resume,
        &mut save,
        &mut progress,
    )
    .map_err(anyhow::Error::msg)?;
    bar.finish();
    Ok(ck)
}

/// The generated training maps of the general network.
fn general_worlds(a: &TrainArgs) -> anyhow::Result<Vec<World>> {
    let gen = GenConfig {
        max_side: a.max_side,
        ..GenConfig::default()
    };
    (0..a.maps)
        .map(|i| Ok(generate::world(a.map_seed + i, &gen)?))
        .collect()
}

pub fn run(a: TrainArgs) -> anyhow::Result<()> {
    let base = episode_config(&a.common)?;
    let v = a.variant.per_world("train")?;
    let cfg = a.config();
    cfg.validate().map_err(anyhow::Error::msg)?;
    let store = WeightsStore::new(&a.weights);
    let worlds: Vec<World> = if a.general {
        general_worlds(&a)?
    } else {
        vec![load_world(&a.world, &a.common.map_options())?]
    };
    let (name, trained_for, outputs) = if a.general {
        let outs = [store.general_int8_path(v), store.general_float_path(v)];
        (GENERAL.to_string(), GENERAL_TRAINED_FOR, outs)
    } else {
        let w = &worlds[0];
        let outs = [store.int8_path(w, v), store.float_path(w, v)];
        (w.name.clone(), w.trained_for(), outs)
    };
    let out = a.out.clone().unwrap_or_else(|| {
        PathBuf::from(format!(
            "out/train/{}-{}",
            worlds_label(&a, &worlds),
            v.name()
        ))
    });
    check_overwrite(&outputs, a.force)?;
    files::create_dir_all(&out)?;
    let mut resume: Option<Checkpoint> = a.resume.as_deref().map(Checkpoint::read).transpose()?;
    if let Some(path) = &a.init {
        let net: crate::net::qnet::FloatNet = files::read_json(path)?;
        net.check()
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        if net.channels != v.channels() {
            anyhow::bail!(
                "{}: field `channels`: {} input channels, --variant {} needs {}",
                path.display(),
                net.channels,
                v.name(),
                v.channels()
            );
        }
        resume = Some(Checkpoint::start_from(&net, &name, trained_for, &cfg));
    }
    let shared: Vec<Arc<World>> = worlds.iter().cloned().map(Arc::new).collect();
    let ck = train_loop(
        &shared,
        &name,
        trained_for,
        &cfg,
        &base,
        resume,
        &out.join("checkpoint.json"),
    )?;
    let curve_ret: Vec<f64> = ck.curve.iter().map(|c| c.2 as f64).collect();
    let curve_sr: Vec<f64> = ck.curve.iter().map(|c| c.3 as f64).collect();
    plot_png(
        &out.join("curve.png"),
        &[(&curve_ret, [30, 80, 230]), (&curve_sr, [220, 40, 40])],
        640,
        320,
    )?;
    // int8 calibration on decisions of greedy episodes on the training targets.
    let (bin, bytes, states, fl) = if a.general {
        let maps = general_calibration_worlds(a.map_seed, a.max_side)?;
        let per_map = CALIBRATION_EPISODES.div_ceil(maps.len());
        let (bytes, states) = calibrate_general(&maps, &ck.online, per_map, a.seed, &base)?;
        let (bin, fl) = store.write_general(v, &ck.online, &bytes)?;
        (bin, bytes.len(), states, fl)
    } else {
        let w = &worlds[0];
        let bin = store.export(w, v, &ck.online, CALIBRATION_EPISODES, a.seed, &base)?;
        let fl = store.write_float(w, v, &ck.online)?;
        (bin.path, bin.bytes, bin.calibration_states, fl)
    };
    println!(
        "trained {} ({}) for {} episodes, {} decisions, {} steps, {} target syncs in {:.0} s; final train SR {:.2}; wrote {} ({} bytes, {} calibration states) and {}",
        name,
        v.name(),
        ck.episode,
        ck.transitions,
        ck.steps,
        ck.syncs,
        ck.wall_s,
        curve_sr.last().copied().unwrap_or(0.0),
        bin.display(),
        bytes,
        states,
        fl.display()
    );
    Ok(())
}

/// `general` or the world's name, for the default output directory.
fn worlds_label(a: &TrainArgs, worlds: &[World]) -> String {
    if a.general {
        GENERAL.to_string()
    } else {
        worlds[0].name.clone()
    }
}
