//! `objsearch eval`: the paper's evaluation protocol, its tables on stdout,
//! and `results.json` + `episodes.csv` in the output directory.

use super::common::{episode_config, load_worlds, progress_bar, Common, MethodArg};
use crate::brain::boards::Board;
use crate::brain::Faults;
use crate::episode::EpisodeConfig;
use crate::eval::{episodes_csv, evaluate, mcu_table, tables, BrainSpec, EvalSpec, MethodSpec};
use crate::io::files;
use crate::net::store::{WeightsStore, DEFAULT_DIR};
use crate::world::World;
use anyhow::{bail, Context};
use objsearch_core::nn::Variant;
use std::path::{Path, PathBuf};

/// Who decides.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BrainArg {
    /// The core in-process.
    #[value(name = "native")]
    Native,
    /// The firmware app in-process over a simulated serial link.
    #[value(name = "firmware")]
    Firmware,
    /// The firmware ELF in qemu-system-arm (the board's machine).
    #[value(name = "qemu")]
    Qemu,
}

#[derive(clap::Args)]
pub struct EvalArgs {
    /// World: office, apartment, or a ROS map YAML (repeatable).
    #[arg(long = "world")]
    worlds: Vec<String>,
    /// Method (repeatable); default rws, pcss, bbums, and bbdps when every
    /// world has `<weights>/<world>.bin`.
    #[arg(long = "method", value_enum)]
    methods: Vec<MethodArg>,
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
    #[arg(long, default_value = DEFAULT_DIR)]
    weights: PathBuf,
    /// Who decides: `native` (the core in-process), `firmware` (the
    /// board's firmware app in-process over a simulated serial link) or
    /// `qemu` (the board's firmware ELF in qemu-system-arm).
    #[arg(long, value_enum, default_value_t = BrainArg::Native)]
    brain: BrainArg,
    /// The firmware's board for `--brain firmware|qemu`, one per folder of
    /// `firmware/boards/`: `f405` (128 KiB, QEMU netduinoplus2, the default)
    /// or `m7` (1 MiB, QEMU mps2-an500). A map larger than the board holds
    /// is refused before the run.
    #[arg(long, value_enum, default_value_t = Board::default())]
    board: Board,
    /// Firmware ELF for `--brain qemu` (default: the board's release ELF,
    /// target/thumbv7em-none-eabihf/release/objsearch-firmware for the f405,
    /// target/m7/thumbv7em-none-eabihf/release/objsearch-firmware for the m7).
    #[arg(long)]
    elf: Option<PathBuf>,
    /// Byte fault rate on the simulated link of `--brain firmware`: each
    /// byte is flipped with this probability and dropped with it (at most
    /// 0.02, `crate::brain::MAX_FAULT_RATE`).
    #[arg(long, default_value_t = 0.0)]
    link_faults: f32,
    /// Also write charts into this folder (`sr.png` with Wilson intervals,
    /// `actions.png` box plots over the pairwise joint episodes with BBUMS,
    /// `spl.png`).
    #[arg(long)]
    plots: Option<PathBuf>,
    #[command(flatten)]
    common: Common,
}

/// The brain to run, checking the fault rate (and making the QEMU log's
/// directory).
fn brain_spec(
    brain: BrainArg,
    board: Board,
    elf: Option<PathBuf>,
    faults: f32,
    out: &Path,
) -> anyhow::Result<BrainSpec> {
    let faults = Faults::symmetric(faults, 1).context("--link-faults")?;
    Ok(match brain {
        BrainArg::Native => BrainSpec::Native,
        BrainArg::Firmware => BrainSpec::Firmware {
            board,
            faults: (faults.flip > 0.0).then_some(faults),
        },
        BrainArg::Qemu => {
            files::create_dir_all(out)?;
            BrainSpec::Qemu {
                board,
                elf: elf.unwrap_or_else(|| board.default_elf()),
                log: out.join("qemu.log"),
            }
        }
    })
}

/// The methods asked for, or the baselines plus `bbdps` when every world
/// has its int8 network.
fn methods_or_default(
    asked: Vec<MethodArg>,
    ws: &[(World, u8)],
    store: &WeightsStore,
) -> Vec<MethodArg> {
    if !asked.is_empty() {
        return asked;
    }
    let mut v = MethodArg::BASELINES.to_vec();
    let general = store.general_int8_path(Variant::Paper).exists();
    if general || ws.iter().all(|(w, _)| store.has_int8(w, Variant::Paper)) {
        v.push(MethodArg::Bbdps);
    } else {
        eprintln!(
            "note: no {}/<world>.bin for every world and no general.bin; bbdps left out (run `objsearch train`)",
            store.dir.display()
        );
    }
    v
}

