//! The int8 inference engine for the Q-network of [`crate::nn::arch`].

use crate::nn::arch::*;
use crate::nn::format::{le_i32, parse, LayerRecord, TrainedFor, WeightsError, WeightsRecord};
use crate::nn::kernels::{dot3x2, dot3x3, pack, word_at, words_mut};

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
    /// `scratch`: [`scratch_len`]`(C_in, width, height, width · height)`.
    pub fn forward(
        &self,
        input: &[u8],
        width: usize,
        height: usize,
        scratch: &mut [i8],
        q: &mut [i32],
    ) -> Result<(), EngineError> {
        let planes = Planes::new(input, width, height, self.variant.channels())?;
        self.run(&planes, width, height, scratch, None, q)
    }

    /// Q accumulators at `cells` only: `q[i]` for `cells[i]`, from input
    /// planes in memory (as [`Int8Net::forward`]). See
    /// [`Int8Net::forward_rows`].
    pub fn forward_cells(
        &self,
        input: &[u8],
        width: usize,
        height: usize,
        scratch: &mut [i8],
        cells: &[u16],
        q: &mut [i32],
    ) -> Result<(), EngineError> {
        let planes = Planes::new(input, width, height, self.variant.channels())?;
        self.run(&planes, width, height, scratch, Some(cells), q)
    }

    /// Q accumulators at `cells` (`q[i]` for `cells[i]`), reading the input
    /// a row at a time from `input`, so that the input tensor is never
    /// stored whole. `scratch`: [`scratch_len`]`(C_in, width, height,
    /// cells.len())`, about 3 bytes per grid cell (see [`scratch_len`]).
    ///
    /// Every layer computes only the outputs the head at `cells` depends on
    /// when the grid is small enough for the sparsity masks (64 × 64): layer
    /// 5 at the cells' half-resolution pixels, layer 4 at their dilated
    /// taps, and so on down; the 1×1 head runs only at the cells. The values
    /// equal [`Int8Net::forward_reference`]'s at those cells (a test holds
    /// them equal). A cell off the grid is an error.
    pub fn forward_rows<I: InputRows + ?Sized>(
        &self,
        input: &I,
        width: usize,
        height: usize,
        scratch: &mut [i8],
        cells: &[u16],
        q: &mut [i32],
    ) -> Result<(), EngineError> {
        self.run(input, width, height, scratch, Some(cells), q)
    }

    /// The forward pass, in place over one half-resolution buffer.
    ///
    /// 1. Layer 0 and the 2×2 max-pool, two full-resolution rows at a time
    ///    from a ring of three input rows held as lane words (each input
    ///    row is read and split once; the ring lives where the dilation
    ///    ring will): the pooled 8 channels go to the half-resolution buffer
    ///    `T` (12 bytes per pixel), and layer 0's output at the requested
    ///    cells is kept for the head's concat.
    /// 2. Layers 1–5 in place in `T`, row by row: before output row `r`
    ///    overwrites input row `r`, the input row is saved in a ring of
    ///    `d + 1` rows, where output rows `r + 1 … r + d` find it (a 3×3
    ///    tap at dilation `d` reads input rows `r − d`, `r`, `r + d`; row `r
    ///    + d` is still unwritten).
    /// 3. The 1×1 head at each cell.
    fn run<I: InputRows + ?Sized>(
        &self,
        input: &I,
        width: usize,
        height: usize,
        scratch: &mut [i8],
        cells: Option<&[u16]>,
        q: &mut [i32],
    ) -> Result<(), EngineError> {
        let cin = self.variant.channels();
        if width == 0 || height == 0 {
            return Err(EngineError::EmptyGrid);
        }
        let n = width * height;
        let ncells = cells.map_or(n, |c| c.len());
        if q.len() < ncells || cells.is_some_and(|c| c.iter().any(|&c| c as usize >= n)) {
            return Err(EngineError::BadBuffer);
        }
        if scratch.len() < scratch_len(cin, width, height, ncells) {
            return Err(EngineError::ScratchTooSmall);
        }
        let cell_at = |i: usize| cells.map_or(i, |c| c[i] as usize);
        let (we, he) = canvas(width, height);
        let (hw, hh) = (we / 2, he / 2);
        let half = hw * hh;
        let l = &self.rec.layers;
        // Which outputs each layer must produce for the head at `cells`
        // (all of them for a dense map or a grid beyond the masks): layer 5
        // at the cells' half-res pixels, each earlier layer at the taps of
        // the next one's, the pool at the pixels layer 1 reads, layer 0
        // under those and at the cells themselves. Skipped outputs are
        // never read, so the Q values are unchanged.
        let mut masks = [HalfMask::EMPTY; 6];
        let mut pooled = HalfMask::EMPTY;
        let mut m0 = FullMask::EMPTY;
        let sparse = match cells {
            Some(cells) if we <= 64 && he <= 64 => {
                for &cell in cells {
                    let (r, c) = (cell as usize / width, cell as usize % width);
                    masks[5].set(r / 2, c / 2);
                }
                for k in (1..5).rev() {
                    masks[k] = masks[k + 1].dilate(hh, hw, DILATIONS[k]);
                }
                pooled = masks[1].dilate(hh, hw, DILATIONS[0]);
                for r in 0..hh {
                    // Each pooled pixel c covers canvas columns 2c and 2c + 1.
                    let mut bits = pooled.0[r];
                    let mut wide = 0u64;
                    while bits != 0 {
                        let c = bits.trailing_zeros();
                        bits &= bits - 1;
                        wide |= 3 << (2 * c);
                    }
                    m0.0[2 * r] |= wide;
                    m0.0[2 * r + 1] |= wide;
                }
                for &cell in cells {
                    let (r, c) = (cell as usize / width, cell as usize % width);
                    m0.set(r, c);
                }
                true
            }
            _ => false,
        };
        let need = |k: usize| sparse.then_some(&masks[k]);
        // Scratch: T, then the region that is layer 0's (input row, split
        // rows, flags, two output rows) and afterwards the dilation ring's,
        // then layer 0 at the cells.
        let (t, rest) = scratch.split_at_mut(CM * half);
        let (shared, rest) = rest.split_at_mut(shared_len(cin, width, height));
        let l0_at = &mut rest[..C0 * ncells];
        let layer0 = Layer0::new(&l[0], cin);
        let lanes = layer0.lanes();
        let px = width + 3;
        let (raw, rest) = shared.split_at_mut(width * cin);
        let (l0rows, rest) = rest.split_at_mut(2 * we * C0);
        let (flags, rest) = rest.split_at_mut(4 * px);
        let split = &mut words_mut(rest)[..4 * px * lanes];
        // Slots 0–2 hold input rows y mod 3; slot 3 stays zero (rows off
        // the grid); the padding pixels of every slot stay zero.
        split.iter_mut().for_each(|x| *x = 0);
        flags.iter_mut().for_each(|x| *x = 0);
        let rw = px * lanes;
        let mut produced = 0;
        for r in 0..hh {
            for dy in 0..2 {
                let y = 2 * r + dy;
                // Input rows y − 1 … y + 1 (those on the grid), slot y mod 3.
                while produced < height && produced <= y + 1 {
                    let s = produced % 3;
                    input.row(produced, raw);
                    layer0.split_row(
                        raw,
                        width,
                        &mut split[s * rw..(s + 1) * rw],
                        &mut flags[s * px..(s + 1) * px],
                    );
                    produced += 1;
                }
                let slot = |yy: Option<usize>| yy.filter(|&v| v < height).map_or(3, |v| v % 3);
                let s = [slot(y.checked_sub(1)), slot(Some(y)), slot(Some(y + 1))];
                let rows = s.map(|s| &split[s * rw..(s + 1) * rw]);
                let fl = s.map(|s| &flags[s * px..(s + 1) * px]);
                let out = &mut l0rows[dy * we * C0..(dy + 1) * we * C0];
                layer0.row(rows, fl, we, |x| !sparse || m0.get(y, x), out);
            }
            for c in 0..hw {
                if sparse && !pooled.get(r, c) {
                    continue;
                }
                let p = |dy: usize, dx: usize| (dy * we + 2 * c + dx) * C0;
                let (p00, p01, p10, p11) = (p(0, 0), p(0, 1), p(1, 0), p(1, 1));
                let o = (r * hw + c) * CM;
                for ch in 0..C0 {
                    let a = l0rows[p00 + ch].max(l0rows[p01 + ch]);
                    t[o + ch] = a.max(l0rows[p10 + ch]).max(l0rows[p11 + ch]);
                }
            }
            // Layer 0 at the cells of rows 2r and 2r + 1.
            let mut keep = |i: usize, cell: usize| {
                let (cr, cc) = (cell / width, cell % width);
                let at = ((cr - 2 * r) * we + cc) * C0;
                l0_at[i * C0..(i + 1) * C0].copy_from_slice(&l0rows[at..at + C0]);
            };
            match cells {
                None => {
                    for cell in (2 * r * width)..((2 * r + 2).min(height) * width) {
                        keep(cell, cell);
                    }
                }
                Some(cs) => {
                    for (i, &cell) in cs.iter().enumerate() {
                        if cell as usize / width / 2 == r {
                            keep(i, cell as usize);
                        }
                    }
                }
            }
        }
        let ring = shared;
        let hs = (hh, hw);
        conv_in_place::<{ C0 / 4 }, { 6 * C0 / 4 }>(t, ring, hs, &l[1], DILATIONS[0], need(1));
        conv_in_place::<{ CM / 4 }, { 6 * CM / 4 }>(t, ring, hs, &l[2], DILATIONS[1], need(2));
        conv_in_place::<{ CM / 4 }, { 6 * CM / 4 }>(t, ring, hs, &l[3], DILATIONS[2], need(3));
        conv_in_place::<{ CM / 4 }, { 6 * CM / 4 }>(t, ring, hs, &l[4], DILATIONS[3], need(4));
        conv_in_place::<{ CM / 4 }, { 6 * CM / 4 }>(t, ring, hs, &l[5], DILATIONS[4], need(5));
        for (i, out) in q.iter_mut().enumerate().take(ncells) {
            let cell = cell_at(i);
            let (r, c) = (cell / width, cell % width);
            let at5 = ((r / 2) * hw + c / 2) * CM;
            *out = self.head(&l0_at[i * C0..(i + 1) * C0], &t[at5..at5 + CM]);
        }
        Ok(())
    }

    /// Layers 6–7 at one cell: a 1×1 conv over [layer 0 (8), upsampled
    /// layer 5 (12)], then a 1×1 conv to Q.
    fn head(&self, l0: &[i8], l5: &[i8]) -> i32 {
        let mut f = [0i8; C0 + CM];
        f[..C0].copy_from_slice(l0);
        f[C0..].copy_from_slice(l5);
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
        acc7
    }

    /// The reference forward pass: the architecture's loops written out
    /// plainly, one multiply-accumulate at a time, over whole planes
    /// (scratch: [`reference_scratch_len`]). [`Int8Net::forward`] computes
    /// the same integers faster and in place; a test holds them equal.
    pub fn forward_reference(
        &self,
        input: &[u8],
        width: usize,
        height: usize,
        scratch: &mut [i8],
        q: &mut [i32],
    ) -> Result<(), EngineError> {
        let cin = self.variant.channels();
        Planes::new(input, width, height, cin)?;
        if scratch.len() < reference_scratch_len(width, height) {
            return Err(EngineError::ScratchTooSmall);
        }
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

/// The network's input, a row at a time: [`InputRows::row`] writes row `y`
/// of the `C_in` input channels, pixel-major (`out[x · C_in + ch]`, the
/// byte `x · 255` stored as its `i8` bit pattern, `v as i8`), for every
/// column `x` of the grid. The engine asks for each row once, in order, so
/// the whole tensor is never stored (see [`Int8Net::forward_rows`]).
pub trait InputRows {
    /// Write row `y` into `out` (`width · C_in` bytes).
    fn row(&self, y: usize, out: &mut [i8]);
}

/// Input planes in memory (`C_in` planes of `width × height` bytes,
/// channel-major) as [`InputRows`].
#[derive(Clone, Copy, Debug)]
pub struct Planes<'a> {
    data: &'a [u8],
    width: usize,
    height: usize,
    channels: usize,
}

