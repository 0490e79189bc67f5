//! The status LED (PA5 on most F405 boards; QEMU has no LED, the writes are
//! ignored), high while a reply is being sent.

use super::regs::{modify, write, GPIOA_BSRR, GPIOA_MODER};
use core::convert::Infallible;
use embedded_hal::digital::{ErrorType, OutputPin};

/// PA5 as a push-pull output, owned: [`super::F405::io`] makes the only one.
pub struct StatusPin {
    _owned: (),
}

impl StatusPin {
    /// Configure PA5 as an output (only PA5's mode bits). The GPIOA clock
    /// must be on.
    pub(super) fn new() -> Self {
        modify(GPIOA_MODER, 0b11 << 10, 0b01 << 10);
        Self { _owned: () }
    }
}

impl ErrorType for StatusPin {
    type Error = Infallible;
}

impl OutputPin for StatusPin {
    fn set_low(&mut self) -> Result<(), Infallible> {
        write(GPIOA_BSRR, 1 << (5 + 16)); // atomic reset of PA5 only
        Ok(())
    }
    fn set_high(&mut self) -> Result<(), Infallible> {
        write(GPIOA_BSRR, 1 << 5); // atomic set of PA5 only
        Ok(())
    }
}
