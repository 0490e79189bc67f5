//! The int8 BBDPS weights embedded in flash (`weights/*.bin`, written by
//! `objsearch export`). They are validated at boot ([`crate::app::App::new`]);
//! the host names the one it wants by its CRC-32 trailer in `Config`.

/// The embedded files, in this order.
pub static WEIGHTS: [&[u8]; 4] = [
    include_bytes!("../../weights/apartment.bin"),
    include_bytes!("../../weights/office.bin"),
    include_bytes!("../../weights/apartment-geodesic5.bin"),
    include_bytes!("../../weights/office-geodesic5.bin"),
];

/// Their names, for the boot log.
pub const NAMES: [&str; 4] = [
    "apartment",
    "office",
    "apartment-geodesic5",
    "office-geodesic5",
];
