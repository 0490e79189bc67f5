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

/// The little-endian word of `bytes[i..i + 4]` (one unaligned `LDR` on
/// ARMv7-M; the bytes are read as their bit patterns).
#[inline(always)]
pub fn word_at(bytes: &[i8], i: usize) -> u32 {
    let b = &bytes[i..i + 4];
    // SAFETY: `b` holds 4 bytes (the slice above is bounds-checked), and
    // `read_unaligned` has no alignment requirement.
    u32::from_le(unsafe { core::ptr::read_unaligned(b.as_ptr() as *const u32) })
}

/// The words of `bytes` from its first 4-byte-aligned address on (at most
/// 3 bytes are skipped; the length is rounded down), for the `LDM` kernels.
#[inline]
pub fn words_mut(bytes: &mut [i8]) -> &mut [u32] {
    // SAFETY: every bit pattern is a valid `u32`, and `align_to_mut` only
    // returns a middle part that is aligned and inside `bytes`.
    let (_, words, _) = unsafe { bytes.align_to_mut::<u32>() };
    words
}

/// Three dot products over one column: `acc[k] + Σ_i col[i]·w[…]` for
/// `k < 3`, with `col` of `3·G` lane words and `w` the three outputs'
/// weights interleaved by groups of three words (`w[9g + 3k + j]` pairs
/// with `col[3g + j]`). Fully unrolled: per group one `LDM` of the column
/// and, per output, one `LDM` of weights and three `SMLAD`s, 13
/// instructions for 9 `SMLAD`s.
#[inline(always)]
pub fn dot3x3<const G: usize>(col: &[u32], w: &[u32], acc: [i32; 3]) -> [i32; 3] {
    assert!(col.len() >= 3 * G && w.len() >= 9 * G);
    #[cfg(all(feature = "arm-dsp", target_arch = "arm"))]
    {
        let [mut a, mut b, mut c] = acc;
        if G == 0 {
            return acc;
        }
        // SAFETY: reads 3G words of `col` and 9G of `w` (both checked
        // above), through pointers the asm advances and discards; writes
        // only the declared registers. LDM needs word alignment, which `&[u32]`
        // guarantees.
        unsafe {
            core::arch::asm!(
                ".rept {g}",
                "ldm {cp}!, {{r2, r3, r4}}",
                "ldm {wp}!, {{r5, r8, r9}}",
                "smlad {a}, r2, r5, {a}",
                "smlad {a}, r3, r8, {a}",
                "smlad {a}, r4, r9, {a}",
                "ldm {wp}!, {{r5, r8, r9}}",
                "smlad {b}, r2, r5, {b}",
                "smlad {b}, r3, r8, {b}",
                "smlad {b}, r4, r9, {b}",
                "ldm {wp}!, {{r5, r8, r9}}",
                "smlad {c}, r2, r5, {c}",
                "smlad {c}, r3, r8, {c}",
                "smlad {c}, r4, r9, {c}",
                ".endr",
                g = const G,
                cp = inout(reg) col.as_ptr() => _,
                wp = inout(reg) w.as_ptr() => _,
                a = inout(reg) a,
                b = inout(reg) b,
                c = inout(reg) c,
                out("r2") _, out("r3") _, out("r4") _,
                out("r5") _, out("r8") _, out("r9") _,
                options(readonly, nostack),
            );
        }
        [a, b, c]
    }
    #[cfg(not(all(feature = "arm-dsp", target_arch = "arm")))]
    {
        dot3_portable::<G, 3>(col, w, acc)
    }
}

/// As [`dot3x3`] for two outputs: `w[6g + 3k + j]` pairs with `col[3g + j]`
/// (10 instructions for 6 `SMLAD`s per group).
#[inline(always)]
pub fn dot3x2<const G: usize>(col: &[u32], w: &[u32], acc: [i32; 2]) -> [i32; 2] {
    assert!(col.len() >= 3 * G && w.len() >= 6 * G);
    #[cfg(all(feature = "arm-dsp", target_arch = "arm"))]
    {
        let [mut a, mut b] = acc;
        if G == 0 {
            return acc;
        }
        // SAFETY: as in `dot3x3`: 3G words of `col`, 6G of `w`, registers
        // declared.
        unsafe {
            core::arch::asm!(
                ".rept {g}",
                "ldm {cp}!, {{r2, r3, r4}}",
                "ldm {wp}!, {{r5, r8, r9}}",
                "smlad {a}, r2, r5, {a}",
                "smlad {a}, r3, r8, {a}",
                "smlad {a}, r4, r9, {a}",
                "ldm {wp}!, {{r5, r8, r9}}",
                "smlad {b}, r2, r5, {b}",
                "smlad {b}, r3, r8, {b}",
                "smlad {b}, r4, r9, {b}",
                ".endr",
                g = const G,
                cp = inout(reg) col.as_ptr() => _,
                wp = inout(reg) w.as_ptr() => _,
                a = inout(reg) a,
                b = inout(reg) b,
                out("r2") _, out("r3") _, out("r4") _,
                out("r5") _, out("r8") _, out("r9") _,
                options(readonly, nostack),
            );
        }
        [a, b]
    }
    #[cfg(not(all(feature = "arm-dsp", target_arch = "arm")))]
    {
        dot3_portable::<G, 2>(col, w, acc)
    }
}

/// The definition of [`dot3x3`] and [`dot3x2`] for `R` outputs, without
/// `SMLAD`: `w[3R g + 3k + j]` pairs with `col[3g + j]`.
#[cfg(not(all(feature = "arm-dsp", target_arch = "arm")))]
fn dot3_portable<const G: usize, const R: usize>(
    col: &[u32],
    w: &[u32],
    mut acc: [i32; R],
) -> [i32; R] {
    for g in 0..G {
        for (k, a) in acc.iter_mut().enumerate() {
            for j in 0..3 {
                *a = smlad_portable(col[3 * g + j], w[3 * R * g + 3 * k + j], *a);
            }
        }
    }
    acc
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
        // dot3x3 / dot3x2 against the definition: group g, output k.
        let w: [u32; 18] = core::array::from_fn(|i| pack(i as i16 * 7 - 60, 33 - 5 * i as i16));
        let got = dot3x3::<2>(&a[..6], &w, [1, -2, 3]);
        let got2 = dot3x2::<3>(&a, &w, [4, 5]);
        for k in 0..3 {
            let mut s = [1, -2, 3][k];
            for g in 0..2 {
                for j in 0..3 {
                    s = smlad_portable(a[3 * g + j], w[9 * g + 3 * k + j], s);
                }
            }
            assert_eq!(got[k], s);
        }
        for k in 0..2 {
            let mut s = [4, 5][k];
            for g in 0..3 {
                for j in 0..3 {
                    s = smlad_portable(a[3 * g + j], w[6 * g + 3 * k + j], s);
                }
            }
            assert_eq!(got2[k], s);
        }
    }
}
