//! The int8 inference engine for the Q-network of [`crate::nn::arch`].

use crate::nn::arch::*;
use crate::nn::format::{le_i32, parse, TrainedFor, WeightsError, WeightsRecord};
use crate::nn::kernels::{dot3s, pack, rows6};

/// Why a forward pass could not run.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum EngineError {
    /// Scratch shorter than [`scratch_len`].
    ScratchTooSmall,
    /// Input shorter than `channels × width × height`, or output shorter than
    /// `width × height`.
    BadBuffer,
    /// A zero-sized grid.
    EmptyGrid,
}

impl core::fmt::Display for EngineError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            EngineError::ScratchTooSmall => {
                "the int8 scratch buffer is smaller than the grid needs"
            }
            EngineError::BadBuffer => "an input or output buffer does not match the grid size",
            EngineError::EmptyGrid => "the grid has no cells",
        })
    }
}

impl core::error::Error for EngineError {}

/// A validated int8 network over borrowed weight bytes.
#[derive(Clone, Copy, Debug)]
pub struct Int8Net<'a> {
    rec: WeightsRecord<'a>,
    variant: Variant,
    crc: u32,
}

impl<'a> Int8Net<'a> {
    /// Parse and validate a weights file (see [`crate::nn::format`]).
    pub fn from_bytes(bytes: &'a [u8]) -> Result<Self, WeightsError> {
        let rec = parse(bytes)?;
        let variant = Variant::from_channels(rec.channels as usize)
            .ok_or(WeightsError::BadVariant(rec.channels))?;
        // `parse` checked the trailer, so the file has at least 4 bytes.
        let t = &bytes[bytes.len() - 4..];
        let crc = u32::from_le_bytes([t[0], t[1], t[2], t[3]]);
        Ok(Self { rec, variant, crc })
    }

    /// The file's CRC-32 trailer: the identity the wire protocol's
    /// `Config::weights_crc` names a network by.
    pub fn crc(&self) -> u32 {
        self.crc
    }

    /// The variant.
    pub fn variant(&self) -> Variant {
        self.variant
    }

