//! The STM32F405 registers the board uses (RM0090), all in one place, with
//! the only volatile accesses to them.
//!
//! Ownership: RCC's enable bits are set once by [`super::F405::io`]; GPIOA is
//! shared by field (USART2's pins PA2/PA3 in `usart`, the status pin PA5 in
//! `pin`, each touching only its own bits, and only from `io`, which
//! runs once); USART2 belongs to [`super::usart::Usart2`], of which `io`
//! makes the only one.

/// RCC AHB1 peripheral clock enable (RM0090 §7.3.10).
pub const RCC_AHB1ENR: usize = 0x4002_3830;
/// `RCC_AHB1ENR`: GPIOA clock.
pub const RCC_AHB1ENR_GPIOAEN: u32 = 1 << 0;
/// RCC APB1 peripheral clock enable (RM0090 §7.3.13).
pub const RCC_APB1ENR: usize = 0x4002_3840;
/// `RCC_APB1ENR`: USART2 clock.
pub const RCC_APB1ENR_USART2EN: u32 = 1 << 17;

/// GPIOA base (RM0090 §8.4).
const GPIOA: usize = 0x4002_0000;
/// GPIOA mode register: 2 bits per pin (00 input, 01 output, 10 alternate).
pub const GPIOA_MODER: usize = GPIOA;
/// GPIOA bit set/reset: bit `n` sets pin `n`, bit `n + 16` resets it.
pub const GPIOA_BSRR: usize = GPIOA + 0x18;
/// GPIOA alternate function, pins 0 to 7: 4 bits per pin.
pub const GPIOA_AFRL: usize = GPIOA + 0x20;

/// USART2 base (RM0090 §30.6).
const USART2: usize = 0x4000_4400;
/// USART2 status register.
pub const USART2_SR: usize = USART2;
/// USART2 data register.
pub const USART2_DR: usize = USART2 + 0x04;
/// USART2 baud rate register.
pub const USART2_BRR: usize = USART2 + 0x08;
/// USART2 control register 1.
pub const USART2_CR1: usize = USART2 + 0x0C;
/// `SR`: overrun error.
pub const SR_ORE: u32 = 1 << 3;
/// `SR`: a byte is waiting in `DR`.
pub const SR_RXNE: u32 = 1 << 5;
/// `SR`: transmission complete.
pub const SR_TC: u32 = 1 << 6;
/// `SR`: `DR` is free for the next byte.
pub const SR_TXE: u32 = 1 << 7;
/// `CR1`: USART enable.
pub const CR1_UE: u32 = 1 << 13;
/// `CR1`: transmitter enable.
pub const CR1_TE: u32 = 1 << 3;
/// `CR1`: receiver enable.
pub const CR1_RE: u32 = 1 << 2;

/// Read the register at `addr`, one of the constants above.
pub fn read(addr: usize) -> u32 {
    // SAFETY: every `addr` passed is one of the RCC/GPIOA/USART2 registers
    // above, always mapped on the STM32F405 (and in QEMU's model of it); a
    // read has no side effect beyond the register's own (RM0090).
    unsafe { core::ptr::read_volatile(addr as *const u32) }
}

/// Write `value` to the register at `addr`, one of the constants above.
pub fn write(addr: usize, value: u32) {
    // SAFETY: as in `read`; which code writes which register (and which of
    // its bits) is the ownership rule of this module's docs.
    unsafe { core::ptr::write_volatile(addr as *mut u32, value) }
}

/// Replace the bits of `mask` in the register at `addr` with `value`'s.
pub fn modify(addr: usize, mask: u32, value: u32) {
    write(addr, (read(addr) & !mask) | (value & mask));
}
