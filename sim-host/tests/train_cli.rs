//! Bad input to `objsearch train` and `objsearch export` (issue 25): every
//! case exits with code 1 before any work (never a panic, a hang or an
//! unbounded allocation), naming the option, or the checkpoint file once
//! and its field once; a run's `--out` folder is not replaced unless
//! resumed from or `--force`.
#![cfg(feature = "train")]

use std::path::Path;
use std::time::Instant;

mod common;
use common::{fails, scratch, succeeds};

const MAX: &str = "18446744073709551615";

/// `fails`, and within a few seconds (the refusal comes before any work).
fn refused(args: &[&str], needles: &[&str]) -> String {
    let t0 = Instant::now();
    let e = fails(args, needles);
    assert!(
        t0.elapsed().as_secs() < 20,
        "{args:?} took {:?}",
        t0.elapsed()
    );
    assert!(!e.contains("panicked"), "{args:?}: {e}");
    e
}

#[test]
fn generated_maps_seeds_past_the_largest_are_refused() {
    refused(
        &["train", "--general", "--maps", "2", "--map-seed", MAX],
        &[
            "--map-seed 18446744073709551615",
            "--maps 2",
            "it may be at most 18446744073709551608",
        ],
    );
    // The training maps fit, the eight calibration maps do not.
    refused(
        &[
            "train",
            "--general",
            "--maps",
            "1",
            "--map-seed",
            "18446744073709551610",
        ],
        &["--map-seed 18446744073709551610", "calibration"],
    );
    refused(
        &["export", "--general", "--map-seed", MAX],
        &["--map-seed 18446744073709551615", "calibration maps"],
    );
}

#[test]
fn counts_are_bounded_and_negative_numbers_are_values() {
    refused(
        &["export", "--calibration-episodes", MAX],
        &[
            "'--calibration-episodes <CALIBRATION_EPISODES>'",
            "0..=10000",
        ],
    );
    refused(
        &["train", "--general", "--maps", MAX],
        &["'--maps <MAPS>'", "1..=1000"],
    );
    for (option, value, range) in [
        ("--episodes", "-1", ""),
        ("--episodes", "1000001", "1..=1000000"),
        ("--buffer", "0", "1..=1000000"),
        ("--batch", "100000", "1..=1024"),
        ("--collect", "100000", "1..=256"),
        ("--train-every", "-8", ""),
        ("--warmup", "-1", ""),
        ("--seed", "-1", ""),
        ("--max-side", "1000", "15..=200"),
    ] {
        let mut args = vec!["train", option, value];
        if option == "--max-side" {
            args.push("--general");
        }
        let needle = format!("invalid value '{value}' for '{option} <");
        refused(&args, &[&needle, range]);
    }
    for bad in ["nan", "inf", "-0.5", "2"] {
        refused(
            &["train", "--eps-start", bad],
            &["'--eps-start <EPS_START>'", "out of range [0, 1]"],
        );
    }
    // A relation between two options names the first.
    refused(
        &["train", "--batch", "64", "--buffer", "32"],
        &["--batch 64: out of range 1..=--buffer (32)"],
    );
    // Memory: 50 000 states of a 200 x 200 generated map are 8 GB.
    refused(
        &["train", "--general", "--max-side", "200"],
        &["--buffer 50000: out of range 1..=", "--max-side 200"],
    );
}

#[test]
fn options_that_would_do_nothing_are_refused() {
    for (option, value) in [("--maps", "3"), ("--map-seed", "5"), ("--max-side", "30")] {
        refused(
            &["train", option, value],
            &[&format!("{option}: only with --general")],
        );
    }
    for (option, value) in [("--map-seed", "5"), ("--max-side", "30")] {
        refused(
            &["export", option, value],
            &[&format!("{option}: only with --general")],
        );
    }
    refused(
        &["train", "--general", "--world", "office"],
        &["--world office: not with --general"],
    );
    refused(
        &["export", "--general", "--world", "apartment"],
        &["--world apartment: not with --general"],
    );
    refused(
        &["train", "--target", "tv"],
        &["--target tv", "training targets"],
    );
    refused(
        &["train", "--general", "--resolution", "0.45"],
        &["--resolution 0.45", "generated maps"],
    );
}

