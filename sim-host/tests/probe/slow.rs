//! The slow set (`OBJSEARCH_PROBE=all`): real training runs and checkpoints,
//! full-size evaluations, writers whose success is a training run, and the
//! large third-party maps of `OBJSEARCH_MAPS` / `OBJSEARCH_MAPS_LARGE`
//! (skipped with a `skipped:` line when the variable is unset).

use crate::fixtures::{checkpoint, put, weights, with_field};
use crate::harness::{argv, Case, RunResult};
use serde_json::json;
use std::path::{Path, PathBuf};

/// The slow cases' timeout, seconds.
const SLOW: u64 = 300;

const TINY: &[&str] = &[
    "train",
    "--episodes",
    "2",
    "--warmup",
    "4",
    "--batch",
    "4",
    "--out",
    "tr",
    "--weights",
    "tw",
];

fn tiny(extra: &[&str]) -> Vec<String> {
    let mut v = argv(TINY);
    v.extend(argv(extra));
    v
}

/// Train the tiny run in `d` with the binary itself; its checkpoint.
fn real_checkpoint(d: &Path) -> serde_json::Value {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_objsearch"))
        .args([
            "train",
            "--episodes",
            "2",
            "--warmup",
            "4",
            "--batch",
            "4",
            "--out",
            "seed-run",
            "--weights",
            "seed-w",
        ])
        .current_dir(d)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "tiny train: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let ck = serde_json::from_slice(&std::fs::read(d.join("seed-run/checkpoint.json")).unwrap())
        .unwrap();
    std::fs::remove_dir_all(d.join("seed-run")).unwrap();
    std::fs::remove_dir_all(d.join("seed-w")).unwrap();
    ck
}

/// Training and checkpoint cases.
fn train_cases() -> Vec<Case> {
    let resume = |extra: &[&str]| {
        let mut v = argv(&[
            "train",
            "--resume",
            "ck.json",
            "--warmup",
            "4",
            "--batch",
            "4",
            "--out",
            "tr",
            "--weights",
            "tw",
        ]);
        v.extend(argv(extra));
        v
    };
    let real = |name: &str, path: &'static str, value: serde_json::Value, key: &'static str| {
        Case::refused(
            format!("slow/checkpoint/real-{name}"),
            resume(&["--episodes", "2"]),
            &[key, "ck.json"],
        )
        .timeout(SLOW)
        .setup(move |d| {
            let ck = with_field(real_checkpoint(d), path, value.clone());
            put(d, "ck.json", ck.to_string());
        })
    };
    let hand = checkpoint(1).to_string();
    vec![
        Case::ok("slow/train/tiny", tiny(&[])).timeout(SLOW),
        Case::ok(
            "slow/train/tiny-geodesic5",
            tiny(&["--variant", "geodesic5"]),
        )
        .timeout(SLOW),
        Case::ok(
            "slow/train/tiny-general",
            tiny(&["--general", "--maps", "2", "--max-side", "30"]),
        )
        .timeout(SLOW),
        Case::ok("slow/train/eps-start-half", tiny(&["--eps-start", "0.5"])).timeout(SLOW),
        Case::ok("slow/train/collect-1", tiny(&["--collect", "1"])).timeout(SLOW),
        Case::any(
            "slow/train/seed-max",
            tiny(&["--seed", "18446744073709551615"]),
        )
        .timeout(SLOW),
        Case::ok(
            "slow/train/init-committed",
            tiny(&["--init", "n.json", "--eps-start", "0.2"]),
        )
        .timeout(SLOW)
        .setup(|d| {
            weights(d, "w");
            std::fs::copy(d.join("w/office.float.json"), d.join("n.json")).unwrap();
        }),
        Case::ok(
            "slow/checkpoint/handmade-resumes",
            resume(&["--episodes", "3"]),
        )
        .timeout(SLOW)
        .setup(move |d| put(d, "ck.json", &hand)),
        Case::ok("slow/checkpoint/real-resumes", resume(&["--episodes", "4"]))
            .timeout(SLOW)
            .setup(|d| put(d, "ck.json", real_checkpoint(d).to_string())),
        real("gamma-0", "config.gamma", json!(0.0), "gamma"),
        real(
            "eps-fraction-negative",
            "config.eps_fraction",
            json!(-1.0),
            "eps_fraction",
        ),
        real("episode-beyond", "episode", json!(9), "episode"),
        real("lr-0", "config.lr", json!(0.0), "lr"),
        Case::ok("slow/train/force-over-old", tiny(&["--force"]))
            .timeout(SLOW)
            .setup(|d| put(d, "tw/office.bin", "OLD")),
        Case::refused(
            "slow/train/full-disk-old-kept",
            tiny(&["--force"]),
            &["checkpoint.json"],
        )
        .timeout(SLOW)
        .fsize(64)
        .setup(|d| put(d, "tw/office.bin", "OLD")),
        Case::refused("slow/train/full-disk-new", tiny(&[]), &["tr"])
            .timeout(SLOW)
            .fsize(64),
    ]
}

