//! The BBDPS input tensor `T_t = [π̂^(κ), H, M, δ(X_t, Y_t)]` (Sec. III-C a)
//! and the admissible mask `M_ℓ` over free cells (eq. (q_mask)).
//!
//! Layout: channel-major, `C = 4` planes of `height × width` in the grid's
//! row-major cell order:
//! - plane 0, `π̂^(κ)`: target-class posterior mean at candidate cells, 0 elsewhere;
//! - plane 1, `H`: normalised entropy at candidate cells, 0 elsewhere;
//! - plane 2, `M`: 1 for occupied or unknown cells, 0 for free cells;
//! - plane 3, `δ`: 1 at the robot's cell, 0 elsewhere;
//! - plane 4 (the [`crate::nn::Variant::Geodesic`] variant only): geodesic
//!   distance from the robot divided by its maximum over reachable cells, 1 for
//!   unreachable cells.
//!
//! [`write_tensor_u8`] stores each value as `round(x · 255)`, the form the
//! network consumes (see [`crate::nn`]).

use crate::belief::BeliefRef;
use crate::map::cluster::ClustersRef;
use crate::map::grid::{CellId, GridRef};
use crate::map::planner::{FieldRef, UNREACHED};

/// Channels of the paper's tensor.
pub const CHANNELS: usize = 4;

/// `round(x · 255)` for `x` clamped to `[0, 1]` (NaN reads as 0).
#[inline]
pub fn to_u8(x: f32) -> u8 {
    let v = x.clamp(0.0, 1.0) * 255.0 + 0.5;
    if v >= 1.0 {
        v as u8
    } else {
        0
    }
}

/// Why a tensor could not be written.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum TensorError {
    /// The output buffer is shorter than `CHANNELS × cells`.
    BufferTooSmall,
}

impl core::fmt::Display for TensorError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            TensorError::BufferTooSmall => "the tensor buffer is shorter than channels x cells, or the channel count is not 4 or 5",
        })
    }
}

impl core::error::Error for TensorError {}

/// Write `T_t` as bytes into `out`: `channels` planes (4, or 5 with the
/// geodesic-distance plane from `robot_field`, the distance field from the
/// robot's cell) of `grid.len()` bytes each.
pub fn write_tensor_u8<const K: usize>(
    grid: GridRef<'_>,
    belief: BeliefRef<'_, K>,
    robot_field: FieldRef<'_>,
    target: usize,
    robot_cell: CellId,
    channels: usize,
    out: &mut [u8],
) -> Result<(), TensorError> {
    let n = grid.len();
    if !(channels == 4 || channels == 5) || out.len() < channels * n {
        return Err(TensorError::BufferTooSmall);
    }
    for i in 0..n {
        let (p, h) = match belief.at(i) {
            Some(b) => (b.posterior(target), b.entropy()),
            None => (0.0, 0.0),
        };
        out[i] = to_u8(p);
        out[n + i] = to_u8(h);
        out[2 * n + i] = if grid.is_free(i) { 0 } else { 255 };
        out[3 * n + i] = if i == robot_cell.index() { 255 } else { 0 };
    }
    if channels == 5 {
        let mut max = 0u32;
        for i in 0..n {
            let d = robot_field.distance(i);
            if d != UNREACHED && d > max {
                max = d;
            }
        }
        for i in 0..n {
            let d = robot_field.distance(i);
            out[4 * n + i] = if d == UNREACHED || max == 0 {
                255
            } else {
                // Integer rounding: identical on every platform.
                ((d as u64 * 255 + max as u64 / 2) / max as u64) as u8
            };
        }
    }
    Ok(())
}

/// Write the admissible mask over the grid's cells: `true` at the centroid
/// cell of every admissible cluster. Returns the number of admissible cells.
pub fn admissible_mask(clusters: ClustersRef<'_>, out: &mut [bool]) -> usize {
    out.iter_mut().for_each(|o| *o = false);
    let mut n = 0;
    for m in clusters.admissible() {
        if let Some(o) = clusters.centroid(m).and_then(|c| out.get_mut(c)) {
            if !*o {
                n += 1;
            }
            *o = true;
        }
    }
    n
}
