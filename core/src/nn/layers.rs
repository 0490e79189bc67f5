//! The int8 engine's layers as it runs them (Sec. III-C c's trunk): the
//! requantisation, layer 0 over lane words split from the input bytes, and
//! layers 1–5 as 3×3 convolutions in place over the half-resolution
//! buffer. Both compute the integers of [`crate::nn::reference`]'s plain
//! loops (integer sums do not depend on order), faster: 16-bit lanes, two
//! multiply-accumulates per instruction in the kernels of
//! [`crate::nn::kernels`].

use crate::nn::arch::*;
use crate::nn::demand::HalfMask;
use crate::nn::format::{le_i32, LayerRecord};
use crate::nn::kernels::{dot3x2, dot3x3, pack, word_at};

/// Bias, requantisation multiplier and shift per output channel.
///
/// Every shift of the committed networks is at least 33, and then
/// `(acc · m + 2^(s−1)) >> s` equals `(hi + 2^(s−33)) >> (s − 32)` with `hi
/// = (acc · m) >> 32` (the product's high word, one `SMULL`): the low word
/// and the rounding bit below it cannot carry into the quotient. A layer
/// with a smaller shift takes [`requantize`] itself.
struct Requant {
    cout: usize,
    bias: [i32; CM],
    mult: [i32; CM],
    shift: [u8; CM],
    /// `2^(s−33)` and `s − 32` per output, for the high-word form.
    add: [i32; CM],
    sh: [u32; CM],
    /// Every shift is at least 33.
    fast: bool,
}

impl Requant {
    fn new(l: &LayerRecord<'_>) -> Self {
        let cout = (l.cout as usize).min(CM);
        let mut r = Requant {
            cout,
            bias: [0; CM],
            mult: [0; CM],
            shift: [0; CM],
            add: [0; CM],
            sh: [0; CM],
            fast: true,
        };
        for o in 0..cout {
            r.bias[o] = le_i32(l.bias, o);
            r.mult[o] = le_i32(l.multiplier, o);
            let s = l.shift[o];
            r.shift[o] = s;
            if (33..=62).contains(&s) {
                r.add[o] = 1 << (s - 33);
                r.sh[o] = s as u32 - 32;
            } else {
                r.fast = false;
            }
        }
        r
    }

    #[inline(always)]
    fn out(&self, o: usize, acc: i32) -> i8 {
        if self.fast {
            let hi = ((acc as i64 * self.mult[o] as i64) >> 32) as i32;
            ((hi + self.add[o]) >> self.sh[o]).clamp(0, 127) as i8
        } else {
            requantize(acc, self.mult[o], self.shift[o], 0, 127)
        }
    }
}

/// Lane word of channels `(lo, hi)` of tap `t` of output `o` of a 3×3 layer
/// with `cin` inputs (channels at or past `cin` read as zero weights).
fn lane_weight(l: &LayerRecord<'_>, cin: usize, o: usize, t: usize, lo: usize, hi: usize) -> u32 {
    let wt = |ci: usize| -> i16 {
        if ci < cin {
            l.weights[(o * cin + ci) * 9 + t] as i8 as i16
        } else {
            0
        }
    };
    pack(wt(lo), wt(hi))
}

/// Most lane words of a layer-0 column (five channels: three pairs per tap).
const L0_WORDS: usize = 27;

/// Layer 0's weights, packed for [`dot3x3`] / [`dot3x2`]: the column of a
/// pixel is, per tap, for 4 input channels one input word split into two
/// lane words (bytes 0, 2 and 1, 3, as in [`conv_in_place`]), for 5
/// channels three i16 channel pairs; outputs 0–2 and 3–5 are triples,
/// 6–7 a pair, each interleaved by groups of three column words.
pub(super) struct Layer0 {
    cin: usize,
    w: [u32; C0 * L0_WORDS],
    rq: Requant,
    /// Each output's value over an all-zero neighbourhood (its bias).
    at_bias: [i8; CM],
}

impl Layer0 {
    pub(super) fn new(l: &LayerRecord<'_>, cin: usize) -> Self {
        let rq = Requant::new(l);
        let words = if cin == 4 { 18 } else { 27 };
        let g = words / 3;
        let mut w = [0u32; C0 * L0_WORDS];
        for o in 0..C0.min(rq.cout) {
            for cw in 0..words {
                let word = if cin == 4 {
                    let (t, hi) = (cw / 2, cw % 2);
                    lane_weight(l, cin, o, t, hi, 2 + hi)
                } else {
                    let (t, p) = (cw / 3, cw % 3);
                    lane_weight(l, cin, o, t, 2 * p, 2 * p + 1)
                };
                // Triples at 0 and 9G, the pair at 18G.
                let (base, k, per) = if o < 6 {
                    ((o / 3) * 9 * g, o % 3, 9)
                } else {
                    (18 * g, o - 6, 6)
                };
                w[base + per * (cw / 3) + 3 * k + cw % 3] = word;
            }
        }
        let mut at_bias = [0i8; CM];
        for (o, a) in at_bias.iter_mut().enumerate().take(rq.cout) {
            *a = rq.out(o, rq.bias[o]);
        }
        Layer0 {
            cin,
            w,
            rq,
            at_bias,
        }
    }

