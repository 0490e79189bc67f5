//! Numeric and enumerated options: every numeric option of every subcommand
//! with negative, zero, non-finite, huge, overflowing, non-numeric and empty
//! values (refused naming the option: convention 1), the values that must
//! work, the seed overflows, and options that do nothing for the chosen
//! brain (convention 3).

use crate::fixtures::{hall, HALL_YAML};
use crate::harness::{argv, Case, Setup};
use std::sync::Arc;

/// `u64::MAX`.
pub const U64_MAX: &str = "18446744073709551615";
/// Bad for any integer option.
const INT_BAD: &[&str] = &["-1", "1.5", "1e300", "abc", "", "18446744073709551616"];
/// Bad for any float option.
const FLOAT_BAD: &[&str] = &["-1", "nan", "inf", "-inf", "1e300", "abc", ""];
/// Bad for any enumerated option.
const ENUM_BAD: &[&str] = &["bogus", ""];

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
const EVAL_FW: &[&str] = &[
    "eval",
    "--world",
    "office",
    "--method",
    "rws",
    "--episodes",
    "1",
    "--out",
    "ev",
    "--brain",
    "firmware",
];
const EVAL_MAP: &[&str] = &[
    "eval",
    "--world",
    "map.yaml",
    "--method",
    "rws",
    "--episodes",
    "1",
    "--out",
    "ev",
];
const TRAIN: &[&str] = &[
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
const TRAIN_GENERAL: &[&str] = &[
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
    "--general",
    "--maps",
    "2",
    "--max-side",
    "30",
];
const TRAIN_MAP: &[&str] = &[
    "train",
    "--world",
    "map.yaml",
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
const EXPORT: &[&str] = &["export", "--calibration-episodes", "1", "--out", "exp"];
const EXPORT_GENERAL: &[&str] = &[
    "export",
    "--calibration-episodes",
    "1",
    "--out",
    "exp",
    "--general",
    "--max-side",
    "30",
];
const QUANT: &[&str] = &[
    "quant-check",
    "--world",
    "office",
    "--episodes",
    "1",
    "--sample-episodes",
    "1",
    "--out",
    "q.json",
];
const EPISODE: &[&str] = &["episode"];
const EPISODE_MAP: &[&str] = &["episode", "--world", "map.yaml"];
const RENDER: &[&str] = &["render", "--out", "r.png"];
const REPLAY: &[&str] = &["replay", "--out", "r.gif"];
const GENERATE: &[&str] = &[
    "generate",
    "--count",
    "1",
    "--max-side",
    "30",
    "--out",
    "gen",
];
const CALIBRATE: &[&str] = &["calibrate", "--samples", "50", "--out", "c.json"];
const WEIGHTS_MAP: &[&str] = &["weights", "--world", "map.yaml"];

/// The option table, one row per option: the base command (see [`base`]),
/// the option, its family of common bad values (`int`, `float`, `enum`),
/// then comma lists (`-` for none) of values out of its range (refused),
/// values that must work (cheap ones), and values that may be accepted or
/// refused but must never panic or hang; `map` if the base needs the hall
/// map `map.yaml`. `MAX` is `u64::MAX`.
const TABLE: &str = "
eval            --episodes             int   0,MAX,4294967296        1,2          -      -
eval            --seed                 int   -                       0            MAX    -
eval-fw         --link-faults          float 0.03,1                  0,0.01       -      -
eval-map        --object-seed          int   -                       0,MAX        -      map
eval-map        --resolution           float 0,0.01,100              0.3,0.6      -      map
eval            --brain                enum  -                       native       -      -
eval-fw         --board                enum  -                       f405,m7      -      -
eval            --method               enum  BBUMS                   pcss         -      -
train           --episodes             int   0,MAX                   -            -      -
train           --seed                 int   -                       -            -      -
train           --train-every          int   0,MAX                   -            -      -
train           --collect              int   0,MAX                   -            -      -
train           --batch                int   0,MAX                   -            -      -
train           --buffer               int   0,3,MAX                 -            -      -
train           --warmup               int   0,3,MAX                 -            -      -
train           --eps-start            float 2,-0.5                  -            -      -
train           --variant              enum  general                 -            -      -
train-general   --maps                 int   0,MAX,1e19              -            -      -
train-general   --map-seed             int   MAX                     -            -      -
train-general   --max-side             int   0,14,201,MAX            -            -      -
train-map       --resolution           float 0,0.01,100              -            -      map
train-map       --object-seed          int   -                       -            -      map
export          --calibration-episodes int   0,MAX                   1            -      -
export          --seed                 int   -                       0            MAX    -
export          --variant              enum  general                 geodesic5    -      -
export-general  --map-seed             int   MAX                     1000         -      -
export-general  --max-side             int   0,14,201,MAX            -            -      -
quant-check     --episodes             int   0,MAX                   1            -      -
quant-check     --sample-episodes      int   0,MAX                   2            -      -
quant-check     --seed                 int   -                       0            -      -
quant-check     --variant              enum  -                       -            -      -
episode         --index                int   388,99999,100000,MAX    0,387        -      -
episode         --seed                 int   -                       0,MAX        -      -
episode         --method               enum  -                       bbdps,bbdps-float -  -
episode         --target               enum  tvv                     tv           -      -
episode-map     --object-seed          int   -                       0,MAX        -      map
episode-map     --resolution           float 0,0.01,100,2.5          0.3,0.45     -      map
render          --index                int   100000,MAX              7            -      -
render          --step                 int   100000,MAX              0,3          -      -
render          --seed                 int   -                       0            -      -
replay          --index                int   100000,MAX              -            -      -
replay          --every                int   0,4294967296,MAX        50           -      -
replay          --cell-px              int   0,3,1000,MAX            4            -      -
replay          --delay-ms             int   4294967296,MAX          100          0,4294967295 -
replay          --seed                 int   -                       -            -      -
replay          --format               enum  -                       apng         -      -
generate        --seed                 int   -                       0,MAX        -      -
generate        --count                int   0,MAX,1e19              2            -      -
generate        --min-side             int   0,14,201,MAX,31         15           -      -
generate        --max-side             int   0,14,201,MAX            15           -      -
calibrate       --samples              int   0,49,1000001,MAX        60           -      -
calibrate       --seed                 int   -                       0,MAX        -      -
weights-map     --resolution           float 0,0.01,100              -            0.3    map
weights-map     --variant              enum  -                       -            -      map
";

/// The base command of a table row.
fn base(label: &str) -> &'static [&'static str] {
    match label {
        "eval" => EVAL,
        "eval-fw" => EVAL_FW,
        "eval-map" => EVAL_MAP,
        "train" => TRAIN,
        "train-general" => TRAIN_GENERAL,
        "train-map" => TRAIN_MAP,
        "export" => EXPORT,
        "export-general" => EXPORT_GENERAL,
        "quant-check" => QUANT,
        "episode" => EPISODE,
        "episode-map" => EPISODE_MAP,
        "render" => RENDER,
        "replay" => REPLAY,
        "generate" => GENERATE,
        "calibrate" => CALIBRATE,
        "weights-map" => WEIGHTS_MAP,
        other => panic!("no base command {other}"),
    }
}

/// A comma list of the table (`-`: none; `MAX`: `u64::MAX`).
fn values(list: &str) -> Vec<&str> {
    if list == "-" {
        return Vec::new();
    }
    list.split(',')
        .map(|v| if v == "MAX" { U64_MAX } else { v })
        .collect()
}

/// `base` with `opt` set to `value` (replaced if present, else appended).
pub fn set(base: &[&str], opt: &str, value: &str) -> Vec<String> {
    let mut v = argv(base);
    match v.iter().position(|a| a == opt) {
        Some(i) if i + 1 < v.len() => v[i + 1] = value.to_string(),
        _ => {
            v.push(opt.to_string());
            v.push(value.to_string());
        }
    }
    v
}

/// A value as shown in a case name.
fn shown(v: &str) -> &str {
    if v.is_empty() {
        "<empty>"
    } else {
        v
    }
}

/// The set-up with the hall map.
pub fn hall_setup() -> Setup {
    Arc::new(|d| hall(d, HALL_YAML))
}

/// The cases of the option table.
fn table_cases() -> Vec<Case> {
    let mut v = Vec::new();
    for row in TABLE.lines().filter(|l| !l.trim().is_empty()) {
        let col: Vec<&str> = row.split_whitespace().collect();
        let [label, opt, family, bad, good, either, map] = col[..] else {
            panic!("bad table row {row:?}");
        };
        let common = match family {
            "int" => INT_BAD,
            "float" => FLOAT_BAD,
            _ => ENUM_BAD,
        };
        let args = |x: &str| set(base(label), opt, x);
        let name = |kind: &str, x: &str| format!("num/{label}/{opt}={}/{kind}", shown(x));
        let hall = hall_setup();
        let mut push = |c: Case| v.push(if map == "map" { c.with(&hall) } else { c });
        for x in common.iter().copied().chain(values(bad)) {
            push(Case::refused(name("refused", x), args(x), &[opt]));
        }
        for x in values(good) {
            push(Case::ok(name("ok", x), args(x)));
        }
        for x in values(either) {
            push(Case::any(name("either", x), args(x)));
        }
    }
    v
}

/// Seeds whose sum with a count overflows: refused naming the options.
fn overflow_cases() -> Vec<Case> {
    vec![
        Case::refused(
            "num/generate/seed-plus-count-overflows",
            argv(&[
                "generate",
                "--seed",
                U64_MAX,
                "--count",
                "2",
                "--max-side",
                "30",
                "--out",
                "gen",
            ]),
            &["--seed", "--count"],
        ),
        Case::refused(
            "num/train/map-seed-plus-maps-overflows",
            set(TRAIN_GENERAL, "--map-seed", U64_MAX),
            &["--map-seed", "--maps"],
        ),
        Case::refused(
            "num/export/general-map-seed-overflows",
            set(EXPORT_GENERAL, "--map-seed", U64_MAX),
            &["--map-seed"],
        ),
        Case::refused(
            "num/export/general-map-seed-near-max",
            set(EXPORT_GENERAL, "--map-seed", "18446744073709551610"),
            &["--map-seed"],
        ),
        Case::any(
            "num/eval/seed-max-two-episodes",
            set(
                &set(EVAL, "--seed", U64_MAX)
                    .iter()
                    .map(String::as_str)
                    .collect::<Vec<_>>(),
                "--episodes",
                "2",
            ),
        ),
        Case::any(
            "num/episode/generated-max-seed",
            argv(&["episode", "--world", "generated:18446744073709551615"]),
        ),
        Case::refused(
            "num/generate/min-above-max",
            argv(&[
                "generate",
                "--min-side",
                "40",
                "--max-side",
                "30",
                "--out",
                "gen",
            ]),
            &["--min-side", "--max-side"],
        ),
    ]
}

/// Options that do nothing for the chosen brain or method (convention 3).
fn useless_option_cases() -> Vec<Case> {
    let e = |extra: &[&str]| {
        let mut v = argv(EVAL);
        v.extend(argv(extra));
        v
    };
    let mut v = vec![
        Case::refused(
            "flags/eval/native-link-faults",
            e(&["--brain", "native", "--link-faults", "0.01"]),
            &["--link-faults"],
        ),
        Case::refused(
            "flags/eval/link-faults-default-brain",
            e(&["--link-faults", "0.01"]),
            &["--link-faults"],
        ),
        Case::refused(
            "flags/eval/native-board",
            e(&["--brain", "native", "--board", "m7"]),
            &["--board"],
        ),
        Case::refused(
            "flags/eval/default-brain-board",
            e(&["--board", "f405"]),
            &["--board"],
        ),
        Case::refused(
            "flags/eval/native-elf",
            e(&["--brain", "native", "--elf", "x"]),
            &["--elf"],
        ),
        Case::refused(
            "flags/eval/firmware-elf",
            e(&["--brain", "firmware", "--elf", "x"]),
            &["--elf"],
        ),
        Case::refused(
            "flags/eval/qemu-link-faults",
            e(&["--brain", "qemu", "--link-faults", "0.01"]),
            &["--link-faults"],
        ),
        // `--weights` without a method that runs a network does nothing.
        Case::refused(
            "flags/eval/weights-without-network",
            e(&["--weights", "w"]),
            &["--weights"],
        ),
        Case::refused(
            "flags/episode/weights-without-network",
            argv(&["episode", "--method", "pcss", "--weights", "w"]),
            &["--weights"],
        ),
        Case::refused(
            "flags/replay/weights-without-network",
            argv(&[
                "replay",
                "--method",
                "rws",
                "--weights",
                "w",
                "--out",
                "r.gif",
            ]),
            &["--weights"],
        ),
        Case::ok(
            "flags/eval/firmware-m7",
            e(&["--brain", "firmware", "--board", "m7"]),
        ),
        Case::ok(
            "flags/eval/firmware-faults",
            e(&["--brain", "firmware", "--link-faults", "0.02"]),
        ),
    ];
    for m in [
        "bbdps-float",
        "bbdps-geodesic5-float",
        "bbdps-general-float",
    ] {
        let args = e(&["--brain", "firmware", "--method", m]);
        v.push(
            Case::refused(format!("flags/eval/firmware-{m}"), args, &[m, "MCU"])
                .forbid("error code"),
        );
    }
    v
}

/// Every case of this family.
pub fn cases() -> Vec<Case> {
    let mut v = table_cases();
    v.extend(overflow_cases());
    v.extend(useless_option_cases());
    v
}
