//! The STM32F405 board (Cortex-M4F, 128 KiB SRAM, 1 MiB flash; QEMU's
//! `netduinoplus2`): USART2 on PA2/PA3 as the host link (QEMU's second
//! `-serial`), PA5 as the status pin.
//!
//! Registers are in [`regs`], the one register file; the drivers can only
//! be made by [`F405::io`], which `super::init` calls once.

mod pin;
mod regs;
mod usart;

pub use pin::StatusPin;
pub use usart::Usart2;

use regs::{modify, RCC_AHB1ENR, RCC_AHB1ENR_GPIOAEN, RCC_APB1ENR, RCC_APB1ENR_USART2EN};

/// After reset the APB1 clock is the 16 MHz HSI (RM0090 §6.2), USART2's
/// input.
const PCLK1: u32 = 16_000_000;
/// The link's baud rate (8N1).
const BAUD: u32 = 115_200;

/// The STM32F405.
pub struct F405;

impl super::Board for F405 {
    /// QEMU's SysTick runs at its model's 168 MHz whatever the RCC says
    /// (the clock calibration absorbs it).
    const TICKS_PER_US: u64 = 168;
    type Link = Usart2;
    type Status = StatusPin;

    /// Turn on the GPIOA and USART2 clocks, start USART2 and the status pin.
    fn io() -> (Usart2, StatusPin) {
        modify(RCC_AHB1ENR, RCC_AHB1ENR_GPIOAEN, RCC_AHB1ENR_GPIOAEN);
        modify(RCC_APB1ENR, RCC_APB1ENR_USART2EN, RCC_APB1ENR_USART2EN);
        (Usart2::new(PCLK1, BAUD), StatusPin::new())
    }
}
