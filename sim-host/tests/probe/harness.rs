//! The probe's harness: what a case is, how its child process is run
//! (limits, timeout, peak memory) and the checks every case gets.
//!
//! A child runs with its sandbox as the working directory, stdin closed,
//! the project's environment variables removed (`OBJSEARCH_CONFIG`,
//! `OBJSEARCH_CALIBRATION`, `OBJSEARCH_WEIGHTS`, `OBJSEARCH_FONT`) unless the
//! case sets them, `RLIMIT_AS` at [`ADDRESS_LIMIT`] (a runaway allocation
//! aborts instead of filling the machine) and, for the full-disk cases,
//! `RLIMIT_FSIZE` with `SIGXFSZ` ignored (so a write past the limit fails
//! with `EFBIG`, as on a full disk). It is reaped with `wait4`, which also
//! gives its peak resident set.

use std::collections::BTreeMap;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Largest peak resident set a case may reach: 1 GiB.
pub const RSS_LIMIT_KIB: i64 = 1 << 20;
/// The child's address-space limit (a safety net, not the check): 6 GiB.
pub const ADDRESS_LIMIT: u64 = 6 << 30;
/// Most stderr bytes a case with a long argument may print (a 100 KB value
/// must not be echoed whole).
pub const ECHO_LIMIT: usize = 2000;
/// Arguments longer than this make a case check [`ECHO_LIMIT`].
const LONG_ARG: usize = 200;

/// Builds a case's sandbox (the folder is empty and is the working directory).
pub type Setup = Arc<dyn Fn(&Path) + Send + Sync>;
/// A check after the run(s): the sandbox and every run's result.
pub type After = Arc<dyn Fn(&Path, &[RunResult]) -> Result<(), String> + Send + Sync>;

/// What a case expects of the command.
#[derive(Clone, Debug)]
pub enum Expect {
    /// Exit code exactly 1, every needle in stderr, and `key` (the option,
    /// file or field at fault) in stderr exactly once.
    Refused { key: String, needles: Vec<String> },
    /// Exit code 0.
    Ok,
    /// Exit 0 or 1: only the universal checks (no panic, hang, signal,
    /// memory, clobbered or temporary file).
    Any,
}

/// One probe case.
#[derive(Clone)]
pub struct Case {
    pub name: String,
    pub args: Vec<String>,
    /// A second command started at the same moment (concurrency cases).
    pub also: Option<Vec<String>>,
    pub env: Vec<(String, String)>,
    pub setup: Option<Setup>,
    pub expect: Expect,
    /// `RLIMIT_FSIZE` in bytes: a full disk.
    pub fsize: Option<u64>,
    /// Most stderr bytes (set automatically for long arguments).
    pub max_stderr: Option<usize>,
    /// Strings stderr must not contain (e.g. "absent" for a dangling link).
    pub forbid: Vec<String>,
    pub after: Option<After>,
    pub timeout: Duration,
    /// Why the case cannot run here (printed as `skipped:`).
    pub skip: Option<String>,
}

/// Strings to owned arguments.
pub fn argv(a: &[&str]) -> Vec<String> {
    a.iter().map(|s| s.to_string()).collect()
}

impl Case {
    fn new(name: impl Into<String>, args: Vec<String>, expect: Expect) -> Self {
        let timeout = match expect {
            Expect::Refused { .. } => Duration::from_secs(15),
            _ => Duration::from_secs(60),
        };
        Case {
            name: name.into(),
            args,
            also: None,
            env: Vec::new(),
            setup: None,
            expect,
            fsize: None,
            max_stderr: None,
            forbid: Vec::new(),
            after: None,
            timeout,
            skip: None,
        }
    }

    /// Expect a refusal naming `needles[0]` exactly once (and containing the rest).
    pub fn refused(name: impl Into<String>, args: Vec<String>, needles: &[&str]) -> Self {
        let key = needles
            .first()
            .expect("a refusal names its key")
            .to_string();
        let needles = needles[1..].iter().map(|s| s.to_string()).collect();
        Self::new(name, args, Expect::Refused { key, needles })
    }

    /// Expect success.
    pub fn ok(name: impl Into<String>, args: Vec<String>) -> Self {
        Self::new(name, args, Expect::Ok)
    }

    /// Accept exit 0 or 1 (universal checks only).
    pub fn any(name: impl Into<String>, args: Vec<String>) -> Self {
        Self::new(name, args, Expect::Any)
    }

