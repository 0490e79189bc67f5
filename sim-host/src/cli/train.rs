//! `objsearch train`: train the BBDPS DQN on a world's training targets,
//! checkpointing, then export the int8 and float weights to the store.
//!
//! Every option is checked before any work ([`Plan::new`]): the counts are
//! bounded (the caps in the `--help` text, from [`crate::learn::train`]'s
//! configuration), the generated maps' seeds must not pass `u64::MAX`, an
//! option that would do nothing (`--maps` without `--general`) is an error,
//! a resumed checkpoint must fit the run ([`Checkpoint::resume`]), and the
//! `--out` folder's files are not replaced unless resumed from or `--force`.
//! The one call into the training loop is [`train_loop`]; everything around
//! it (configuration, checkpoint files, progress, export) is the CLI's.

use super::common::{
    episode_config, general_calibration_worlds, load_world, progress_bar, Common, Force,
    VariantArg, CALIBRATION_EPISODES, OUT_WEIGHTS,
};
use super::export::{
    check_common, check_store_dir, count, refuse_existing, unit_interval, WEIGHTS_BYTES,
};
use crate::episode::setup::{CALIBRATION_MAPS, GENERAL_MAP_SEED, GENERAL_MAX_SIDE};
use crate::episode::EpisodeConfig;
use crate::io::files;
use crate::io::output::{OutFile, OutFolder, Outputs};
use crate::learn::export::Export;
use crate::learn::quant::calibrate_general;
use crate::learn::train::{
    self, Checkpoint, Progress, TrainConfig, MAX_BATCH, MAX_BUFFER, MAX_COLLECT, MAX_EPISODES,
    MAX_PERIOD,
};
use crate::maps::generate::{self, GenConfig};
use crate::net::store::WeightsStore;
use crate::net::store::{GENERAL, GENERAL_TRAINED_FOR};
use crate::viz::render::plot_png;
use crate::world::World;
use anyhow::bail;
use objsearch_core::nn::format::TrainedFor;
use objsearch_core::nn::Variant;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Generated maps the general network trains on unless `--maps` says.
const DEFAULT_MAPS: u64 = 64;

/// Most generated maps (`--maps`; five times the committed network's 200):
/// all of them are held in memory during training.
pub const MAX_MAPS: u64 = 1000;

/// The files `train` writes in its `--out` folder.
const OUT_FILES: [&str; 2] = ["checkpoint.json", "curve.png"];

/// Bytes the `--out` folder's files may take (a checkpoint is about 0.5
/// MB of JSON), for the free-space check of its claim.
const OUT_BYTES: u64 = 4 << 20;