/// Whitespace-separated words as arguments.
fn words(s: &str) -> Vec<String> {
    s.split_whitespace().map(String::from).collect()
}

/// Full-size runs of the other commands: `ok` or `any`, name, command.
const RUNS: &str = "
ok  eval/default-protocol      eval --out ev
ok  eval/firmware-bbdps        eval --brain firmware --method bbdps --episodes 10 --out ev
ok  eval/plots                 eval --episodes 5 --out ev --plots pl
ok  quant-check/short          quant-check --episodes 5 --sample-episodes 20 --out q.json
any quant-check/general        quant-check --variant general --episodes 2 --sample-episodes 5 --out q.json
ok  export/general             export --general --out exp
ok  export/default-calibration export --out exp
ok  calibrate/default-samples  calibrate --out c.json
ok  generate/ten-large         generate --count 10 --max-side 200 --out gen
ok  replay/three-methods       replay --method rws --method bbums --method bbdps --out r.gif --record r.mcap
any eval/episodes-100000       eval --world office --method rws --episodes 100000 --out ev
";

fn run_cases() -> Vec<Case> {
    RUNS.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let mut col = l.split_whitespace();
            let (kind, name) = (col.next().unwrap(), col.next().unwrap());
            let args: Vec<String> = col.map(String::from).collect();
            let name = format!("slow/{name}");
            let c = if kind == "ok" {
                Case::ok(name, args)
            } else {
                Case::any(name, args)
            };
            c.timeout(SLOW)
        })
        .collect()
}

/// The map YAMLs in the folder named by `var` (one level of sub-folders).
fn map_yamls(var: &str) -> Option<Vec<PathBuf>> {
    let dir = std::env::var_os(var).filter(|v| !v.is_empty())?;
    let mut out = Vec::new();
    for e in std::fs::read_dir(&dir).ok()?.flatten() {
        for f in std::fs::read_dir(e.path()).into_iter().flatten().flatten() {
            if f.path().extension().is_some_and(|x| x == "yaml") {
                out.push(f.path());
            }
        }
    }
    out.sort();
    Some(out)
}

/// Whether the MCAP `rel` exists and is under 100 MB.
fn mcap_under_100mb(d: &Path, rel: &str) -> Result<(), String> {
    let n = std::fs::metadata(d.join(rel))
        .map_err(|e| format!("{rel}: {e}"))?
        .len();
    if n >= 100_000_000 {
        return Err(format!("{rel} is {} MB (limit 100 MB)", n / 1_000_000));
    }
    Ok(())
}

/// The cases of one third-party map `yaml` (folder name `label`).
fn one_map(label: &str, yaml: &Path) -> Vec<Case> {
    let y = yaml.display().to_string();
    let case = |what: &str, cmd: &str| {
        let args = words(&cmd.replace('@', &y));
        Case::any(format!("slow/maps/{label}/{what}"), args).timeout(SLOW)
    };
    let mut v = vec![
        case("episode", "episode --world @ --method bbums"),
        case("episode-0.6", "episode --world @ --resolution 0.6"),
        case(
            "eval",
            "eval --world @ --method rws --method bbums --episodes 3 --out ev",
        ),
        case("weights", "weights --world @"),
        case("render", "render --world @ --out r.png"),
    ];
    if label == "willow_full" {
        v.push(case(
            "replay-cell-px-30",
            "replay --world @ --cell-px 30 --out r.gif",
        ));
        v.push(case(
            "firmware-f405",
            "eval --world @ --brain firmware --episodes 1 --out ev",
        ));
        let rec = words(&format!("episode --world {y} --record e.mcap"));
        v.push(
            Case::ok(format!("slow/maps/{label}/episode-record"), rec)
                .timeout(SLOW)
                .after(|d: &Path, _: &[RunResult]| mcap_under_100mb(d, "e.mcap")),
        );
    }
    v
}

/// Cases on the third-party maps (one skipped case per unset variable).
fn map_cases() -> Vec<Case> {
    let mut v = Vec::new();
    for var in ["OBJSEARCH_MAPS", "OBJSEARCH_MAPS_LARGE"] {
        let Some(yamls) = map_yamls(var) else {
            let c = Case::ok(format!("slow/maps/{var}"), argv(&["episode"]));
            v.push(c.skip(format!("{var} is not set")));
            continue;
        };
        for y in yamls {
            let label = y.parent().and_then(|p| p.file_name()).unwrap();
            v.extend(one_map(&label.to_string_lossy(), &y));
        }
    }
    v
}

/// Every slow case.
pub fn cases() -> Vec<Case> {
    let mut v = train_cases();
    v.extend(run_cases());
    v.extend(map_cases());
    v.extend(crate::outputs::slow_cases());
    v
}
