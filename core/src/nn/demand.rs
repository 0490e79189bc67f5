//! The demand-driven trunk: which outputs each layer of the int8 engine
//! must produce for the 1×1 head at the requested cells, so that a decision
//! evaluates the network only where the centroids' Q values depend on it.
//! Layer 5 at the cells' half-resolution pixels, each earlier layer at the
//! taps of the next one's, the pool at the pixels layer 1 reads, layer 0
//! under those and at the cells themselves. Skipped outputs are never read,
//! so the Q values are those of the dense pass.

use crate::nn::arch::DILATIONS;

/// Which outputs each layer must produce for the head at some cells, or
/// all of them (a dense map, or a grid beyond the masks' 64 × 64).
pub(super) struct Demand {
    /// Whether the masks apply (otherwise every output is needed).
    sparse: bool,
    /// Layers 1–5's outputs, `layers[k]` for layer `k` (`layers[0]` is
    /// unused).
    layers: [HalfMask; 6],
    /// The pooled pixels layer 1 reads.
    pooled: HalfMask,
    /// Layer 0's canvas pixels: under the pooled ones, and the cells.
    l0: FullMask,
}

impl Demand {
    /// Every output (a dense pass).
    pub(super) const ALL: Self = Demand {
        sparse: false,
        layers: [HalfMask::EMPTY; 6],
        pooled: HalfMask::EMPTY,
        l0: FullMask::EMPTY,
    };

    /// Only the outputs the head at `cells` (of a `width`-wide grid on a
    /// `we × he` canvas) depends on, when the canvas is within the masks
    /// (64 × 64); otherwise no change. In place: the masks are ~1.4 KiB.
    pub(super) fn restrict(&mut self, cells: &[u16], width: usize, (we, he): (usize, usize)) {
        if we > 64 || he > 64 {
            return;
        }
        let (hw, hh) = (we / 2, he / 2);
        for &cell in cells {
            let (r, c) = (cell as usize / width, cell as usize % width);
            self.layers[5].set(r / 2, c / 2);
        }
        for k in (1..5).rev() {
            self.layers[k] = self.layers[k + 1].dilate(hh, hw, DILATIONS[k]);
        }
        self.pooled = self.layers[1].dilate(hh, hw, DILATIONS[0]);
        for r in 0..hh {
            // Each pooled pixel c covers canvas columns 2c and 2c + 1.
            let mut bits = self.pooled.0[r];
            let mut wide = 0u64;
            while bits != 0 {
                let c = bits.trailing_zeros();
                bits &= bits - 1;
                wide |= 3 << (2 * c);
            }
            self.l0.0[2 * r] |= wide;
            self.l0.0[2 * r + 1] |= wide;
        }
        for &cell in cells {
            let (r, c) = (cell as usize / width, cell as usize % width);
            self.l0.set(r, c);
        }
        self.sparse = true;
    }

    /// Layer `k`'s outputs (1–5), or `None` for all of them.
    pub(super) fn layer(&self, k: usize) -> Option<&HalfMask> {
        self.sparse.then_some(&self.layers[k])
    }

    /// Whether pooled pixel (`r`, `c`) is needed.
    pub(super) fn pooled(&self, r: usize, c: usize) -> bool {
        !self.sparse || self.pooled.get(r, c)
    }

    /// Whether layer 0's output at canvas pixel (`y`, `x`) is needed.
    pub(super) fn layer0(&self, y: usize, x: usize) -> bool {
        !self.sparse || self.l0.get(y, x)
    }
}

/// A bit per pixel of a layer's output, one word per row (bit `c` of
/// word `r`): `B` columns (the word's bits) and `R` rows at most; larger
/// grids run densely.
#[derive(Clone, Copy)]
pub(super) struct Mask<T, const R: usize>([T; R]);

/// Half-resolution layers: up to 32 × 32 pixels (a 64 × 64 grid).
pub(super) type HalfMask = Mask<u32, 32>;
/// Layer 0 on the canvas: up to 64 × 64 pixels.
type FullMask = Mask<u64, 64>;

impl HalfMask {
    const EMPTY: Self = Mask([0; 32]);

    #[inline]
    pub(super) fn get(&self, r: usize, c: usize) -> bool {
        self.0.get(r).is_some_and(|w| c < 32 && w & (1 << c) != 0)
    }

    fn set(&mut self, r: usize, c: usize) {
        if let (Some(w), true) = (self.0.get_mut(r), c < 32) {
            *w |= 1 << c;
        }
    }

    /// The pixels a 3×3 convolution with dilation `d` (below 32) reads to
    /// produce the pixels of `self` on an `h × w` layer: each row's bits and
    /// their shifts by `±d` columns, at rows `r − d`, `r`, `r + d`.
    fn dilate(&self, h: usize, w: usize, d: usize) -> Self {
        let cols = if w >= 32 { u32::MAX } else { (1u32 << w) - 1 };
        let mut out = Self::EMPTY;
        for r in 0..h.min(32) {
            let x = self.0[r];
            if x == 0 {
                continue;
            }
            let s = (x | x << d | x >> d) & cols;
            for rr in [r.checked_sub(d), Some(r), Some(r + d)]
                .into_iter()
                .flatten()
            {
                if rr < h.min(32) {
                    out.0[rr] |= s;
                }
            }
        }
        out
    }
}

impl FullMask {
    const EMPTY: Self = Mask([0; 64]);

    #[inline]
    fn get(&self, r: usize, c: usize) -> bool {
        self.0.get(r).is_some_and(|w| c < 64 && w & (1 << c) != 0)
    }

    fn set(&mut self, r: usize, c: usize) {
        if let (Some(w), true) = (self.0.get_mut(r), c < 64) {
            *w |= 1 << c;
        }
    }
}
