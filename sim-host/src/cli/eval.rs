//! `objsearch eval`: the paper's evaluation protocol, its tables on stdout,
//! and `results.json` + `episodes.csv` in the output directory.

use super::common::{progress_bar, Common, MethodArg, WeightsArg};
use crate::brain::boards::Board;
use crate::eval::setup::{BrainKind, EvalOptions, EvalPlan};
use crate::eval::{mcu_table, tables};
use crate::io::files;
use std::path::PathBuf;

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

pub fn run(a: EvalArgs) -> anyhow::Result<()> {
    // Refuse an unusable output directory before the episodes, not after.
    files::check_writable_dir(&a.out)?;
    for f in ["results.json", "episodes.csv"] {
        files::check_writable_file(&a.out.join(f))?;
    }
    let out = a.out.clone();
    let plots = a.plots.clone();
    if let Some(p) = &plots {
        files::check_writable_dir(p)?;
        crate::viz::text::ensure_font()?;
    }
    let plan = a.plan()?;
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
    // Both files or neither: never a new results.json beside an old CSV.
    plan.write(&r, &out)?;
    eprintln!("wrote {}/results.json and episodes.csv", out.display());
    if let Some(p) = &plots {
        let written = crate::eval::plots::write_plots(&r, p)?;
        let names: Vec<String> = written.iter().map(|f| f.display().to_string()).collect();
        eprintln!("wrote {}", names.join(", "));
    }
    Ok(())
}