    /// Lane words per input pixel: one input word split into two for 4
    /// channels, three channel pairs for 5.
    pub(super) fn lanes(&self) -> usize {
        if self.cin == 4 {
            2
        } else {
            3
        }
    }

    /// Input row `raw` (pixel-major bytes, `iw` pixels) as lane words:
    /// pixel `x` at words `(x + 1)·L … (x + 2)·L` of `split` (`L =`
    /// [`Layer0::lanes`]), and `flags[x + 1]` nonzero if any of its bytes is.
    /// The padding pixels (`0` and past `iw`) are left as they are (zero).
    pub(super) fn split_row(&self, raw: &[i8], iw: usize, split: &mut [u32], flags: &mut [i8]) {
        const LO: u32 = 0x00FF_00FF;
        if self.cin == 4 {
            for x in 0..iw {
                let v = word_at(raw, 4 * x);
                split[2 * x + 2] = v & LO;
                split[2 * x + 3] = (v >> 8) & LO;
                flags[x + 1] = (v != 0) as i8;
            }
        } else {
            let cin = self.cin;
            for x in 0..iw {
                let b = |ci: usize| {
                    if ci < cin {
                        raw[x * cin + ci] as u8 as i16
                    } else {
                        0
                    }
                };
                let (a, c, e) = (pack(b(0), b(1)), pack(b(2), b(3)), pack(b(4), b(5)));
                split[3 * x + 3] = a;
                split[3 * x + 4] = c;
                split[3 * x + 5] = e;
                flags[x + 1] = (a | c | e != 0) as i8;
            }
        }
    }

    /// One output row of layer 0 (3×3, dilation 1, zero padding, ReLU):
    /// `rows` are the input rows above, at and below as lane words
    /// ([`Layer0::split_row`]; an all-zero row off the grid) with their
    /// flags, `ow` the canvas width; outputs for which `need(x)` is false are
    /// skipped. `out`: `ow · C0` bytes.
    ///
    /// Output pixel `x` reads lane words `x·L … (x + 3)·L` of each row, so
    /// its column is three copies; the outputs are dot products of that
    /// column with their weight pairs, three at a time ([`dot3x3`]), and a
    /// neighbourhood of zeros (free space away from walls and candidates)
    /// is its bias. Integer sums do not depend on order, so the outputs
    /// equal the reference's.
    pub(super) fn row(
        &self,
        rows: [&[u32]; 3],
        flags: [&[i8]; 3],
        ow: usize,
        need: impl Fn(usize) -> bool,
        out: &mut [i8],
    ) {
        if self.cin == 4 {
            self.row_g::<2, 6>(rows, flags, ow, need, out)
        } else {
            self.row_g::<3, 9>(rows, flags, ow, need, out)
        }
    }

    fn row_g<const L: usize, const G: usize>(
        &self,
        rows: [&[u32]; 3],
        flags: [&[i8]; 3],
        ow: usize,
        need: impl Fn(usize) -> bool,
        out: &mut [i8],
    ) {
        const { assert!(G == 3 * L) };
        let rq = &self.rq;
        let mut col = [0u32; L0_WORDS];
        let (w0, rest) = self.w.split_at(9 * G);
        let (w1, w2) = rest.split_at(9 * G);
        let [f0, f1, f2] = flags;
        let v = |p: usize| f0[p] | f1[p] | f2[p];
        let (mut va, mut vb) = (v(0), v(1));
        for c in 0..ow {
            let vc = v(c + 2);
            let any = va | vb | vc;
            (va, vb) = (vb, vc);
            if !need(c) {
                continue;
            }
            let px = c * C0;
            let o = &mut out[px..px + C0];
            if any == 0 {
                o.copy_from_slice(&self.at_bias[..C0]);
                continue;
            }
            for (ky, row) in rows.iter().enumerate() {
                col[ky * G..(ky + 1) * G].copy_from_slice(&row[c * L..c * L + G]);
            }
            let b = &rq.bias;
            let [a0, a1, a2] = dot3x3::<G>(&col, w0, [b[0], b[1], b[2]]);
            let [a3, a4, a5] = dot3x3::<G>(&col, w1, [b[3], b[4], b[5]]);
            let [a6, a7] = dot3x2::<G>(&col, w2, [b[6], b[7]]);
            for (k, a) in [a0, a1, a2, a3, a4, a5, a6, a7].into_iter().enumerate() {
                o[k] = rq.out(k, a);
            }
        }
    }
}

