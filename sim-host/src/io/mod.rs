//! Files: reading and writing with errors that name the file.

pub mod files;
pub mod png;