    /// What the network was trained for (world name, map digest).
    pub fn trained_for(&self) -> TrainedFor<'a> {
        self.rec.trained_for
    }

    /// The record.
    pub fn record(&self) -> &WeightsRecord<'a> {
        &self.rec
    }

    /// Scale of the output accumulators: `Q ≈ acc · q_scale()`.
    pub fn q_scale(&self) -> f32 {
        self.rec.scales[LAYERS - 1]
    }

    /// Dense forward pass. `input`: `C_in` planes of `width × height` bytes
    /// (`x · 255`), channel-major; `q`: `width × height` i32 Q accumulators.
    pub fn forward(
        &self,
        input: &[u8],
        width: usize,
        height: usize,
        scratch: &mut [i8],
        q: &mut [i32],
    ) -> Result<(), EngineError> {
        let n = width * height;
        if q.len() < n {
            return Err(EngineError::BadBuffer);
        }
        self.trunk(input, width, height, scratch, None)?;
        for (cell, out) in q.iter_mut().enumerate().take(n) {
            *out = self.head(scratch, width, height, cell);
        }
        Ok(())
    }

    /// Q accumulators at `cells` only: `q[i]` for `cells[i]`. Every layer
    /// computes only the outputs the head at those cells depends on (layer
    /// 5 at the cells' half-resolution pixels, layer 4 at their dilated
    /// taps, and so on down), and the 1×1 head runs only at the cells, so a
    /// decision over a few dozen centroids skips the head's 0.71 M MACs and
    /// most of the last dilated layers. The values equal
    /// [`Int8Net::forward`]'s at those cells. A cell off the grid is an
    /// error.
    pub fn forward_cells(
        &self,
        input: &[u8],
        width: usize,
        height: usize,
        scratch: &mut [i8],
        cells: &[u16],
        q: &mut [i32],
    ) -> Result<(), EngineError> {
        let n = width * height;
        if q.len() < cells.len() || cells.iter().any(|&c| c as usize >= n) {
            return Err(EngineError::BadBuffer);
        }
        self.trunk(input, width, height, scratch, Some(cells))?;
        for (out, &cell) in q.iter_mut().zip(cells) {
            *out = self.head(scratch, width, height, cell as usize);
        }
        Ok(())
    }

    /// The buffer checks every pass makes: a non-empty grid, `C_in` input
    /// planes, enough scratch.
    fn check(
        &self,
        input: &[u8],
        width: usize,
        height: usize,
        scratch: &[i8],
    ) -> Result<(), EngineError> {
        let cin = self.variant.channels();
        if width == 0 || height == 0 {
            return Err(EngineError::EmptyGrid);
        }
        if input.len() < cin * width * height {
            return Err(EngineError::BadBuffer);
        }
        if scratch.len() < scratch_len(cin, width, height) {
            return Err(EngineError::ScratchTooSmall);
        }
        Ok(())
    }

    /// Layers 0–5 into `scratch`: layer 0's output (full canvas) first, then
    /// two half-resolution buffers, of which the second holds layer 5.
    fn trunk(
        &self,
        input: &[u8],
        width: usize,
        height: usize,
        scratch: &mut [i8],
        cells: Option<&[u16]>,
    ) -> Result<(), EngineError> {
        self.check(input, width, height, scratch)?;
        let cin = self.variant.channels();
        let n = width * height;
        let (we, he) = canvas(width, height);
        let full = we * he;
        let (hw, hh) = (we / 2, he / 2);
        let half = hw * hh;
        let l = &self.rec.layers;
        // Which outputs each layer must produce for the head at `cells`
        // (all of them for a dense map): layer 5 at the cells' half-res
        // pixels, each earlier layer at the taps of the next one's, layer 0
        // under the pooled pixels layer 1 reads and at the cells themselves.
        // Skipped outputs are never read, so the Q values are unchanged.
        let mut masks = [HalfMask::EMPTY; 6];
        let mut m0 = FullMask::EMPTY;
        let sparse = match cells {
            Some(cells) if half <= HalfMask::BITS && full <= FullMask::BITS => {
                for &cell in cells {
                    let (r, c) = (cell as usize / width, cell as usize % width);
                    masks[5].set((r / 2) * hw + c / 2);
                }
                for k in (1..5).rev() {
                    masks[k] = masks[k + 1].dilate(hh, hw, DILATIONS[k]);
                }
                let pooled = masks[1].dilate(hh, hw, DILATIONS[0]);
                for p in 0..half {
                    if pooled.get(p) {
                        let (r, c) = (p / hw, p % hw);
                        for (dr, dc) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                            m0.set((2 * r + dr) * we + 2 * c + dc);
                        }
                    }
                }
                for &cell in cells {
                    let (r, c) = (cell as usize / width, cell as usize % width);
                    m0.set(r * we + c);
                }
                true
            }
            _ => false,
        };
        let need = |k: usize| sparse.then_some(&masks[k]);
        let n0 = sparse.then_some(&m0);
        // Activations are stored pixel-major (all channels of a pixel
        // together: `C0` bytes per pixel on the canvas, `CM` at half
        // resolution), so a tap's channels are whole 32-bit words.
        let (a0, rest) = scratch.split_at_mut(C0 * full);
        if cin == 4 {
            // The four input planes, transposed to one word per pixel in the
            // half-resolution buffers (free until layer 1; 6·full ≥ 4·n).
            let tin = &mut rest[..4 * n];
            for (i, px) in tin.chunks_exact_mut(4).enumerate() {
                for (ch, b) in px.iter_mut().enumerate() {
                    *b = input[ch * n + i] as i8;
                }
            }
            conv3x3_in4(tin, (height, width), (he, we), &l[0], n0, a0);
        } else {
            conv3x3_cp::<3>(input, cin, (height, width), (he, we), &l[0], 1, n0, a0);
        }
        let (ha, rest) = rest.split_at_mut(CM * half);
        let hb = &mut rest[..CM * half];
        // 2x2 max-pool into ha (C0 bytes per pixel).
        for r in 0..hh {
            for c in 0..hw {
                let p = |dr: usize, dc: usize| ((2 * r + dr) * we + 2 * c + dc) * C0;
                let (p00, p01, p10, p11) = (p(0, 0), p(0, 1), p(1, 0), p(1, 1));
                let o = (r * hw + c) * C0;
                for ch in 0..C0 {
                    let a = a0[p00 + ch].max(a0[p01 + ch]);
                    ha[o + ch] = a.max(a0[p10 + ch]).max(a0[p11 + ch]);
                }
            }
        }
        let hs = (hh, hw);
        conv3x3_words::<{ C0 / 4 }, 32>(ha, hs, hs, &l[1], DILATIONS[0], need(1), hb);
        conv3x3_words::<{ CM / 4 }, 32>(hb, hs, hs, &l[2], DILATIONS[1], need(2), ha);
        conv3x3_words::<{ CM / 4 }, 32>(ha, hs, hs, &l[3], DILATIONS[2], need(3), hb);
        conv3x3_words::<{ CM / 4 }, 32>(hb, hs, hs, &l[4], DILATIONS[3], need(4), ha);
        conv3x3_words::<{ CM / 4 }, 32>(ha, hs, hs, &l[5], DILATIONS[4], need(5), hb);
        Ok(())
    }

    /// Layers 6–7 at one cell, from the trunk in `scratch`: a 1×1 conv over
    /// [layer 0 (8), upsampled layer 5 (12)], then a 1×1 conv to Q.
    fn head(&self, scratch: &[i8], width: usize, height: usize, cell: usize) -> i32 {
        let (we, he) = canvas(width, height);
        let full = we * he;
        let (hw, hh) = (we / 2, he / 2);
        let half = hw * hh;
        let (r, c) = (cell / width, cell % width);
        let hb = &scratch[C0 * full + CM * half..];
        let mut f = [0i8; C0 + CM];
        let at0 = (r * we + c) * C0;
        f[..C0].copy_from_slice(&scratch[at0..at0 + C0]);
        let at5 = ((r / 2) * hw + c / 2) * CM;
        f[C0..].copy_from_slice(&hb[at5..at5 + CM]);
        let (l6, l7) = (&self.rec.layers[6], &self.rec.layers[7]);
        let mut acc7 = le_i32(l7.bias, 0);
        for (o, w7) in l7.weights.iter().enumerate().take(CH) {
            let mut acc = le_i32(l6.bias, o);
            let w = &l6.weights[o * (C0 + CM)..(o + 1) * (C0 + CM)];
            for (wi, xi) in w.iter().zip(f.iter()) {
                acc += (*wi as i8) as i32 * *xi as i32;
            }
            let h = requantize(acc, le_i32(l6.multiplier, o), l6.shift[o], 0, 127);
            acc7 += (*w7 as i8) as i32 * h as i32;
        }
        let _ = hh;
        acc7
    }

    /// The reference forward pass: the architecture's loops written out
    /// plainly, one multiply-accumulate at a time. [`Int8Net::forward`]
    /// computes the same integers faster; a test holds them equal.
    pub fn forward_reference(
        &self,
        input: &[u8],
        width: usize,
        height: usize,
        scratch: &mut [i8],
        q: &mut [i32],
    ) -> Result<(), EngineError> {
        self.check(input, width, height, scratch)?;
        let cin = self.variant.channels();
        if q.len() < width * height {
            return Err(EngineError::BadBuffer);
        }
        let (we, he) = canvas(width, height);
        let full = we * he;
        let (hw, hh) = (we / 2, he / 2);
        let half = hw * hh;
        let (a0, rest) = scratch.split_at_mut(C0 * full);
        let (ha, rest) = rest.split_at_mut(CM * half);
        let hb = &mut rest[..CM * half];
        let l = &self.rec.layers;
        conv3x3_reference(input, cin, (height, width), (he, we), &l[0], 1, a0);
        // 2x2 max-pool into ha (first C0 planes).
        for ch in 0..C0 {
            for r in 0..hh {
                for c in 0..hw {
                    let p = |dr: usize, dc: usize| a0[ch * full + (2 * r + dr) * we + 2 * c + dc];
                    ha[ch * half + r * hw + c] = p(0, 0).max(p(0, 1)).max(p(1, 0)).max(p(1, 1));
                }
            }
        }
        conv3x3_reference(ha, C0, (hh, hw), (hh, hw), &l[1], DILATIONS[0], hb);
        conv3x3_reference(hb, CM, (hh, hw), (hh, hw), &l[2], DILATIONS[1], ha);
        conv3x3_reference(ha, CM, (hh, hw), (hh, hw), &l[3], DILATIONS[2], hb);
        conv3x3_reference(hb, CM, (hh, hw), (hh, hw), &l[4], DILATIONS[3], ha);
        conv3x3_reference(ha, CM, (hh, hw), (hh, hw), &l[5], DILATIONS[4], hb);
        // Head: 1x1 over [a0 (8), upsampled hb (12)], then 1x1 to Q.
        let (l6, l7) = (&l[6], &l[7]);
        let mut f = [0i8; C0 + CM];
        let mut h1 = [0i8; CH];
        for r in 0..height {
            for c in 0..width {
                for ch in 0..C0 {
                    f[ch] = a0[ch * full + r * we + c];
                }
                for ch in 0..CM {
                    f[C0 + ch] = hb[ch * half + (r / 2) * hw + c / 2];
                }
                for (o, h) in h1.iter_mut().enumerate() {
                    let mut acc = le_i32(l6.bias, o);
                    let w = &l6.weights[o * (C0 + CM)..(o + 1) * (C0 + CM)];
                    for (wi, xi) in w.iter().zip(f.iter()) {
                        acc += (*wi as i8) as i32 * *xi as i32;
                    }
                    *h = requantize(acc, le_i32(l6.multiplier, o), l6.shift[o], 0, 127);
                }
                let mut acc = le_i32(l7.bias, 0);
                for (wi, xi) in l7.weights.iter().zip(h1.iter()) {
                    acc += (*wi as i8) as i32 * *xi as i32;
                }
                q[r * width + c] = acc;
            }
        }
        Ok(())
    }
}

