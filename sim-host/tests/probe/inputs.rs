//! Input files other than maps: search configuration fields (convention 2),
//! weights, calibration and configuration files with junk or special files
//! (conventions 5 and 7), the font of `OBJSEARCH_FONT`, and `train --resume`
//! checkpoints with bad fields (convention 6).

use crate::fixtures::{checkpoint, committed, fifo, junk, link, put, weights, with_field};
use crate::harness::{argv, Case};
use serde_json::json;
use std::path::Path;

const EVAL: &[&str] = &[
    "eval",
    "--world",
    "office",
    "--method",
    "rws",
    "--episodes",
    "1",
    "--out",
    "ev",
];

/// `(table, key, values refused, values accepted)` of the search config.
const FIELDS: &[(&str, &str, &[&str], &[&str])] = &[
    (
        "search",
        "tau",
        &["-1", "0", "nan", "inf", "-inf", "1e300", "2", "\"x\""],
        &["1"],
    ),
    (
        "search",
        "horizon_factor",
        &["-1", "0", "nan", "inf", "-inf", "1e300"],
        &["0.5"],
    ),
    (
        "search",
        "epsilon",
        &["-1", "nan", "inf", "-inf", "1e300", "1.5"],
        &["0", "0.1"],
    ),
    (
        "search",
        "max_blocked",
        &["-1", "1e300", "4294967296", "\"x\""],
        &["1"],
    ),
    ("search", "look_around", &["1", "\"yes\""], &["false"]),
    (
        "search.perception",
        "snap_radius",
        &["-1", "1e300", "nan"],
        &["0"],
    ),
    (
        "search.perception",
        "eta",
        &["-1", "0", "nan", "inf", "-inf", "1e300"],
        &["0.2"],
    ),
    (
        "search.perception",
        "lambda",
        &["-1", "0", "nan", "inf", "-inf", "1e300"],
        &["0.5"],
    ),
    (
        "search.motion",
        "forward_step",
        &["-1", "0", "nan", "inf", "-inf", "1e300"],
        &["0.3"],
    ),
    (
        "search.motion",
        "turn_step",
        &["-1", "0", "nan", "inf", "-inf", "1e300"],
        &["0.4"],
    ),
    (
        "search.planner",
        "robot_radius",
        &["-1", "nan", "inf", "-inf", "1e300"],
        &["0"],
    ),
    ("search.cluster", "k0", &["-1", "0", "1e300"], &["4"]),
    (
        "search.cluster",
        "max_iterations",
        &["-1", "0", "1e300"],
        &["5"],
    ),
    (
        "search.cluster",
        "max_clusters",
        &["-1", "0", "255", "65536"],
        &["64"],
    ),
    (
        "search.cluster",
        "refinement",
        &["\"bogus\"", "1"],
        &["\"split\""],
    ),
    ("search.border", "goals", &["-1", "1e300"], &["3"]),
    (
        "search.border",
        "min_range",
        &["-1", "nan", "inf", "-inf", "1e300"],
        &["0"],
    ),
    (
        "search.border",
        "max_range",
        &["-1", "0", "nan", "inf", "-inf", "1e300"],
        &["3"],
    ),
    ("search.border", "min_level", &["-1", "1e300"], &["1"]),
    ("search.border", "min_face", &["-1", "26"], &["5"]),
    ("search.border", "min_unseen_pct", &["-1", "101"], &["50"]),
    (
        "search.border",
        "near",
        &["-1", "nan", "-inf"],
        &["inf", "2"],
    ),
    (
        "episode",
        "success_radius",
        &["-1", "0", "nan", "inf", "-inf", "1e300"],
        &["1.5"],
    ),
];

/// The config file `c.toml` setting `[table] key = value`.
fn toml(table: &str, key: &str, value: &str) -> String {
    format!("# probe\n[{table}]\n{key} = {value}\n")
}

fn with_eval(extra: &[&str]) -> Vec<String> {
    let mut v = argv(EVAL);
    v.extend(argv(extra));
    v
}

