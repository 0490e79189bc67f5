//! Project tasks, run as `cargo xtask <task>` (the alias is in
//! `.cargo/config.toml`). Each task does its own set-up, so one command works
//! on a fresh clone:
//!
//! - `test [ARGS]`: set-up (rustup target and `llvm-tools`, `qemu-system-arm`),
//!   then `cargo test --workspace ARGS` (without `--workspace` when ARGS pick a
//!   package with `-p`); without ARGS also the Python package's tests (a venv
//!   in `target/python-venv`, `pip install ./python pytest`, `pytest python/tests`).
//! - `check`: the board folders, format, lints, the no_std core builds, the
//!   core's dependency allowlist and every board's firmware build (the
//!   boards are the folders of `firmware/boards/`).
//! - `budget`: every board's firmware memory budget (`scripts/memory-budget.sh`).
//! - `fixtures`: redraw the map fixtures in `tests/fixtures/maps/`.
//! - `probe`: the whole bad-input probe of the CLI (fast and slow set, release):
//!   `OBJSEARCH_PROBE=all cargo test -p objsearch-sim --release --test probe`.
//! - `setup`: only the set-up.
//!
//! Only std: the task must build in seconds before anything else is built.

mod check;
mod cmd;
mod setup;
mod sizes;

use cmd::{cargo, command, run, section, TaskError};
use std::path::Path;
use std::process::Command;

/// The help text.
pub const USAGE: &str = "\
usage: cargo xtask <task> [ARGS]

tasks:
  test [ARGS]  set up (rustup target + llvm-tools, qemu-system-arm), then run
               `cargo test --workspace ARGS`; ARGS with -p/--package test only
               those packages, e.g. `cargo xtask test -p objsearch-tests --test maps`;
               without ARGS, then the Python package: a venv in target/python-venv,
               `pip install ./python pytest`, `pytest python/tests`
  check        board folders (firmware/boards/), cargo fmt --check, clippy (host
               and Cortex-M, every board), no_std core builds, core dependency
               allowlist, every board's firmware build
  budget       firmware memory budget of every board (scripts/memory-budget.sh;
               SKIP_HIL=1 reuses the stack figures of the last HIL tests)
  fixtures     redraw the map fixtures in tests/fixtures/maps/
  probe        the bad-input probe of the CLI, fast and slow set (release):
               OBJSEARCH_PROBE=all cargo test -p objsearch-sim --release --test probe;
               the fast set alone runs in `test`
  sizes        the size rule of `check` alone (files <= 800 lines, functions <= 100;
               exceptions in xtask/size-exceptions.txt, a list that only shrinks)
  setup        only the set-up of `test`

environment:
  OBJSEARCH_MAPS        folder of the third-party ROS maps (e.g. ../shared/maps);
                        unset: their tests print that they are skipped
  OBJSEARCH_MAPS_LARGE  folder of the large third-party maps (../shared/maps-large)";

/// The variables that name the third-party map folders.
const MAP_VARS: [&str; 2] = ["OBJSEARCH_MAPS", "OBJSEARCH_MAPS_LARGE"];

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Err(e) = dispatch(&args) {
        eprintln!("xtask: {e}");
        std::process::exit(e.exit_code());
    }
}

fn dispatch(args: &[String]) -> Result<(), TaskError> {
    let (task, rest) = args
        .split_first()
        .ok_or_else(|| TaskError::Usage("no task given".into()))?;
    let no_args = || {
        if rest.is_empty() {
            Ok(())
        } else {
            Err(TaskError::Usage(format!(
                "`{task}` takes no arguments, found {rest:?}"
            )))
        }
    };
    match task.as_str() {
        "test" => test(rest),
        "check" => no_args().and_then(|()| check::Check::default().run()),
        "budget" => no_args().and_then(|()| budget()),
        "fixtures" => no_args().and_then(|()| fixtures()),
        "probe" => no_args().and_then(|()| probe()),
        "sizes" => no_args().and_then(|()| check::Check::default().sizes()),
        "setup" => no_args().and_then(|()| setup::Setup::default().all()),
        "help" | "-h" | "--help" => {
            println!("{USAGE}");
            Ok(())
        }
        other => Err(TaskError::Usage(format!("unknown task `{other}`"))),
    }
}

/// Set up, then run the tests.
fn test(args: &[String]) -> Result<(), TaskError> {
    setup::Setup::default().all()?;
    section("third-party maps");
    map_folders()?;
    section("tests");
    let mut c = cargo();
    c.arg("test");
    let whole = !picks_packages(args);
    if whole {
        c.arg("--workspace");
    }
    run(c.args(args))?;
    if whole && args.is_empty() {
        python()?;
    }
    Ok(())
}