/// A bit per pixel of a layer's output, `32·W` pixels at most (larger
/// grids run densely).
#[derive(Clone, Copy)]
struct Mask<const W: usize>([u32; W]);

/// Half-resolution layers: up to 1024 pixels (a 64 × 64 grid).
type HalfMask = Mask<32>;
/// Layer 0 on the canvas: up to 2304 pixels (a 48 × 48 grid).
type FullMask = Mask<72>;

impl<const W: usize> Mask<W> {
    const BITS: usize = 32 * W;
    const EMPTY: Self = Mask([0; W]);

    fn get(&self, i: usize) -> bool {
        self.0.get(i / 32).is_some_and(|w| w & (1 << (i % 32)) != 0)
    }

    fn set(&mut self, i: usize) {
        if let Some(w) = self.0.get_mut(i / 32) {
            *w |= 1 << (i % 32);
        }
    }

    /// The pixels a 3×3 convolution with dilation `d` reads to produce the
    /// pixels of `self` on an `h × w` layer.
    fn dilate(&self, h: usize, w: usize, d: usize) -> Self {
        let mut out = Self::EMPTY;
        for p in 0..h * w {
            if !self.get(p) {
                continue;
            }
            let (r, c) = (p / w, p % w);
            for ky in 0..3 {
                let Some(rr) = (r + ky * d).checked_sub(d).filter(|&v| v < h) else {
                    continue;
                };
                for kx in 0..3 {
                    if let Some(cc) = (c + kx * d).checked_sub(d).filter(|&v| v < w) {
                        out.set(rr * w + cc);
                    }
                }
            }
        }
        out
    }
}