    pub fn env(mut self, k: &str, v: &str) -> Self {
        self.env.push((k.into(), v.into()));
        self
    }

    pub fn setup(mut self, f: impl Fn(&Path) + Send + Sync + 'static) -> Self {
        self.setup = Some(Arc::new(f));
        self
    }

    /// Use a shared set-up.
    pub fn with(mut self, s: &Setup) -> Self {
        self.setup = Some(s.clone());
        self
    }

    pub fn fsize(mut self, bytes: u64) -> Self {
        self.fsize = Some(bytes);
        self
    }

    pub fn small_stderr(mut self) -> Self {
        self.max_stderr = Some(ECHO_LIMIT);
        self
    }

    pub fn forbid(mut self, s: &str) -> Self {
        self.forbid.push(s.into());
        self
    }

    pub fn after(
        mut self,
        f: impl Fn(&Path, &[RunResult]) -> Result<(), String> + Send + Sync + 'static,
    ) -> Self {
        self.after = Some(Arc::new(f));
        self
    }

    pub fn also(mut self, args: Vec<String>) -> Self {
        self.also = Some(args);
        self
    }

    pub fn timeout(mut self, secs: u64) -> Self {
        self.timeout = Duration::from_secs(secs);
        self
    }

    pub fn skip(mut self, why: impl Into<String>) -> Self {
        self.skip = Some(why.into());
        self
    }

    fn forced(&self) -> bool {
        self.args.iter().any(|a| a == "--force")
    }
}

/// How one child ended.
#[derive(Clone, Debug)]
#[allow(dead_code)] // stdout and elapsed: for `after` checks and debugging
pub struct RunResult {
    pub code: Option<i32>,
    pub signal: Option<i32>,
    pub stdout: String,
    pub stderr: String,
    pub max_rss_kib: i64,
    pub elapsed: Duration,
    pub timed_out: bool,
}

/// One failed check of one case.
#[derive(Clone, Debug)]
pub struct Failure {
    pub case: String,
    /// The class (`panic`, `hang`, `accepted`, `not-named-once`, ...).
    pub class: &'static str,
    pub detail: String,
    pub command: String,
    pub stderr_head: String,
}

/// Run `args` of the binary `bin` in `dir` under the case's limits.
fn spawn(bin: &Path, case: &Case, args: &[String], dir: &Path) -> std::io::Result<Running> {
    let mut cmd = Command::new(bin);
    cmd.args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    for v in [
        "OBJSEARCH_CONFIG",
        "OBJSEARCH_CALIBRATION",
        "OBJSEARCH_WEIGHTS",
        "OBJSEARCH_FONT",
        "RUST_BACKTRACE",
    ] {
        cmd.env_remove(v);
    }
    cmd.env("RAYON_NUM_THREADS", "1");
    for (k, v) in &case.env {
        cmd.env(k, v.replace("{sb}", &dir.display().to_string()));
    }
    let fsize = case.fsize;
    // SAFETY: only async-signal-safe calls (setrlimit, signal) between fork
    // and exec.
    unsafe {
        cmd.pre_exec(move || {
            let limit = |res, n: u64| {
                let r = libc::rlimit {
                    rlim_cur: n as libc::rlim_t,
                    rlim_max: n as libc::rlim_t,
                };
                if libc::setrlimit(res, &r) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            };
            limit(libc::RLIMIT_AS, ADDRESS_LIMIT)?;
            if let Some(n) = fsize {
                limit(libc::RLIMIT_FSIZE, n)?;
                libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            }
            Ok(())
        });
    }
    let mut child = cmd.spawn()?;
    let read = |r: Option<Box<dyn std::io::Read + Send>>| {
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            if let Some(mut r) = r {
                let _ = r.read_to_end(&mut buf);
            }
            String::from_utf8_lossy(&buf).into_owned()
        })
    };
    let out = read(child.stdout.take().map(|s| Box::new(s) as _));
    let err = read(child.stderr.take().map(|s| Box::new(s) as _));
    Ok(Running {
        pid: child.id() as libc::pid_t,
        out,
        err,
        t0: Instant::now(),
    })
}

/// A child being waited for.
struct Running {
    pid: libc::pid_t,
    out: std::thread::JoinHandle<String>,
    err: std::thread::JoinHandle<String>,
    t0: Instant,
}

