//! The output layer every writer goes through: outputs are claimed before any
//! work, and written so that nothing is clobbered and nothing is left
//! half-written.
//!
//! A command first claims each file or folder it will write with
//! [`Outputs::file`] / [`Outputs::folder`]. A claim is refused, naming the
//! option and the path once, when
//! - the file exists and the command was not given `--force`;
//! - the same path is claimed twice in one command (`replay --out x.gif
//!   --record x.gif`);
//! - the path is a directory or a special file, a parent is a file, the
//!   folder is not writable (a read-only file system), or the file system has
//!   less free space than the output needs;
//! - another run holds the folder's lock (folders only: `eval --out`,
//!   `generate --out`, `train --out`).
//!
//! Writing then goes to a temporary file in the target folder (hidden:
//! `.<name>.<pid>.<n>.tmp`), is flushed to disk and renamed into place
//! ([`OutFile::write`], or [`OutFile::create`] + [`Pending::commit`] for
//! streams). A failure (full disk, a signal) leaves the old file as it was
//! and removes the temporary. Without `--force` the rename never replaces a
//! file that appeared meanwhile (`RENAME_NOREPLACE`).
//!
//! [`OutFolder::write_all`] writes several files as one step: a staging
//! folder beside the target receives them (and what else the folder held),
//! then the two folders are swapped atomically (`renameat2(RENAME_EXCHANGE)`
//! on Linux), so a reader sees all old files or all new ones: never a new
//! `results.json` beside an old `episodes.csv`.
//!
//! The folder lock is `flock` on the folder itself (no lock file is left
//! behind); it is taken without waiting and held until the [`Outputs`] is
//! dropped.

use std::ffi::OsString;
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Component, Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// An output that cannot be claimed or written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The file exists and `--force` was not given.
    #[error("{option} {}: exists; pass --force to replace it", path.display())]
    Exists {
        /// The option that named it.
        option: String,
        /// The path.
        path: PathBuf,
    },
    /// The command would write the same path twice.
    #[error("{option} {}: the same file as {first}", path.display())]
    Twice {
        /// The option named second.
        option: String,
        /// The path.
        path: PathBuf,
        /// The option (or output) that claimed it first.
        first: String,
    },
    /// The path is a directory, device, FIFO or socket.
    #[error("{option} {}: a directory or special file, not a file to write", path.display())]
    NotFile {
        /// The option.
        option: String,
        /// The path.
        path: PathBuf,
    },
    /// A folder on the way is an existing non-directory.
    #[error("{option} {}: {} is not a folder", path.display(), at.display())]
    NotFolder {
        /// The option.
        option: String,
        /// The path asked for.
        path: PathBuf,
        /// The ancestor that is not a folder.
        at: PathBuf,
    },
    /// The folder it would be created in cannot be written.
    #[error("{option} {}: cannot write in {}: {error}", path.display(), at.display())]
    NotWritable {
        /// The option.
        option: String,
        /// The path asked for.
        path: PathBuf,
        /// The existing folder that refuses writes.
        at: PathBuf,
        /// The system's reason.
        error: std::io::Error,
    },
    /// Less space is free than the output needs.
    #[error("{option} {}: {free} bytes free, the output needs about {need}", path.display())]
    NoSpace {
        /// The option.
        option: String,
        /// The path.
        path: PathBuf,
        /// Bytes available to this user.
        free: u64,
        /// Bytes the command expects to write there.
        need: u64,
    },
    /// Another run holds the folder's lock.
    #[error("{option} {}: another objsearch run is writing this folder", path.display())]
    Locked {
        /// The option.
        option: String,
        /// The folder.
        path: PathBuf,
    },
    /// The file appeared while this run worked (without `--force`).
    #[error("{}: created by another program while this run worked; not replaced (pass --force)", path.display())]
    AppearedMeanwhile {
        /// The path.
        path: PathBuf,
    },
    /// Writing failed (a full disk, a signal); the old file is intact.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The system's reason.
        error: std::io::Error,
    },
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
    move |error| OutputError::Io {
        path: path.to_path_buf(),
        error,
    }
}

