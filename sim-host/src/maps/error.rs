//! The map loader's error: which file, which line, which field, and what;
//! every part of the loader (YAML, image, resampling, objects, placement)
//! reports through it.

use crate::io::files::FileError;
use std::path::{Path, PathBuf};

/// A map loading error: which file, which line, which field, and what.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{}{}: {message}", file.display(), at_line(line), in_field(field))]
pub struct MapError {
    /// The file at fault.
    pub file: PathBuf,
    /// 1-based line, if known.
    pub line: Option<usize>,
    /// The YAML field, if any.
    pub field: Option<String>,
    /// What is wrong.
    pub message: String,
}

/// `:<line>` when the line is known.
fn at_line(line: &Option<usize>) -> String {
    line.map_or(String::new(), |l| format!(":{l}"))
}

/// `: field `<name>`` when a field is at fault.
fn in_field(field: &Option<String>) -> String {
    field
        .as_ref()
        .map_or(String::new(), |f| format!(": field `{f}`"))
}

/// A [`MapError`] on `file`.
pub(super) fn err(
    file: &Path,
    line: Option<usize>,
    field: Option<&str>,
    msg: impl Into<String>,
) -> MapError {
    MapError {
        file: file.to_path_buf(),
        line,
        field: field.map(str::to_string),
        message: msg.into(),
    }
}

/// The reason of a file error, without the path it starts with.
pub(super) fn reason(path: &Path, e: &FileError) -> String {
    if let FileError::Json { error, .. } = e {
        // The line is the error's own; the column and reason follow it.
        return format!(
            "column {}: {}",
            error.column(),
            crate::io::files::json_reason(error)
        );
    }
    let text = e.to_string();
    let prefix = format!("{}: ", path.display());
    text.strip_prefix(&prefix).unwrap_or(&text).to_string()
}