/// Layer 0 over the input planes (channel-major bytes) with `cin ≤ 2·P`
/// channels in `P` two-lane words: a 3×3 convolution with zero padding,
/// dilation `d`, ReLU and requantisation, written pixel-major (`cout` bytes
/// per pixel). Used for the 5-channel variant ([`conv3x3_in4`] takes the
/// 4-channel one); the plain loops are [`conv3x3_reference`].
///
/// Per output pixel, the nine taps' input values are gathered once into a
/// column of i16 pairs (`im2col`, zeros outside the input), and every output
/// channel is a dot product of that column with its i16 weight pairs
/// ([`crate::nn::kernels::dot3s`]). Zero columns add nothing, and integer sums do not depend on
/// order, so the outputs equal the reference's (a test in
/// `tests/tests/quant.rs` checks).
#[allow(clippy::too_many_arguments)]
fn conv3x3_cp<const P: usize>(
    input: &[u8],
    cin: usize,
    (ih, iw): (usize, usize),
    (oh, ow): (usize, usize),
    l: &crate::nn::format::LayerRecord<'_>,
    d: usize,
    need: Option<&FullMask>,
    out: &mut [i8],
) {
    let cout = (l.cout as usize).min(CM);
    let plane = ih * iw;
    let wt = |o: usize, ci: usize, t: usize| -> i16 {
        if ci < cin {
            l.weights[(o * cin + ci) * 9 + t] as i8 as i16
        } else {
            0
        }
    };
    // Weights as i16 pairs, [o][tap][channel pair].
    let mut w = [[[0u32; P]; 9]; CM];
    for (o, wo) in w.iter_mut().enumerate().take(cout) {
        for (t, wtap) in wo.iter_mut().enumerate() {
            for (p, x) in wtap.iter_mut().enumerate() {
                *x = pack(wt(o, 2 * p, t), wt(o, 2 * p + 1, t));
            }
        }
    }
    let mut bias = [0i32; CM];
    let mut mult = [0i32; CM];
    for o in 0..cout {
        bias[o] = le_i32(l.bias, o);
        mult[o] = le_i32(l.multiplier, o);
    }
    let at = |ci: usize, src: usize| -> i16 {
        if ci < cin {
            input[ci * plane + src] as i16
        } else {
            0
        }
    };
    // All nine taps every time: a tap outside the input is a zero column
    // (this layer runs at full resolution with dilation 1, so only the
    // border pixels have any).
    let mut col = [[0u32; P]; 9];
    let mut acc = [0i32; CM];
    for r in 0..oh {
        for c in 0..ow {
            if need.is_some_and(|m| !m.get(r * ow + c)) {
                continue;
            }
            for ky in 0..3 {
                let rr = (r + ky * d).checked_sub(d).filter(|&v| v < ih);
                for kx in 0..3 {
                    let cc = (c + kx * d).checked_sub(d).filter(|&v| v < iw);
                    let tap = &mut col[ky * 3 + kx];
                    match (rr, cc) {
                        (Some(rr), Some(cc)) => {
                            let src = rr * iw + cc;
                            for (p, x) in tap.iter_mut().enumerate() {
                                *x = pack(at(2 * p, src), at(2 * p + 1, src));
                            }
                        }
                        _ => *tap = [0; P],
                    }
                }
            }
            let cf = col.as_flattened();
            for (o, (a, wo)) in acc.iter_mut().zip(w.iter()).enumerate().take(cout) {
                *a = dot3s(cf, wo.as_flattened(), bias[o]);
            }
            let px = (r * ow + c) * cout;
            for o in 0..cout {
                out[px + o] = requantize(acc[o], mult[o], l.shift[o], 0, 127);
            }
        }
    }
}

