//! The Dirichlet belief map `B = {β_ij}` (Sec. III-B).
//!
//! Each candidate cell holds `β ∈ R^{K+1}_{>0}` over `K` tracked classes and
//! background, with the uniform prior `β = 1`. Storage is dense over candidate
//! cells only: `slot_of[cell]` gives a cell's slot (or [`NO_SLOT`]) and
//! `cell_of[slot]` the reverse, so memory is
//! `2 N + C (4 (K + 1) + 2)` bytes for `N` grid cells and `C` candidates
//! (see `memory-budget.md`).
//!
//! **Storage type: `f32`.** Kaplan's update multiplies `β` by factors close to
//! 1; a 16-bit format (f16, or u16 fixed point) has a relative step of about
//! 1e-3, which rounds the typical far-range background factor of
//! `1 + 0.26/Σβ` back to 1 once `Σβ` passes ~250 and freezes the belief. On a
//! Cortex-M4F `f32` is also the only hardware float. So `β` is `f32`, exact to
//! the equation up to `f32` rounding.

use crate::evidence::Evidence;
use crate::fusion::{kaplan_update, FusionError};
use crate::grid::Grid;

/// Slot value for a cell without a belief.
pub const NO_SLOT: u16 = u16::MAX;

/// Dirichlet parameters of one cell: `β_1 … β_K` and `β_bg`.
#[derive(Clone, Copy, PartialEq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Dirichlet<const K: usize> {
    /// `β_1 … β_K`.
    pub classes: [f32; K],
    /// `β_bg`.
    pub background: f32,
}

impl<const K: usize> Dirichlet<K> {
    /// The uniform prior `β = 1`.
    pub const fn uniform() -> Self {
        Self {
            classes: [1.0; K],
            background: 1.0,
        }
    }

    /// `Σ_m β_m`.
    pub fn sum(&self) -> f32 {
        let mut s = self.background;
        for &b in &self.classes {
            s += b;
        }
        s
    }

    /// Whether every entry is finite and > 0.
    pub fn is_valid(&self) -> bool {
        self.background.is_finite()
            && self.background > 0.0
            && self.classes.iter().all(|b| b.is_finite() && *b > 0.0)
    }

    /// Posterior mean `π̂_k = β_k / Σ_m β_m`: `(classes, background)`.
    pub fn mean(&self) -> ([f32; K], f32) {
        let s = self.sum();
        let mut out = self.classes;
        for o in out.iter_mut() {
            *o /= s;
        }
        (out, self.background / s)
    }

    /// `π̂_k` of one tracked class.
    pub fn posterior(&self, k: usize) -> f32 {
        match self.classes.get(k) {
            Some(b) => b / self.sum(),
            None => 0.0,
        }
    }

    /// Normalised categorical entropy of `π̂`, `H = -Σ π̂ log π̂ / log(K+1)`,
    /// in `[0, 1]`.
    pub fn entropy(&self) -> f32 {
        let (c, bg) = self.mean();
        let mut h = 0.0f32;
        for p in c.iter().copied().chain(core::iter::once(bg)) {
            if p > 0.0 {
                h -= p * libm::logf(p);
            }
        }
        let norm = libm::logf(K as f32 + 1.0);
        if norm > 0.0 {
            (h / norm).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }
}

/// Why a belief could not be built.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum BeliefError {
    /// The grid has more candidate cells than the compiled capacity `C`.
    TooManyCandidates {
        /// Candidates in the grid.
        needed: u32,
        /// Compiled capacity.
        capacity: u32,
    },
    /// The grid has more cells than the belief's index `N`.
    GridTooLarge,
    /// An observation was refused by the fusion rule.
    Fusion(FusionError),
}

/// Beliefs over `K` classes for up to `C` candidate cells of an `N`-cell grid.
#[derive(Clone, Debug)]
pub struct Belief<const K: usize, const N: usize, const C: usize> {
    slot_of: [u16; N],
    cell_of: [u16; C],
    beta: [Dirichlet<K>; C],
    len: u16,
}

