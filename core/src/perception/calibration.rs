//! Temperature-scaled softmax (Sec. III-A).
//!
//! The paper replaces the detector's sigmoid head with a softmax and tunes a
//! temperature `T` so that confidences match accuracy:
//! `p_i = exp(z_i / T) / Σ_j exp(z_j / T)`.
//! The maximum logit is subtracted before exponentiating, so every finite input
//! gives a finite distribution that sums to 1 (the largest term is `exp(0) = 1`).

/// Why a softmax could not be computed.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum CalibrationError {
    /// A logit is NaN or infinite.
    NonFiniteLogit,
    /// The temperature is not finite and positive.
    BadTemperature,
    /// `logits` and `out` differ in length, or are empty.
    LengthMismatch,
}

impl core::fmt::Display for CalibrationError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            CalibrationError::NonFiniteLogit => "a logit is NaN or infinite",
            CalibrationError::BadTemperature => "the temperature is not a finite positive number",
            CalibrationError::LengthMismatch => "the logits and the output have different lengths",
        })
    }
}

impl core::error::Error for CalibrationError {}

/// Write `softmax(logits / temperature)` into `out`.
///
/// Also fails on a temperature so small that `z / T` overflows.
pub fn softmax(logits: &[f32], temperature: f32, out: &mut [f32]) -> Result<(), CalibrationError> {
    if logits.len() != out.len() || logits.is_empty() {
        return Err(CalibrationError::LengthMismatch);
    }
    if !(temperature.is_finite() && temperature > 0.0) {
        return Err(CalibrationError::BadTemperature);
    }
    let mut max = f32::NEG_INFINITY;
    for &z in logits {
        if !z.is_finite() {
            return Err(CalibrationError::NonFiniteLogit);
        }
        if z > max {
            max = z;
        }
    }
    let mut sum = 0.0f32;
    for (o, &z) in out.iter_mut().zip(logits) {
        let s = (z - max) / temperature;
        if !s.is_finite() && s != f32::NEG_INFINITY {
            return Err(CalibrationError::BadTemperature);
        }
        let e = libm::expf(s);
        *o = e;
        sum += e;
    }
    // sum >= 1 because the max term is exp(0).
    for o in out.iter_mut() {
        *o /= sum;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn temperature_flattens() {
        let z = [2.0, 0.0, -1.0];
        let mut a = [0.0; 3];
        let mut b = [0.0; 3];
        softmax(&z, 1.0, &mut a).unwrap();
        softmax(&z, 3.0, &mut b).unwrap();
        assert!(b[0] < a[0] && b[2] > a[2]);
        let want0 = libm::expf(2.0) / (libm::expf(2.0) + 1.0 + libm::expf(-1.0));
        assert!((a[0] - want0).abs() < 1e-6);
    }

    #[test]
    fn rejects_bad_input() {
        let mut o = [0.0; 2];
        assert_eq!(
            softmax(&[f32::NAN, 0.0], 1.0, &mut o),
            Err(CalibrationError::NonFiniteLogit)
        );
        assert_eq!(
            softmax(&[f32::INFINITY, 0.0], 1.0, &mut o),
            Err(CalibrationError::NonFiniteLogit)
        );
        assert_eq!(
            softmax(&[1.0, 0.0], 0.0, &mut o),
            Err(CalibrationError::BadTemperature)
        );
        assert_eq!(
            softmax(&[1.0], 1.0, &mut o),
            Err(CalibrationError::LengthMismatch)
        );
    }

    proptest! {
        #[test]
        fn finite_and_normalised(
            z in proptest::collection::vec(-3.0e38f32..3.0e38f32, 1..90),
            t in 1e-3f32..1e3,
        ) {
            let mut o = [0.0f32; 90];
            let out = &mut o[..z.len()];
            if softmax(&z, t, out).is_ok() {
                let s: f32 = out.iter().sum();
                prop_assert!((s - 1.0).abs() < 1e-4);
                prop_assert!(out.iter().all(|p| p.is_finite() && *p >= 0.0));
            }
        }
    }
}
