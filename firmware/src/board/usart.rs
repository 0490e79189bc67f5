//! A polled USART2 driver for the STM32F405 (RM0090 §30), exposed as
//! embedded-io `Read + Write`. PA2 = TX, PA3 = RX, alternate function 7.
//! Under QEMU's netduinoplus2, USART2 is the second `-serial` port.

use core::ptr::{read_volatile, write_volatile};
use embedded_io::{ErrorKind, ErrorType, Read, Write};

const USART2: usize = 0x4000_4400;
const SR: usize = USART2;
const DR: usize = USART2 + 0x04;
const BRR: usize = USART2 + 0x08;
const CR1: usize = USART2 + 0x0C;
const SR_ORE: u32 = 1 << 3;
const SR_RXNE: u32 = 1 << 5;
const SR_TC: u32 = 1 << 6;
const SR_TXE: u32 = 1 << 7;
const CR1_UE: u32 = 1 << 13;
const CR1_TE: u32 = 1 << 3;
const CR1_RE: u32 = 1 << 2;
const RCC_AHB1ENR: usize = 0x4002_3830;
const RCC_APB1ENR: usize = 0x4002_3840;
const GPIOA_MODER: usize = 0x4002_0000;
const GPIOA_AFRL: usize = 0x4002_0020;

fn read(addr: usize) -> u32 {
    // SAFETY: `addr` is one of the USART2/RCC/GPIOA registers above, which
    // are always mapped on the STM32F405 (and in QEMU's model of it).
    unsafe { read_volatile(addr as *const u32) }
}

fn write(addr: usize, v: u32) {
    // SAFETY: as in `read`; this driver is the only user of these registers.
    unsafe { write_volatile(addr as *mut u32, v) }
}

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

/// USART2, owned.
pub struct Usart2 {
    _owned: (),
}

impl Usart2 {
    /// Enable the clocks, route PA2/PA3 to the USART and start it at `baud`
    /// from an APB1 clock of `pclk1` Hz (8N1).
    pub fn new(pclk1: u32, baud: u32) -> Self {
        write(RCC_AHB1ENR, read(RCC_AHB1ENR) | 1); // GPIOAEN
        write(RCC_APB1ENR, read(RCC_APB1ENR) | (1 << 17)); // USART2EN
        let moder = read(GPIOA_MODER) & !(0b1111 << 4);
        write(GPIOA_MODER, moder | (0b1010 << 4)); // PA2, PA3: alternate
        let afrl = read(GPIOA_AFRL) & !(0xFF << 8);
        write(GPIOA_AFRL, afrl | (0x77 << 8)); // AF7
        write(BRR, pclk1 / baud);
        write(CR1, CR1_UE | CR1_TE | CR1_RE);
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
            let sr = read(SR);
            if sr & SR_ORE != 0 {
                let _ = read(DR); // SR then DR clears ORE
                return Err(UsartError::Overrun);
            }
            if sr & SR_RXNE != 0 {
                buf[n] = read(DR) as u8;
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
            while read(SR) & SR_TXE == 0 {}
            write(DR, b as u32);
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> Result<(), UsartError> {
        while read(SR) & SR_TC == 0 {}
        Ok(())
    }
}
