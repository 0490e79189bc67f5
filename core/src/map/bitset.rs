//! A fixed-capacity bit set over cell indices.
//!
//! Out-of-range indices read as `false` and writes to them are ignored, so no
//! index can panic.

/// `W * 32` bits stored in `W` words.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub struct BitSet<const W: usize> {
    words: [u32; W],
}

impl<const W: usize> Default for BitSet<W> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const W: usize> BitSet<W> {
    /// Capacity in bits.
    pub const CAPACITY: usize = W * 32;

    /// An empty set.
    pub const fn new() -> Self {
        Self { words: [0; W] }
    }

    /// Whether bit `i` is set; `false` for `i` out of range.
    #[inline]
    pub fn get(&self, i: usize) -> bool {
        match self.words.get(i / 32) {
            Some(w) => (w >> (i % 32)) & 1 == 1,
            None => false,
        }
    }

    /// Set bit `i` to `value`; ignored for `i` out of range.
    #[inline]
    pub fn set(&mut self, i: usize, value: bool) {
        if let Some(w) = self.words.get_mut(i / 32) {
            let m = 1u32 << (i % 32);
            if value {
                *w |= m;
            } else {
                *w &= !m;
            }
        }
    }

    /// Bits `i`, `i + 1` and `i + 2` as bits 0, 1 and 2 (out of range
    /// reads as unset): three neighbouring cells of a row in one read.
    #[inline]
    pub fn window3(&self, i: usize) -> u32 {
        let (wi, b) = (i / 32, i % 32);
        let lo = self.words.get(wi).copied().unwrap_or(0) as u64;
        let hi = self.words.get(wi + 1).copied().unwrap_or(0) as u64;
        (((hi << 32 | lo) >> b) & 0b111) as u32
    }

    /// Clear every bit.
    pub fn clear(&mut self) {
        self.words.fill(0);
    }

    /// Number of set bits.
    pub fn count(&self) -> usize {
        self.bits().count()
    }

    /// Set bits in increasing order.
    pub fn iter(&self) -> impl Iterator<Item = usize> + '_ {
        self.bits().iter()
    }

    /// A borrowed, capacity-free view of the words.
    pub fn bits(&self) -> Bits<'_> {
        Bits(&self.words)
    }
}

/// A borrowed bit set: the words of a [`BitSet`] of any capacity, read-only.
/// Algorithms take this instead of `&BitSet<W>`, so they carry no capacity.
#[derive(Clone, Copy, Debug)]
pub struct Bits<'a>(pub &'a [u32]);

impl<'a> Bits<'a> {
    /// Whether bit `i` is set; `false` for `i` out of range.
    #[inline]
    pub fn get(self, i: usize) -> bool {
        match self.0.get(i / 32) {
            Some(w) => (w >> (i % 32)) & 1 == 1,
            None => false,
        }
    }

    /// Number of set bits.
    pub fn count(self) -> usize {
        self.0.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// Set bits at or after `start`, in increasing order.
    pub fn iter_from(self, start: usize) -> impl Iterator<Item = usize> + 'a {
        let first = start / 32;
        let head = if start.is_multiple_of(32) {
            !0u32
        } else {
            !0u32 << (start % 32)
        };
        self.0
            .iter()
            .enumerate()
            .skip(first)
            .flat_map(move |(wi, &w)| {
                let mut rest = if wi == first { w & head } else { w };
                core::iter::from_fn(move || {
                    if rest == 0 {
                        None
                    } else {
                        let b = rest.trailing_zeros() as usize;
                        rest &= rest - 1;
                        Some(wi * 32 + b)
                    }
                })
            })
    }

    /// Set bits in increasing order.
    pub fn iter(self) -> impl Iterator<Item = usize> + 'a {
        self.iter_from(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_get_count_iter() {
        let mut b = BitSet::<3>::new();
        for i in [0, 31, 32, 70, 95] {
            b.set(i, true);
        }
        b.set(200, true); // ignored
        assert!(b.get(70) && !b.get(69) && !b.get(200));
        assert_eq!(b.count(), 5);
        let v: heapless::Vec<usize, 8> = b.iter().collect();
        assert_eq!(v.as_slice(), &[0, 31, 32, 70, 95]);
        b.set(31, false);
        assert_eq!(b.count(), 4);
    }
}