/// The Python package's tests, as its issue states them: a venv
/// (`target/python-venv`), `pip install ./python pytest`, `pytest
/// python/tests`, comparing with the CLI `cargo test` just built.
fn python() -> Result<(), TaskError> {
    section("python package (pip install ./python, pytest python/tests)");
    let python = setup::find_on_path("python3").ok_or_else(|| {
        TaskError::Rule(
            "python3 not found: the python/ package tests need Python 3.9+ with venv and pip"
                .into(),
        )
    })?;
    let venv = cmd::root().join("target").join("python-venv");
    if !venv.join("bin").join("pip").exists() {
        run(Command::new(python).args(["-m", "venv"]).arg(&venv))?;
    }
    let bin = venv.join("bin");
    run(Command::new(bin.join("pip"))
        .args(["install", "--quiet", "./python", "pytest"])
        .current_dir(cmd::root()))?;
    let cli = cmd::root().join("target").join("debug").join("objsearch");
    run(Command::new(bin.join("pytest"))
        .args(["-q", "python/tests"])
        .env("OBJSEARCH_CLI", cli)
        .current_dir(cmd::root()))
}

/// Report the map variables; fail early if one names a missing folder (the
/// map tests would fail after the whole build).
fn map_folders() -> Result<(), TaskError> {
    for var in MAP_VARS {
        match std::env::var_os(var).filter(|v| !v.is_empty()) {
            None => eprintln!("{var} is not set: the tests of those maps will be skipped"),
            Some(dir) if Path::new(&dir).is_dir() => {
                eprintln!("{var} = {}", Path::new(&dir).display())
            }
            Some(dir) => {
                return Err(TaskError::Rule(format!(
                    "{var} names {}, which is not a folder",
                    Path::new(&dir).display()
                )))
            }
        }
    }
    Ok(())
}

/// Whether cargo arguments (before any `--`) choose packages themselves.
fn picks_packages(args: &[String]) -> bool {
    args.iter().take_while(|a| *a != "--").any(|a| {
        a == "-p"
            || a == "--package"
            || a.starts_with("--package=")
            || (a.starts_with("-p") && !a.starts_with("--"))
            || a == "--manifest-path"
            || a.starts_with("--manifest-path=")
            || a == "--workspace"
    })
}

/// The memory budget script (needs python3).
fn budget() -> Result<(), TaskError> {
    setup::Setup::default().all()?;
    let boards: Vec<String> = check::board_folders()?
        .into_iter()
        .map(|b| b.name)
        .collect();
    section(&format!(
        "memory budget, {} (release ELFs + stack high-water marks from the HIL runs)",
        boards.join(" and ")
    ));
    run(command("bash").arg("scripts/memory-budget.sh"))
}

/// The bad-input probe with its slow set (`sim-host/tests/probe.rs`), on
/// the release binary; the map variables are passed on when set.
fn probe() -> Result<(), TaskError> {
    section("third-party maps");
    map_folders()?;
    section("bad-input probe, fast and slow set (OBJSEARCH_PROBE=all)");
    let mut c = cargo();
    c.args([
        "test",
        "-p",
        "objsearch-sim",
        "--release",
        "--test",
        "probe",
    ])
    .env("OBJSEARCH_PROBE", "all");
    run(&mut c)
}

/// Redraw the map fixtures with the generator in `tests/src/fixtures.rs`.
fn fixtures() -> Result<(), TaskError> {
    run(cargo().args([
        "run",
        "--quiet",
        "-p",
        "objsearch-tests",
        "--example",
        "write-fixtures",
    ]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings(a: &[&str]) -> Vec<String> {
        a.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn package_arguments_replace_workspace() {
        assert!(!picks_packages(&strings(&[])));
        assert!(!picks_packages(&strings(&["--release", "--", "-p"])));
        assert!(picks_packages(&strings(&["-p", "objsearch-tests"])));
        assert!(picks_packages(&strings(&["-pobjsearch-tests"])));
        assert!(picks_packages(&strings(&[
            "--package=objsearch-sim",
            "--lib"
        ])));
        assert!(!picks_packages(&strings(&["--test", "maps"])));
    }

    #[test]
    fn usage_errors_exit_2_and_show_the_help() {
        let e = dispatch(&strings(&["frobnicate"])).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("unknown task `frobnicate`"), "{e}");
        assert!(e.to_string().contains("cargo xtask <task>"), "{e}");
        let e = dispatch(&strings(&["check", "extra"])).unwrap_err();
        assert!(e.to_string().contains("takes no arguments"), "{e}");
        assert!(dispatch(&[]).is_err());
    }
}