/// Every field of the search configuration with bad and good values.
fn config_field_cases() -> Vec<Case> {
    let mut v = Vec::new();
    for (table, key, bad, good) in FIELDS {
        for x in *bad {
            let text = toml(table, key, x);
            v.push(
                Case::refused(
                    format!("config/field/{key}={x}"),
                    with_eval(&["--config", "c.toml"]),
                    &[key, "c.toml"],
                )
                .setup(move |d| put(d, "c.toml", &text)),
            );
        }
        for x in *good {
            let text = toml(table, key, x);
            v.push(
                Case::ok(
                    format!("config/field/{key}={x}/ok"),
                    with_eval(&["--config", "c.toml"]),
                )
                .setup(move |d| put(d, "c.toml", &text)),
            );
        }
    }
    // The same refusals through `episode`, `config --print` and the variable.
    for (name, args) in [
        ("episode", argv(&["episode", "--config", "c.toml"])),
        (
            "config-print",
            argv(&["config", "--print", "--config", "c.toml"]),
        ),
        (
            "render",
            argv(&["render", "--config", "c.toml", "--out", "r.png"]),
        ),
        (
            "replay",
            argv(&["replay", "--config", "c.toml", "--out", "r.gif"]),
        ),
        (
            "quant-check",
            argv(&[
                "quant-check",
                "--world",
                "office",
                "--episodes",
                "1",
                "--sample-episodes",
                "1",
                "--config",
                "c.toml",
                "--out",
                "q.json",
            ]),
        ),
    ] {
        v.push(
            Case::refused(format!("config/via/{name}"), args, &["tau", "c.toml"])
                .setup(|d| put(d, "c.toml", toml("search", "tau", "nan"))),
        );
    }
    v.push(
        Case::refused("config/via/env", argv(EVAL), &["tau", "c.toml"])
            .env("OBJSEARCH_CONFIG", "c.toml")
            .setup(|d| put(d, "c.toml", toml("search", "tau", "-1"))),
    );
    v.push(
        Case::refused(
            "config/max-range-below-min",
            with_eval(&["--config", "c.toml"]),
            &["max_range", "c.toml"],
        )
        .setup(|d| {
            put(
                d,
                "c.toml",
                "[search.border]\nmin_range = 2\nmax_range = 1\n",
            )
        }),
    );
    v
}

/// Makes the file `path` (relative) in the sandbox.
type MakeFile = fn(&Path, &str);
/// Makes the sandbox of a font case.
type MakeFont = fn(&Path);

/// A file given to `--config`, `--calibration`, `--weights`, `--resume`,
/// `--init` or a variable: junk, empty, special or missing.
fn file_kinds() -> Vec<(&'static str, MakeFile)> {
    vec![
        ("junk", |d, p| put(d, p, junk(3000))),
        ("empty", |d, p| put(d, p, "")),
        ("folder", |d, p| std::fs::create_dir_all(d.join(p)).unwrap()),
        ("missing", |_, _| {}),
        ("dangling-link", |d, p| link(d, "gone", p)),
        ("looping-link", |d, p| {
            link(d, p.rsplit('/').next().unwrap(), p)
        }),
        ("fifo", |d, p| {
            if let Some(parent) = Path::new(p).parent() {
                std::fs::create_dir_all(d.join(parent)).unwrap();
            }
            fifo(d, p)
        }),
        ("dev-zero", |d, p| link(d, "/dev/zero", p)),
        ("text-1mb-line", |d, p| put(d, p, "y".repeat(1 << 20))),
    ]
}

/// Each kind of bad file as `path` for `args` (empty config is valid TOML).
fn bad_file_cases(
    family: &str,
    args: Vec<String>,
    path: &'static str,
    key: &'static str,
) -> Vec<Case> {
    let mut v = Vec::new();
    for (kind, make) in file_kinds() {
        if family == "config" && kind == "empty" {
            v.push(
                Case::ok("input/config/empty-is-defaults", args.clone())
                    .setup(move |d| make(d, path)),
            );
            continue;
        }
        let mut c = Case::refused(format!("input/{family}/{kind}"), args.clone(), &[key])
            .setup(move |d| make(d, path));
        if kind.ends_with("link") {
            c = c.forbid("absent").forbid("no bbdps network");
        }
        if kind == "text-1mb-line" {
            c = c.small_stderr();
        }
        v.push(c);
    }
    v
}

/// Weights, calibration and configuration files, and the font.
fn file_cases() -> Vec<Case> {
    let mut v = Vec::new();
    v.extend(bad_file_cases(
        "config",
        with_eval(&["--config", "c.toml"]),
        "c.toml",
        "c.toml",
    ));
    v.extend(bad_file_cases(
        "calibration",
        argv(&["episode", "--calibration", "cal.json"]),
        "cal.json",
        "cal.json",
    ));
    v.extend(weights_file_cases());
    v.extend(float_weights_cases());
    v.extend(calibration_cases());
    v.extend(font_cases());
    v
}