/// 3×3 convolution with zero padding, dilation `d`, ReLU and
/// requantisation over pixel-major activations of `4·Q` channels (`Q` words
/// per pixel; input `ih × iw`, output `oh × ow`, reading zeros outside the
/// input), to `cout` channels per pixel. Layers 1–5, and layer 0 for the
/// 4-channel input once transposed to pixel-major bytes.
///
/// Activations are ReLU outputs in `[0, 127]` (input bytes: `[0, 255]`),
/// both non-negative, so a word's four bytes split
/// into two words of 16-bit lanes by masking: bytes 0 and 2 (`x & 0x00FF00FF`)
/// and bytes 1 and 3 (`(x >> 8) & 0x00FF00FF`). The weights are packed in
/// the same lane order; each output is then a dot product over the valid
/// taps' `2·Q` lane words.
fn conv3x3_words<const Q: usize, const MW: usize>(
    input: &[i8],
    (ih, iw): (usize, usize),
    (oh, ow): (usize, usize),
    l: &crate::nn::format::LayerRecord<'_>,
    d: usize,
    need: Option<&Mask<MW>>,
    out: &mut [i8],
) {
    const LO: u32 = 0x00FF_00FF;
    let cin = 4 * Q;
    let cout = (l.cout as usize).min(CM);
    let wt =
        |o: usize, ci: usize, t: usize| -> i16 { l.weights[(o * cin + ci) * 9 + t] as i8 as i16 };
    // [tap][o][2q]: lanes (4q, 4q+2), then (4q+1, 4q+3); words past 2Q are
    // zero (layer 1 has 8 channels, 4 words of 6).
    let mut wp = [[[0u32; 6]; CM]; 9];
    for (t, wtap) in wp.iter_mut().enumerate() {
        for (o, wo) in wtap.iter_mut().enumerate().take(cout) {
            for q in 0..Q {
                wo[2 * q] = pack(wt(o, 4 * q, t), wt(o, 4 * q + 2, t));
                wo[2 * q + 1] = pack(wt(o, 4 * q + 1, t), wt(o, 4 * q + 3, t));
            }
        }
    }
    let mut bias = [0i32; CM];
    let mut mult = [0i32; CM];
    for o in 0..cout {
        bias[o] = le_i32(l.bias, o);
        mult[o] = le_i32(l.multiplier, o);
    }
    let mut col = [[0u32; 6]; 9];
    let mut taps = [0usize; 9];
    let mut acc = [0i32; CM];
    for r in 0..oh {
        for c in 0..ow {
            if need.is_some_and(|m| !m.get(r * ow + c)) {
                continue;
            }
            let mut nt = 0;
            for ky in 0..3 {
                let Some(rr) = (r + ky * d).checked_sub(d).filter(|&v| v < ih) else {
                    continue;
                };
                for kx in 0..3 {
                    let Some(cc) = (c + kx * d).checked_sub(d).filter(|&v| v < iw) else {
                        continue;
                    };
                    let at = rr * iw + cc;
                    let src = &input[at * cin..(at + 1) * cin];
                    for (q, x) in src.chunks_exact(4).enumerate() {
                        let x =
                            u32::from_le_bytes([x[0] as u8, x[1] as u8, x[2] as u8, x[3] as u8]);
                        col[nt][2 * q] = x & LO;
                        col[nt][2 * q + 1] = (x >> 8) & LO;
                    }
                    taps[nt] = ky * 3 + kx;
                    nt += 1;
                }
            }
            // Tap by tap: the tap's lane words stay in registers while every
            // output channel accumulates its dot product with them.
            acc[..cout].copy_from_slice(&bias[..cout]);
            for (k, &t) in taps.iter().enumerate().take(nt) {
                rows6(&col[k], wp[t.min(8)].as_flattened(), &mut acc[..cout]);
            }
            let px = (r * ow + c) * cout;
            for o in 0..cout {
                out[px + o] = requantize(acc[o], mult[o], l.shift[o], 0, 127);
            }
        }
    }
}

