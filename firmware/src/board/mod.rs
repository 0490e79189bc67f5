//! Board support, one folder per board behind one small interface, as
//! embassy separates boards from the application: the application
//! (`src/main.rs`) sees only [`Board`] and [`Parts`], never a register.
//!
//! - Per board, in its folder `firmware/boards/<board>/` (outside `src/`,
//!   with the board's facts; `docs/design/boards.md`): `mod.rs` and its
//!   modules, the serial link (embedded-io `Read + Write`), the status pin
//!   (embedded-hal `OutputPin`), its registers and its clock rate, as a
//!   type named after the folder in upper case (`F405`) implementing
//!   [`Board`]; and its linker script (`memory.x`, chosen by `build/main.rs`).
//! - Shared by every Cortex-M board, here: the SysTick tick counter and its
//!   instruction calibration ([`clock`]) and stack painting ([`stack`]).
//!
//! The board feature (`board-<board>`) picks [`Selected`]: `build/main.rs`
//! writes the module of its folder's `mod.rs` and the alias.

pub mod clock;
pub mod stack;

// `#[path = ".../firmware/boards/<board>/mod.rs"] mod <board>;` and
// `pub type Selected = <board>::<BOARD>;` for the build's board feature.
include!(concat!(env!("OUT_DIR"), "/board_support.rs"));

pub use clock::{Calibration, TickDelay};
use embedded_hal::digital::OutputPin;
use embedded_io::{Read, Write};

/// One board: how fast its SysTick counts, and how its serial link and
/// status pin come up. Its name is its folder's
/// (`objsearch_firmware::boards::selected::SPEC`).
pub trait Board {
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
