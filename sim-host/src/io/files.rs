//! Reading and writing files with errors that name the file (and, for JSON,
//! the line), so that every caller reports a fault the same way:
//! `<path>: <reason>` or `<path>:<line>: <reason>`.

use serde::de::DeserializeOwned;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// A file that could not be read, parsed, encoded or written.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The operating system refused (missing file, permissions, full disk).
    #[error("{}: {error}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The system's reason.
        error: std::io::Error,
    },
    /// The text is not the JSON expected (syntax, a missing or mistyped field).
    #[error("{}:{line}:{}: {}", path.display(), error.column(), json_reason(error))]
    Json {
        /// The file.
        path: PathBuf,
        /// 1-based line of the fault.
        line: usize,
        /// serde_json's reason (names the field and column).
        error: serde_json::Error,
    },
    /// The path names a directory, a device, a FIFO or a socket: only regular
    /// files are read, so that `/dev/zero` or a pipe cannot exhaust memory or hang.
    #[error("{}: not a regular file (a directory, device, FIFO or socket)", path.display())]
    NotRegular {
        /// The path.
        path: PathBuf,
    },
    /// The path is a symbolic link to nothing (a missing file, or a loop):
    /// not taken for an absent file.
    #[error("{}: a symbolic link to a missing file (or a loop of links)", path.display())]
    DanglingLink {
        /// The link.
        path: PathBuf,
    },
    /// The file is larger than the cap for its kind.
    #[error("{}: {size} bytes is more than the {cap}-byte limit for this file", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its size in bytes (at least `cap + 1` if it grew while read).
        size: u64,
        /// The limit.
        cap: u64,
    },
    /// The file is not UTF-8 text.
    #[error("{}: not UTF-8 text (at byte {at})", path.display())]
    NotText {
        /// The file.
        path: PathBuf,
        /// Offset of the first invalid byte.
        at: usize,
    },
    /// A value could not be encoded as JSON (a non-string map key, say).
    #[error("{}: cannot encode JSON: {error}", path.display())]
    Encode {
        /// The file it was meant for.
        path: PathBuf,
        /// serde_json's reason.
        error: serde_json::Error,
    },
}

/// serde_json's reason without its ` at line L column C` (the message names
/// the line and column once, as `path:line:column:`).
pub fn json_reason(error: &serde_json::Error) -> String {
    let text = error.to_string();
    match text.rsplit_once(" at line ") {
        Some((reason, _)) if error.line() > 0 => reason.to_string(),
        _ => text,
    }
}

impl FileError {
    /// An I/O error on `path`.
    pub fn io(path: &Path, error: std::io::Error) -> Self {
        FileError::Io {
            path: path.to_path_buf(),
            error,
        }
    }

    /// Whether the file does not exist.
    pub fn is_not_found(&self) -> bool {
        matches!(self, FileError::Io { error, .. } if error.kind() == std::io::ErrorKind::NotFound)
    }
}

/// Whether something is at `path`, a dangling symbolic link included (so that
/// a broken link is reported, not taken for an absent optional file).
pub fn present(path: &Path) -> bool {
    std::fs::symlink_metadata(path).is_ok()
}

/// `error` from following `path`: a dangling link when the link itself exists.
fn link_or_io(path: &Path, error: std::io::Error) -> FileError {
    let is_link = std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink());
    if is_link {
        FileError::DanglingLink {
            path: path.to_path_buf(),
        }
    } else {
        FileError::io(path, error)
    }
}

/// Largest file [`read`] and [`read_to_string`] accept: 64 MiB, far above any
/// weights, calibration, checkpoint or map file the project writes or reads.
pub const MAX_FILE_BYTES: u64 = 64 << 20;

/// The bytes of `path`, at most [`MAX_FILE_BYTES`].
pub fn read(path: &Path) -> Result<Vec<u8>, FileError> {
    read_capped(path, MAX_FILE_BYTES)
}

/// The bytes of the regular file `path`, refusing other kinds of file
/// (devices, FIFOs: unbounded or blocking) and files over `cap` bytes. The
/// read itself stops at `cap + 1` bytes, so a file that grows is caught too.
pub fn read_capped(path: &Path, cap: u64) -> Result<Vec<u8>, FileError> {
    use std::io::Read;
    let meta = std::fs::metadata(path).map_err(|e| link_or_io(path, e))?;
    if !meta.is_file() {
        return Err(FileError::NotRegular {
            path: path.to_path_buf(),
        });
    }
    let too_large = |size| FileError::TooLarge {
        path: path.to_path_buf(),
        size,
        cap,
    };
    if meta.len() > cap {
        return Err(too_large(meta.len()));
    }
    let file = std::fs::File::open(path).map_err(|e| link_or_io(path, e))?;
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(cap + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| FileError::io(path, e))?;
    if bytes.len() as u64 > cap {
        return Err(too_large(bytes.len() as u64));
    }
    Ok(bytes)
}

