//! Two 16-bit multiply-accumulates at once, for the int8 engine's inner
//! loops ([`crate::nn`]).
//!
//! A `u32` holds two `i16` lanes (low half first). [`smlad`] returns
//! `acc + lo(a)·lo(b) + hi(a)·hi(b)`. With the `arm-dsp` feature on a 32-bit
//! Arm target it is the ARMv7E-M `SMLAD` instruction (Cortex-M4/M7, one
//! instruction for two MACs); otherwise the same arithmetic in plain Rust.
//! The two agree exactly: the lane products are at most 2^15 · 2^15 and the
//! engine's sums never approach `i32::MAX` (≤ 108 products of |x| ≤ 255 and
//! |w| ≤ 127 per output), and `SMLAD` wraps like `wrapping_add` anyway.
//! The HIL parity test (`tests/tests/hil.rs`) runs this instruction in QEMU
//! against the plain version on the host.
#![allow(unsafe_code)]

/// Pack two `i16` lanes into a word, `lo` in bits 0–15.
#[inline(always)]
pub fn pack(lo: i16, hi: i16) -> u32 {
    (lo as u16 as u32) | ((hi as u16 as u32) << 16)
}

/// `acc + lo(a)·lo(b) + hi(a)·hi(b)` (the plain-Rust definition).
#[inline(always)]
pub fn smlad_portable(a: u32, b: u32, acc: i32) -> i32 {
    let (al, ah) = (a as u16 as i16 as i32, (a >> 16) as u16 as i16 as i32);
    let (bl, bh) = (b as u16 as i16 as i32, (b >> 16) as u16 as i16 as i32);
    acc.wrapping_add(al * bl).wrapping_add(ah * bh)
}

/// `acc + lo(a)·lo(b) + hi(a)·hi(b)`.
#[inline(always)]
pub fn smlad(a: u32, b: u32, acc: i32) -> i32 {
    #[cfg(all(feature = "arm-dsp", target_arch = "arm"))]
    {
        let mut acc = acc;
        // SAFETY: SMLAD reads and writes only the three registers named; it
        // exists on every ARMv7E-M core, which the `arm-dsp` feature asserts.
        unsafe {
            core::arch::asm!(
                "smlad {acc}, {a}, {b}, {acc}",
                acc = inout(reg) acc,
                a = in(reg) a,
                b = in(reg) b,
                options(pure, nomem, nostack),
            );
        }
        acc
    }
    #[cfg(not(all(feature = "arm-dsp", target_arch = "arm")))]
    {
        smlad_portable(a, b, acc)
    }
}

/// `acc + Σ_i a[i]·b[i]` over lane words, `a.len()` a multiple of 3 and
/// `b` at least as long: three words of each per step.
#[inline(always)]
pub fn dot3s(a: &[u32], b: &[u32], acc: i32) -> i32 {
    let n = a.len() / 3 * 3;
    let b = &b[..n];
    #[cfg(all(feature = "arm-dsp", target_arch = "arm"))]
    {
        if n == 0 {
            return acc;
        }
        let mut acc = acc;
        // SAFETY: reads n words from each slice (both hold at least n, and
        // n is a positive multiple of 3, so the loop runs n/3 times); writes
        // only registers, all declared.
        unsafe {
            core::arch::asm!(
                "2:",
                "ldm {a}!, {{r2, r3, r4}}",
                "ldm {b}!, {{r5, r8, r9}}",
                "smlad {acc}, r2, r5, {acc}",
                "smlad {acc}, r3, r8, {acc}",
                "smlad {acc}, r4, r9, {acc}",
                "subs {g}, {g}, #1",
                "bne 2b",
                a = inout(reg) a.as_ptr() => _,
                b = inout(reg) b.as_ptr() => _,
                g = inout(reg) (n / 3) as u32 => _,
                acc = inout(reg) acc,
                out("r2") _, out("r3") _, out("r4") _,
                out("r5") _, out("r8") _, out("r9") _,
                options(readonly, nostack),
            );
        }
        acc
    }
    #[cfg(not(all(feature = "arm-dsp", target_arch = "arm")))]
    {
        let mut acc = acc;
        for (x, y) in a[..n].iter().zip(b) {
            acc = smlad_portable(*x, *y, acc);
        }
        acc
    }
}

/// `acc[r] += Σ_{i<6} col[i]·w[6r + i]` for every row `r < acc.len()` (and
/// `w` long enough): the six column words stay in registers while the rows
/// stream past.
#[inline(always)]
pub fn rows6(col: &[u32; 6], w: &[u32], acc: &mut [i32]) {
    let rows = acc.len().min(w.len() / 6);
    #[cfg(all(feature = "arm-dsp", target_arch = "arm"))]
    {
        let mut p = w.as_ptr();
        for a in acc.iter_mut().take(rows) {
            let mut s = *a;
            // SAFETY: reads the 6 words at `p`, inside `w` (row < rows ≤
            // w.len() / 6), and advances `p` past them; writes only the
            // declared registers.
            unsafe {
                core::arch::asm!(
                    "ldm {p}!, {{r8, r9, r10}}",
                    "smlad {s}, r0, r8, {s}",
                    "smlad {s}, r1, r9, {s}",
                    "smlad {s}, r2, r10, {s}",
                    "ldm {p}!, {{r8, r9, r10}}",
                    "smlad {s}, r3, r8, {s}",
                    "smlad {s}, r4, r9, {s}",
                    "smlad {s}, r5, r10, {s}",
                    p = inout(reg) p,
                    s = inout(reg) s,
                    in("r0") col[0], in("r1") col[1], in("r2") col[2],
                    in("r3") col[3], in("r4") col[4], in("r5") col[5],
                    out("r8") _, out("r9") _, out("r10") _,
                    options(readonly, nostack),
                );
            }
            *a = s;
        }
    }
    #[cfg(not(all(feature = "arm-dsp", target_arch = "arm")))]
    {
        for (r, a) in acc.iter_mut().take(rows).enumerate() {
            let mut s = *a;
            for i in 0..6 {
                s = smlad_portable(col[i], w[6 * r + i], s);
            }
            *a = s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_and_signs() {
        let a = pack(-3, 7);
        let b = pack(5, -2);
        assert_eq!(smlad(a, b, 100), 100 - 15 - 14);
        assert_eq!(smlad(pack(i16::MIN, 0), pack(i16::MIN, 0), 0), 1 << 30);
        assert_eq!(smlad_portable(pack(255, 255), pack(-127, 127), 1), 1);
    }

    #[test]
    fn kernels_match_the_definition() {
        let a: [u32; 9] = core::array::from_fn(|i| pack(i as i16 * 3 - 7, 100 - i as i16));
        let b: [u32; 12] = core::array::from_fn(|i| pack(-(i as i16), i as i16 * 11 - 40));
        let mut want = 5;
        for i in 0..9 {
            want = smlad_portable(a[i], b[i], want);
        }
        assert_eq!(dot3s(&a, &b, 5), want);
        assert_eq!(dot3s(&a[..2], &b, 5), 5); // no whole group
        let col: [u32; 6] = core::array::from_fn(|i| a[i]);
        let mut acc = [1, 2];
        rows6(&col, &b, &mut acc);
        for (r, got) in acc.iter().enumerate() {
            let mut s = r as i32 + 1;
            for i in 0..6 {
                s = smlad_portable(col[i], b[6 * r + i], s);
            }
            assert_eq!(*got, s);
        }
    }
}
