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
//! Each value is stored as `round(x · 255)`, the form the network consumes
//! (see [`crate::nn`]). [`TensorRows`] produces the tensor a row at a time
//! (what BBDPS hands its network, so the MCU never stores it whole);
//! a host that wants it whole reads every row (`nn::read_planes`).

use crate::belief::{BeliefRef, Dirichlet};
use crate::map::cluster::ClustersRef;
use crate::map::grid::{CellId, GridRef};
use crate::map::planner::{FieldRef, UNREACHED};
use crate::nn::InputRows;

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

/// Why a tensor could not be made.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum TensorError {
    /// The network asks for a channel count other than 4 or 5.
    BadChannels,
}

impl core::fmt::Display for TensorError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            TensorError::BadChannels => "the network asks for a channel count other than 4 or 5",
        })
    }
}

impl core::error::Error for TensorError {}

/// `T_t` as rows: the byte values of the planes above, produced a row at
/// a time for the int8 engine ([`crate::nn::InputRows`]), so that BBDPS
/// on the MCU never holds the `C × N`-byte tensor. The geodesic plane's
/// normaliser (the largest reachable distance) is found once, at
/// construction.
#[derive(Clone, Copy, Debug)]
pub struct TensorRows<'a, const K: usize> {
    grid: GridRef<'a>,
    belief: BeliefRef<'a, K>,
    robot_field: FieldRef<'a>,
    target: usize,
    robot_cell: CellId,
    channels: usize,
    max_distance: u32,
}

impl<'a, const K: usize> TensorRows<'a, K> {
    /// The tensor of `channels` planes (4, or 5 with the geodesic distance
    /// from `robot_field`, the field from the robot's cell).
    pub fn new(
        grid: GridRef<'a>,
        belief: BeliefRef<'a, K>,
        robot_field: FieldRef<'a>,
        target: usize,
        robot_cell: CellId,
        channels: usize,
    ) -> Result<Self, TensorError> {
        if !(channels == 4 || channels == 5) {
            return Err(TensorError::BadChannels);
        }
        let mut max_distance = 0u32;
        if channels == 5 {
            for i in 0..grid.len() {
                let d = robot_field.distance(i);
                if d != UNREACHED && d > max_distance {
                    max_distance = d;
                }
            }
        }
        Ok(Self {
            grid,
            belief,
            robot_field,
            target,
            robot_cell,
            channels,
            max_distance,
        })
    }
    /// Input channels.
    pub fn channels(&self) -> usize {
        self.channels
    }
    /// Grid width.
    pub fn width(&self) -> usize {
        self.grid.width() as usize
    }
    /// Grid height.
    pub fn height(&self) -> usize {
        self.grid.height() as usize
    }
    /// The `channels` values of cell `i`, as bytes.
    #[inline]
    pub fn cell(&self, i: usize) -> [u8; 5] {
        let ph = match self.belief.at(i) {
            Some(b) => self.belief_bytes(b),
            None => [0, 0],
        };
        self.cell_with(i, ph)
    }

    /// The `π̂^(κ)` and `H` bytes of a cell with belief `b`.
    #[inline]
    fn belief_bytes(&self, b: &Dirichlet<K>) -> [u8; 2] {
        [to_u8(b.posterior(self.target)), to_u8(b.entropy())]
    }

    /// Cell `i`'s values, given its `π̂^(κ)` and `H` bytes.
    #[inline]
    fn cell_with(&self, i: usize, [p, h]: [u8; 2]) -> [u8; 5] {
        let mut v = [
            p,
            h,
            if self.grid.is_free(i) { 0 } else { 255 },
            if i == self.robot_cell.index() { 255 } else { 0 },
            0,
        ];
        if self.channels == 5 {
            let d = self.robot_field.distance(i);
            let max = self.max_distance;
            v[4] = if d == UNREACHED || max == 0 {
                255
            } else {
                // Integer rounding: identical on every platform.
                ((d as u64 * 255 + max as u64 / 2) / max as u64) as u8
            };
        }
        v
    }
}

impl<const K: usize> InputRows for TensorRows<'_, K> {
    /// The belief bytes (a posterior mean and seven logarithms) are the
    /// costly part of a cell; the cells a row reads often carry identical
    /// `β` (the untouched prior), so the last distinct `β` and its bytes are
    /// kept and reused for a bit-identical `β` (the bytes are a function of
    /// `β` and the target alone).
    fn row(&self, y: usize, out: &mut [i8]) {
        let w = self.grid.width() as usize;
        let ch = self.channels;
        let mut last: Option<(&Dirichlet<K>, [u8; 2])> = None;
        for (x, px) in out.chunks_exact_mut(ch).enumerate().take(w) {
            let i = y * w + x;
            let ph = match self.belief.at(i) {
                None => [0, 0],
                Some(b) => match last {
                    Some((l, ph)) if same_bits(l, b) => ph,
                    _ => {
                        let ph = self.belief_bytes(b);
                        last = Some((b, ph));
                        ph
                    }
                },
            };
            let v = self.cell_with(i, ph);
            for (b, &val) in px.iter_mut().zip(v.iter()) {
                *b = val as i8;
            }
        }
    }
}

/// Whether two beliefs have the same bits (so every function of them agrees).
#[inline]
fn same_bits<const K: usize>(a: &Dirichlet<K>, b: &Dirichlet<K>) -> bool {
    a.background.to_bits() == b.background.to_bits()
        && a.classes
            .iter()
            .zip(&b.classes)
            .all(|(x, y)| x.to_bits() == y.to_bits())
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
