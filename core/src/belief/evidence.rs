//! Cell-level observation vectors `o ∈ Δ^K` (Sec. III-B a).
//!
//! - A detection with tracked-class probabilities `p` gives eq. (obs_from_det):
//!   `o_k = p_k K/(K+1)`, `o_bg = 1/(K+1)`, plus the untracked mass folded
//!   into background (see the perception layer's `classes`).
//! - A visible candidate cell without a detection gives background evidence
//!   that decays with the distance `ρ`: `o_bg = (1-η)/(1+λρ)`,
//!   `o_k = (1-o_bg)/K`.

/// Parameters of background evidence.
#[derive(Clone, Copy, PartialEq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct EvidenceConfig {
    /// Detector false-negative rate `η`. Default 0.1.
    pub eta: f32,
    /// Distance decay `λ`, per metre. Default 0.25 /m.
    ///
    /// With the defaults, `o_bg` falls from 0.90 at the robot to 0.40 at the
    /// 5 m camera range, always above `1/(K+1)` for `K ≥ 2`, so a miss always
    /// favours background (if `o_bg < 1/(K+1)` the "negative" evidence would
    /// raise every object class instead).
    pub lambda: f32,
}

impl EvidenceConfig {
    /// The defaults: the paper's values where it gives them (see the
    /// fields). A `const`, so that firmware statics can be built at compile
    /// time.
    pub const DEFAULT: Self = Self {
        eta: 0.1,
        lambda: 0.25,
    };
}

impl Default for EvidenceConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl EvidenceConfig {
    /// Whether `0 ≤ η < 1` and `λ > 0`, both finite.
    pub fn is_valid(&self) -> bool {
        self.eta.is_finite()
            && self.eta >= 0.0
            && self.eta < 1.0
            && self.lambda.is_finite()
            && self.lambda > 0.0
    }
}

/// An observation vector over `K` object classes and background, summing to 1.
#[derive(Clone, Copy, PartialEq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Evidence<const K: usize> {
    /// `o_1 … o_K`.
    pub classes: [f32; K],
    /// `o_bg`.
    pub background: f32,
}

impl<const K: usize> Evidence<K> {
    /// The uniform observation `o = 1/(K+1)`: Kaplan's rule leaves `β` unchanged.
    pub fn uniform() -> Self {
        let u = 1.0 / (K as f32 + 1.0);
        Self {
            classes: [u; K],
            background: u,
        }
    }

    /// Evidence from one calibrated detection, eq. (obs_from_det), with the
    /// untracked-class mass `p_untracked` moved to background.
    ///
    /// Inputs are clamped to `[0, 1]` and non-finite values read as 0, so the
    /// result is always a valid distribution.
    pub fn from_detection(p_tracked: &[f32; K], p_untracked: f32) -> Self {
        let kf = K as f32;
        let scale = kf / (kf + 1.0);
        let mut classes = [0.0f32; K];
        let mut total = 0.0f32;
        for (o, &p) in classes.iter_mut().zip(p_tracked) {
            let p = if p.is_finite() {
                p.clamp(0.0, 1.0)
            } else {
                0.0
            };
            *o = p;
            total += p;
        }
        let pu = if p_untracked.is_finite() {
            p_untracked.clamp(0.0, 1.0)
        } else {
            0.0
        };
        total += pu;
        // Renormalise the (tracked, untracked) split to sum to exactly 1.
        let (norm, pu) = if total > 0.0 {
            (1.0 / total, pu / total)
        } else {
            (0.0, 1.0)
        };
        for o in classes.iter_mut() {
            *o *= norm * scale;
        }
        Self {
            classes,
            background: 1.0 / (kf + 1.0) + pu * scale,
        }
    }

    /// Background evidence for a visible cell without a detection at distance
    /// `rho` (m): `o_bg = (1-η)/(1+λρ)`, `o_k = (1-o_bg)/K`.
    pub fn background(rho: f32, cfg: &EvidenceConfig) -> Self {
        let rho = if rho.is_finite() && rho > 0.0 {
            rho
        } else {
            0.0
        };
        let bg = ((1.0 - cfg.eta) / (1.0 + cfg.lambda * rho)).clamp(0.0, 1.0);
        let ok = (1.0 - bg) / K as f32;
        Self {
            classes: [ok; K],
            background: bg,
        }
    }

    /// Whether every entry is finite, non-negative, and they sum to 1 ± 1e-3.
    pub fn is_valid(&self) -> bool {
        let mut sum = self.background;
        if !(self.background.is_finite() && self.background >= 0.0) {
            return false;
        }
        for &o in &self.classes {
            if !(o.is_finite() && o >= 0.0) {
                return false;
            }
            sum += o;
        }
        (sum - 1.0).abs() <= 1e-3
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detection_matches_paper_when_all_tracked() {
        let e = Evidence::<3>::from_detection(&[0.7, 0.2, 0.1], 0.0);
        assert!((e.classes[0] - 0.7 * 0.75).abs() < 1e-6);
        assert!((e.background - 0.25).abs() < 1e-6);
        assert!(e.is_valid());
    }

    #[test]
    fn untracked_mass_goes_to_background() {
        let e = Evidence::<2>::from_detection(&[0.05, 0.05], 0.9);
        assert!(e.is_valid());
        assert!((e.background - (1.0 / 3.0 + 0.9 * 2.0 / 3.0)).abs() < 1e-6);
        assert!(e.classes[0] < 0.04);
    }

    #[test]
    fn background_decays_with_distance() {
        let cfg = EvidenceConfig::default();
        let near = Evidence::<6>::background(0.5, &cfg);
        let far = Evidence::<6>::background(5.0, &cfg);
        assert!(near.is_valid() && far.is_valid());
        assert!(near.background > far.background);
        assert!((far.background - 0.9 / 2.25).abs() < 1e-6);
        assert!(far.background > 1.0 / 7.0);
    }

    #[test]
    fn garbage_in_valid_out() {
        let e = Evidence::<2>::from_detection(&[f32::NAN, -3.0], f32::INFINITY);
        assert!(e.is_valid());
        let b = Evidence::<2>::background(f32::NAN, &EvidenceConfig::default());
        assert!(b.is_valid());
    }
}
