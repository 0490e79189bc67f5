//! The BBDPS input tensor `T_t = [π̂^(κ), H, M, δ(X_t, Y_t)]` (Sec. III-C a)
//! and the admissible mask `M_ℓ` over free cells (eq. (q_mask)).
//!
//! Layout: channel-major, `C = 4` planes of `height × width` in the grid's
//! row-major cell order:
//! - plane 0, `π̂^(κ)`: target-class posterior mean at candidate cells, 0 elsewhere;
//! - plane 1, `H`: normalised entropy at candidate cells, 0 elsewhere;
//! - plane 2, `M`: 1 for occupied or unknown cells, 0 for free cells;
//! - plane 3, `δ`: 1 at the robot's cell, 0 elsewhere.

use crate::belief::Belief;
use crate::cluster::Clusters;
use crate::grid::Grid;

/// Channels of the paper's tensor.
pub const CHANNELS: usize = 4;

/// Why a tensor could not be written.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum TensorError {
    /// The output buffer is shorter than `CHANNELS × cells`.
    BufferTooSmall,
}

/// Write `T_t` into `out[..4 × grid.len()]`.
pub fn write_tensor<const K: usize, const N: usize, const W: usize, const C: usize>(
    grid: &Grid<N, W>,
    belief: &Belief<K, N, C>,
    target: usize,
    robot_cell: usize,
    out: &mut [f32],
) -> Result<(), TensorError> {
    let n = grid.len();
    if out.len() < CHANNELS * n {
        return Err(TensorError::BufferTooSmall);
    }
    let (post, rest) = out.split_at_mut(n);
    let (ent, rest) = rest.split_at_mut(n);
    let (occ, rest) = rest.split_at_mut(n);
    let robot = &mut rest[..n];
    belief.posterior_map(target, post);
    belief.entropy_map(ent);
    for (i, o) in occ.iter_mut().enumerate() {
        *o = if grid.is_free(i) { 0.0 } else { 1.0 };
    }
    for (i, o) in robot.iter_mut().enumerate() {
        *o = if i == robot_cell { 1.0 } else { 0.0 };
    }
    Ok(())
}

/// Write the admissible mask over the grid's cells: `true` at the centroid
/// cell of every admissible cluster. Returns the number of admissible cells.
pub fn admissible_mask<const N: usize, const M: usize>(
    clusters: &Clusters<N, M>,
    out: &mut [bool],
) -> usize {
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