/// Layer 0 for four input channels, transposed to one word per pixel: a
/// 3×3 convolution (dilation 1) with zero padding, ReLU and requantisation,
/// to `cout` bytes per output pixel. Each tap is one input word split into
/// two lane words (bytes 0, 2 and 1, 3, as in [`conv3x3_words`]); all nine
/// taps (zero outside the input) make an 18-word column, and each output
/// is one [`crate::nn::kernels::dot3s`] over it.
fn conv3x3_in4(
    input: &[i8],
    (ih, iw): (usize, usize),
    (oh, ow): (usize, usize),
    l: &crate::nn::format::LayerRecord<'_>,
    need: Option<&FullMask>,
    out: &mut [i8],
) {
    const LO: u32 = 0x00FF_00FF;
    let cout = (l.cout as usize).min(CM);
    let wt =
        |o: usize, ci: usize, t: usize| -> i16 { l.weights[(o * 4 + ci) * 9 + t] as i8 as i16 };
    let mut w = [[0u32; 18]; CM];
    for (o, wo) in w.iter_mut().enumerate().take(cout) {
        for t in 0..9 {
            wo[2 * t] = pack(wt(o, 0, t), wt(o, 2, t));
            wo[2 * t + 1] = pack(wt(o, 1, t), wt(o, 3, t));
        }
    }
    let mut bias = [0i32; CM];
    let mut mult = [0i32; CM];
    for o in 0..cout {
        bias[o] = le_i32(l.bias, o);
        mult[o] = le_i32(l.multiplier, o);
    }
    let mut at_bias = [0i8; CM];
    for o in 0..cout {
        at_bias[o] = requantize(bias[o], mult[o], l.shift[o], 0, 127);
    }
    let mut col = [0u32; 18];
    for r in 0..oh {
        for c in 0..ow {
            if need.is_some_and(|m| !m.get(r * ow + c)) {
                continue;
            }
            for ky in 0..3 {
                let rr = (r + ky).checked_sub(1).filter(|&v| v < ih);
                for kx in 0..3 {
                    let cc = (c + kx).checked_sub(1).filter(|&v| v < iw);
                    let x = match (rr, cc) {
                        (Some(rr), Some(cc)) => {
                            let a = (rr * iw + cc) * 4;
                            let b = &input[a..a + 4];
                            u32::from_le_bytes([b[0] as u8, b[1] as u8, b[2] as u8, b[3] as u8])
                        }
                        _ => 0,
                    };
                    let t = ky * 3 + kx;
                    col[2 * t] = x & LO;
                    col[2 * t + 1] = (x >> 8) & LO;
                }
            }
            let px = (r * ow + c) * cout;
            if col.iter().all(|&x| x == 0) {
                // Nothing around this pixel (free space away from walls and
                // candidates): every output is its bias, requantised.
                out[px..px + cout].copy_from_slice(&at_bias[..cout]);
                continue;
            }
            for (o, wo) in w.iter().enumerate().take(cout) {
                let acc = dot3s(&col, wo, bias[o]);
                out[px + o] = requantize(acc, mult[o], l.shift[o], 0, 127);
            }
        }
    }
}