impl<'a> Planes<'a> {
    /// The planes in `data`; an error if it is shorter than `channels ×
    /// width × height`.
    pub fn new(
        data: &'a [u8],
        width: usize,
        height: usize,
        channels: usize,
    ) -> Result<Self, EngineError> {
        if width == 0 || height == 0 {
            return Err(EngineError::EmptyGrid);
        }
        if data.len() < channels * width * height {
            return Err(EngineError::BadBuffer);
        }
        Ok(Self {
            data,
            width,
            height,
            channels,
        })
    }
}

impl InputRows for Planes<'_> {
    fn row(&self, y: usize, out: &mut [i8]) {
        let n = self.width * self.height;
        let base = y * self.width;
        for (x, px) in out
            .chunks_exact_mut(self.channels)
            .enumerate()
            .take(self.width)
        {
            for (ch, b) in px.iter_mut().enumerate() {
                *b = self.data[ch * n + base + x] as i8;
            }
        }
    }
}

/// A bit per pixel of a layer's output, one word per row (bit `c` of
/// word `r`): `B` columns (the word's bits) and `R` rows at most; larger
/// grids run densely.
#[derive(Clone, Copy)]
struct Mask<T, const R: usize>([T; R]);

/// Half-resolution layers: up to 32 × 32 pixels (a 64 × 64 grid).
type HalfMask = Mask<u32, 32>;
/// Layer 0 on the canvas: up to 64 × 64 pixels.
type FullMask = Mask<u64, 64>;