impl Running {
    /// Reap the child with `wait4` (killing it after `timeout`).
    fn wait(self, timeout: Duration) -> RunResult {
        let mut status = 0;
        // SAFETY: rusage is plain data, filled by wait4.
        let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
        let mut timed_out = false;
        loop {
            // SAFETY: the pid is our unreaped child.
            let r = unsafe { libc::wait4(self.pid, &mut status, libc::WNOHANG, &mut ru) };
            if r == self.pid || r < 0 {
                break;
            }
            if !timed_out && self.t0.elapsed() > timeout {
                timed_out = true;
                // SAFETY: signalling our own child.
                unsafe { libc::kill(self.pid, libc::SIGKILL) };
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let elapsed = self.t0.elapsed();
        let exited = libc::WIFEXITED(status);
        RunResult {
            code: exited.then(|| libc::WEXITSTATUS(status)),
            signal: libc::WIFSIGNALED(status).then(|| libc::WTERMSIG(status)),
            stdout: self.out.join().unwrap_or_default(),
            stderr: self.err.join().unwrap_or_default(),
            max_rss_kib: ru.ru_maxrss,
            elapsed,
            timed_out,
        }
    }
}

/// What a sandbox path is, for the before/after comparison.
#[derive(Clone, Debug, PartialEq)]
enum Entry {
    File(Vec<u8>),
    Dir,
    Link(PathBuf),
    Other,
}

/// Every path under `dir` (symlinks are not followed, special files not read).
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Entry> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd.flatten() {
            let p = e.path();
            let rel = p.strip_prefix(dir).unwrap().to_path_buf();
            let Ok(m) = std::fs::symlink_metadata(&p) else {
                continue;
            };
            let entry = if m.file_type().is_symlink() {
                Entry::Link(std::fs::read_link(&p).unwrap_or_default())
            } else if m.is_dir() {
                stack.push(p.clone());
                Entry::Dir
            } else if m.is_file() {
                Entry::File(std::fs::read(&p).unwrap_or_default())
            } else {
                Entry::Other
            };
            out.insert(rel, entry);
        }
    }
    out
}

/// Occurrences of `key` in `text` not inside a longer option or word (a
/// letter, digit, `_` or `-` right before or after does not count).
pub fn count_named(text: &str, key: &str) -> usize {
    let word = |c: char| c.is_alphanumeric() || c == '_' || c == '-';
    let mut n = 0;
    for (i, _) in text.match_indices(key) {
        let before = text[..i].chars().next_back();
        let after = text[i + key.len()..].chars().next();
        let key_starts_word = key.chars().next().is_some_and(word);
        let key_ends_word = key.chars().next_back().is_some_and(word);
        let bad_before = key_starts_word && before.is_some_and(word);
        let bad_after = key_ends_word && after.is_some_and(word);
        if !bad_before && !bad_after {
            n += 1;
        }
    }
    n
}

/// The first `n` characters of `s` on one line.
fn head(s: &str, n: usize) -> String {
    let t: String = s.chars().take(n).collect();
    t.replace('\n', " | ")
}

/// Whether a path looks like a temporary file of an atomic write.
fn is_temp(p: &Path) -> bool {
    p.components().any(|c| {
        let s = c.as_os_str().to_string_lossy();
        s.ends_with(".tmp") || s.starts_with(".tmp") || s.contains(".tmp.")
    })
}

/// Run one case in `dir` (created empty); the failures of its checks.
pub fn run_case(bin: &Path, case: &Case, dir: &Path) -> Vec<Failure> {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    if let Some(s) = &case.setup {
        s(dir);
    }
    let before = snapshot(dir);
    let mut runs = Vec::new();
    let mut commands = vec![case.args.clone()];
    commands.extend(case.also.clone());
    let started: Vec<_> = commands.iter().map(|a| spawn(bin, case, a, dir)).collect();
    for s in started {
        match s {
            Ok(r) => runs.push(r.wait(case.timeout)),
            Err(e) => panic!("{}: cannot start {}: {e}", case.name, bin.display()),
        }
    }
    let after = snapshot(dir);
    let mut fails = Vec::new();
    for (i, r) in runs.iter().enumerate() {
        fails.extend(check_run(case, &commands[i], r));
    }
    let stderr = runs.first().map_or(String::new(), |r| r.stderr.clone());
    let mut fail = |class, detail: String| {
        fails.push(failure(case, &case.args, class, detail, &stderr));
    };
    let any_ok = runs.iter().any(|r| r.code == Some(0));
    let refused = !any_ok;
    let may_change = any_ok && case.forced();
    for (p, e) in &before {
        if may_change || *e == Entry::Dir {
            continue;
        }
        match after.get(p) {
            Some(a) if a == e => {}
            Some(_) => fail("clobbered", format!("{} changed", p.display())),
            None => fail("clobbered", format!("{} removed", p.display())),
        }
    }
    let mut temps = Vec::new();
    let mut created = Vec::new();
    for (p, e) in &after {
        if is_temp(p) {
            temps.push(p.display().to_string());
        } else if refused && !before.contains_key(p) && matches!(e, Entry::File(_)) {
            created.push(p.display().to_string());
        }
    }
    if !temps.is_empty() {
        fail("temp-left", format!("left behind: {}", listed(&temps)));
    }
    if !created.is_empty() {
        let what = format!("created by a refused command: {}", listed(&created));
        fail("new-file-on-refusal", what);
    }
    if let Some(check) = &case.after {
        if let Err(e) = check(dir, &runs) {
            fail("check", e);
        }
    }
    fails
}