/// 3×3 convolution with zero padding, dilation `d`, ReLU and
/// requantisation. The input planes are `ih × iw`; the output planes `oh ×
/// ow` may be larger (layer 0 writes the even canvas from the unpadded input
/// bytes), and input outside `ih × iw` reads as zero. `T` is `u8` for the
/// input bytes and `i8` for activations.
#[allow(clippy::too_many_arguments)]
fn conv3x3_reference<T: Copy + Into<i32>>(
    input: &[T],
    cin: usize,
    (ih, iw): (usize, usize),
    (oh, ow): (usize, usize),
    l: &crate::nn::format::LayerRecord<'_>,
    d: usize,
    out: &mut [i8],
) {
    let plane = ih * iw;
    let d = d as isize;
    for o in 0..l.cout as usize {
        let bias = le_i32(l.bias, o);
        let m = le_i32(l.multiplier, o);
        let s = l.shift[o];
        let wo = &l.weights[o * cin * 9..(o + 1) * cin * 9];
        for r in 0..oh {
            for c in 0..ow {
                let mut acc = bias;
                for ci in 0..cin {
                    let wk = &wo[ci * 9..ci * 9 + 9];
                    for ky in 0..3 {
                        let rr = r as isize + (ky as isize - 1) * d;
                        if rr < 0 || rr >= ih as isize {
                            continue;
                        }
                        let row = ci * plane + rr as usize * iw;
                        for kx in 0..3 {
                            let cc = c as isize + (kx as isize - 1) * d;
                            if cc < 0 || cc >= iw as isize {
                                continue;
                            }
                            acc += (wk[ky * 3 + kx] as i8) as i32 * input[row + cc as usize].into();
                        }
                    }
                }
                out[o * oh * ow + r * ow + c] = requantize(acc, m, s, 0, 127);
            }
        }
    }
}

