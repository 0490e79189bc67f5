//! # objsearch-firmware
//!
//! The onboard search behind a serial link, for an STM32F405 (Cortex-M4F,
//! `thumbv7em-none-eabihf`). This library is the board-independent part: the
//! protocol application ([`app`]), its framing and serve loop over
//! embedded-io ([`server`]), the policy set ([`policies`]), the compiled
//! capacities with their compile-time RAM check ([`capacity`]) and the
//! embedded weights ([`blobs`]). It builds and is tested on the host too.
//! The binary (`src/main.rs`) adds the board: cortex-m-rt, the USART2
//! driver, SysTick instruction counting, stack painting and defmt logging.
#![no_std]
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod app;
pub mod blobs;
pub mod capacity;
pub mod policies;
pub mod selftest;
pub mod server;

pub use app::{App, BlobStatus, Platform};
pub use server::Server;
