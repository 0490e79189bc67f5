//! Outputs (convention 4): every writer refuses an existing output unless
//! `--force`, refuses one path given twice, refuses unwritable places before
//! the work, survives a full disk with the old file intact and no temporary
//! file, and two concurrent `eval --out` runs never lose one's results.

use crate::fixtures::{link, put, read_only, root_ignores_modes};
use crate::harness::{Case, RunResult};
use std::path::Path;

/// A writer: its arguments with `@` for the output path, whether the output
/// is a folder (and the file in it that an earlier run left), and whether a
/// successful run is quick enough for the fast set.
struct Writer {
    label: &'static str,
    args: Vec<&'static str>,
    /// For folder outputs: a file an earlier run wrote there.
    dir_file: Option<&'static str>,
    quick: bool,
}

/// The writers, one a line: label, the file an earlier run left in a
/// folder output (`-`: the output is a file), `quick` or `slow`, the command.
const WRITERS: &str = "
eval-out       results.json    quick eval --world office --method rws --episodes 1 --out @
eval-plots     sr.png          quick eval --world office --method rws --episodes 1 --out ev --plots @
render         -               quick render --step 3 --out @
replay-out     -               quick replay --every 20 --out @
replay-record  -               quick replay --every 20 --out r.gif --record @
episode-record -               quick episode --record @
generate       gen-0.yaml      quick generate --count 1 --max-side 30 --out @
calibrate      -               quick calibrate --samples 50 --out @
quant-check    -               quick quant-check --world office --episodes 1 --sample-episodes 1 --out @
export         office.bin      quick export --calibration-episodes 1 --out @
train-out      checkpoint.json slow  train --episodes 2 --warmup 4 --batch 4 --weights tw --out @
train-weights  office.bin      slow  train --episodes 2 --warmup 4 --batch 4 --out tr --weights @
";

const TINY_TRAIN: &[&str] = &["train", "--episodes", "2", "--warmup", "4", "--batch", "4"];

fn writers() -> Vec<Writer> {
    WRITERS
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let mut col = l.split_whitespace();
            let mut next = || col.next().expect("a full writer row");
            let (label, dir_file, speed) = (next(), next(), next());
            Writer {
                label,
                dir_file: (dir_file != "-").then_some(dir_file),
                quick: speed == "quick",
                args: col.collect(),
            }
        })
        .collect()
}

/// `args` with `@` replaced by `path`, plus `extra`.
fn fill(args: &[&str], path: &str, extra: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = args
        .iter()
        .map(|a| {
            if *a == "@" {
                path.to_string()
            } else {
                a.to_string()
            }
        })
        .collect();
    v.extend(extra.iter().map(|s| s.to_string()));
    v
}

/// The output name of a writer (a file name with the right extension).
fn out_name(wr: &Writer) -> &'static str {
    match wr.label {
        "render" => "o.png",
        "replay-out" => "o.gif",
        "replay-record" | "episode-record" => "o.mcap",
        "calibrate" | "quant-check" => "o.json",
        _ => "outdir",
    }
}

/// The earlier output: the file itself, or a folder with its file.
fn old_output(d: &Path, wr_dir_file: Option<&str>, name: &str) {
    match wr_dir_file {
        Some(f) => put(d, &format!("{name}/{f}"), "OLD OUTPUT\n"),
        None => put(d, name, "OLD OUTPUT\n"),
    }
}

/// The cases of one writer.
fn writer_cases(wr: &Writer, ro_skip: Option<&str>) -> Vec<Case> {
    let name = out_name(wr);
    let df = wr.dir_file;
    let id = |what: &str| format!("out/{}/{what}", wr.label);
    let mut v = Vec::new();
    let existing = fill(&wr.args, name, &[]);
    v.push(
        Case::refused(id("exists"), existing, &[name, "--force"])
            .setup(move |d| old_output(d, df, name)),
    );
    // The output is a link to a file of the user's: refused, the file kept.
    v.push(
        Case::refused(
            id("exists-as-link"),
            fill(&wr.args, name, &[]),
            &[name, "--force"],
        )
        .setup(move |d| {
            put(d, "precious.txt", "the user's file\n");
            match df {
                Some(f) => {
                    std::fs::create_dir_all(d.join(name)).unwrap();
                    link(d, "../precious.txt", &format!("{name}/{f}"));
                }
                None => link(d, "precious.txt", name),
            }
        }),
    );
    let under = format!("plain/{name}");
    v.push(
        Case::refused(id("under-a-file"), fill(&wr.args, &under, &[]), &["plain"])
            .setup(|d| put(d, "plain", "a file\n")),
    );
    // A folder where a file goes, or a file where a folder goes.
    let wrong = fill(&wr.args, name, &[]);
    v.push(
        Case::refused(id("wrong-kind"), wrong, &[name]).setup(move |d| match df {
            Some(_) => put(d, name, "a file, not a folder\n"),
            None => std::fs::create_dir_all(d.join(name).join("inside")).unwrap(),
        }),
    );
    let ro = format!("ro/{name}");
    let mut c = Case::refused(id("read-only-folder"), fill(&wr.args, &ro, &[]), &["ro"])
        .setup(|d| read_only(d, "ro"));
    if let Some(why) = ro_skip {
        c = c.skip(why);
    }
    v.push(c);
    v
}

