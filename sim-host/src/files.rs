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
    #[error("{}:{line}: {error}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// 1-based line of the fault.
        line: usize,
        /// serde_json's reason (names the field and column).
        error: serde_json::Error,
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

/// The bytes of `path`.
pub fn read(path: &Path) -> Result<Vec<u8>, FileError> {
    std::fs::read(path).map_err(|e| FileError::io(path, e))
}

/// The text of `path`.
pub fn read_to_string(path: &Path) -> Result<String, FileError> {
    std::fs::read_to_string(path).map_err(|e| FileError::io(path, e))
}

/// Parse `path` as JSON.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T, FileError> {
    let text = read_to_string(path)?;
    serde_json::from_str(&text).map_err(|error| FileError::Json {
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

/// Write `contents` to `path` through a temporary file beside it and a rename,
/// so that a reader (or a crash) never sees a half-written file.
pub fn write_atomic(path: &Path, contents: impl AsRef<[u8]>) -> Result<(), FileError> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    write(&tmp, contents)?;
    std::fs::rename(&tmp, path).map_err(|e| FileError::io(path, e))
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
            e.to_string().starts_with(&format!("{}:3: ", bad.display())),
            "{e}"
        );
        let ok = dir.join("ok.json");
        write_atomic(&ok, to_json(&ok, &[1u32, 2]).unwrap()).unwrap();
        assert_eq!(read_json::<Vec<u32>>(&ok).unwrap(), vec![1, 2]);
        assert!(!dir.join("ok.json.tmp").exists());
        std::fs::remove_dir_all(&dir).ok();
    }
}
