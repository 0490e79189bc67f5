//! The Dirichlet belief map `B = {β_ij}` (Sec. III-B).
//!
//! Each candidate cell holds `β ∈ R^{K+1}_{>0}` over `K` tracked classes and
//! background, with the uniform prior `β = 1`. Storage is dense over candidate
//! cells only, in cell order: slot `s` is the `s`-th candidate cell. A cell's
//! slot is its rank among the candidates, found in O(1) from a bit per cell
//! and a `u16` count per 32-cell word ([`SlotIndex`]); `cell_of[slot]` is
//! the reverse. Memory is `6 W + C (4 (K + 1) + 2)` bytes for `W = ⌈N/32⌉`
//! bit-set words and `C` candidates, i.e. 0.19 bytes per grid cell (a `u16`
//! slot per cell, the earlier index, was 2; see `memory-budget.md`).
//!
//! **Storage type: `f32`.** Kaplan's update multiplies `β` by factors close to
//! 1; a 16-bit format (f16, or u16 fixed point) has a relative step of about
//! 1e-3, which rounds the typical far-range background factor of
//! `1 + 0.26/Σβ` back to 1 once `Σβ` passes ~250 and freezes the belief. On a
//! Cortex-M4F `f32` is also the only hardware float. So `β` is `f32`, exact to
//! the equation up to `f32` rounding.

use crate::belief::dirichlet::Dirichlet;
use crate::belief::evidence::Evidence;
use crate::belief::fusion::{kaplan_update, FusionError};
use crate::map::bitset::BitSet;
use crate::map::grid::GridRef;

/// Most candidate cells any belief indexes (slots and cells are `u16`).
pub const MAX_SLOTS: usize = u16::MAX as usize;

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
    /// The grid has more cells than the belief's index (`32 W` cells).
    GridTooLarge,
    /// An observation was refused by the fusion rule.
    Fusion(FusionError),
}

impl core::fmt::Display for BeliefError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            BeliefError::TooManyCandidates { needed, capacity } => write!(
                f,
                "the map has {needed} candidate cells; the compiled capacity is {capacity}"
            ),
            BeliefError::GridTooLarge => {
                f.write_str("the grid is larger than the belief's capacity")
            }
            BeliefError::Fusion(e) => write!(f, "fusion: {e}"),
        }
    }
}

impl core::error::Error for BeliefError {}

/// Beliefs over `K` classes for up to `C` candidate cells of a grid of up
/// to `32 W` cells (`W` bit-set words, as the [`crate::map::grid::Grid`]'s).
#[derive(Clone, Debug)]
pub struct Belief<const K: usize, const W: usize, const C: usize> {
    /// The candidate cells.
    member: BitSet<W>,
    /// `rank[w]`: candidates in words `0..w`.
    rank: [u16; W],
    cell_of: [u16; C],
    beta: [Dirichlet<K>; C],
    len: u16,
}

impl<const K: usize, const W: usize, const C: usize> Default for Belief<K, W, C> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const K: usize, const W: usize, const C: usize> Belief<K, W, C> {
    /// An empty belief (no candidate cells). Call [`Belief::reset`].
    pub const fn new() -> Self {
        Self {
            member: BitSet::new(),
            rank: [0; W],
            cell_of: [0; C],
            beta: [Dirichlet::uniform(); C],
            len: 0,
        }
    }

    /// Index the grid's candidate cells and set every belief to the prior.
    /// On error the belief is left empty.
    pub fn reset(&mut self, grid: GridRef<'_>) -> Result<(), BeliefError> {
        self.len = 0;
        self.member.clear();
        self.rank = [0; W];
        if grid.len() > 32 * W {
            return Err(BeliefError::GridTooLarge);
        }
        let needed = grid.candidates().count();
        if needed > C || C > MAX_SLOTS {
            return Err(BeliefError::TooManyCandidates {
                needed: needed as u32,
                capacity: C as u32,
            });
        }
        // Candidates come in increasing cell order, so slot = rank.
        for (slot, cell) in grid.candidates().iter().enumerate() {
            self.member.set(cell, true);
            self.cell_of[slot] = cell as u16;
            self.beta[slot] = Dirichlet::uniform();
        }
        let mut before = 0u16;
        for (r, &word) in self.rank.iter_mut().zip(self.member.bits().0) {
            *r = before;
            before += word.count_ones() as u16;
        }
        self.len = needed as u16;
        Ok(())
    }