/// The cases of one writer that do its work: with `--force` over an old
/// output, and on a full disk (64-byte files), new and over an old output.
fn working_cases(wr: &Writer) -> Vec<Case> {
    let name = out_name(wr);
    let df = wr.dir_file;
    let id = |what: &str| format!("out/{}/{what}", wr.label);
    let mut v = vec![
        Case::ok(id("exists-force"), fill(&wr.args, name, &["--force"]))
            .setup(move |d| old_output(d, df, name)),
    ];
    // eval --plots, replay --record and train --weights write another
    // output first (results.json, the GIF, the checkpoint).
    if !["eval-plots", "replay-record", "train-weights"].contains(&wr.label) {
        v.push(Case::refused(id("full-disk-new"), fill(&wr.args, name, &[]), &[name]).fsize(64));
        let full_old = Case::refused(
            id("full-disk-old-kept"),
            fill(&wr.args, name, &["--force"]),
            &[name],
        )
        .fsize(64)
        .setup(move |d| old_output(d, df, name));
        v.push(full_old);
    }
    if !wr.quick {
        v = v.into_iter().map(|c| c.timeout(300)).collect();
    }
    v
}

/// The working cases of the writers too slow for the fast set (training).
pub fn slow_cases() -> Vec<Case> {
    writers()
        .iter()
        .filter(|w| !w.quick)
        .flat_map(working_cases)
        .collect()
}

/// The same file given twice in one command.
fn twice_cases() -> Vec<Case> {
    let a = |s: &[&str]| s.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    vec![
        Case::refused(
            "out/twice/replay-out-record",
            a(&[
                "replay", "--every", "20", "--out", "x.gif", "--record", "x.gif",
            ]),
            &["x.gif"],
        ),
        Case::refused(
            "out/twice/replay-dot-slash",
            a(&[
                "replay", "--every", "20", "--out", "./x.gif", "--record", "x.gif",
            ]),
            &["x.gif"],
        ),
        Case::refused(
            "out/twice/replay-via-folder",
            a(&[
                "replay",
                "--every",
                "20",
                "--out",
                "sub/../x.gif",
                "--record",
                "x.gif",
            ]),
            &["x.gif"],
        )
        .setup(|d| std::fs::create_dir(d.join("sub")).unwrap()),
        // One folder for the results and the charts: different files, so
        // either answer is fine, but nothing may be clobbered.
        Case::any(
            "out/twice/eval-out-plots-same-folder",
            a(&[
                "eval",
                "--world",
                "office",
                "--method",
                "rws",
                "--episodes",
                "1",
                "--out",
                "same",
                "--plots",
                "same",
            ]),
        ),
    ]
}

/// Rows of `episodes.csv` and episodes in `results.json` under `dir`.
fn eval_counts(dir: &Path) -> Result<(usize, u64), String> {
    let csv = std::fs::read_to_string(dir.join("episodes.csv"))
        .map_err(|e| format!("episodes.csv: {e}"))?;
    let json = std::fs::read_to_string(dir.join("results.json"))
        .map_err(|e| format!("results.json: {e}"))?;
    let v: serde_json::Value =
        serde_json::from_str(&json).map_err(|e| format!("results.json: {e}"))?;
    let mut n = 0;
    for w in v["worlds"].as_array().into_iter().flatten() {
        for m in w["methods"].as_array().into_iter().flatten() {
            n += m["episodes"].as_u64().unwrap_or(0);
        }
    }
    Ok((csv.lines().count().saturating_sub(1), n))
}

