//! The STM32F405 board: [`init`] brings it up once and hands out what the
//! serve loop owns (USART2, the status pin, the delay); SysTick counting
//! and stack painting stay here for the platform's probes.
//!
//! Registers are in [`regs`], the one register file; the drivers can only
//! be made by [`init`], which takes `cortex_m::Peripherals` by value and so
//! runs at most once.

pub mod clock;
mod pin;
mod regs;
pub mod stack;
pub mod usart;

pub use clock::{Calibration, TickDelay};
pub use pin::StatusPin;
pub use usart::Usart2;

use regs::{modify, RCC_AHB1ENR, RCC_AHB1ENR_GPIOAEN, RCC_APB1ENR, RCC_APB1ENR_USART2EN};

/// How the board is brought up.
#[derive(Clone, Copy, Debug)]
pub struct BoardConfig {
    /// APB1 clock in Hz, USART2's input.
    pub pclk1: u32,
    /// USART2 baud rate (8N1).
    pub baud: u32,
    /// SysTick ticks per microsecond, for the delay.
    pub ticks_per_us: u64,
}

impl BoardConfig {
    /// After reset the APB1 clock is the 16 MHz HSI (RM0090 §6.2); the link
    /// runs at 115 200 baud. QEMU's SysTick runs at its model's 168 MHz
    /// whatever the RCC says (the clock calibration absorbs it).
    pub const DEFAULT: BoardConfig = BoardConfig {
        pclk1: 16_000_000,
        baud: 115_200,
        ticks_per_us: 168,
    };
}

impl Default for BoardConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// The board, brought up; the fields in the order the serve loop takes
/// them.
pub struct Board {
    /// USART2, the host link.
    pub link: Usart2,
    /// The status pin.
    pub status: StatusPin,
    /// A delay on the running clock.
    pub delay: TickDelay,
    /// The clock's boot calibration.
    pub calibration: Calibration,
}

/// Bring the board up: paint the stack, start and calibrate the SysTick
/// clock, turn on the GPIOA and USART2 clocks, start USART2 and the status
/// pin. Taking the core peripherals by value makes this run once.
pub fn init(cp: cortex_m::Peripherals, cfg: BoardConfig) -> Board {
    stack::paint();
    clock::start(cp.SYST);
    let calibration = clock::calibrate();
    modify(RCC_AHB1ENR, RCC_AHB1ENR_GPIOAEN, RCC_AHB1ENR_GPIOAEN);
    modify(RCC_APB1ENR, RCC_APB1ENR_USART2EN, RCC_APB1ENR_USART2EN);
    Board {
        link: Usart2::new(cfg.pclk1, cfg.baud),
        status: StatusPin::new(),
        delay: TickDelay::new(cfg.ticks_per_us),
        calibration,
    }
}