#[derive(clap::Args)]
pub struct TrainArgs {
    /// World to train on: office, apartment, generated:SEED or a ROS map
    /// .yaml (default office); not with --general.
    #[arg(long)]
    world: Option<String>,
    /// Network variant.
    #[arg(long, value_enum, default_value_t = VariantArg::Paper4)]
    variant: VariantArg,
    /// Episodes (paper: 5000), 1 to 1000000.
    #[arg(long, default_value_t = 5000, allow_negative_numbers = true, value_parser = count(MAX_EPISODES))]
    episodes: usize,
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    seed: u64,
    /// New transitions per training step, 1 to 10000000.
    #[arg(long, default_value_t = 8, allow_negative_numbers = true, value_parser = count(MAX_PERIOD))]
    train_every: usize,
    /// Episodes collected in parallel between training phases, 1 to 256.
    #[arg(long, default_value_t = 4, allow_negative_numbers = true, value_parser = count(MAX_COLLECT))]
    collect: usize,
    /// Transitions per training step, 1 to 1024 and at most --buffer; less
    /// on large maps (the batch may take 1 GiB).
    #[arg(long, default_value_t = 64, allow_negative_numbers = true, value_parser = count(MAX_BATCH))]
    batch: usize,
    /// Replay capacity, transitions, 1 to 1000000; less on large maps (the
    /// replay may hold 1 GiB of states).
    #[arg(long, default_value_t = 50_000, allow_negative_numbers = true, value_parser = count(MAX_BUFFER))]
    buffer: usize,
    /// Transitions stored before training starts, from --batch to --buffer.
    #[arg(long, default_value_t = 1000, allow_negative_numbers = true, value_parser = count(MAX_BUFFER))]
    warmup: usize,
    /// Output directory (checkpoint.json, curve.png); default
    /// out/train/<world>-<variant>. Its files are not replaced unless
    /// --resume names its checkpoint.json, or with --force.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Resume from this checkpoint (of the same world and variant, with no
    /// more episodes done than --episodes).
    #[arg(long)]
    resume: Option<PathBuf>,
    /// Start from this float network (`*.float.json`, e.g. the general
    /// network) instead of a random one: fine-tuning.
    #[arg(long, conflicts_with = "resume")]
    init: Option<PathBuf>,
    /// Initial ε, 0 to 1 (paper: 1.0; lower when fine-tuning with --init).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true, value_parser = unit_interval)]
    eps_start: f32,
    /// Weights directory to export into: by default out/weights, never the
    /// committed weights/ unless named here (with --force if the files exist).
    #[arg(long, default_value = OUT_WEIGHTS)]
    weights: PathBuf,
    /// `--force`: replace existing output files, the weights in --weights
    /// and the checkpoint and curve in --out.
    #[command(flatten)]
    force: Force,
    /// Train the general network (weights `general.bin`) on generated floor
    /// plans `generated:<map-seed>` .. `generated:<map-seed + maps - 1>`
    /// instead of --world.
    #[arg(long)]
    general: bool,
    /// With --general: generated maps to train on, 1 to 1000 (default 64).
    #[arg(long, allow_negative_numbers = true, value_parser = count(MAX_MAPS as usize))]
    maps: Option<usize>,
    /// With --general: seed of the first generated training map (default
    /// 1000; keep clear of the seeds used for evaluation). The maps' seeds,
    /// and the eight calibration maps', must not pass 2^64 - 1.
    #[arg(long, allow_negative_numbers = true)]
    map_seed: Option<u64>,
    /// With --general: largest side of the generated training maps, cells,
    /// 15 to 200 (default 64).
    #[arg(long, allow_negative_numbers = true, value_parser = clap::value_parser!(u16).range(15..=200))]
    max_side: Option<u16>,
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

    /// The generated maps' parameters: `(first seed, count, largest side)`.
    fn general_maps(&self) -> (u64, u64, usize) {
        (
            self.map_seed.unwrap_or(GENERAL_MAP_SEED),
            self.maps.map_or(DEFAULT_MAPS, |m| m as u64),
            self.max_side.map_or(GENERAL_MAX_SIDE, usize::from),
        )
    }