    fn index(&self) -> SlotIndex<'_> {
        SlotIndex {
            member: self.member.bits().0,
            rank: &self.rank,
        }
    }

    /// A borrowed, capacity-free view for the algorithms that read the belief.
    pub fn view(&self) -> BeliefRef<'_, K> {
        let n = self.len as usize;
        BeliefRef {
            index: self.index(),
            cell_of: &self.cell_of[..n],
            beta: &self.beta[..n],
        }
    }

    /// A borrowed, capacity-free view for the algorithms that fuse evidence
    /// (the frame update, [`crate::perception::observation::update`]).
    pub fn view_mut(&mut self) -> BeliefMut<'_, K> {
        let n = self.len as usize;
        let index = SlotIndex {
            member: self.member.bits().0,
            rank: &self.rank,
        };
        BeliefMut {
            index,
            cell_of: &self.cell_of[..n],
            beta: &mut self.beta[..n],
        }
    }

    /// Number of candidate cells with a belief.
    pub fn len(&self) -> usize {
        self.len as usize
    }
    /// Whether no cell has a belief.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// See [`BeliefRef::slot`].
    pub fn slot(&self, cell: usize) -> Option<usize> {
        self.view().slot(cell)
    }
    /// See [`BeliefRef::cell`].
    pub fn cell(&self, slot: usize) -> Option<usize> {
        self.view().cell(slot)
    }
    /// See [`BeliefRef::at`].
    pub fn at(&self, cell: usize) -> Option<&Dirichlet<K>> {
        self.view().at(cell)
    }
    /// See [`BeliefRef::iter`].
    pub fn iter(&self) -> impl Iterator<Item = (usize, &Dirichlet<K>)> + '_ {
        self.view().iter()
    }
    /// See [`BeliefMut::fuse`].
    pub fn fuse(&mut self, cell: usize, o: &Evidence<K>) -> Result<bool, BeliefError> {
        self.view_mut().fuse(cell, o)
    }
    /// See [`BeliefRef::posterior`].
    pub fn posterior(&self, cell: usize, k: usize) -> f32 {
        self.view().posterior(cell, k)
    }
    /// See [`BeliefRef::entropy`].
    pub fn entropy(&self, cell: usize) -> f32 {
        self.view().entropy(cell)
    }
    /// See [`BeliefRef::posterior_map`].
    pub fn posterior_map(&self, k: usize, out: &mut [f32]) {
        self.view().posterior_map(k, out)
    }
    /// See [`BeliefRef::entropy_map`].
    pub fn entropy_map(&self, out: &mut [f32]) {
        self.view().entropy_map(out)
    }
    /// See [`BeliefRef::max_posterior`].
    pub fn max_posterior(
        &self,
        k: usize,
        cells: impl IntoIterator<Item = usize>,
    ) -> Option<(usize, f32)> {
        self.view().max_posterior(k, cells)
    }
}

/// The slot of a candidate cell: its rank among the candidates, from the
/// membership bits and the per-word counts (`rank[w] + popcount` of the
/// word's bits below the cell).
#[derive(Clone, Copy, Debug)]
pub struct SlotIndex<'a> {
    member: &'a [u32],
    rank: &'a [u16],
}

impl SlotIndex<'_> {
    /// The slot of `cell`, if it is a candidate.
    #[inline]
    pub fn slot(&self, cell: usize) -> Option<usize> {
        let (w, b) = (cell / 32, cell % 32);
        let word = *self.member.get(w)?;
        if word & (1 << b) == 0 {
            return None;
        }
        let below = (word & ((1u32 << b) - 1)).count_ones() as usize;
        Some(*self.rank.get(w)? as usize + below)
    }
}

/// A borrowed, capacity-free view of a [`Belief`]: what the policies and the
/// tensor read. `K` is the model's class count, not a capacity.
#[derive(Clone, Copy, Debug)]
pub struct BeliefRef<'a, const K: usize> {
    index: SlotIndex<'a>,
    cell_of: &'a [u16],
    beta: &'a [Dirichlet<K>],
}