impl<const K: usize, const N: usize, const C: usize> Default for Belief<K, N, C> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const K: usize, const N: usize, const C: usize> Belief<K, N, C> {
    /// An empty belief (no candidate cells). Call [`Belief::reset`].
    pub const fn new() -> Self {
        Self {
            slot_of: [NO_SLOT; N],
            cell_of: [0; C],
            beta: [Dirichlet::uniform(); C],
            len: 0,
        }
    }

    /// Index the grid's candidate cells and set every belief to the prior.
    /// On error the belief is left empty.
    pub fn reset<const W: usize>(&mut self, grid: &Grid<N, W>) -> Result<(), BeliefError> {
        self.len = 0;
        self.slot_of = [NO_SLOT; N];
        if grid.len() > N {
            return Err(BeliefError::GridTooLarge);
        }
        let needed = grid.candidates().count();
        if needed > C || C > NO_SLOT as usize {
            return Err(BeliefError::TooManyCandidates {
                needed: needed as u32,
                capacity: C as u32,
            });
        }
        for (slot, cell) in grid.candidates().iter().enumerate() {
            self.slot_of[cell] = slot as u16;
            self.cell_of[slot] = cell as u16;
            self.beta[slot] = Dirichlet::uniform();
        }
        self.len = needed as u16;
        Ok(())
    }

    /// Number of candidate cells with a belief.
    pub fn len(&self) -> usize {
        self.len as usize
    }

    /// Whether no cell has a belief.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The slot of a grid cell, if it is a candidate.
    #[inline]
    pub fn slot(&self, cell: usize) -> Option<usize> {
        match self.slot_of.get(cell) {
            Some(&s) if s != NO_SLOT => Some(s as usize),
            _ => None,
        }
    }

    /// The grid cell of a slot.
    pub fn cell(&self, slot: usize) -> Option<usize> {
        if slot < self.len() {
            Some(self.cell_of[slot] as usize)
        } else {
            None
        }
    }

    /// `β` at a grid cell, if it is a candidate.
    pub fn at(&self, cell: usize) -> Option<&Dirichlet<K>> {
        self.slot(cell).map(|s| &self.beta[s])
    }