/// [`crate::nn::QNetwork`] over an [`Int8Net`] and caller scratch.
pub struct Int8Q<'a, 's> {
    /// The network.
    pub net: Int8Net<'a>,
    scratch: &'s mut [i8],
    acc: &'s mut [i32],
}

impl<'a, 's> Int8Q<'a, 's> {
    /// Wrap a network with scratch (≥ [`scratch_len`]) and an accumulator
    /// buffer (≥ cells).
    pub fn new(net: Int8Net<'a>, scratch: &'s mut [i8], acc: &'s mut [i32]) -> Self {
        Self { net, scratch, acc }
    }
    /// The last pass's raw accumulators.
    pub fn accumulators(&self) -> &[i32] {
        self.acc
    }
}

impl crate::nn::QNetwork for Int8Q<'_, '_> {
    type Error = EngineError;
    fn channels(&self) -> usize {
        self.net.variant().channels()
    }
    fn q_map(
        &mut self,
        input: &[u8],
        width: u16,
        height: u16,
        q: &mut [f32],
    ) -> Result<(), EngineError> {
        let n = width as usize * height as usize;
        if q.len() < n || self.acc.len() < n {
            return Err(EngineError::BadBuffer);
        }
        self.net.forward(
            input,
            width as usize,
            height as usize,
            self.scratch,
            self.acc,
        )?;
        let s = self.net.q_scale();
        for (o, &a) in q.iter_mut().zip(self.acc.iter()).take(n) {
            *o = a as f32 * s;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_names() {
        use core::fmt::Write;
        let shown = |n: WeightsName<'_>| {
            let mut out = heapless::String::<32>::new();
            write!(out, "{n}").unwrap();
            out
        };
        let paper = WeightsName {
            world: "apartment",
            variant: Variant::Paper,
        };
        let geo = WeightsName {
            world: "office",
            variant: Variant::Geodesic,
        };
        assert_eq!(shown(paper), "apartment");
        assert_eq!(shown(geo), "office-geodesic5");
    }

    #[test]
    fn budget_numbers() {
        assert_eq!(total_weights(4), 6672);
        assert_eq!(total_weights(5), 6744);
        assert!(macs(4, 46, 46) <= 5_000_000, "{}", macs(4, 46, 46));
        assert!(macs(5, 46, 46) <= 5_000_000, "{}", macs(5, 46, 46));
        assert!(total_weights(5) <= 32 * 1024);
    }

    #[test]
    fn requantize_rounds_and_saturates() {
        let (m, s) = quantize_multiplier(0.5).unwrap();
        assert_eq!(requantize(10, m, s, 0, 127), 5);
        assert_eq!(requantize(11, m, s, 0, 127), 6); // 5.5 rounds up
        assert_eq!(requantize(1000, m, s, 0, 127), 127);
        assert_eq!(requantize(-10, m, s, 0, 127), 0);
        let (m, s) = quantize_multiplier(0.0123).unwrap();
        assert!((m as f64 / (1u64 << s) as f64 - 0.0123).abs() < 1e-9);
        assert!(quantize_multiplier(0.0).is_none());
    }
}
