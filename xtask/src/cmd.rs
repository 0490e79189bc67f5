//! Running commands from the workspace root, and the one error type of the
//! tasks.

use std::fmt;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus};

/// Why a task stopped.
#[derive(Debug)]
pub enum TaskError {
    /// A command could not be started (usually: not installed).
    Spawn {
        /// The command line.
        command: String,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A command ran and failed.
    Failed {
        /// The command line.
        command: String,
        /// Its exit status.
        status: ExitStatus,
    },
    /// A tool the tests need is missing and could not be installed here.
    MissingTool {
        /// What is missing and how to install it.
        help: String,
    },
    /// A check of the project's own rules failed.
    Rule(String),
    /// The task's arguments are wrong.
    Usage(String),
}

impl fmt::Display for TaskError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Spawn { command, source } => write!(f, "cannot run `{command}`: {source}"),
            Self::Failed { command, status } => write!(f, "`{command}` failed ({status})"),
            Self::MissingTool { help } => f.write_str(help),
            Self::Rule(m) => f.write_str(m),
            Self::Usage(m) => write!(f, "{m}\n\n{}", crate::USAGE),
        }
    }
}

impl std::error::Error for TaskError {}

impl TaskError {
    /// The exit code for this error: a failed command's own code (so that
    /// `cargo xtask test` exits like `cargo test`), else 1; 2 for usage.
    pub fn exit_code(&self) -> i32 {
        match self {
            Self::Failed { status, .. } => status.code().filter(|&c| c != 0).unwrap_or(1),
            Self::Usage(_) => 2,
            _ => 1,
        }
    }
}

/// The workspace root (the folder above `xtask/`).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask/ lives inside the workspace")
        .to_path_buf()
}

/// The cargo that runs this task (`$CARGO`, set by `cargo run`), else `cargo`.
pub fn cargo() -> Command {
    let mut c = Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()));
    c.current_dir(root());
    c
}

/// A command run from the workspace root.
pub fn command(program: &str) -> Command {
    let mut c = Command::new(program);
    c.current_dir(root());
    c
}

/// The command line, for messages.
pub fn line(c: &Command) -> String {
    let prog = Path::new(c.get_program())
        .file_name()
        .unwrap_or(c.get_program())
        .to_string_lossy()
        .into_owned();
    std::iter::once(prog)
        .chain(c.get_args().map(|a| a.to_string_lossy().into_owned()))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Run `c`, echoing it; succeed only if it exits with status 0.
pub fn run(c: &mut Command) -> Result<(), TaskError> {
    let command = line(c);
    eprintln!("$ {command}");
    let status = c.status().map_err(|source| TaskError::Spawn {
        command: command.clone(),
        source,
    })?;
    if status.success() {
        Ok(())
    } else {
        Err(TaskError::Failed { command, status })
    }
}

/// Run `c` quietly and return its standard output; fail like [`run`].
pub fn output(c: &mut Command) -> Result<String, TaskError> {
    let command = line(c);
    let out = c.output().map_err(|source| TaskError::Spawn {
        command: command.clone(),
        source,
    })?;
    if !out.status.success() {
        eprint!("{}", String::from_utf8_lossy(&out.stderr));
        return Err(TaskError::Failed {
            command,
            status: out.status,
        });
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// A section heading in the task's output.
pub fn section(title: &str) {
    eprintln!("== {title}");
}
