//! Byte faults on a simulated link ([`Faults`]): seeded drops and bit
//! flips, the largest rate a run can finish at ([`MAX_FAULT_RATE`]), and
//! the attempts per request that rate needs.

use crate::brain::DEFAULT_ATTEMPTS;
use objsearch_core::util::rng::Rng;

/// Byte faults on a simulated link: each byte, in each direction, is
/// dropped with probability `drop` and has one random bit flipped with
/// probability `flip`. Seeded, so a run is reproducible.
#[derive(Clone, Copy, Debug)]
pub struct Faults {
    /// Flip probability per byte.
    pub flip: f32,
    /// Drop probability per byte.
    pub drop: f32,
    /// Seed of the fault stream.
    pub seed: u64,
}

/// The largest per-byte fault rate [`Faults::symmetric`] accepts. Every
/// request is one frame there and one back, at most [`ROUND_TRIP_BYTES`]
/// in all (a 64-byte map or detection chunk with its header, CRC and COBS
/// overhead, and the reply), and it gets through only if no byte of either
/// is hit: at rate `p` (flip and drop each) with probability
/// `(1 - p)^(2 · 128)`. That is 1/175 at 0.02 and 1/500 000 at 0.05, so
/// above 0.02 the retries a run needs grow without useful bound.
pub const MAX_FAULT_RATE: f32 = 0.02;

/// An upper bound on the bytes of one request and its reply (see
/// [`MAX_FAULT_RATE`]).
pub const ROUND_TRIP_BYTES: i32 = 128;

/// A fault rate [`Faults::symmetric`] refuses.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error(
    "link fault rate {0} is outside [0, {MAX_FAULT_RATE}]: above {MAX_FAULT_RATE} a \
     {ROUND_TRIP_BYTES}-byte request and reply almost never cross the link intact, \
     so the run could not finish"
)]
pub struct FaultRateError(pub f32);

impl Faults {
    /// Flips and drops each at `rate`, which must be in
    /// `[0, MAX_FAULT_RATE]`.
    pub fn symmetric(rate: f32, seed: u64) -> Result<Self, FaultRateError> {
        if !(0.0..=MAX_FAULT_RATE).contains(&rate) {
            return Err(FaultRateError(rate));
        }
        Ok(Self {
            flip: rate,
            drop: rate,
            seed,
        })
    }

    /// Attempts per request so that one fails with probability below
    /// 1e-12 (at least [`DEFAULT_ATTEMPTS`]): with `s` the chance a round
    /// trip of [`ROUND_TRIP_BYTES`] is clean, `ln(1e-12) / ln(1 - s)`. About
    /// 4 900 at [`MAX_FAULT_RATE`]; an in-process attempt costs microseconds.
    pub fn attempts(&self) -> u32 {
        let clean = ((1.0 - self.drop as f64) * (1.0 - self.flip as f64)).powi(ROUND_TRIP_BYTES);
        let n = (1e-12f64).ln() / (1.0 - clean).ln();
        if n.is_finite() {
            (n.ceil() as u32).max(DEFAULT_ATTEMPTS)
        } else {
            // `clean` is 0 (rate 1) or 1 (no faults).
            if clean > 0.5 {
                DEFAULT_ATTEMPTS
            } else {
                u32::MAX
            }
        }
    }
}

/// Copy `bytes` into `out` through the faults (drawn from `rng`), counting
/// the bytes dropped or flipped in `count`.
pub(super) fn corrupt(
    bytes: &[u8],
    faults: &Faults,
    rng: &mut Rng,
    out: &mut Vec<u8>,
    count: &mut u64,
) {
    for &b in bytes {
        if rng.unit() < faults.drop {
            *count += 1;
            continue;
        }
        if rng.unit() < faults.flip {
            *count += 1;
            out.push(b ^ (1 << rng.below(8)));
        } else {
            out.push(b);
        }
    }
}
