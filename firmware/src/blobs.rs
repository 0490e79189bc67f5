//! The int8 BBDPS weights embedded in flash (`weights/*.bin`, written by
//! `objsearch export`). They are validated at boot
//! ([`crate::app::App::load_weights`]); the host names the one it wants by
//! its CRC-32 trailer in `Config`.

/// `weights/apartment.bin` (paper4, trained on the apartment).
pub static APARTMENT: [u8; include_bytes!("../../weights/apartment.bin").len()] =
    *include_bytes!("../../weights/apartment.bin");
/// `weights/office.bin`.
pub static OFFICE: [u8; include_bytes!("../../weights/office.bin").len()] =
    *include_bytes!("../../weights/office.bin");
/// `weights/apartment-geodesic5.bin`.
pub static APARTMENT_GEODESIC5: [u8; include_bytes!("../../weights/apartment-geodesic5.bin")
    .len()] = *include_bytes!("../../weights/apartment-geodesic5.bin");
/// `weights/office-geodesic5.bin`.
pub static OFFICE_GEODESIC5: [u8; include_bytes!("../../weights/office-geodesic5.bin").len()] =
    *include_bytes!("../../weights/office-geodesic5.bin");

/// The embedded files, in this order.
pub static WEIGHTS: [&[u8]; 4] = [&APARTMENT, &OFFICE, &APARTMENT_GEODESIC5, &OFFICE_GEODESIC5];

/// Their names, for the boot log.
pub const NAMES: [&str; 4] = [
    "apartment",
    "office",
    "apartment-geodesic5",
    "office-geodesic5",
];