/// The outputs one command writes, claimed before any work (module docs).
pub struct Outputs {
    force: bool,
    /// Normalised path and the option that claimed it.
    claimed: Vec<(PathBuf, String)>,
    /// Folder locks, held while this value lives.
    locks: Vec<File>,
    /// Folders the claims created, deepest first: removed again if still
    /// empty when this value is dropped (a run that failed leaves nothing).
    created: Vec<PathBuf>,
}

impl Drop for Outputs {
    fn drop(&mut self) {
        self.locks.clear();
        for d in &self.created {
            let _ = std::fs::remove_dir(d);
        }
    }
}

impl Outputs {
    /// No outputs claimed yet; `force` lets claims replace existing files.
    pub fn new(force: bool) -> Self {
        Outputs {
            force,
            claimed: Vec::new(),
            locks: Vec::new(),
            created: Vec::new(),
        }
    }

    /// Whether existing files may be replaced.
    pub fn force(&self) -> bool {
        self.force
    }

    /// Claim the file `path` named by `option` (module docs list the refusals);
    /// `need` is about how many bytes it will take.
    pub fn file(&mut self, option: &str, path: &Path, need: u64) -> Result<OutFile, OutputError> {
        self.claim(option, path)?;
        check_file(option, path, self.force)?;
        if let Some(dir) = path.parent() {
            check_folder(option, path, dir, need)?;
        }
        Ok(OutFile {
            path: path.to_path_buf(),
            replace: self.force,
        })
    }

    /// Claim the folder `dir` named by `option`, which will hold `names`:
    /// creates it, takes its lock, and refuses existing `names` unless
    /// `--force`.
    pub fn folder(
        &mut self,
        option: &str,
        dir: &Path,
        names: &[&str],
        need: u64,
    ) -> Result<OutFolder, OutputError> {
        check_folder(option, dir, dir, need)?;
        for n in names {
            let p = dir.join(n);
            self.claim(option, &p)?;
            check_file(option, &p, self.force)?;
        }
        let missing: Vec<PathBuf> = dir
            .ancestors()
            .filter(|a| !a.as_os_str().is_empty())
            .take_while(|a| std::fs::symlink_metadata(a).is_err())
            .map(Path::to_path_buf)
            .collect();
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        self.created.extend(missing);
        let lock = File::open(dir).map_err(io_err(dir))?;
        match lock.try_lock() {
            Ok(()) => self.locks.push(lock),
            Err(std::fs::TryLockError::WouldBlock) => {
                return Err(OutputError::Locked {
                    option: option.into(),
                    path: dir.to_path_buf(),
                })
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io_err(dir)(e)),
        }
        Ok(OutFolder {
            dir: dir.to_path_buf(),
            replace: self.force,
        })
    }

    /// Refuse `path` when it was claimed before in this command.
    fn claim(&mut self, option: &str, path: &Path) -> Result<(), OutputError> {
        let key = normalise(path);
        if let Some((_, first)) = self.claimed.iter().find(|(k, _)| *k == key) {
            return Err(OutputError::Twice {
                option: option.into(),
                path: path.to_path_buf(),
                first: first.clone(),
            });
        }
        self.claimed.push((key, option.to_string()));
        Ok(())
    }
}

/// A claimed file: written whole ([`OutFile::write`]) or streamed
/// ([`OutFile::create`]).
#[derive(Clone, Debug)]
pub struct OutFile {
    path: PathBuf,
    replace: bool,
}

impl OutFile {
    /// Where it goes.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Write `bytes` as the whole file: temporary file, flush, rename.
    pub fn write(&self, bytes: &[u8]) -> Result<(), OutputError> {
        let mut p = self.create()?;
        p.write_all(bytes).map_err(io_err(&self.path))?;
        p.commit()
    }

