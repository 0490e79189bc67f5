//! The bad-input probe of the `objsearch` binary (issue 25): hundreds of
//! generated cases over every subcommand, each run as a child process in a
//! fresh sandbox folder (its working directory), two at a time.
//!
//! Run it:
//!
//! - `cargo test -p objsearch-sim --test probe`: the fast set (debug
//!   binary, a few minutes; part of `cargo xtask test`).
//! - `OBJSEARCH_PROBE=all cargo test -p objsearch-sim --release --test probe`,
//!   or `cargo xtask probe`: the fast and the slow set (real training runs,
//!   the large maps of `OBJSEARCH_MAPS` / `OBJSEARCH_MAPS_LARGE`; cases on an
//!   unset variable print `skipped:`).
//! - `OBJSEARCH_PROBE_FILTER=word` runs only the cases whose name contains it;
//!   `OBJSEARCH_PROBE_LOG=FILE` also writes the failure report there;
//!   `OBJSEARCH_PROBE_KEEP=1` keeps the sandboxes of failed cases.
//!
//! A case is the arguments of one command (sometimes two started at once),
//! environment variables, a sandbox set-up, and an expectation: refused
//! (exit code exactly 1, stderr holding the needles, and the option, file or
//! field at fault named exactly once), success (exit 0), or either. Every
//! case is also checked for what must never happen:
//!
//! - no panic (exit 101 or "panicked"), no death by a signal;
//! - no hang: killed after 15 s when a refusal is expected (a refusal comes
//!   before the work), 60 s otherwise (300 s in the slow set);
//! - peak resident set at most 1 GiB (`wait4`'s `ru_maxrss`); the child's
//!   address space is capped at 6 GiB so a runaway allocation aborts;
//! - every file of the sandbox unchanged byte for byte (unless the command
//!   succeeded with `--force`), no temporary file (`*.tmp`) left, and no
//!   new file at all after a refusal;
//! - a long argument (a 100 KB value) not echoed whole: stderr under 2000
//!   bytes.
//!
//! Full disks are `RLIMIT_FSIZE` with `SIGXFSZ` ignored (writes fail with
//! `EFBIG`). The committed `weights/` and `config/` are compared before and
//! after the whole probe. All failures are reported together at the end,
//! grouped by class, so one run lists everything.

#[path = "probe/fixtures.rs"]
mod fixtures;
#[path = "probe/harness.rs"]
mod harness;
#[path = "probe/inputs.rs"]
mod inputs;
#[path = "probe/maps.rs"]
mod maps;
#[path = "probe/numbers.rs"]
mod numbers;
#[path = "probe/outputs.rs"]
mod outputs;
#[path = "probe/slow.rs"]
mod slow;

use harness::{run_case, Case, Failure};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// Cases run at the same time.
const PARALLEL: usize = 2;

/// The fast set: every family of cases.
fn fast_cases() -> Vec<Case> {
    let mut v = numbers::cases();
    v.extend(maps::cases());
    v.extend(inputs::cases());
    v.extend(outputs::cases());
    v
}

/// Every committed file under `weights/` and `config/` with its bytes.
fn committed_files() -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    for sub in ["weights", "config"] {
        for e in std::fs::read_dir(fixtures::root().join(sub))
            .unwrap()
            .flatten()
        {
            if e.path().is_file() {
                out.insert(e.path(), std::fs::read(e.path()).unwrap());
            }
        }
    }
    out
}

