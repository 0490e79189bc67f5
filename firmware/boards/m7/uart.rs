//! A polled driver for the AN500's UART0 (CMSDK APB UART, one-byte buffers
//! each way), exposed as embedded-io `Read + Write`. Under QEMU's
//! `mps2-an500` it is the first `-serial` port.

use super::regs::{
    read, write, CTRL_RX_EN, CTRL_TX_EN, STATE_RX_FULL, STATE_RX_OVERRUN, STATE_TX_FULL,
    UART0_BAUDDIV, UART0_CTRL, UART0_DATA, UART0_STATE,
};
use embedded_io::{ErrorKind, ErrorType, Read, Write};

/// A receive error.
#[derive(Clone, Copy, Debug, PartialEq, Eq, defmt::Format)]
pub enum UartError {
    /// A byte arrived before the previous one was read.
    Overrun,
}

impl core::fmt::Display for UartError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            UartError::Overrun => f.write_str("UART0 overrun: a received byte was lost"),
        }
    }
}

impl core::error::Error for UartError {}

impl embedded_io::Error for UartError {
    fn kind(&self) -> ErrorKind {
        ErrorKind::Other
    }
}

/// UART0, owned: [`super::M7::io`] makes the only one.
pub struct Uart0 {
    _owned: (),
}

impl Uart0 {
    /// Start UART0 at `baud` from a peripheral clock of `pclk` Hz (8N1; the
    /// CMSDK UART has no other framing). The divider must be at least 16.
    pub(super) fn new(pclk: u32, baud: u32) -> Self {
        write(UART0_BAUDDIV, (pclk / baud).max(16));
        write(UART0_CTRL, CTRL_TX_EN | CTRL_RX_EN);
        Self { _owned: () }
    }
}

impl ErrorType for Uart0 {
    type Error = UartError;
}

impl Read for Uart0 {
    /// Block for the first byte, then take what else is already there.
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, UartError> {
        if buf.is_empty() {
            return Ok(0);
        }
        let mut n = 0;
        loop {
            let state = read(UART0_STATE);
            if state & STATE_RX_OVERRUN != 0 {
                write(UART0_STATE, STATE_RX_OVERRUN); // write 1 to clear
                return Err(UartError::Overrun);
            }
            if state & STATE_RX_FULL != 0 {
                buf[n] = read(UART0_DATA) as u8;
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

impl Write for Uart0 {
    fn write(&mut self, buf: &[u8]) -> Result<usize, UartError> {
        for &b in buf {
            while read(UART0_STATE) & STATE_TX_FULL != 0 {}
            write(UART0_DATA, b as u32);
        }
        Ok(buf.len())
    }

    /// The CMSDK UART has no "transmission complete" flag: flushed when its
    /// one-byte TX buffer is empty.
    fn flush(&mut self) -> Result<(), UartError> {
        while read(UART0_STATE) & STATE_TX_FULL != 0 {}
        Ok(())
    }
}
