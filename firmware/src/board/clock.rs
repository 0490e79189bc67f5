//! A 64-bit tick counter from SysTick (24-bit, core clock) plus a wrap
//! count, and its conversion to instructions.
//!
//! Under `qemu-system-arm -icount shift=0` every instruction advances QEMU's
//! virtual clock by exactly 1 ns and SysTick counts that clock at the
//! machine model's rate (168 MHz on `netduinoplus2`: 5.95 instructions per
//! tick; 25 MHz on `mps2-an500`: 40), so ticks are a deterministic measure
//! of instructions executed (DWT's cycle counter reads zero in QEMU).
//! [`calibrate`] measures the ratio once at boot with a loop of known
//! length instead of assuming it. On hardware the same code counts core
//! cycles. Shared by every board: SysTick is part of the Cortex-M core.

use core::sync::atomic::{AtomicU32, Ordering};
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::{SCB, SYST};
use cortex_m_rt::exception;
use embedded_hal::delay::DelayNs;

const RELOAD: u32 = 0x00FF_FFFF;
static WRAPS: AtomicU32 = AtomicU32::new(0);
/// Instructions per tick, 16.16 fixed point.
static RATIO_Q16: AtomicU32 = AtomicU32::new(1 << 16);

#[exception]
fn SysTick() {
    WRAPS.fetch_add(1, Ordering::Relaxed);
}

/// Start SysTick from the core clock, wrapping every 2^24 ticks.
pub(super) fn start(mut syst: SYST) {
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(RELOAD);
    syst.clear_current();
    syst.enable_counter();
    // The first tick loads RELOAD into the cleared counter without an
    // interrupt; start counting from there so `now` is monotonic.
    while SYST::get_current() == 0 {}
    WRAPS.store(0, Ordering::Relaxed);
    syst.enable_interrupt();
}

/// Ticks since [`start`].
pub fn now() -> u64 {
    loop {
        let w1 = WRAPS.load(Ordering::Relaxed);
        let cvr = SYST::get_current();
        let pending = SCB::is_pendst_pending();
        let w2 = WRAPS.load(Ordering::Relaxed);
        if w1 == w2 {
            // A wrap whose interrupt has not run yet is not in `WRAPS`. It
            // came before `cvr` was read if the counter has just reloaded
            // (upper half); otherwise `cvr` is from just before it. Without
            // this, `now` could step back 2^24 ticks and a timed call read
            // as 2^64 - x.
            let w = w1 as u64 + (pending && cvr > RELOAD / 2) as u64;
            return (w << 24) | (RELOAD - cvr) as u64;
        }
    }
}

/// Ticks to instructions with the calibrated ratio.
pub fn to_instructions(ticks: u64) -> u64 {
    ((ticks as u128 * RATIO_Q16.load(Ordering::Relaxed) as u128) >> 16) as u64
}

/// Loop iterations of the calibration (2 instructions each).
pub const CALIBRATION_LOOPS: u32 = 1_000_000;

/// The boot calibration of the clock: a loop of known length, timed.
#[derive(Clone, Copy, Debug)]
pub struct Calibration {
    /// Instructions the loop executed.
    pub instructions: u64,
    /// Ticks it took.
    pub ticks: u64,
}

/// Time `subs; bne` run [`CALIBRATION_LOOPS`] times (2 instructions per
/// iteration, plus 1 for the `mov`) and set the instructions-per-tick ratio.
pub(super) fn calibrate() -> Calibration {
    let t0 = now();
    // SAFETY: a register-only countdown loop; it touches no memory.
    unsafe {
        core::arch::asm!(
            "mov {n}, {loops}",
            "2:",
            "subs {n}, {n}, #1",
            "bne 2b",
            loops = in(reg) CALIBRATION_LOOPS,
            n = out(reg) _,
            options(nomem, nostack),
        );
    }
    let ticks = now().wrapping_sub(t0).max(1);
    let instructions = 2 * CALIBRATION_LOOPS as u64 + 1;
    RATIO_Q16.store(
        ((instructions << 16) / ticks).min(u32::MAX as u64) as u32,
        Ordering::Relaxed,
    );
    Calibration {
        instructions,
        ticks,
    }
}

/// A busy-wait delay on the tick counter; [`super::init`] makes it once the
/// clock runs.
pub struct TickDelay {
    ticks_per_us: u64,
}

impl TickDelay {
    /// A delay for a clock of `ticks_per_us` ticks per microsecond.
    pub(super) fn new(ticks_per_us: u64) -> Self {
        Self { ticks_per_us }
    }
}

impl DelayNs for TickDelay {
    fn delay_ns(&mut self, ns: u32) {
        let t0 = now();
        let wait = (ns as u64 * self.ticks_per_us).div_ceil(1000);
        while now().wrapping_sub(t0) < wait {}
    }
}