    /// Refuse options that would do nothing, and generated maps' seeds
    /// beyond `u64::MAX` (the training maps' and the calibration maps').
    fn check_options(&self) -> anyhow::Result<()> {
        check_common(&self.common, self.general)?;
        if !self.general {
            for (given, option) in [
                (self.maps.is_some(), "--maps"),
                (self.map_seed.is_some(), "--map-seed"),
                (self.max_side.is_some(), "--max-side"),
            ] {
                if given {
                    bail!("{option}: only with --general (it sets the generated maps the general network trains on)");
                }
            }
            return Ok(());
        }
        if let Some(w) = &self.world {
            bail!("--world {w}: not with --general, which trains on generated maps (--maps, --map-seed, --max-side)");
        }
        let (seed, maps, _) = self.general_maps();
        let last = maps.max(CALIBRATION_MAPS) - 1;
        if seed.checked_add(last).is_none() {
            bail!(
                "--map-seed {seed}: with --maps {maps} the training and calibration maps' seeds \
                 {seed}..={seed}+{last} pass the largest seed {}; it may be at most {}",
                u64::MAX,
                u64::MAX - last
            );
        }
        Ok(())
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
    ck_file: &OutFile,
) -> anyhow::Result<Checkpoint> {
    let ck_path = ck_file.path();
    let bar = progress_bar(
        cfg.episodes as u64,
        "{elapsed_precise} [{bar:30}] {pos}/{len} ep, ETA {eta} {msg}",
    )?;
    let mut save = |ck: &Checkpoint| -> Result<(), String> {
        let json = files::to_json(ck_path, ck).map_err(|e| e.to_string())?;
        ck_file.write(json.as_bytes()).map_err(|e| e.to_string())?;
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
    let (seed, maps, max_side) = a.general_maps();
    let gen = GenConfig {
        max_side,
        ..GenConfig::default()
    };
    // `check_options` made sure `seed + maps - 1` fits.
    (0..maps)
        .map(|i| Ok(generate::world(seed + i, &gen)?))
        .collect()
}

/// What a run trains and writes, checked and claimed before any work.
struct Plan {
    cfg: TrainConfig,
    variant: Variant,
    /// The world trained on (`None`: the general network's generated maps,
    /// made after the checks).
    world: Option<World>,
    resume: Option<Checkpoint>,
    /// The int8 and float weights files in --weights.
    weights: [OutFile; 2],
    /// The --out folder (locked while the plan lives).
    out: OutFolder,
    /// The claims: held for the run (the folder lock; folders a failed run
    /// created are removed again).
    _claims: [Outputs; 2],
}

impl Plan {
    /// Check every option and the checkpoint to resume, claim the outputs,
    /// and load the world (not the general network's maps, which take long).
    fn new(a: &TrainArgs) -> anyhow::Result<Plan> {
        a.check_options()?;
        check_store_dir("--weights", &a.weights)?;
        let variant = a.variant.per_world("train")?;
        let cfg = a.config();
        cfg.validate()
            .map_err(|e| anyhow::anyhow!("{}", e.as_option()))?;
        let store = WeightsStore::new(&a.weights);
        let (world, paths) = if a.general {
            let side = a.general_maps().2 + 2;
            cfg.check_memory(side * side)
                .map_err(|e| anyhow::anyhow!("{} (--max-side {})", e.as_option(), side - 2))?;
            let paths = [
                store.general_int8_path(variant),
                store.general_float_path(variant),
            ];
            (None, paths)
        } else {
            let w = load_world(
                a.world.as_deref().unwrap_or("office"),
                &a.common.map_options(),
            )?;
            cfg.check_memory(w.grid.len())
                .map_err(|e| anyhow::anyhow!("{} (--world {})", e.as_option(), w.name))?;
            let paths = [store.int8_path(&w, variant), store.float_path(&w, variant)];
            (Some(w), paths)
        };
        let force = a.force.force;
        refuse_existing(&paths, force, "--weights")?;
        let mut claims = Outputs::new(force);
        let weights = [
            claims.file("--weights", &paths[0], WEIGHTS_BYTES)?,
            claims.file("--weights", &paths[1], WEIGHTS_BYTES)?,
        ];
        let dir = a.out.clone().unwrap_or_else(|| {
            let label = world.as_ref().map_or(GENERAL, |w| w.name.as_str());
            PathBuf::from(format!("out/train/{label}-{}", variant.name()))
        });
        check_out_folder(&dir, a.resume.as_deref(), force)?;
        // The checkpoint is rewritten every `checkpoint_every` episodes and
        // a resumed run replaces its own: the folder's files are claimed
        // replaceable, once `check_out_folder` has refused another run's.
        let mut folder_claims = Outputs::new(true);
        let out = folder_claims.folder("--out", &dir, &OUT_FILES, OUT_BYTES)?;
        let mut plan = Plan {
            cfg,
            variant,
            world,
            resume: None,
            weights,
            out,
            _claims: [claims, folder_claims],
        };
        plan.resume = plan.initial(a)?;
        Ok(plan)
    }
    /// The checkpoint name and what the network records.
    fn name(&self) -> (String, TrainedFor<'_>) {
        match &self.world {
            Some(w) => (w.name.clone(), w.trained_for()),
            None => (GENERAL.to_string(), GENERAL_TRAINED_FOR),
        }
    }

    /// The checkpoint to start from: `--resume`'s (checked against the
    /// run), `--init`'s network, or none (a random network).
    fn initial(&self, a: &TrainArgs) -> anyhow::Result<Option<Checkpoint>> {
        let (name, trained_for) = self.name();
        if let Some(path) = &a.resume {
            return Ok(Some(Checkpoint::resume(
                path,
                &name,
                trained_for,
                &self.cfg,
            )?));
        }
        let Some(path) = &a.init else {
            return Ok(None);
        };
        let net: crate::net::qnet::FloatNet = files::read_json(path)?;
        net.check()
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let v = self.variant;
        if net.channels != v.channels() {
            bail!(
                "{}: field `channels`: {} input channels, --variant {} needs {}",
                path.display(),
                net.channels,
                v.name(),
                v.channels()
            );
        }
        Ok(Some(Checkpoint::start_from(
            &net,
            &name,
            trained_for,
            &self.cfg,
        )))
    }
}

/// Refuse to replace the files of a run in `out` (its checkpoint or
/// curve) unless `resume` is that run's checkpoint or `force`.
fn check_out_folder(out: &Path, resume: Option<&Path>, force: bool) -> anyhow::Result<()> {
    let ck = out.join(OUT_FILES[0]);
    let resumed = resume.is_some_and(|r| same_file(r, &ck));
    if force || resumed {
        return Ok(());
    }
    for name in OUT_FILES {
        let f = out.join(name);
        if f.exists() {
            bail!(
                "--out {}: {name} exists (another run's); pass --resume with it to continue that run, \
                 --force to replace it, or choose another --out",
                out.display()
            );
        }
    }
    Ok(())
}

/// Whether `a` and `b` name the same existing file.
fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

pub fn run(a: TrainArgs) -> anyhow::Result<()> {
    let base = episode_config(&a.common)?;
    let mut plan = Plan::new(&a)?;
    let resume = plan.resume.take();
    let worlds: Vec<World> = match &plan.world {
        Some(w) => vec![w.clone()],
        None => general_worlds(&a)?,
    };
    let (name, trained_for) = plan.name();
    let (cfg, v) = (&plan.cfg, plan.variant);
    let shared: Vec<Arc<World>> = worlds.iter().cloned().map(Arc::new).collect();
    let ck_file = plan.out.file(OUT_FILES[0]);
    let ck = train_loop(&shared, &name, trained_for, cfg, &base, resume, &ck_file)?;
    let curve_ret: Vec<f64> = ck.curve.iter().map(|c| c.2 as f64).collect();
    let curve_sr: Vec<f64> = ck.curve.iter().map(|c| c.3 as f64).collect();
    // Claimed with the folder; `plot_png` writes it through a temporary
    // file and a rename.
    plot_png(
        plan.out.file(OUT_FILES[1]).path(),
        &[(&curve_ret, [30, 80, 230]), (&curve_sr, [220, 40, 40])],
        640,
        320,
    )?;
    // int8 calibration on decisions of greedy episodes on the training targets.
    let (bytes, states) = match &plan.world {
        None => {
            let (seed, _, max_side) = a.general_maps();
            let maps = general_calibration_worlds(seed, max_side)?;
            let per_map = CALIBRATION_EPISODES.div_ceil(maps.len());
            calibrate_general(&maps, &ck.online, per_map, a.seed, &base)?
        }
        Some(w) => WeightsStore::new(&a.weights).quantized(
            w,
            v,
            &ck.online,
            CALIBRATION_EPISODES,
            a.seed,
            &base,
        )?,
    };
    let [bin, fl] = &plan.weights;
    bin.write(&bytes)?;
    fl.write(files::to_json(fl.path(), &ck.online)?.as_bytes())?;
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
        bin.path().display(),
        bytes.len(),
        states,
        fl.path().display()
    );
    Ok(())
}
