//! The search configuration file (`--config`, `objsearch config --print`)
//! and the built-in defaults (weights, calibration): the binary runs the
//! same from any working directory.

use objsearch_sim::episode::config::ConfigFile;
use std::path::Path;
use std::process::{Command, Output};

mod common;
use common::{fails, root, run, scratch, succeeds};

/// `objsearch args` from `dir`, without the variables that would point it
/// elsewhere.
fn run_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_objsearch"))
        .args(args)
        .current_dir(dir)
        .env_remove("OBJSEARCH_WEIGHTS")
        .env_remove("OBJSEARCH_CALIBRATION")
        .env_remove("OBJSEARCH_CONFIG")
        .output()
        .expect("objsearch runs")
}

#[test]
fn print_of_no_file_is_the_committed_example_and_the_defaults() {
    let printed = succeeds(&["config", "--print"]);
    assert!(printed.contains("T = 1.573"), "{printed}");
    let committed = root().join("config/search.toml");
    let text = std::fs::read_to_string(&committed).unwrap();
    let from_print = ConfigFile::parse(Path::new("print"), &printed).unwrap();
    let from_file = ConfigFile::parse(&committed, &text).unwrap();
    assert_eq!(from_print, from_file);
    assert_eq!(from_file, ConfigFile::default());
    // A file's values show, the rest stay the defaults.
    let d = scratch("config-print");
    let f = d.join("b.toml");
    std::fs::write(&f, "[search.border]\ngoals = 3\n").unwrap();
    let printed = succeeds(&["config", "--print", "--config", &f.display().to_string()]);
    let back = ConfigFile::parse(Path::new("print"), &printed).unwrap();
    assert_eq!(back.search.border.goals, 3);
    assert_eq!(back.search.cluster, ConfigFile::default().search.cluster);
}

#[test]
fn unknown_keys_and_bad_values_are_refused_naming_the_file_and_key() {
    let d = scratch("config-bad");
    let f = d.join("bad.toml");
    let fs = f.display().to_string();
    std::fs::write(&f, "[search.border]\ngoal = 3\n").unwrap();
    fails(
        &["episode", "--config", &fs],
        &["bad.toml", "unknown field `goal`"],
    );
    std::fs::write(&f, "[search.cluster]\nmax_clusters = 0\n").unwrap();
    let t0 = std::time::Instant::now();
    fails(
        &[
            "eval",
            "--config",
            &fs,
            "--out",
            &d.join("o").display().to_string(),
        ],
        &["bad.toml", "field `search.cluster.max_clusters`", "found 0"],
    );
    assert!(t0.elapsed().as_secs() < 20, "refused only after the run");
    assert!(!d.join("o").join("episodes.csv").exists());
    fails(
        &[
            "eval",
            "--config",
            &d.join("none.toml").display().to_string(),
        ],
        &["none.toml"],
    );
    // The research flags are gone: the file sets them.
    fails(&["eval", "--border-goals", "3"], &["--border-goals"]);
}

#[test]
fn a_file_changes_the_search_as_the_core_setting_does() {
    let d = scratch("config-border");
    let f = root().join("config/border3.toml").display().to_string();
    let with = |cfg: Option<&str>| {
        let mut args = vec!["episode", "--method", "pcss", "--index", "2"];
        if let Some(c) = cfg {
            args.extend(["--config", c]);
        }
        succeeds(&args)
    };
    let (plain, border) = (with(None), with(Some(&f)));
    assert_ne!(plain, border, "border viewpoints change the episode");
    let defaults = d.join("defaults.toml");
    std::fs::copy(root().join("config/search.toml"), &defaults).unwrap();
    assert_eq!(with(Some(&defaults.display().to_string())), plain);
}

#[test]
fn eval_runs_from_any_directory_with_the_built_in_weights_and_calibration() {
    let anywhere = scratch("anywhere");
    let (a, b) = (anywhere.join("a"), scratch("anywhere-root").join("b"));
    let args = |out: &Path| {
        vec![
            "eval".to_string(),
            "--method".into(),
            "pcss".into(),
            "--method".into(),
            "bbdps".into(),
            "--episodes".into(),
            "4".into(),
            "--out".into(),
            out.display().to_string(),
        ]
    };
    let args_a = args(&a);
    let o = run_in(
        &anywhere,
        &args_a.iter().map(String::as_str).collect::<Vec<_>>(),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(!err.contains("warning"), "{err}");
    assert!(
        err.contains("bbdps on office: <built-in>/weights/office.bin"),
        "{err}"
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("T = 1.573"), "{stdout}");
    // The same episodes as from the repository root with its files named.
    let mut args_b = args(&b);
    let (w, c) = (
        root().join("weights"),
        root().join("config/calibration.json"),
    );
    args_b.extend(["--weights".into(), w.display().to_string()]);
    args_b.extend(["--calibration".into(), c.display().to_string()]);
    let o = run(&args_b.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = |d: &Path| std::fs::read(d.join("episodes.csv")).unwrap();
    assert_eq!(csv(&a), csv(&b));
    let lines = String::from_utf8(csv(&a)).unwrap();
    assert!(lines.lines().any(|l| l.contains(",bbdps,")), "{lines}");
    // A variable names a weights folder; a missing one is an error, not a fallback.
    let o = Command::new(env!("CARGO_BIN_EXE_objsearch"))
        .args(["episode", "--method", "bbdps"])
        .current_dir(&anywhere)
        .env("OBJSEARCH_WEIGHTS", anywhere.join("nothing"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("nothing/"));
}
