//! Files: reading and writing with errors that name the file, and the output
//! layer every writer uses ([`output`]: claimed up front, never clobbered,
//! never half-written).

pub mod files;
pub mod output;
pub mod png;

pub use output::echo;