/// `--weights DIR` (and `$OBJSEARCH_WEIGHTS`) whose int8 file is bad.
fn weights_file_cases() -> Vec<Case> {
    let mut v = Vec::new();
    let bbdps = argv(&["episode", "--method", "bbdps", "--weights", "w"]);
    let store = |f: fn(&Path, &str)| {
        move |d: &Path| {
            weights(d, "w");
            std::fs::remove_file(d.join("w/office.bin")).unwrap();
            f(d, "w/office.bin");
        }
    };
    for (kind, make) in file_kinds() {
        if kind == "missing" {
            // No world network: the general one decides, as documented
            // (docs/guide/training.md), and the run says so.
            v.push(
                Case::ok("input/weights-bin/missing-uses-general", bbdps.clone())
                    .setup(store(make)),
            );
            continue;
        }
        let mut c = Case::refused(
            format!("input/weights-bin/{kind}"),
            bbdps.clone(),
            &["office.bin"],
        )
        .setup(store(make));
        if kind.ends_with("link") {
            c = c.forbid("no bbdps network");
        }
        v.push(c);
    }
    let truncated = |d: &Path| {
        weights(d, "w");
        let b = committed("weights/office.bin");
        put(d, "w/office.bin", &b[..b.len() / 2]);
    };
    v.push(
        Case::refused(
            "input/weights-bin/truncated",
            bbdps.clone(),
            &["office.bin"],
        )
        .setup(truncated),
    );
    let flipped = |d: &Path| {
        weights(d, "w");
        let mut b = committed("weights/office.bin");
        let n = b.len();
        b[n / 2] ^= 0xff;
        put(d, "w/office.bin", b);
    };
    v.push(
        Case::refused(
            "input/weights-bin/one-byte-flipped",
            bbdps.clone(),
            &["office.bin"],
        )
        .setup(flipped),
    );
    v.push(
        Case::refused(
            "input/weights-bin/via-env",
            argv(&["episode", "--method", "bbdps"]),
            &["office.bin"],
        )
        .env("OBJSEARCH_WEIGHTS", "w")
        .setup(|d| {
            weights(d, "w");
            put(d, "w/office.bin", junk(500));
        }),
    );
    v.push(
        Case::refused(
            "input/weights-general/junk",
            argv(&["episode", "--method", "bbdps-general", "--weights", "w"]),
            &["general.bin"],
        )
        .setup(|d| {
            weights(d, "w");
            put(d, "w/general.bin", junk(800));
        }),
    );
    v
}

/// Calibration files with a bad temperature, through the option and the variable.
fn calibration_cases() -> Vec<Case> {
    let mut v = Vec::new();
    for (kind, v2) in [
        ("-1", "-1"),
        ("0", "0"),
        ("1e300", "1e300"),
        ("text", "\"hot\""),
        ("null", "null"),
    ] {
        v.push(
            Case::refused(
                format!("input/calibration/temperature={kind}"),
                argv(&["episode", "--calibration", "cal.json"]),
                &["cal.json", "temperature"],
            )
            .setup(move |d| put(d, "cal.json", format!("{{\"temperature\": {v2}}}"))),
        );
    }
    v.push(
        Case::refused(
            "input/calibration/via-env",
            argv(&["episode"]),
            &["cal.json"],
        )
        .env("OBJSEARCH_CALIBRATION", "cal.json")
        .setup(|d| put(d, "cal.json", junk(100))),
    );
    v.push(
        Case::refused(
            "input/calibration/eval-junk",
            with_eval(&["--calibration", "cal.json"]),
            &["cal.json"],
        )
        .setup(|d| put(d, "cal.json", junk(100))),
    );
    v
}

/// Float networks (`bbdps-float`, `train --init`) with bad contents.
fn float_weights_cases() -> Vec<Case> {
    let base: serde_json::Value =
        serde_json::from_slice(&committed("weights/office.float.json")).unwrap();
    let mut v = Vec::new();
    let muts: [(&str, &str, serde_json::Value); 5] = [
        ("channels-7", "channels", json!(7)),
        ("channels-text", "channels", json!("four")),
        ("w-1e39", "w.0.0", json!(1e39)),
        ("b-missing-layer", "b", json!([])),
        (
            "trained-for-apartment",
            "trained_for.world",
            json!("apartment"),
        ),
    ];
    for (name, path, value) in muts {
        let text = with_field(base.clone(), path, value).to_string();
        let t2 = text.clone();
        v.push(
            Case::refused(
                format!("input/weights-float/{name}"),
                argv(&["episode", "--method", "bbdps-float", "--weights", "w"]),
                &["office.float.json"],
            )
            .setup(move |d| {
                weights(d, "w");
                put(d, "w/office.float.json", &text);
            }),
        );
        if name != "trained-for-apartment" {
            v.push(
                Case::refused(
                    format!("input/train-init/{name}"),
                    argv(&[
                        "train",
                        "--init",
                        "n.json",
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
                    ]),
                    &["n.json"],
                )
                .setup(move |d| put(d, "n.json", &t2)),
            );
        }
    }
    v.extend(bad_file_cases(
        "train-init",
        argv(&[
            "train",
            "--init",
            "n.json",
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
        ]),
        "n.json",
        "n.json",
    ));
    v
}

