//! Board support, one folder per board behind one small interface, as
//! embassy separates boards from the application: the application
//! (`src/main.rs`) sees only [`Board`] and [`Parts`], never a register.
//!
//! - Per board (`f405/`, `m7/`): the serial link (embedded-io `Read +
//!   Write`), the status pin (embedded-hal `OutputPin`), its registers, its
//!   linker script (`memory.x`, chosen by `build.rs`) and its clock rate.
//! - Shared by every Cortex-M board: the SysTick tick counter and its
//!   instruction calibration ([`clock`]) and stack painting ([`stack`]).
//!
//! The board feature (`board-f405`, `board-m7`) picks [`Selected`].

pub mod clock;
pub mod stack;

#[cfg(feature = "board-f405")]
mod f405;
#[cfg(all(feature = "board-m7", not(feature = "board-f405")))]
mod m7;

pub use clock::{Calibration, TickDelay};
use embedded_hal::digital::OutputPin;
use embedded_io::{Read, Write};

/// The board this binary is built for.
#[cfg(feature = "board-f405")]
pub type Selected = f405::F405;
/// The board this binary is built for.
#[cfg(all(feature = "board-m7", not(feature = "board-f405")))]
pub type Selected = m7::M7;

/// One board: what it is called, how fast its SysTick counts, and how its
/// serial link and status pin come up.
pub trait Board {
    /// The board's name, as `objsearch eval --board` spells it.
    const NAME: &'static str;
    /// SysTick ticks per microsecond (the core clock), for the delay. Under
    /// QEMU this is the machine model's fixed clock; the instruction
    /// calibration does not depend on it.
    const TICKS_PER_US: u64;
    /// The host link.
    type Link: Read + Write;
    /// The status pin, high while a reply is being sent.
    type Status: OutputPin;
    /// Turn on the peripherals' clocks and start the link and the pin. Only
    /// [`init`] calls it, once (it takes the core peripherals by value).
    fn io() -> (Self::Link, Self::Status);
}

/// A board, brought up; the fields in the order the serve loop takes them.
pub struct Parts<L, P> {
    /// The host link.
    pub link: L,
    /// The status pin.
    pub status: P,
    /// A delay on the running clock.
    pub delay: TickDelay,
    /// The clock's boot calibration.
    pub calibration: Calibration,
}

/// Bring board `B` up: paint the stack, start and calibrate the SysTick
/// clock, then the board's link and status pin. Taking the core peripherals
/// by value makes this run once.
pub fn init<B: Board>(cp: cortex_m::Peripherals) -> Parts<B::Link, B::Status> {
    stack::paint();
    clock::start(cp.SYST);
    let calibration = clock::calibrate();
    let (link, status) = B::io();
    Parts {
        link,
        status,
        delay: TickDelay::new(B::TICKS_PER_US),
        calibration,
    }
}
