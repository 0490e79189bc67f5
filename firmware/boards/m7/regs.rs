//! The `mps2-an500` registers the board uses, all in one place, with the
//! only volatile accesses to them: UART0, a CMSDK APB UART (Arm DDI 0479C,
//! Cortex-M System Design Kit TRM §4.3, as QEMU 7.2's `cmsdk-apb-uart`
//! models it), and the FPGA I/O block's LED register (Arm AN500 / QEMU's
//! `mps2-fpgaio`).
//!
//! Ownership: UART0 belongs to [`super::uart::Uart0`] and the LED register to
//! [`super::pin::StatusPin`]; [`super::M7::io`] makes the only one of each.

/// UART0 base: the first `-serial` of `qemu-system-arm -machine mps2-an500`.
const UART0: usize = 0x4000_4000;
/// Received byte (read) or byte to send (write), bits 7:0.
pub const UART0_DATA: usize = UART0;
/// Status: TX buffer full, RX buffer full, TX and RX overrun (write 1 to
/// clear the overruns).
pub const UART0_STATE: usize = UART0 + 0x04;
/// Control: TX and RX enable (and interrupt enables, unused here).
pub const UART0_CTRL: usize = UART0 + 0x08;
/// Baud divider: baud = PCLK / BAUDDIV, at least 16.
pub const UART0_BAUDDIV: usize = UART0 + 0x10;
/// `STATE`: a byte waits in the TX buffer.
pub const STATE_TX_FULL: u32 = 1 << 0;
/// `STATE`: a received byte waits in `DATA`.
pub const STATE_RX_FULL: u32 = 1 << 1;
/// `STATE`: a byte arrived while `DATA` was still full (write 1 to clear).
pub const STATE_RX_OVERRUN: u32 = 1 << 3;
/// `CTRL`: transmitter enable.
pub const CTRL_TX_EN: u32 = 1 << 0;
/// `CTRL`: receiver enable.
pub const CTRL_RX_EN: u32 = 1 << 1;

/// FPGA I/O block base (AN500's "FPGA system control and I/O").
const FPGAIO: usize = 0x4002_8000;
/// LED0: bit `n` drives user LED `n` (two LEDs).
pub const FPGAIO_LED0: usize = FPGAIO;

/// Read the register at `addr`, one of the constants above.
pub fn read(addr: usize) -> u32 {
    // SAFETY: every `addr` passed is one of the UART0/FPGAIO registers above,
    // always mapped on the MPS2 AN500 (and in QEMU's model of it); a read
    // has no side effect beyond the register's own (reading DATA takes the
    // received byte).
    unsafe { core::ptr::read_volatile(addr as *const u32) }
}

/// Write `value` to the register at `addr`, one of the constants above.
pub fn write(addr: usize, value: u32) {
    // SAFETY: as in `read`; which code writes which register is the
    // ownership rule of this module's docs.
    unsafe { core::ptr::write_volatile(addr as *mut u32, value) }
}
