//! The CLI's subcommands (the `objsearch` binary is `main.rs` over these):
//! one module each, with its arguments (`XArgs`) and its `run`. Shared
//! argument groups and value types are in [`common`]. In the library so that
//! other front ends (the Python package, `python/`) build worlds, methods and
//! evaluations exactly as the CLI does. `train` needs the `train` feature.

pub mod calibrate;
pub mod common;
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
