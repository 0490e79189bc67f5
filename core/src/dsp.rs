//! Two 16-bit multiply-accumulates at once, for the int8 engine's inner
//! loops ([`crate::dqn`]).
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
}