impl HalfMask {
    const EMPTY: Self = Mask([0; 32]);

    #[inline]
    fn get(&self, r: usize, c: usize) -> bool {
        self.0.get(r).is_some_and(|w| c < 32 && w & (1 << c) != 0)
    }

    fn set(&mut self, r: usize, c: usize) {
        if let (Some(w), true) = (self.0.get_mut(r), c < 32) {
            *w |= 1 << c;
        }
    }

    /// The pixels a 3×3 convolution with dilation `d` (below 32) reads to
    /// produce the pixels of `self` on an `h × w` layer: each row's bits and
    /// their shifts by `±d` columns, at rows `r − d`, `r`, `r + d`.
    fn dilate(&self, h: usize, w: usize, d: usize) -> Self {
        let cols = if w >= 32 { u32::MAX } else { (1u32 << w) - 1 };
        let mut out = Self::EMPTY;
        for r in 0..h.min(32) {
            let x = self.0[r];
            if x == 0 {
                continue;
            }
            let s = (x | x << d | x >> d) & cols;
            for rr in [r.checked_sub(d), Some(r), Some(r + d)]
                .into_iter()
                .flatten()
            {
                if rr < h.min(32) {
                    out.0[rr] |= s;
                }
            }
        }
        out
    }
}

impl FullMask {
    const EMPTY: Self = Mask([0; 64]);

