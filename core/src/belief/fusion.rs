//! Kaplan's conservative Dirichlet fusion (Sec. III-B b, eq. (kaplan_update)).
//!
//! For a prior `β` and an observation `o`:
//!
//! `β_k⁺ = β_k · (Σ_j β_j o_j + o_k) / (Σ_j β_j o_j + min_i o_i)`, `k = 1…K+1`.
//!
//! Every factor is ≥ 1 (because `o_k ≥ min_i o_i`), so `β` never decreases and
//! stays positive; a uniform `o` gives factor 1 everywhere. The update grows
//! `Σβ` by less than 1 per call, so `β` stays far from `f32` overflow in any
//! episode; as a guard for unbounded runs, a cell whose `Σβ` exceeds
//! [`BETA_SUM_CAP`] is rescaled to `Σβ = BETA_SUM_RESCALED`, which keeps the
//! posterior mean and lowers the concentration.

use crate::belief::dirichlet::Dirichlet;
use crate::belief::evidence::Evidence;

/// Above this concentration `Σβ` a cell is rescaled.
pub const BETA_SUM_CAP: f32 = 1.0e6;
/// `Σβ` after a rescale.
pub const BETA_SUM_RESCALED: f32 = 1.0e4;

/// Why an update was refused. The belief is unchanged when this is returned.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum FusionError {
    /// The observation is not a finite, non-negative distribution.
    InvalidEvidence,
    /// The prior holds a non-finite or non-positive entry.
    InvalidPrior,
}

impl core::fmt::Display for FusionError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            FusionError::InvalidEvidence => {
                "the observation vector is not a finite positive distribution"
            }
            FusionError::InvalidPrior => "the Dirichlet parameters are not finite and positive",
        })
    }
}

impl core::error::Error for FusionError {}

/// Apply eq. (kaplan_update) to `beta` in place.
pub fn kaplan_update<const K: usize>(
    beta: &mut Dirichlet<K>,
    o: &Evidence<K>,
) -> Result<(), FusionError> {
    if !o.is_valid() {
        return Err(FusionError::InvalidEvidence);
    }
    if !beta.is_valid() {
        return Err(FusionError::InvalidPrior);
    }
    let mut s = beta.background * o.background;
    let mut min_o = o.background;
    for (&b, &ok) in beta.classes.iter().zip(&o.classes) {
        s += b * ok;
        if ok < min_o {
            min_o = ok;
        }
    }
    let denom = s + min_o;
    let mut next = *beta;
    for (b, &ok) in next.classes.iter_mut().zip(&o.classes) {
        *b *= (s + ok) / denom;
    }
    next.background *= (s + o.background) / denom;
    let sum = next.sum();
    if sum > BETA_SUM_CAP {
        let f = BETA_SUM_RESCALED / sum;
        for b in next.classes.iter_mut() {
            *b = (*b * f).max(f32::MIN_POSITIVE);
        }
        next.background = (next.background * f).max(f32::MIN_POSITIVE);
    }
    if !next.is_valid() {
        return Err(FusionError::InvalidPrior);
    }
    *beta = next;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn matches_the_equation_by_hand() {
        let mut b = Dirichlet::<2> {
            classes: [1.0, 2.0],
            background: 3.0,
        };
        let o = Evidence::<2> {
            classes: [0.5, 0.2],
            background: 0.3,
        };
        kaplan_update(&mut b, &o).unwrap();
        let s = 1.0 * 0.5 + 2.0 * 0.2 + 3.0 * 0.3; // 1.8
        let d = s + 0.2;
        assert!((b.classes[0] - 1.0 * (s + 0.5) / d).abs() < 1e-6);
        assert!((b.classes[1] - 2.0 * (s + 0.2) / d).abs() < 1e-6);
        assert!((b.background - 3.0 * (s + 0.3) / d).abs() < 1e-6);
    }

    #[test]
    fn refuses_invalid_evidence_and_keeps_prior() {
        let mut b = Dirichlet::<2>::uniform();
        let o = Evidence::<2> {
            classes: [f32::NAN, 0.5],
            background: 0.5,
        };
        assert_eq!(kaplan_update(&mut b, &o), Err(FusionError::InvalidEvidence));
        assert_eq!(b, Dirichlet::uniform());
    }

    #[test]
    fn rescale_keeps_the_mean() {
        let mut b = Dirichlet::<2> {
            classes: [6.0e5, 3.0e5],
            background: 1.0e5,
        };
        let before = b.mean();
        kaplan_update(&mut b, &Evidence::from_detection(&[0.8, 0.1], 0.1)).unwrap();
        assert!(b.sum() <= BETA_SUM_RESCALED * 1.001);
        let after = b.mean();
        assert!((before.0[0] - after.0[0]).abs() < 1e-3);
    }

    proptest! {
        /// A uniform observation leaves β unchanged.
        #[test]
        fn uniform_is_identity(c in proptest::array::uniform4(1e-3f32..1e5), bg in 1e-3f32..1e5) {
            let mut b = Dirichlet::<4> { classes: c, background: bg };
            let before = b;
            kaplan_update(&mut b, &Evidence::uniform()).unwrap();
            for k in 0..4 {
                prop_assert!((b.classes[k] - before.classes[k]).abs() <= before.classes[k] * 1e-6);
            }
            prop_assert!((b.background - before.background).abs() <= before.background * 1e-6);
        }

        /// Any sequence of detections and misses keeps β positive and finite.
        #[test]
        fn stays_positive_and_finite(
            steps in proptest::collection::vec(
                (proptest::array::uniform3(proptest::num::f32::ANY), proptest::num::f32::ANY, any::<bool>(), proptest::num::f32::ANY),
                1..200),
        ) {
            let mut b = Dirichlet::<3>::uniform();
            let cfg = crate::EvidenceConfig::default();
            for (p, pu, det, rho) in steps {
                let o = if det { Evidence::from_detection(&p, pu) } else { Evidence::background(rho, &cfg) };
                let _ = kaplan_update(&mut b, &o);
                prop_assert!(b.is_valid());
            }
        }

        /// Repeated detections of class k make k the argmax at that cell.
        #[test]
        fn repeated_detections_win(k in 0usize..4, conf in 0.3f32..1.0, n in 30usize..80) {
            let mut b = Dirichlet::<4>::uniform();
            let mut p = [(1.0 - conf) / 4.0; 4];
            p[k] += conf;
            for _ in 0..n {
                kaplan_update(&mut b, &Evidence::from_detection(&p, (1.0 - conf) / 4.0 * 0.0)).unwrap();
            }
            let m = b.mean();
            let arg = (0..4).max_by(|&i, &j| m.0[i].total_cmp(&m.0[j])).unwrap();
            prop_assert_eq!(arg, k);
            prop_assert!(m.0[k] > m.1);
        }

        /// Background evidence lowers the posterior of every object class.
        #[test]
        fn background_lowers_objects(c in proptest::array::uniform3(0.1f32..50.0), bg in 0.1f32..50.0, rho in 0.0f32..5.0) {
            let mut b = Dirichlet::<3> { classes: c, background: bg };
            let before = b.mean();
            kaplan_update(&mut b, &Evidence::background(rho, &crate::EvidenceConfig::default())).unwrap();
            let after = b.mean();
            for k in 0..3 {
                prop_assert!(after.0[k] < before.0[k]);
            }
        }
    }
}