/// The text of `path` (a regular file of at most [`MAX_FILE_BYTES`]).
pub fn read_to_string(path: &Path) -> Result<String, FileError> {
    read_text_capped(path, MAX_FILE_BYTES)
}

/// The UTF-8 text of the regular file `path` of at most `cap` bytes.
pub fn read_text_capped(path: &Path, cap: u64) -> Result<String, FileError> {
    String::from_utf8(read_capped(path, cap)?).map_err(|e| FileError::NotText {
        path: path.to_path_buf(),
        at: e.utf8_error().valid_up_to(),
    })
}

/// Parse `path` as JSON.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T, FileError> {
    let text = read_to_string(path)?;
    parse_json(path, text.as_bytes())
}

/// Parse `bytes` as the JSON of `path` (errors name it).
pub fn parse_json<T: DeserializeOwned>(path: &Path, bytes: &[u8]) -> Result<T, FileError> {
    serde_json::from_slice(bytes).map_err(|error| FileError::Json {
        path: path.to_path_buf(),
        line: error.line(),
        error,
    })
}

/// Create `dir` and its parents.
pub fn create_dir_all(dir: &Path) -> Result<(), FileError> {
    std::fs::create_dir_all(dir).map_err(|e| FileError::io(dir, e))
}

/// Create the directory `path` will be written in, if it has one.
pub fn create_parent(path: &Path) -> Result<(), FileError> {
    match path.parent() {
        Some(p) => create_dir_all(p),
        None => Ok(()),
    }
}

/// Write `contents` to `path`.
pub fn write(path: &Path, contents: impl AsRef<[u8]>) -> Result<(), FileError> {
    std::fs::write(path, contents).map_err(|e| FileError::io(path, e))
}

/// The temporary file [`write_atomic`] writes beside `path`.
fn temp_beside(path: &Path) -> PathBuf {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(format!(".{}.tmp", std::process::id()));
    PathBuf::from(tmp)
}

/// Write `contents` to `path` through a temporary file beside it and a rename,
/// so that a reader (or a crash) never sees a half-written file.
pub fn write_atomic(path: &Path, contents: impl AsRef<[u8]>) -> Result<(), FileError> {
    write_all_atomic(&[(path, contents.as_ref())])
}

/// Write several files as one step: every file goes to a temporary file
/// first, and only when all are written are they renamed into place, so a
/// failed write leaves every old file as it was (never a new `results.json`
/// beside an old `episodes.csv`). Temporary files are removed on failure.
pub fn write_all_atomic(files: &[(&Path, &[u8])]) -> Result<(), FileError> {
    let temps: Vec<PathBuf> = files.iter().map(|(p, _)| temp_beside(p)).collect();
    let cleanup = |temps: &[PathBuf]| {
        for t in temps {
            let _ = std::fs::remove_file(t);
        }
    };
    for ((_, contents), tmp) in files.iter().zip(&temps) {
        if let Err(e) = write(tmp, contents) {
            cleanup(&temps);
            return Err(e);
        }
    }
    for ((path, _), tmp) in files.iter().zip(&temps) {
        if let Err(e) = std::fs::rename(tmp, path) {
            cleanup(&temps);
            return Err(FileError::io(path, e));
        }
    }
    Ok(())
}

/// Check before any work that `path` can be written as a file: it is not an
/// existing directory or special file, and its directory is not a file.
pub fn check_writable_file(path: &Path) -> Result<(), FileError> {
    if let Ok(m) = std::fs::metadata(path) {
        if !m.is_file() {
            return Err(FileError::NotRegular {
                path: path.to_path_buf(),
            });
        }
    }
    match path.parent().filter(|p| !p.as_os_str().is_empty()) {
        Some(p) => check_writable_dir(p),
        None => Ok(()),
    }
}