/// Run `cases` `PARALLEL` at a time; their failures and the skipped ones.
fn run_all(cases: &[Case], base: &Path) -> (Vec<Failure>, Vec<String>) {
    let bin = Path::new(env!("CARGO_BIN_EXE_objsearch"));
    let keep = std::env::var_os("OBJSEARCH_PROBE_KEEP").is_some();
    let next = AtomicUsize::new(0);
    let fails = Mutex::new(Vec::new());
    let skipped = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..PARALLEL {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                let Some(case) = cases.get(i) else { break };
                if let Some(why) = &case.skip {
                    println!("skipped: {}: {why}", case.name);
                    skipped.lock().unwrap().push(case.name.clone());
                    continue;
                }
                let dir = base.join(format!("{i:04}"));
                let t0 = Instant::now();
                let f = run_case(bin, case, &dir);
                let secs = t0.elapsed().as_secs_f64();
                let verdict = if f.is_empty() { "ok" } else { "FAIL" };
                println!("{verdict:4} {secs:6.2} s  {}", case.name);
                if f.is_empty() || !keep {
                    remove_sandbox(&dir);
                }
                fails.lock().unwrap().extend(f);
            });
        }
    });
    (fails.into_inner().unwrap(), skipped.into_inner().unwrap())
}

/// Remove a case's sandbox (read-only folders made writable first).
fn remove_sandbox(dir: &Path) {
    use std::os::unix::fs::PermissionsExt;
    if std::fs::remove_dir_all(dir).is_ok() {
        return;
    }
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let _ = std::fs::set_permissions(&d, std::fs::Permissions::from_mode(0o755));
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            if e.file_type().is_ok_and(|t| t.is_dir()) {
                stack.push(e.path());
            }
        }
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// The failures grouped by class, one line each.
fn report(fails: &[Failure]) -> String {
    let mut by_class: BTreeMap<&str, Vec<&Failure>> = BTreeMap::new();
    for f in fails {
        by_class.entry(f.class).or_default().push(f);
    }
    let mut out = String::new();
    for (class, fs) in &by_class {
        out.push_str(&format!("\n== {class}: {} ==\n", fs.len()));
        for f in fs {
            out.push_str(&format!(
                "- {}: {}\n    $ {}\n    stderr: {}\n",
                f.case, f.detail, f.command, f.stderr_head
            ));
        }
    }
    out
}

/// Check that case names are unique (they name sandboxes and reports).
fn unique_names(cases: &[Case]) {
    let mut seen = std::collections::HashSet::new();
    for c in cases {
        assert!(seen.insert(c.name.as_str()), "two cases named {}", c.name);
    }
}

#[test]
fn probe() {
    let all = std::env::var("OBJSEARCH_PROBE").is_ok_and(|v| v == "all");
    let fast = fast_cases();
    let slow_set = slow::cases();
    unique_names(&fast.iter().chain(&slow_set).cloned().collect::<Vec<_>>());
    println!(
        "probe: {} fast cases, {} slow cases ({})",
        fast.len(),
        slow_set.len(),
        if all {
            "running both"
        } else {
            "slow set skipped: set OBJSEARCH_PROBE=all"
        }
    );
    let mut cases = fast;
    if all {
        cases.extend(slow_set);
    }
    if let Ok(word) = std::env::var("OBJSEARCH_PROBE_FILTER") {
        cases.retain(|c| c.name.contains(&word));
    }
    let base = std::env::temp_dir().join(format!("objsearch-probe-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let before = committed_files();
    let t0 = Instant::now();
    let (mut fails, skipped) = run_all(&cases, &base);
    for (p, bytes) in &before {
        if std::fs::read(p).ok().as_ref() != Some(bytes) {
            fails.push(Failure {
                case: "repository".into(),
                class: "repo-changed",
                detail: format!("{} changed during the probe", p.display()),
                command: String::new(),
                stderr_head: String::new(),
            });
        }
    }
    let failed: std::collections::BTreeSet<&str> = fails.iter().map(|f| f.case.as_str()).collect();
    let summary = format!(
        "{} cases in {:.0} s: {} failed, {} skipped (sandboxes under {})",
        cases.len(),
        t0.elapsed().as_secs_f64(),
        failed.len(),
        skipped.len(),
        base.display()
    );
    println!("{summary}");
    let text = report(&fails);
    if let Ok(log) = std::env::var("OBJSEARCH_PROBE_LOG") {
        std::fs::write(log, format!("{summary}\n{text}")).unwrap();
    }
    if std::env::var_os("OBJSEARCH_PROBE_KEEP").is_none() {
        remove_sandbox(&base);
    }
    assert!(fails.is_empty(), "{summary}\n{text}");
}