    /// Every `(cell, β)` in slot order.
    pub fn iter(&self) -> impl Iterator<Item = (usize, &Dirichlet<K>)> + '_ {
        self.cell_of[..self.len()]
            .iter()
            .zip(&self.beta[..self.len()])
            .map(|(&c, b)| (c as usize, b))
    }

    /// Fuse an observation into a cell with eq. (kaplan_update). Returns
    /// `Ok(false)` if the cell carries no belief.
    pub fn fuse(&mut self, cell: usize, o: &Evidence<K>) -> Result<bool, BeliefError> {
        match self.slot(cell) {
            Some(s) => kaplan_update(&mut self.beta[s], o)
                .map(|_| true)
                .map_err(BeliefError::Fusion),
            None => Ok(false),
        }
    }

    /// Posterior `π̂_k` of tracked class `k` at a cell; 0 for non-candidates.
    pub fn posterior(&self, cell: usize, k: usize) -> f32 {
        self.at(cell).map_or(0.0, |b| b.posterior(k))
    }

    /// Normalised entropy at a cell; 0 for non-candidates (nothing unknown
    /// about a cell that cannot hold an object).
    pub fn entropy(&self, cell: usize) -> f32 {
        self.at(cell).map_or(0.0, |b| b.entropy())
    }

    /// The target-class posterior map `π̂^(κ)` over the grid, row-major, 0 for
    /// non-candidates. Writes `min(out.len(), grid cells)` entries.
    pub fn posterior_map(&self, k: usize, out: &mut [f32]) {
        out.iter_mut().for_each(|o| *o = 0.0);
        for (c, b) in self.iter() {
            if let Some(o) = out.get_mut(c) {
                *o = b.posterior(k);
            }
        }
    }

    /// The entropy map `H` over the grid, 0 for non-candidates.
    pub fn entropy_map(&self, out: &mut [f32]) {
        out.iter_mut().for_each(|o| *o = 0.0);
        for (c, b) in self.iter() {
            if let Some(o) = out.get_mut(c) {
                *o = b.entropy();
            }
        }
    }

    /// The maximum posterior of class `k` over a set of cells, and the cell
    /// where it is reached (first in iteration order on ties).
    pub fn max_posterior(
        &self,
        k: usize,
        cells: impl IntoIterator<Item = usize>,
    ) -> Option<(usize, f32)> {
        let mut best: Option<(usize, f32)> = None;
        for c in cells {
            if let Some(b) = self.at(c) {
                let p = b.posterior(k);
                if best.is_none_or(|(_, bp)| p > bp) {
                    best = Some((c, p));
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::CellState;

    fn grid() -> Grid<36, 2> {
        let mut g = Grid::new(6, 6, 0.3, (0.0, 0.0)).unwrap();
        for i in 0..6 {
            g.set(i, 0, CellState::Occupied).unwrap();
            g.set(i, 5, CellState::Occupied).unwrap();
            g.set(0, i, CellState::Occupied).unwrap();
            g.set(5, i, CellState::Occupied).unwrap();
        }
        g.derive(None).unwrap();
        g
    }

    #[test]
    fn indexes_candidates_densely() {
        let g = grid();
        let mut b = Belief::<3, 36, 32>::new();
        b.reset(&g).unwrap();
        assert_eq!(b.len(), 20); // ring minus 4 corners... all 8-adjacent: 6*6-16
        assert!(b.slot(g.index(2, 2).unwrap()).is_none());
        let c = g.index(0, 0).unwrap();
        assert_eq!(b.cell(b.slot(c).unwrap()), Some(c));
        let mut small = Belief::<3, 36, 8>::new();
        assert_eq!(
            small.reset(&g),
            Err(BeliefError::TooManyCandidates {
                needed: 20,
                capacity: 8
            })
        );
    }

    #[test]
    fn prior_posterior_and_entropy() {
        let d = Dirichlet::<3>::uniform();
        assert_eq!(d.posterior(0), 0.25);
        assert!((d.entropy() - 1.0).abs() < 1e-6);
        let peaked = Dirichlet::<3> {
            classes: [1e6, 1e-3, 1e-3],
            background: 1e-3,
        };
        assert!(peaked.entropy() < 0.01);
    }

    #[test]
    fn maps_and_max() {
        let g = grid();
        let mut b = Belief::<2, 36, 32>::new();
        b.reset(&g).unwrap();
        let c = g.index(0, 3).unwrap();
        for _ in 0..5 {
            b.fuse(c, &Evidence::from_detection(&[0.9, 0.1], 0.0))
                .unwrap();
        }
        let mut map = [0.0f32; 36];
        b.posterior_map(0, &mut map);
        assert!(map[c] > 0.5);
        assert_eq!(map[g.index(2, 2).unwrap()], 0.0);
        let (best, p) = b.max_posterior(0, 0..36).unwrap();
        assert_eq!(best, c);
        assert_eq!(p, map[c]);
        assert_eq!(
            b.fuse(g.index(2, 2).unwrap(), &Evidence::uniform()),
            Ok(false)
        );
    }

    proptest::proptest! {
        #[test]
        fn entropy_in_unit_interval(c in proptest::array::uniform5(proptest::num::f32::POSITIVE), bg in proptest::num::f32::POSITIVE) {
            let d = Dirichlet::<5> { classes: c, background: bg };
            if d.is_valid() && d.sum().is_finite() {
                let h = d.entropy();
                proptest::prop_assert!((0.0..=1.0).contains(&h));
            }
        }
    }
}