/// What an `eval` runs, built from its arguments: the worlds with their
/// targets, the methods with their networks, and the protocol's settings.
/// Front ends other than the CLI (the Python package) build it the same way
/// and may add methods of their own to `methods` before [`EvalPlan::spec`].
pub struct EvalPlan {
    /// Worlds, each with its target.
    pub worlds: Vec<(World, u8)>,
    /// Methods, in table order.
    pub methods: Vec<MethodSpec>,
    /// Episodes per world.
    pub episodes: usize,
    /// The eval seed.
    pub seed: u64,
    /// The episode configuration (calibrated temperature, cluster options).
    pub cfg: EpisodeConfig,
    /// Who decides.
    pub brain: BrainSpec,
}

impl EvalPlan {
    /// The spec [`evaluate`] runs.
    pub fn spec(&self) -> EvalSpec<'_> {
        EvalSpec {
            worlds: &self.worlds,
            methods: &self.methods,
            episodes: self.episodes,
            seed: self.seed,
            cfg: self.cfg.clone(),
            brain: self.brain.clone(),
        }
    }
}

impl EvalArgs {
    /// The plan: worlds, calibration, weights and methods loaded and checked.
    /// With `defaults` and no `--method`, the CLI's default methods.
    pub fn plan(self, defaults: bool) -> anyhow::Result<EvalPlan> {
        if self.episodes == 0 {
            bail!("--episodes must be at least 1");
        }
        let cfg = episode_config(&self.common)?;
        let brain = brain_spec(
            self.brain,
            self.board,
            self.elf,
            self.link_faults,
            &self.out,
        )?;
        let worlds = load_worlds(&self.worlds, &self.common)?;
        let store = WeightsStore::new(self.weights);
        let asked = if defaults {
            methods_or_default(self.methods, &worlds, &store)
        } else {
            self.methods
        };
        let methods = asked
            .into_iter()
            .map(|m| m.spec(&worlds, &store))
            .collect::<anyhow::Result<Vec<_>>>()?;
        Ok(EvalPlan {
            worlds,
            methods,
            episodes: self.episodes,
            seed: self.seed,
            cfg,
            brain,
        })
    }
}

pub fn run(a: EvalArgs) -> anyhow::Result<()> {
    // Refuse an unusable output directory before the episodes, not after.
    files::check_writable_dir(&a.out)?;
    for f in ["results.json", "episodes.csv"] {
        files::check_writable_file(&a.out.join(f))?;
    }
    let out = a.out.clone();
    let ahead = a.common.ahead;
    let plots = a.plots.clone();
    if let Some(p) = &plots {
        files::check_writable_dir(p)?;
        crate::viz::text::ensure_font()?;
    }
    let plan = a.plan(true)?;
    let (ws, methods) = (&plan.worlds, &plan.methods);
    let total = (ws.len() * methods.len() * plan.episodes) as u64;
    let bar = progress_bar(
        total,
        "{elapsed_precise} [{bar:40}] {pos}/{len} episodes, ETA {eta}",
    )?;
    let t0 = std::time::Instant::now();
    let spec = plan.spec();
    let r = evaluate(&spec, &|| bar.inc(1))?;
    bar.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    println!("{}", tables(&r));
    println!(
        "{} episodes in {wall:.2} s on {} threads (seed {}, T = {:.3})",
        total,
        rayon::current_num_threads(),
        plan.seed,
        r.temperature
    );
    if let Some(ahead) = ahead {
        let late: u32 = r.episodes.iter().map(|e| e.3.late_refinements as u32).sum();
        let eps = r
            .episodes
            .iter()
            .filter(|e| e.3.late_refinements > 0)
            .count();
        println!(
            "cluster levels built ahead ({} units per step, {} per decision, {} at reset): {late} refinements late, in {eps} episodes",
            ahead.per_step, ahead.per_decision, ahead.at_reset
        );
    }
    if let Some(m) = &r.mcu {
        println!("\n{}", mcu_table(m));
    }
    let out = &out;
    files::create_dir_all(out)?;
    let results = out.join("results.json");
    let json = files::to_json_pretty(&results, &r)?;
    let csv = episodes_csv(&r, ws, methods);
    // Both files or neither: never a new results.json beside an old CSV.
    files::write_all_atomic(&[
        (&results, json.as_bytes()),
        (&out.join("episodes.csv"), csv.as_bytes()),
    ])?;
    eprintln!("wrote {}/results.json and episodes.csv", out.display());
    if let Some(p) = &plots {
        let written = crate::eval::plots::write_plots(&r, p)?;
        let names: Vec<String> = written.iter().map(|f| f.display().to_string()).collect();
        eprintln!("wrote {}", names.join(", "));
    }
    Ok(())
}
