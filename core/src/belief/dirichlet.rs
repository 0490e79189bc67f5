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
        let norm = ln_count(K + 1);
        if norm > 0.0 {
            (h / norm).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }
}

/// `ln n` for `n = 2..=17` as the bits `libm::logf(n)` returns (a test
/// checks every entry): the entropy's normaliser `log(K+1)` without a
/// logarithm per cell (BBUMS takes the entropy of every border candidate
/// at every decision).
const LN_BITS: [u32; 16] = [
    0x3f31_7218,
    0x3f8c_9f54,
    0x3fb1_7218,
    0x3fce_0210,
    0x3fe5_5860,
    0x3ff9_1396,
    0x4005_1592,
    0x400c_9f54,
    0x4013_5d8e,
    0x4019_771e,
    0x401f_08b6,
    0x4024_2821,
    0x4028_e651,
    0x402d_50b2,
    0x4031_7218,
    0x4035_535e,
];

/// `libm::logf(n)`, from [`LN_BITS`] where it has `n`.
fn ln_count(n: usize) -> f32 {
    match n.checked_sub(2).and_then(|i| LN_BITS.get(i)) {
        Some(&b) => f32::from_bits(b),
        None => libm::logf(n as f32),
    }
}

#[cfg(test)]
mod ln_tests {
    use super::*;

    #[test]
    fn ln_table_is_libm() {
        for n in 0..40usize {
            assert_eq!(
                ln_count(n).to_bits(),
                libm::logf(n as f32).to_bits(),
                "n = {n}"
            );
        }
    }
}