    #[inline]
    fn get(&self, r: usize, c: usize) -> bool {
        self.0.get(r).is_some_and(|w| c < 64 && w & (1 << c) != 0)
    }

    fn set(&mut self, r: usize, c: usize) {
        if let (Some(w), true) = (self.0.get_mut(r), c < 64) {
            *w |= 1 << c;
        }
    }
}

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
struct Layer0 {
    cin: usize,
    w: [u32; C0 * L0_WORDS],
    rq: Requant,
    /// Each output's value over an all-zero neighbourhood (its bias).
    at_bias: [i8; CM],
}

impl Layer0 {
    fn new(l: &LayerRecord<'_>, cin: usize) -> Self {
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
    fn lanes(&self) -> usize {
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
    fn split_row(&self, raw: &[i8], iw: usize, split: &mut [u32], flags: &mut [i8]) {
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
    fn row(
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
fn conv_in_place<const Q: usize, const G: usize>(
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
    /// Wrap a network with scratch (≥ [`scratch_len`] for the grid and the
    /// most cells asked for) and an accumulator buffer (≥ those cells).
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
    fn q_cells(
        &mut self,
        input: &dyn InputRows,
        width: u16,
        height: u16,
        cells: &[u16],
        q: &mut [f32],
    ) -> Result<(), EngineError> {
        let k = cells.len();
        if q.len() < k || self.acc.len() < k {
            return Err(EngineError::BadBuffer);
        }
        let acc = &mut self.acc[..k];
        self.net.forward_rows(
            input,
            width as usize,
            height as usize,
            self.scratch,
            cells,
            acc,
        )?;
        let s = self.net.q_scale();
        for (o, &a) in q.iter_mut().zip(acc.iter()) {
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
        // memory-budget.md's scratch row: 46 × 46, 128 centroids (layer 0's
        // buffers fit in the dilation ring, so both variants need the same).
        assert_eq!(scratch_len(4, 46, 46, 128), 12_064);
        assert_eq!(scratch_len(5, 46, 46, 128), 12_064);
        // The f405's scratch (sides up to 64, 4 096 cells, 128 clusters).
        assert_eq!(max_scratch_len(5, 4096, 64, 128), 19_840);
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
