//! # objsearch-firmware
//!
//! The onboard search behind a serial link, for an STM32F405 (Cortex-M4F,
//! `thumbv7em-none-eabihf`). This library is the board-independent part,
//! in layers (each module uses only those above it in this list):
//!
//! - [`capacity`]: the compiled capacities, plain constants;
//! - [`blobs`]: the embedded weights;
//! - [`selftest`]: the boot self-test of the DSP kernels;
//! - [`policies`]: the policy set, sized by the capacities;
//! - [`app`]: the protocol application and its session state;
//! - [`server`]: its framing and serve loop over embedded-io;
//! - [`budget`]: the RAM budget, a compile-time check of the sizes of all
//!   of the above.
//!
//! It builds and is tested on the host too. The binary (`src/main.rs`) adds
//! the board: cortex-m-rt, the USART2 driver, SysTick instruction counting,
//! stack painting and defmt logging.
#![no_std]
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod app;
pub mod blobs;
pub mod budget;
pub mod capacity;
pub mod policies;
pub mod selftest;
pub mod server;

pub use app::{App, BlobStatus, Phase, Platform};
pub use server::Server;
