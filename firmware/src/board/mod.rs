//! The STM32F405 board: USART2, SysTick counting, stack painting, and the
//! status pin and delay the serve loop asks for.

pub mod clock;
pub mod stack;
pub mod usart;

use core::convert::Infallible;
use embedded_hal::delay::DelayNs;
use embedded_hal::digital::{ErrorType, OutputPin};

/// The status LED (PA5 on most F405 boards; QEMU has no LED, the writes
/// are ignored). High while a reply is being sent.
pub struct StatusPin;

const GPIOA_MODER: usize = 0x4002_0000;
const GPIOA_BSRR: usize = 0x4002_0018;

impl StatusPin {
    /// Configure PA5 as a push-pull output.
    pub fn new() -> Self {
        // SAFETY: GPIOA registers; USART2's driver touches only PA2/PA3's
        // bits, this only PA5's.
        unsafe {
            let m = core::ptr::read_volatile(GPIOA_MODER as *const u32) & !(0b11 << 10);
            core::ptr::write_volatile(GPIOA_MODER as *mut u32, m | (0b01 << 10));
        }
        StatusPin
    }
}

impl ErrorType for StatusPin {
    type Error = Infallible;
}

impl OutputPin for StatusPin {
    fn set_low(&mut self) -> Result<(), Infallible> {
        // SAFETY: BSRR writes are atomic set/reset of PA5 only.
        unsafe { core::ptr::write_volatile(GPIOA_BSRR as *mut u32, 1 << (5 + 16)) };
        Ok(())
    }
    fn set_high(&mut self) -> Result<(), Infallible> {
        // SAFETY: as above.
        unsafe { core::ptr::write_volatile(GPIOA_BSRR as *mut u32, 1 << 5) };
        Ok(())
    }
}

/// A busy-wait delay on the SysTick tick counter.
pub struct TickDelay {
    /// Ticks per microsecond.
    pub ticks_per_us: u64,
}

impl DelayNs for TickDelay {
    fn delay_ns(&mut self, ns: u32) {
        let t0 = clock::now();
        let wait = (ns as u64 * self.ticks_per_us).div_ceil(1000);
        while clock::now().wrapping_sub(t0) < wait {}
    }
}
