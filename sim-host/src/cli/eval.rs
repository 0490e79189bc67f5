//! `objsearch eval`: the paper's evaluation protocol, its tables on stdout,
//! and `results.json` + `episodes.csv` in the output directory.

use super::common::{progress_bar, Common, Force, MethodArg, WeightsArg};
use crate::brain::boards::Board;
use crate::eval::plots::{draw_plots, PLOT_FILES};
use crate::eval::setup::{BrainKind, EvalOptions, EvalPlan, EVAL_FILES};
use crate::eval::{mcu_table, tables, EvalResult};
use crate::io::output::{OutFolder, Outputs};
use std::path::PathBuf;

#[derive(clap::Args, Clone)]
pub struct EvalArgs {
    /// World: office, apartment, or a ROS map YAML (repeatable).
    #[arg(long = "world")]
    worlds: Vec<String>,
    /// Method (repeatable); default rws, pcss, bbums, and bbdps when every
    /// world has `<weights>/<world>.bin`.
    #[arg(long = "method", value_enum)]
    methods: Vec<MethodArg>,
    /// Episodes per world (1 to 100000).
    #[arg(long, default_value_t = 100, allow_negative_numbers = true)]
    episodes: usize,
    /// Seed.
    #[arg(long, default_value_t = 2024, allow_negative_numbers = true)]
    seed: u64,
    /// Output directory for results.json and episodes.csv (written as one
    /// step; an existing one is refused without --force).
    #[arg(long, default_value = "out/eval")]
    out: PathBuf,
    #[command(flatten)]
    weights: WeightsArg,
    /// Who decides: `native` (the core in-process), `firmware` (the
    /// board's firmware app in-process over a simulated serial link) or
    /// `qemu` (the board's firmware ELF in qemu-system-arm).
    #[arg(long, value_enum, default_value_t = BrainKind::Native)]
    brain: BrainKind,
    /// The firmware's board for `--brain firmware|qemu`, one per folder of
    /// `firmware/boards/`: `f405` (128 KiB,
    /// QEMU netduinoplus2) or `m7` (1 MiB, QEMU mps2-an500). A map larger
    /// than the board holds is refused before the run.
    /// Default: f405.
    #[arg(long, value_enum)]
    board: Option<Board>,
    /// Firmware ELF for `--brain qemu` (default: the board's release ELF,
    /// target/thumbv7em-none-eabihf/release/objsearch-firmware for the f405,
    /// target/m7/thumbv7em-none-eabihf/release/objsearch-firmware for the m7).
    #[arg(long)]
    elf: Option<PathBuf>,
    /// Byte fault rate on the simulated link of `--brain firmware`: each
    /// byte is flipped with this probability and dropped with it (at most
    /// 0.02, `crate::brain::MAX_FAULT_RATE`).
    /// Default: 0.
    #[arg(long, allow_negative_numbers = true)]
    link_faults: Option<f32>,
    /// Also write charts into this folder (`sr.png` with Wilson intervals,
    /// `actions.png` box plots over the pairwise joint episodes with BBUMS,
    /// `spl.png`).
    #[arg(long)]
    plots: Option<PathBuf>,
    #[command(flatten)]
    force: Force,
    #[command(flatten)]
    common: Common,
}

impl EvalArgs {
    /// The library's typed options.
    pub fn options(self) -> EvalOptions {
        EvalOptions {
            worlds: self.worlds,
            methods: self.methods,
            defaults: true,
            episodes: self.episodes,
            seed: self.seed,
            weights: self.weights.weights,
            brain: self.brain,
            board: self.board,
            elf: self.elf,
            link_faults: self.link_faults,
            out: self.out,
            setup: self.common.options(),
        }
    }

    /// The plan: worlds, calibration, weights and methods loaded and checked.
    pub fn plan(self) -> anyhow::Result<EvalPlan> {
        self.options().plan()
    }
}

/// Bytes an evaluation writes, about: a CSV row and its share of the JSON
/// per episode, and the charts.
fn need(a: &EvalArgs) -> u64 {
    let worlds = a.worlds.len().max(2) as u64;
    let methods = a.methods.len().max(4) as u64;
    (a.episodes as u64).saturating_mul(worlds * methods * 400) + (1 << 20)
}

/// Claim `--out` (and `--plots`, the same folder or another) before any work.
fn claim(a: &EvalArgs) -> anyhow::Result<(Outputs, OutFolder, Option<OutFolder>)> {
    let mut outputs = a.force.outputs();
    let same = a
        .plots
        .as_ref()
        .is_some_and(|p| crate::io::output::same_path(p, &a.out));
    let mut names: Vec<&str> = EVAL_FILES.to_vec();
    names.extend(a.brain.files());
    if same {
        names.extend(PLOT_FILES);
    }
    let out = outputs.folder("--out", &a.out, &names, need(a))?;
    let plots = match &a.plots {
        Some(p) if !same => Some(outputs.folder("--plots", p, &PLOT_FILES, 1 << 20)?),
        _ => None,
    };
    if a.plots.is_some() {
        crate::viz::text::ensure_font()?;
    }
    Ok((outputs, out, plots))
}

pub fn run(a: EvalArgs) -> anyhow::Result<()> {
    // The options are checked and the worlds loaded, then every output is
    // claimed (and the charts' font found): all before the episodes.
    let with_plots = a.plots.is_some();
    let plan = a.clone().plan()?;
    let (_outputs, out, plots_folder) = claim(&a)?;
    let r = run_plan(&plan)?;
    // The charts are drawn before anything is written: a chart that fails
    // leaves the old results too.
    let charts = if with_plots {
        draw_plots(&r)?
    } else {
        Vec::new()
    };
    let charts: Vec<(&str, &[u8])> = charts.iter().map(|(n, b)| (*n, b.as_slice())).collect();
    match &plots_folder {
        Some(p) => {
            p.write_all(&charts)?;
            plan.write(&r, &out, &[])?;
            eprintln!("wrote {}/{{{}}}", p.dir().display(), PLOT_FILES.join(","));
        }
        None => plan.write(&r, &out, &charts)?,
    }
    let mut names = EVAL_FILES.to_vec();
    if with_plots && plots_folder.is_none() {
        names.extend(PLOT_FILES);
    }
    eprintln!("wrote {}/{{{}}}", out.dir().display(), names.join(","));
    Ok(())
}

/// Run the plan with a progress bar and print its tables.
fn run_plan(plan: &EvalPlan) -> anyhow::Result<EvalResult> {
    let ahead = plan.cfg.search.cluster.ahead;
    let (ws, methods) = (&plan.worlds, &plan.methods);
    let total = (ws.len() * methods.len() * plan.episodes) as u64;
    let bar = progress_bar(
        total,
        "{elapsed_precise} [{bar:40}] {pos}/{len} episodes, ETA {eta}",
    )?;
    let t0 = std::time::Instant::now();
    let r = plan.run(None, &|| bar.inc(1))?;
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
    Ok(r)
}
