//! Small platform-independent helpers below every layer: the seeded RNG and
//! CRC-32.

pub mod crc;
pub mod rng;