    /// A writer on a temporary file beside the target; [`Pending::commit`]
    /// puts it in place, dropping it removes it.
    pub fn create(&self) -> Result<Pending, OutputError> {
        if let Some(dir) = self.path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        }
        let tmp = temp_name(&self.path);
        let file = File::options()
            .write(true)
            .read(true)
            .create_new(true)
            .open(&tmp)
            .map_err(io_err(&self.path))?;
        Ok(Pending {
            file: Some(BufWriter::new(file)),
            tmp,
            dest: self.path.clone(),
            replace: self.replace,
        })
    }
}

/// A file being written; nothing is at its path until [`Pending::commit`].
pub struct Pending {
    file: Option<BufWriter<File>>,
    tmp: PathBuf,
    dest: PathBuf,
    replace: bool,
}

impl Pending {
    /// Flush to disk and rename into place.
    pub fn commit(mut self) -> Result<(), OutputError> {
        let w = self.file.take().expect("a pending file holds its writer");
        let file = w
            .into_inner()
            .map_err(|e| io_err(&self.dest)(e.into_error()))?;
        file.sync_all().map_err(io_err(&self.dest))?;
        drop(file);
        place(&self.tmp, &self.dest, self.replace)
    }

    /// The temporary file's path (for tests).
    pub fn temp_path(&self) -> &Path {
        &self.tmp
    }

    fn writer(&mut self) -> &mut BufWriter<File> {
        self.file.as_mut().expect("a pending file holds its writer")
    }
}

impl Write for Pending {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.writer().write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.writer().flush()
    }
}

impl Seek for Pending {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.writer().seek(pos)
    }
}

