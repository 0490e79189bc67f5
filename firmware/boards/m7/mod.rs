//! A 1 MiB-SRAM Cortex-M7 board (the STM32H743 / i.MX RT1062 class),
//! emulated on QEMU's `mps2-an500` (Cortex-M7, 25 MHz): UART0 (a CMSDK APB
//! UART, QEMU's first `-serial`) as the host link, FPGA I/O LED 0 as the
//! status pin. The linker script (`memory.x`) limits the AN500's 4 MiB
//! SSRAMs to 2 MiB of "flash" at 0x0 and 1 MiB of SRAM at 0x2000_0000, the
//! memories of the class.
//!
//! Registers are in [`regs`]; the drivers can only be made by [`M7::io`],
//! which `super::init` calls once.

mod pin;
mod regs;
mod uart;

pub use pin::StatusPin;
pub use uart::Uart0;

/// The AN500's peripheral clock (its 25 MHz SYSCLK), UART0's input.
const PCLK: u32 = 25_000_000;
/// The link's baud rate (8N1).
const BAUD: u32 = 115_200;

/// The Cortex-M7 board.
pub struct M7;

impl super::Board for M7 {
    /// SysTick counts the 25 MHz SYSCLK (about 40 instructions per tick
    /// under `-icount shift=0`; measured at boot).
    const TICKS_PER_US: u64 = 25;
    type Link = Uart0;
    type Status = StatusPin;

    /// Start UART0 and the status LED (the AN500's peripherals need no
    /// clock enables).
    fn io() -> (Uart0, StatusPin) {
        (Uart0::new(PCLK, BAUD), StatusPin::new())
    }
}
