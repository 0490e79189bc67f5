//! A polled USART2 driver for the STM32F405 (RM0090 §30), exposed as
//! embedded-io `Read + Write`. PA2 = TX, PA3 = RX, alternate function 7.
//! Under QEMU's netduinoplus2, USART2 is the second `-serial` port.

use super::regs::{
    modify, read, write, CR1_RE, CR1_TE, CR1_UE, GPIOA_AFRL, GPIOA_MODER, SR_ORE, SR_RXNE, SR_TC,
    SR_TXE, USART2_BRR, USART2_CR1, USART2_DR, USART2_SR,
};
use embedded_io::{ErrorKind, ErrorType, Read, Write};

/// A receive error.
#[derive(Clone, Copy, Debug, PartialEq, Eq, defmt::Format)]
pub enum UsartError {
    /// A byte arrived before the previous one was read.
    Overrun,
}

impl core::fmt::Display for UsartError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            UsartError::Overrun => f.write_str("USART2 overrun: a received byte was lost"),
        }
    }
}

impl core::error::Error for UsartError {}

impl embedded_io::Error for UsartError {
    fn kind(&self) -> ErrorKind {
        ErrorKind::Other
    }
}

/// USART2, owned: [`super::F405::io`] makes the only one.
pub struct Usart2 {
    _owned: (),
}

impl Usart2 {
    /// Route PA2/PA3 to the USART and start it at `baud` from an APB1 clock
    /// of `pclk1` Hz (8N1). The GPIOA and USART2 clocks must be on.
    pub(super) fn new(pclk1: u32, baud: u32) -> Self {
        modify(GPIOA_MODER, 0b1111 << 4, 0b1010 << 4); // PA2, PA3: alternate
        modify(GPIOA_AFRL, 0xFF << 8, 0x77 << 8); // AF7
        write(USART2_BRR, pclk1 / baud);
        write(USART2_CR1, CR1_UE | CR1_TE | CR1_RE);
        Self { _owned: () }
    }
}

impl ErrorType for Usart2 {
    type Error = UsartError;
}

impl Read for Usart2 {
    /// Block for the first byte, then take what else is already there.
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, UsartError> {
        if buf.is_empty() {
            return Ok(0);
        }
        let mut n = 0;
        loop {
            let sr = read(USART2_SR);
            if sr & SR_ORE != 0 {
                let _ = read(USART2_DR); // SR then DR clears ORE
                return Err(UsartError::Overrun);
            }
            if sr & SR_RXNE != 0 {
                buf[n] = read(USART2_DR) as u8;
                n += 1;
                if n == buf.len() {
                    return Ok(n);
                }
            } else if n > 0 {
                return Ok(n);
            }
        }
    }
}

impl Write for Usart2 {
    fn write(&mut self, buf: &[u8]) -> Result<usize, UsartError> {
        for &b in buf {
            while read(USART2_SR) & SR_TXE == 0 {}
            write(USART2_DR, b as u32);
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> Result<(), UsartError> {
        while read(USART2_SR) & SR_TC == 0 {}
        Ok(())
    }
}
