//! Small platform-independent helpers below every layer: the seeded RNG,
//! the registry of its streams, and CRC-32.

pub mod crc;
pub mod rng;
pub mod streams;