/// Two `eval --out ev` at once (2 and 3 episodes): never both exit 0 without
/// `--force`, and the files left agree with each other.
fn concurrent_cases() -> Vec<Case> {
    let args = |n: &str, force: bool| {
        let mut v: Vec<String> = [
            "eval",
            "--world",
            "office",
            "--method",
            "rws",
            "--episodes",
            n,
            "--out",
            "ev",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        if force {
            v.push("--force".into());
        }
        v
    };
    let consistent = |d: &Path, runs: &[RunResult], force: bool| -> Result<(), String> {
        let ok = runs.iter().filter(|r| r.code == Some(0)).count();
        if ok == 0 {
            return Err("neither run succeeded".into());
        }
        if ok == 2 && !force {
            return Err(
                "both runs exited 0 without --force: one's results were overwritten".into(),
            );
        }
        let (rows, n) = eval_counts(&d.join("ev"))?;
        if rows as u64 != n || !(n == 20 || n == 30) {
            return Err(format!(
                "episodes.csv has {rows} rows, results.json counts {n} episodes"
            ));
        }
        Ok(())
    };
    vec![
        Case::any("out/concurrent/eval-same-out", args("20", false))
            .also(args("30", false))
            .env("RAYON_NUM_THREADS", "2")
            .after(move |d, r| consistent(d, r, false)),
        Case::any("out/concurrent/eval-same-out-force", args("20", true))
            .also(args("30", true))
            .env("RAYON_NUM_THREADS", "2")
            .after(move |d, r| consistent(d, r, true)),
    ]
}

/// Writers with default output paths that hold committed-looking files.
fn default_path_cases() -> Vec<Case> {
    let a = |s: &[&str]| s.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    vec![
        // The sandbox is the working directory: config/calibration.json here
        // stands for the committed file, which must not be overwritten.
        // The default output is out/calibration.json: the committed
        // config/calibration.json (a sentinel here) is never touched.
        Case::ok(
            "out/default/calibrate-no-out-keeps-config",
            a(&["calibrate", "--samples", "50"]),
        )
        .setup(|d| put(d, "config/calibration.json", "{\"temperature\": 1.5}\n")),
        Case::refused(
            "out/default/render",
            a(&["render", "--step", "2"]),
            &["out/render.png", "--force"],
        )
        .setup(|d| put(d, "out/render.png", "OLD")),
        Case::refused(
            "out/default/replay",
            a(&["replay", "--every", "20"]),
            &["out/replay.gif", "--force"],
        )
        .setup(|d| put(d, "out/replay.gif", "OLD")),
        Case::refused(
            "out/default/eval",
            a(&[
                "eval",
                "--world",
                "office",
                "--method",
                "rws",
                "--episodes",
                "1",
            ]),
            &["out/eval", "--force"],
        )
        .setup(|d| put(d, "out/eval/episodes.csv", "OLD")),
        Case::refused(
            "out/default/generate",
            a(&["generate", "--max-side", "30"]),
            &["out/generated", "--force"],
        )
        .setup(|d| put(d, "out/generated/gen-0.pgm", "OLD")),
        Case::refused(
            "out/default/quant-check",
            a(&[
                "quant-check",
                "--world",
                "office",
                "--episodes",
                "1",
                "--sample-episodes",
                "1",
            ]),
            &["out/quant-check.json", "--force"],
        )
        .setup(|d| put(d, "out/quant-check.json", "OLD")),
        Case::refused(
            "out/default/export",
            a(&["export", "--calibration-episodes", "1"]),
            &["out/weights/office.bin", "--force"],
        )
        .setup(|d| put(d, "out/weights/office.bin", "OLD")),
        Case::refused(
            "out/default/train-weights",
            a(TINY_TRAIN),
            &["out/weights/office.bin", "--force"],
        )
        .setup(|d| put(d, "out/weights/office.bin", "OLD")),
    ]
}

/// Every case of this family.
pub fn cases() -> Vec<Case> {
    let ro_skip = root_ignores_modes().then_some("running as root: mode 0555 does not stop writes");
    let mut v = Vec::new();
    for wr in writers() {
        v.extend(writer_cases(&wr, ro_skip));
        if wr.quick {
            v.extend(working_cases(&wr));
        }
    }
    v.extend(twice_cases());
    v.extend(concurrent_cases());
    v.extend(default_path_cases());
    v
}