impl Drop for Pending {
    fn drop(&mut self) {
        if self.file.take().is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// A claimed, locked folder.
#[derive(Debug)]
pub struct OutFolder {
    dir: PathBuf,
    replace: bool,
}

impl OutFolder {
    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The file `name` in it (claimed with the folder, or written per file).
    pub fn file(&self, name: &str) -> OutFile {
        OutFile {
            path: self.dir.join(name),
            replace: self.replace,
        }
    }

    /// Write `files` (names in the folder) as one step: a staging folder
    /// beside it gets them and everything else the folder holds, then the
    /// two are swapped. Where the swap is not supported, each file is renamed
    /// into place after all are written.
    pub fn write_all(&self, files: &[(&str, &[u8])]) -> Result<(), OutputError> {
        let stage = temp_name(&self.dir);
        let staged = self.stage(&stage, files);
        if let Err(e) = staged {
            let _ = std::fs::remove_dir_all(&stage);
            return Err(e);
        }
        match sys::exchange(&stage, &self.dir) {
            Ok(()) => {
                let _ = std::fs::remove_dir_all(&stage);
                Ok(())
            }
            Err(_) => {
                // No atomic swap here: every file is written, rename each.
                let r = files
                    .iter()
                    .try_for_each(|(n, _)| place(&stage.join(n), &self.dir.join(n), self.replace));
                let _ = std::fs::remove_dir_all(&stage);
                r
            }
        }
    }

    fn stage(&self, stage: &Path, files: &[(&str, &[u8])]) -> Result<(), OutputError> {
        std::fs::create_dir(stage).map_err(io_err(&self.dir))?;
        for (name, bytes) in files {
            let p = stage.join(name);
            let mut f = File::create(&p).map_err(io_err(&self.dir.join(name)))?;
            f.write_all(bytes)
                .and_then(|()| f.sync_all())
                .map_err(io_err(&self.dir.join(name)))?;
        }
        if !self.replace {
            // Files that appeared since the claim are not replaced.
            for (name, _) in files {
                let p = self.dir.join(name);
                if p.symlink_metadata().is_ok() {
                    return Err(OutputError::AppearedMeanwhile { path: p });
                }
            }
        }
        // Carry over what else the folder holds: files as hard links (the
        // originals stay until the swap), folders moved last.
        let entries = std::fs::read_dir(&self.dir).map_err(io_err(&self.dir))?;
        let mut folders = Vec::new();
        for e in entries {
            let e = e.map_err(io_err(&self.dir))?;
            let name = e.file_name();
            if files.iter().any(|(n, _)| OsString::from(n) == name) {
                continue;
            }
            let ty = e.file_type().map_err(io_err(&e.path()))?;
            if ty.is_dir() {
                folders.push(name);
            } else {
                std::fs::hard_link(e.path(), stage.join(&name))
                    .or_else(|_| std::fs::copy(e.path(), stage.join(&name)).map(|_| ()))
                    .map_err(io_err(&e.path()))?;
            }
        }
        for name in folders {
            std::fs::rename(self.dir.join(&name), stage.join(&name))
                .map_err(io_err(&self.dir.join(&name)))?;
        }
        Ok(())
    }
}

/// Refuse an existing `path` without `force`, and any non-file at `path`.
fn check_file(option: &str, path: &Path, force: bool) -> Result<(), OutputError> {
    if path.as_os_str().is_empty() || path.file_name().is_none() {
        return Err(OutputError::NotFile {
            option: option.into(),
            path: path.to_path_buf(),
        });
    }
    let Ok(link) = std::fs::symlink_metadata(path) else {
        return Ok(());
    };
    let is_file = std::fs::metadata(path).map(|m| m.is_file());
    if !link.file_type().is_symlink() && !link.is_file() || matches!(is_file, Ok(false)) {
        return Err(OutputError::NotFile {
            option: option.into(),
            path: path.to_path_buf(),
        });
    }
    if !force {
        return Err(OutputError::Exists {
            option: option.into(),
            path: path.to_path_buf(),
        });
    }
    Ok(())
}

/// Check that `dir` (where `path` goes) is or can be a folder, writable, with
/// `need` bytes free.
fn check_folder(option: &str, path: &Path, dir: &Path, need: u64) -> Result<(), OutputError> {
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let at = dir
        .ancestors()
        .find(|a| !a.as_os_str().is_empty() && std::fs::metadata(a).is_ok())
        .unwrap_or(Path::new("."));
    if !std::fs::metadata(at).is_ok_and(|m| m.is_dir()) {
        return Err(OutputError::NotFolder {
            option: option.into(),
            path: path.to_path_buf(),
            at: at.to_path_buf(),
        });
    }
    if let Err(error) = sys::writable(at) {
        return Err(OutputError::NotWritable {
            option: option.into(),
            path: path.to_path_buf(),
            at: at.to_path_buf(),
            error,
        });
    }
    match sys::free_bytes(at) {
        Some(free) if free < need => Err(OutputError::NoSpace {
            option: option.into(),
            path: path.to_path_buf(),
            free,
            need,
        }),
        _ => Ok(()),
    }
}

/// A fresh hidden name beside `path`.
fn temp_name(path: &Path) -> PathBuf {
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let name = path
        .file_name()
        .map_or_else(|| OsString::from("out"), |n| n.to_os_string());
    let mut t = OsString::from(".");
    t.push(name);
    t.push(format!(".{}.{n}.tmp", std::process::id()));
    path.with_file_name(t)
}

/// Rename `tmp` to `dest`; without `replace` never over an existing file.
fn place(tmp: &Path, dest: &Path, replace: bool) -> Result<(), OutputError> {
    let r = if replace {
        std::fs::rename(tmp, dest).map_err(io_err(dest))
    } else {
        sys::rename_noreplace(tmp, dest).map_err(|e| {
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                OutputError::AppearedMeanwhile {
                    path: dest.to_path_buf(),
                }
            } else {
                io_err(dest)(e)
            }
        })
    };
    if r.is_err() {
        let _ = std::fs::remove_file(tmp);
    }
    r
}

/// `path` made absolute, `.` and `..` resolved, and its deepest existing
/// ancestor replaced by its real path: two spellings of one file compare
/// equal.
fn normalise(path: &Path) -> PathBuf {
    let abs = std::env::current_dir()
        .map(|c| c.join(path))
        .unwrap_or_else(|_| path.to_path_buf());
    let mut clean = PathBuf::new();
    for c in abs.components() {
        match c {
            Component::ParentDir => {
                clean.pop();
            }
            Component::CurDir => {}
            c => clean.push(c),
        }
    }
    let real = clean
        .ancestors()
        .find_map(|a| a.canonicalize().ok().map(|r| (a, r)));
    match real {
        Some((a, r)) => r.join(clean.strip_prefix(a).unwrap_or(Path::new(""))),
        None => clean,
    }
}

/// Whether `a` and `b` name the same file or folder (existing or not).
pub fn same_path(a: &Path, b: &Path) -> bool {
    normalise(a) == normalise(b)
}

/// User input as a message echoes it: at most 80 characters, `…` marking a cut.
pub fn echo(s: &str) -> String {
    const MAX: usize = 80;
    match s.char_indices().nth(MAX) {
        None => s.to_string(),
        Some((i, _)) => format!("{}…", &s[..i]),
    }
}

mod sys {
    //! The few system calls std does not offer.
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    use std::path::Path;