/// A 3×3 convolution with zero padding, dilation `d`, ReLU and
/// requantisation, in place over the half-resolution buffer `t` (`CM`
/// bytes per pixel, of which the input uses the first `4·Q`), with `ring`
/// ([`ring_rows`] rows) holding the input rows already overwritten. Layers
/// 1–5 (`G = 6·Q` groups of three column words). Outputs not in `need` are
/// skipped (they keep the input's bytes, which no later layer reads).
///
/// Activations are ReLU outputs in `[0, 127]`, so a word's four bytes split
/// into two words of 16-bit lanes by masking: bytes 0 and 2 (`x &
/// 0x00FF00FF`) and bytes 1 and 3 (`(x >> 8) & 0x00FF00FF`). A pixel's
/// column is its nine taps' `2·Q` lane words (zeros for a tap off the
/// grid), and the weights are packed in the same lane order, three outputs
/// interleaved by groups of three words; each triple of outputs is one
/// unrolled kernel call ([`dot3x3`]).
// Not inlined: its ~3 KiB of packed weights and column would otherwise
// stay in its caller's frame while the next layer's call runs.
#[inline(never)]
pub(super) fn conv_in_place<const Q: usize, const G: usize>(
    t: &mut [i8],
    ring: &mut [i8],
    (hh, hw): (usize, usize),
    l: &LayerRecord<'_>,
    d: usize,
    need: Option<&HalfMask>,
) {
    const LO: u32 = 0x00FF_00FF;
    const { assert!(G == 6 * Q && CM.is_multiple_of(3)) };
    let cin = 4 * Q;
    let rq = Requant::new(l);
    let cout = rq.cout;
    // wp[(o / 3) · 9G + 9g + 3(o % 3) + j] pairs with column word 3g + j,
    // which is lane word (3g + j) mod 2Q of tap (3g + j) / 2Q.
    let mut wp = [0u32; CM * 54];
    for (o, wo) in l.weights.chunks_exact(cin * 9).enumerate().take(cout) {
        let base = (o / 3) * 9 * G + 3 * (o % 3);
        let (mut g, mut j) = (0, 0);
        for tap in 0..9 {
            for ch in (0..cin).step_by(4) {
                for hi in 0..2 {
                    let w = |c: usize| wo[(ch + hi + c) * 9 + tap] as i8 as i16;
                    wp[base + 9 * g + j] = pack(w(0), w(2));
                    j += 1;
                    if j == 3 {
                        (g, j) = (g + 1, 0);
                    }
                }
            }
        }
    }
    let triples = cout.div_ceil(3);
    let rb = hw * CM;
    let slots = d + 1;
    let mut col = [0u32; 54];
    for r in 0..hh {
        let slot = r % slots;
        ring[slot * rb..(slot + 1) * rb].copy_from_slice(&t[r * rb..(r + 1) * rb]);
        let (head, tail) = t.split_at_mut((r + 1) * rb);
        let out = &mut head[r * rb..];
        let ring = &*ring;
        let above = r
            .checked_sub(d)
            .map(|a| &ring[(a % slots) * rb..(a % slots + 1) * rb]);
        let mid = Some(&ring[slot * rb..(slot + 1) * rb]);
        let below = (r + d < hh).then(|| &tail[(d - 1) * rb..d * rb]);
        let rows = [above, mid, below];
        for c in 0..hw {
            if need.is_some_and(|m| !m.get(r, c)) {
                continue;
            }
            for (ky, row) in rows.iter().enumerate() {
                for kx in 0..3 {
                    let dst = &mut col[(ky * 3 + kx) * 2 * Q..(ky * 3 + kx + 1) * 2 * Q];
                    let cc = (c + kx * d).checked_sub(d).filter(|&v| v < hw);
                    match row.zip(cc) {
                        Some((row, cc)) => {
                            for q in 0..Q {
                                let x = word_at(row, cc * CM + 4 * q);
                                dst[2 * q] = x & LO;
                                dst[2 * q + 1] = (x >> 8) & LO;
                            }
                        }
                        None => dst.iter_mut().for_each(|x| *x = 0),
                    }
                }
            }
            let px = c * CM;
            for tr in 0..triples {
                let o = 3 * tr;
                let b = &rq.bias;
                let acc = dot3x3::<G>(
                    &col,
                    &wp[tr * 9 * G..(tr + 1) * 9 * G],
                    [b[o], b[o + 1], b[o + 2]],
                );
                for (k, a) in acc.into_iter().enumerate() {
                    if o + k < cout {
                        out[px + o + k] = rq.out(o + k, a);
                    }
                }
            }
        }
    }
}
