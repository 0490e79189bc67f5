//! The Dirichlet parameters `β` of one cell (Sec. III-B): posterior mean and
//! normalised entropy.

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