    fn c(p: &Path) -> std::io::Result<CString> {
        CString::new(p.as_os_str().as_bytes())
            .map_err(|_| std::io::Error::new(std::io::ErrorKind::InvalidInput, "NUL in path"))
    }

    /// Whether this process may create files in `dir` (a read-only file
    /// system or a folder without write permission says no).
    pub fn writable(dir: &Path) -> std::io::Result<()> {
        let p = c(dir)?;
        // SAFETY: `p` is a NUL-terminated path that outlives the call.
        if unsafe { libc::access(p.as_ptr(), libc::W_OK | libc::X_OK) } == 0 {
            Ok(())
        } else {
            Err(std::io::Error::last_os_error())
        }
    }

    /// Bytes available to this user on `dir`'s file system.
    pub fn free_bytes(dir: &Path) -> Option<u64> {
        let p = c(dir).ok()?;
        // SAFETY: statvfs writes into the zeroed struct we own.
        let mut s: libc::statvfs = unsafe { std::mem::zeroed() };
        if unsafe { libc::statvfs(p.as_ptr(), &mut s) } != 0 {
            return None;
        }
        Some((s.f_bavail as u64).saturating_mul(s.f_frsize as u64))
    }

    #[cfg(target_os = "linux")]
    fn renameat2(a: &Path, b: &Path, flags: libc::c_uint) -> std::io::Result<()> {
        let (pa, pb) = (c(a)?, c(b)?);
        // SAFETY: both paths are NUL-terminated and outlive the call.
        let r = unsafe {
            libc::renameat2(
                libc::AT_FDCWD,
                pa.as_ptr(),
                libc::AT_FDCWD,
                pb.as_ptr(),
                flags,
            )
        };
        if r == 0 {
            Ok(())
        } else {
            Err(std::io::Error::last_os_error())
        }
    }

    /// Rename without replacing: `AlreadyExists` if `to` exists.
    pub fn rename_noreplace(from: &Path, to: &Path) -> std::io::Result<()> {
        #[cfg(target_os = "linux")]
        match renameat2(from, to, libc::RENAME_NOREPLACE) {
            Err(e) if matches!(e.raw_os_error(), Some(libc::EINVAL) | Some(libc::ENOSYS)) => {}
            r => return r,
        }
        // Fallback: a hard link fails on an existing target.
        std::fs::hard_link(from, to)?;
        std::fs::remove_file(from)
    }

    /// Swap two paths atomically (Linux only; an error elsewhere).
    pub fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
        #[cfg(target_os = "linux")]
        return renameat2(a, b, libc::RENAME_EXCHANGE);
        #[cfg(not(target_os = "linux"))]
        Err(std::io::Error::new(
            std::io::ErrorKind::Unsupported,
            "no atomic exchange",
        ))
    }
}

#[cfg(test)]
mod tests;
