//! The CLI's subcommands (the `objsearch` binary is `main.rs` over these):
//! one module each, with its arguments (`XArgs`) and its `run`. Shared
//! argument groups and value types are in [`common`]. Each parses into the
//! library's typed set-up ([`crate::episode::setup`], [`crate::eval::setup`],
//! [`crate::eval::methods`]), which the Python package (`python/`) calls too.
//! `train` needs the `train` feature.

pub mod calibrate;
pub mod common;
pub mod config;
pub mod episode;
pub mod eval;
pub mod export;
pub mod generate;
pub mod quant_check;
pub mod render;
pub mod replay;
#[cfg(feature = "train")]
pub mod train;
pub mod weights;
