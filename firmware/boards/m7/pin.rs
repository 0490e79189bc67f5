//! The status LED: user LED 0 of the AN500's FPGA I/O block (QEMU models
//! the register; nothing lights), high while a reply is being sent.

use super::regs::{read, write, FPGAIO_LED0};
use core::convert::Infallible;
use embedded_hal::digital::{ErrorType, OutputPin};

/// LED 0, owned: [`super::M7::io`] makes the only one.
pub struct StatusPin {
    _owned: (),
}

impl StatusPin {
    /// LED 0 off.
    pub(super) fn new() -> Self {
        let mut p = Self { _owned: () };
        let _ = p.set_low();
        p
    }
}

impl ErrorType for StatusPin {
    type Error = Infallible;
}

impl OutputPin for StatusPin {
    fn set_low(&mut self) -> Result<(), Infallible> {
        write(FPGAIO_LED0, read(FPGAIO_LED0) & !1); // LED 0 only
        Ok(())
    }
    fn set_high(&mut self) -> Result<(), Infallible> {
        write(FPGAIO_LED0, read(FPGAIO_LED0) | 1);
        Ok(())
    }
}