/// A short office run into `out` (weights into `weights`): 4 episodes
/// unless `extra` says `--episodes`.
fn short_run(out: &Path, weights: &Path, extra: &[&str]) -> Vec<String> {
    let episodes = match extra.iter().position(|a| *a == "--episodes") {
        Some(i) => extra[i + 1],
        None => "4",
    };
    let extra: Vec<&str> = match extra.iter().position(|a| *a == "--episodes") {
        Some(i) => [&extra[..i], &extra[i + 2..]].concat(),
        None => extra.to_vec(),
    };
    let mut args: Vec<String> = [
        "train",
        "--episodes",
        episodes,
        "--out",
        &out.display().to_string(),
        "--weights",
        &weights.display().to_string(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

#[test]
fn a_resumed_checkpoint_must_fit_the_run_and_out_is_not_replaced() {
    let d = scratch("train-resume");
    let out = d.join("run");
    succeeds(&strs(&short_run(&out, &d.join("w1"), &[])));
    let ck = out.join("checkpoint.json");
    let first = std::fs::read_to_string(&ck).unwrap();

    // Run twice into the same --out: refused before any work, the
    // checkpoint untouched; resumed from it (or --force) it goes on.
    refused(
        &strs(&short_run(&out, &d.join("w2"), &[])),
        &["--out", "checkpoint.json exists", "--resume", "--force"],
    );
    assert_eq!(std::fs::read_to_string(&ck).unwrap(), first);
    let other = d.join("elsewhere.json");
    std::fs::write(&other, &first).unwrap();
    let from_other = ["--resume", other.to_str().unwrap()];
    refused(
        &strs(&short_run(&out, &d.join("w2"), &from_other)),
        &["checkpoint.json exists"],
    );
    let resume = ["--resume", ck.to_str().unwrap(), "--episodes", "8"];
    succeeds(&strs(&short_run(&out, &d.join("w3"), &resume)));
    succeeds(&strs(&short_run(&out, &d.join("w4"), &["--force"])));

    // Damaged or foreign checkpoints: the file once, the field once.
    let bad = d.join("ck.json");
    let shown = bad.display().to_string();
    let edit = |from: &str, to: &str| {
        assert!(first.contains(from), "{from}");
        std::fs::write(&bad, first.replacen(from, to, 1)).unwrap();
    };
    let fresh = d.join("fresh");
    let run = |extra: &[&str], needles: &[&str]| {
        let mut e = vec!["--resume", shown.as_str()];
        e.extend_from_slice(extra);
        let msg = refused(&strs(&short_run(&fresh, &d.join("w5"), &e)), needles);
        assert_eq!(msg.matches(&shown).count(), 1, "{msg}");
        msg
    };
    edit("\"gamma\":0.99", "\"gamma\":0.0");
    let msg = run(
        &[],
        &["ck.json: field `config.gamma`: 0 is out of range (0, 1]"],
    );
    assert_eq!(msg.matches("gamma").count(), 1, "{msg}");
    edit("\"eps_fraction\":0.6", "\"eps_fraction\":-1.0");
    run(
        &[],
        &["field `config.eps_fraction`: -1 is out of range [0, 1]"],
    );
    edit("\"episode\":4", "\"episode\":999999");
    run(
        &[],
        &["field `episode`: 999999 is more than config.episodes (4)"],
    );
    std::fs::write(&bad, &first).unwrap();
    run(
        &["--episodes", "2"],
        &["field `episode`: 4 is more than this run's episodes (2, --episodes)"],
    );
    run(
        &["--world", "apartment"],
        &["field `world`: \"office\", this run trains \"apartment\""],
    );
    run(
        &["--variant", "geodesic5"],
        &["field `config.channels`: 4, this run trains geodesic5"],
    );
    assert!(!fresh.join("checkpoint.json").exists());
}

#[test]
fn outputs_are_claimed_before_the_work() {
    let d = scratch("train-outputs");
    let file = d.join("file");
    std::fs::write(&file, "keep").unwrap();
    let f = file.display().to_string();
    refused(
        &["export", "--out", &f],
        &["--out", "a folder on its path is a file"],
    );
    refused(
        &["train", "--episodes", "4", "--weights", &f],
        &["--weights", "a folder on its path is a file"],
    );
    let inside = file.join("run").display().to_string();
    refused(
        &[
            "train",
            "--episodes",
            "4",
            "--out",
            &inside,
            "--weights",
            &d.join("w").display().to_string(),
        ],
        &["--out", "a folder on its path is a file"],
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep");
    assert!(!d.join("w").exists(), "a refused run leaves no folder");
    refused(
        &["export", "--out", "<built-in>/weights"],
        &["--out <built-in>/weights: the built-in weights are read-only"],
    );
}
