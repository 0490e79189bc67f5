//! Boot self-test of the `SMLAD` kernels (`objsearch_core::nn::kernels`): on the
//! target they are inline assembly, and this compares them with their
//! plain-Rust definition on pseudo-random lane words before BBDPS may use
//! them. (On the host both sides are the definition.)

use objsearch_core::nn::kernels::{dot3s, rows6, smlad, smlad_portable};
use objsearch_core::util::rng::Rng;

/// Whether `smlad`, `dot3s` and `rows6` agree with `smlad_portable` on
/// 64 random cases each (words of any bits: signs and extremes included).
pub fn dsp_kernels_agree() -> bool {
    let mut rng = Rng::new(0x5e1f);
    let mut ok = true;
    for _ in 0..64 {
        let a: [u32; 18] = core::array::from_fn(|_| rng.next_u32());
        let b: [u32; 72] = core::array::from_fn(|_| rng.next_u32());
        let acc0 = rng.next_u32() as i32;
        ok &= smlad(a[0], b[0], acc0) == smlad_portable(a[0], b[0], acc0);
        let mut want = acc0;
        for i in 0..18 {
            want = smlad_portable(a[i], b[i], want);
        }
        ok &= dot3s(&a, &b, acc0) == want;
        let col: [u32; 6] = core::array::from_fn(|i| a[i]);
        let mut acc = [acc0; 12];
        rows6(&col, &b, &mut acc);
        for (r, got) in acc.iter().enumerate() {
            let mut s = acc0;
            for i in 0..6 {
                s = smlad_portable(col[i], b[6 * r + i], s);
            }
            ok &= *got == s;
        }
    }
    ok
}

#[cfg(test)]
mod tests {
    #[test]
    fn kernels_agree_on_the_host() {
        assert!(super::dsp_kernels_agree());
    }
}
