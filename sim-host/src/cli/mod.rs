//! The subcommands: one module each, with its arguments (`XArgs`) and its
//! `run`. Shared argument groups and value types are in [`common`].

pub mod calibrate;
pub mod common;
pub mod episode;
pub mod eval;
pub mod export;
pub mod generate;
pub mod quant_check;
pub mod render;
pub mod train;
pub mod weights;