/// The first three of `paths`, and how many more there are.
fn listed(paths: &[String]) -> String {
    let mut s = paths[..paths.len().min(3)].join(", ");
    if paths.len() > 3 {
        s.push_str(&format!(" and {} more", paths.len() - 3));
    }
    s
}

/// The universal and expectation checks of one run.
fn check_run(case: &Case, args: &[String], r: &RunResult) -> Vec<Failure> {
    let mut fails = Vec::new();
    let mut fail = |class, detail: String| {
        fails.push(failure(case, args, class, detail, &r.stderr));
    };
    if r.timed_out {
        let what = match case.expect {
            Expect::Refused { .. } => "not refused within",
            _ => "still running after",
        };
        fail(
            "hang",
            format!("{what} {} s (killed)", case.timeout.as_secs()),
        );
        return fails;
    }
    if r.max_rss_kib > RSS_LIMIT_KIB {
        fail("memory", format!("peak RSS {} MiB", r.max_rss_kib >> 10));
    }
    if r.stderr.contains("memory allocation of") {
        fail("memory", "allocation failed (address-space limit)".into());
    }
    if r.code == Some(101) || r.stderr.contains("panicked") {
        fail("panic", format!("exit {:?}", r.code));
        return fails;
    }
    if let Some(s) = r.signal {
        fail("signal", format!("killed by signal {s}"));
        return fails;
    }
    let long_arg = args.iter().any(|a| a.len() > LONG_ARG);
    let limit = case.max_stderr.or(long_arg.then_some(ECHO_LIMIT));
    if let Some(n) = limit.filter(|&n| r.stderr.len() > n) {
        fail(
            "long-echo",
            format!("{} bytes of stderr (limit {n})", r.stderr.len()),
        );
    }
    for f in &case.forbid {
        if r.stderr.contains(f.as_str()) {
            fail("wrong-message", format!("stderr says {f:?}"));
        }
    }
    match &case.expect {
        Expect::Refused { key, needles } => match r.code {
            Some(0) => fail("accepted", "exit 0: nonsense accepted".into()),
            Some(1) => {
                for n in needles {
                    if !r.stderr.contains(n.as_str()) {
                        fail("needle-missing", format!("{n:?} not in stderr"));
                    }
                }
                match count_named(&r.stderr, key) {
                    1 => {}
                    0 => fail("not-named", format!("{key:?} not named")),
                    n => fail("named-repeatedly", format!("{key:?} named {n} times")),
                }
            }
            c => fail("exit-code", format!("exit {c:?}, expected 1")),
        },
        Expect::Ok => match r.code {
            Some(0) => {}
            Some(1) => fail("unexpected-refusal", "exit 1, expected success".into()),
            c => fail("exit-code", format!("exit {c:?}, expected 0")),
        },
        Expect::Any => {
            if !matches!(r.code, Some(0) | Some(1)) {
                fail("exit-code", format!("exit {:?}, expected 0 or 1", r.code));
            }
        }
    }
    fails
}

fn failure(
    case: &Case,
    args: &[String],
    class: &'static str,
    detail: String,
    err: &str,
) -> Failure {
    let shown: Vec<String> = args
        .iter()
        .map(|a| {
            let a = if a.len() > 60 {
                format!("<{} bytes>", a.len())
            } else {
                a.clone()
            };
            if a.is_empty() || a.contains(' ') {
                format!("'{a}'")
            } else {
                a
            }
        })
        .collect();
    Failure {
        case: case.name.clone(),
        class,
        detail,
        command: format!("objsearch {}", shown.join(" ")),
        stderr_head: head(err.trim(), 200),
    }
}