/// Check before any work that `dir` is, or can be created as, a directory:
/// neither it nor any ancestor is an existing non-directory.
pub fn check_writable_dir(dir: &Path) -> Result<(), FileError> {
    for d in dir.ancestors().filter(|p| !p.as_os_str().is_empty()) {
        if let Ok(m) = std::fs::metadata(d) {
            if m.is_dir() {
                return Ok(());
            }
            return Err(FileError::io(
                d,
                std::io::Error::new(
                    std::io::ErrorKind::NotADirectory,
                    "exists and is not a directory",
                ),
            ));
        }
    }
    Ok(())
}

/// `value` as compact JSON, for `path` (named in the error).
pub fn to_json<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<String, FileError> {
    serde_json::to_string(value).map_err(|error| FileError::Encode {
        path: path.to_path_buf(),
        error,
    })
}

/// `value` as indented JSON, for `path` (named in the error).
pub fn to_json_pretty<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<String, FileError> {
    serde_json::to_string_pretty(value).map_err(|error| FileError::Encode {
        path: path.to_path_buf(),
        error,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_the_file_and_line() {
        let dir = std::env::temp_dir().join(format!("objsearch-files-{}", std::process::id()));
        create_dir_all(&dir).unwrap();
        let missing = dir.join("missing.json");
        let e = read_json::<Vec<u32>>(&missing).unwrap_err();
        assert!(e.is_not_found());
        assert!(
            e.to_string()
                .starts_with(&format!("{}: ", missing.display())),
            "{e}"
        );
        let bad = dir.join("bad.json");
        write(&bad, "[1,\n2,\nx]").unwrap();
        let e = read_json::<Vec<u32>>(&bad).unwrap_err();
        assert!(!e.is_not_found());
        assert!(
            e.to_string()
                .starts_with(&format!("{}:3:1: ", bad.display())),
            "{e}"
        );
        let ok = dir.join("ok.json");
        write_atomic(&ok, to_json(&ok, &[1u32, 2]).unwrap()).unwrap();
        assert_eq!(read_json::<Vec<u32>>(&ok).unwrap(), vec![1, 2]);
        assert!(!temp_beside(&ok).exists());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn special_and_oversized_files_are_refused() {
        let e = read(Path::new("/dev/zero")).unwrap_err();
        assert!(matches!(e, FileError::NotRegular { .. }), "{e}");
        assert!(e.to_string().contains("not a regular file"), "{e}");
        let e = read(Path::new("/")).unwrap_err();
        assert!(matches!(e, FileError::NotRegular { .. }), "{e}");
        let dir = std::env::temp_dir().join(format!("objsearch-files-cap-{}", std::process::id()));
        create_dir_all(&dir).unwrap();
        let big = dir.join("big");
        write(&big, [0u8; 100]).unwrap();
        let e = read_capped(&big, 99).unwrap_err();
        assert!(
            e.to_string()
                .contains("100 bytes is more than the 99-byte limit"),
            "{e}"
        );
        assert_eq!(read_capped(&big, 100).unwrap().len(), 100);
        let bin = dir.join("bin");
        write(&bin, [b'a', 0xff]).unwrap();
        let e = read_to_string(&bin).unwrap_err();
        assert!(e.to_string().contains("not UTF-8 text (at byte 1)"), "{e}");
        assert!(check_writable_dir(&big.join("sub")).is_err());
        assert!(check_writable_file(&dir).is_err());
        assert!(check_writable_file(&dir.join("new.json")).is_ok());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn writing_several_files_keeps_the_old_ones_on_failure() {
        let dir = std::env::temp_dir().join(format!("objsearch-files-all-{}", std::process::id()));
        create_dir_all(&dir).unwrap();
        let a = dir.join("a.json");
        let b = dir.join("b.csv");
        write(&a, "old a").unwrap();
        write(&b, "old b").unwrap();
        // A directory where the second file's temporary goes makes it fail.
        let blocked = dir.join("sub");
        create_dir_all(&temp_beside(&blocked)).unwrap();
        let e = write_all_atomic(&[(&a, b"new a"), (&blocked, b"x")]);
        assert!(e.is_err());
        assert_eq!(read_to_string(&a).unwrap(), "old a");
        assert!(!temp_beside(&a).exists());
        write_all_atomic(&[(&a, b"new a"), (&b, b"new b")]).unwrap();
        assert_eq!(read_to_string(&a).unwrap(), "new a");
        assert_eq!(read_to_string(&b).unwrap(), "new b");
        std::fs::remove_dir_all(&dir).ok();
    }
}