/// `OBJSEARCH_FONT` naming what is not a font: refused without reading.
fn font_cases() -> Vec<Case> {
    let mut v = Vec::new();
    let kinds: [(&str, &str, MakeFont); 7] = [
        ("dev-zero", "/dev/zero", |_| {}),
        ("fifo", "font.ttf", |d| fifo(d, "font.ttf")),
        ("folder", "font.ttf", |d| {
            std::fs::create_dir(d.join("font.ttf")).unwrap()
        }),
        ("junk", "font.ttf", |d| put(d, "font.ttf", junk(10_000))),
        ("empty", "font.ttf", |d| put(d, "font.ttf", "")),
        ("missing", "font.ttf", |_| {}),
        ("dangling-link", "font.ttf", |d| {
            link(d, "gone.ttf", "font.ttf")
        }),
    ];
    for (kind, path, make) in kinds {
        for (cmd, args) in [
            ("replay", argv(&["replay", "--out", "r.gif"])),
            ("eval-plots", with_eval(&["--plots", "pl"])),
        ] {
            v.push(
                Case::refused(format!("input/font/{cmd}/{kind}"), args, &[path])
                    .env("OBJSEARCH_FONT", path)
                    .setup(make),
            );
        }
    }
    v
}

const RESUME: &[&str] = &[
    "train",
    "--resume",
    "ck.json",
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

/// `train --resume` with a checkpoint whose field `path` is `value`.
fn ck_case(
    name: &str,
    episode: usize,
    path: &str,
    value: serde_json::Value,
    key: &'static str,
) -> Case {
    let text = with_field(checkpoint(episode), path, value).to_string();
    Case::refused(
        format!("input/checkpoint/{name}"),
        argv(RESUME),
        &[key, "ck.json"],
    )
    .setup(move |d| put(d, "ck.json", &text))
}

/// Checkpoints with a bad field (convention 6) and damaged files.
fn checkpoint_cases() -> Vec<Case> {
    let mut v = vec![
        ck_case("gamma-0", 1, "config.gamma", json!(0.0), "gamma"),
        ck_case("gamma-2", 1, "config.gamma", json!(2.0), "gamma"),
        ck_case("gamma-1e39", 1, "config.gamma", json!(1e39), "gamma"),
        ck_case(
            "eps-fraction-negative",
            1,
            "config.eps_fraction",
            json!(-1.0),
            "eps_fraction",
        ),
        ck_case("eps-end-2", 1, "config.eps_end", json!(2.0), "eps_end"),
        ck_case("lr-0", 1, "config.lr", json!(0.0), "lr"),
        ck_case("lr-negative", 1, "config.lr", json!(-0.1), "lr"),
        ck_case("batch-0", 1, "config.batch", json!(0), "batch"),
        ck_case("buffer-below-batch", 1, "config.buffer", json!(2), "buffer"),
        ck_case(
            "target-update-0",
            1,
            "config.target_update",
            json!(0),
            "target_update",
        ),
        ck_case(
            "checkpoint-every-0",
            1,
            "config.checkpoint_every",
            json!(0),
            "checkpoint_every",
        ),
        ck_case("channels-7", 1, "config.channels", json!(7), "channels"),
        ck_case("episode-beyond-episodes", 9, "steps", json!(1), "episode"),
        ck_case("episode-max", 1, "episode", json!(u64::MAX), "episode"),
        ck_case("episode-negative", 1, "episode", json!(-1), "episode"),
        ck_case("adam-m-short", 1, "adam.m.0", json!([0.0]), "adam.m"),
        ck_case("adam-v-missing", 1, "adam.v", json!([]), "adam.v"),
        ck_case("online-channels", 1, "online.channels", json!(5), "online"),
        ck_case(
            "target-weight-1e39",
            1,
            "target.w.0.0",
            json!(1e39),
            "target",
        ),
        ck_case("curve-1e39", 1, "curve.0.2", json!(1e39), "curve"),
        ck_case("wall-negative", 1, "wall_s", json!(-5.0), "wall_s"),
        ck_case("world-apartment", 1, "world", json!("apartment"), "world"),
        ck_case(
            "world-text-100kb",
            1,
            "world",
            json!("z".repeat(100_000)),
            "world",
        )
        .small_stderr(),
    ];
    let full = checkpoint(1).to_string();
    let half = full[..full.len() / 2].to_string();
    v.push(
        Case::refused("input/checkpoint/truncated", argv(RESUME), &["ck.json"])
            .setup(move |d| put(d, "ck.json", &half)),
    );
    v.extend(bad_file_cases(
        "checkpoint",
        argv(RESUME),
        "ck.json",
        "ck.json",
    ));
    v
}

/// Every case of this family.
pub fn cases() -> Vec<Case> {
    let mut v = config_field_cases();
    v.extend(file_cases());
    v.extend(checkpoint_cases());
    v
}