impl<'a, const K: usize> BeliefRef<'a, K> {
    /// Number of candidate cells with a belief.
    pub fn len(&self) -> usize {
        self.cell_of.len()
    }

    /// Whether no cell has a belief.
    pub fn is_empty(&self) -> bool {
        self.cell_of.is_empty()
    }

    /// The slot of a grid cell, if it is a candidate.
    #[inline]
    pub fn slot(&self, cell: usize) -> Option<usize> {
        self.index.slot(cell)
    }

    /// The grid cell of a slot.
    pub fn cell(&self, slot: usize) -> Option<usize> {
        self.cell_of.get(slot).map(|&c| c as usize)
    }

    /// `β` at a grid cell, if it is a candidate.
    pub fn at(&self, cell: usize) -> Option<&'a Dirichlet<K>> {
        let beta = self.beta;
        self.slot(cell).and_then(move |s| beta.get(s))
    }

    /// Every `(cell, β)` in slot order.
    pub fn iter(&self) -> impl Iterator<Item = (usize, &'a Dirichlet<K>)> + 'a {
        let (cells, beta) = (self.cell_of, self.beta);
        cells.iter().zip(beta).map(|(&c, b)| (c as usize, b))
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

/// A borrowed, capacity-free view of a [`Belief`] that can fuse evidence.
#[derive(Debug)]
pub struct BeliefMut<'a, const K: usize> {
    index: SlotIndex<'a>,
    cell_of: &'a [u16],
    beta: &'a mut [Dirichlet<K>],
}

impl<const K: usize> BeliefMut<'_, K> {
    /// The read-only view.
    pub fn view(&self) -> BeliefRef<'_, K> {
        BeliefRef {
            index: self.index,
            cell_of: self.cell_of,
            beta: self.beta,
        }
    }

    /// Fuse an observation into a cell with eq. (kaplan_update). Returns
    /// `Ok(false)` if the cell carries no belief.
    pub fn fuse(&mut self, cell: usize, o: &Evidence<K>) -> Result<bool, BeliefError> {
        match self.view().slot(cell) {
            Some(s) => kaplan_update(&mut self.beta[s], o)
                .map(|_| true)
                .map_err(BeliefError::Fusion),
            None => Ok(false),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::grid::CellState;
    use crate::map::grid::Grid;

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
        let mut b = Belief::<3, 2, 32>::new();
        b.reset(g.view()).unwrap();
        assert_eq!(b.len(), 20); // ring minus 4 corners... all 8-adjacent: 6*6-16
        assert!(b.slot(g.index(2, 2).unwrap()).is_none());
        let c = g.index(0, 0).unwrap();
        assert_eq!(b.cell(b.slot(c).unwrap()), Some(c));
        let mut small = Belief::<3, 2, 8>::new();
        assert_eq!(
            small.reset(g.view()),
            Err(BeliefError::TooManyCandidates {
                needed: 20,
                capacity: 8
            })
        );
    }

    #[test]
    fn slot_is_the_rank_among_candidates() {
        // Scattered obstacles over four bit-set words: every cell's slot is
        // its position in the candidate list, and non-candidates have none.
        let mut g = Grid::<100, 4>::new(10, 10, 0.3, (0.0, 0.0)).unwrap();
        let mut x = 12345u32;
        for r in 0..10 {
            for c in 0..10 {
                x = x.wrapping_mul(1_103_515_245).wrapping_add(12_345);
                let state = if (x >> 16).is_multiple_of(4) {
                    CellState::Occupied
                } else {
                    CellState::Free
                };
                g.set(c, r, state).unwrap();
            }
        }
        g.derive(None).unwrap();
        let mut b = Belief::<2, 4, 100>::new();
        b.reset(g.view()).unwrap();
        assert!(b.len() > 10);
        let cands: heapless::Vec<usize, 100> = g.view().candidates().iter().collect();
        for cell in 0..100 {
            let want = cands.iter().position(|&c| c == cell);
            assert_eq!(b.slot(cell), want, "cell {cell}");
            if let Some(s) = want {
                assert_eq!(b.cell(s), Some(cell));
            }
        }
        assert_eq!(b.slot(100), None);
        assert_eq!(b.slot(10_000), None);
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
        let mut b = Belief::<2, 2, 32>::new();
        b.reset(g.view()).unwrap();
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
