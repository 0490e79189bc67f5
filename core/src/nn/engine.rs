//! The int8 inference engine for the Q-network of [`crate::nn::arch`]:
//! the validated network ([`Int8Net`]), its input as rows ([`InputRows`],
//! [`Planes`]), the [`crate::nn::QNetwork`] adapter ([`Int8Q`]), and the
//! forward pass in place over one half-resolution buffer, which runs the
//! layers of `nn::layers` at the outputs a decision needs (`nn::demand`).
//! Its integers are defined by the plain reference pass
//! ([`Int8Net::forward_reference`], `nn::reference`).

use crate::nn::arch::*;
use crate::nn::demand::Demand;
use crate::nn::format::{le_i32, parse, TrainedFor, WeightsError, WeightsRecord};
use crate::nn::kernels::words_mut;
use crate::nn::layers::{conv_in_place, Layer0};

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

    /// The forward pass, in place over one half-resolution buffer `T`.
    ///
    /// 1. Layer 0 and the 2×2 max-pool ([`Int8Net::layer0_pooled`]), two
    ///    full-resolution rows at a time from a ring of three input rows
    ///    held as lane words (each input row is read and split once; the
    ///    ring lives where the dilation ring will): the pooled 8 channels
    ///    go to `T` (12 bytes per pixel), and layer 0's output at the
    ///    requested cells is kept for the head's concat.
    /// 2. Layers 1–5 in place in `T`, row by row ([`conv_in_place`]):
    ///    before output row `r` overwrites input row `r`, the input row is
    ///    saved in a ring of `d + 1` rows, where output rows `r + 1 … r + d`
    ///    find it (a 3×3 tap at dilation `d` reads input rows `r − d`, `r`,
    ///    `r + d`; row `r + d` is still unwritten).
    /// 3. The 1×1 head at each cell ([`Int8Net::head`]).
    ///
    /// Every layer computes only the outputs the head at `cells` depends on
    /// ([`Demand`]); skipped outputs are never read, so the Q values are
    /// unchanged.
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
        let ncells = check_buffers(cin, (width, height), scratch.len(), cells, q.len())?;
        let shape = Shape::new(width, height);
        let mut demand = Demand::ALL;
        if let Some(cells) = cells {
            demand.restrict(cells, width, (shape.we, shape.he));
        }
        let mut s = Scratch::split(scratch, cin, shape, ncells);
        self.layer0_pooled(input, shape, cells, &demand, &mut s);
        let (ring, t, hs, l) = (s.shared, s.t, (shape.hh, shape.hw), &self.rec.layers);
        let need = |k: usize| demand.layer(k);
        conv_in_place::<{ C0 / 4 }, { 6 * C0 / 4 }>(t, ring, hs, &l[1], DILATIONS[0], need(1));
        conv_in_place::<{ CM / 4 }, { 6 * CM / 4 }>(t, ring, hs, &l[2], DILATIONS[1], need(2));
        conv_in_place::<{ CM / 4 }, { 6 * CM / 4 }>(t, ring, hs, &l[3], DILATIONS[2], need(3));
        conv_in_place::<{ CM / 4 }, { 6 * CM / 4 }>(t, ring, hs, &l[4], DILATIONS[3], need(4));
        conv_in_place::<{ CM / 4 }, { 6 * CM / 4 }>(t, ring, hs, &l[5], DILATIONS[4], need(5));
        for (i, out) in q.iter_mut().enumerate().take(ncells) {
            let cell = cells.map_or(i, |c| c[i] as usize);
            let (r, c) = (cell / width, cell % width);
            let at5 = ((r / 2) * shape.hw + c / 2) * CM;
            *out = self.head(&s.l0_at[i * C0..(i + 1) * C0], &t[at5..at5 + CM]);
        }
        Ok(())
    }

    /// Step 1 of [`Int8Net::run`]: layer 0 and the 2×2 max-pool into `T`,
    /// and layer 0 at the cells, reading each input row once into the
    /// shared region (the input row, a ring of four split-row slots, their
    /// flags, two output rows).
    fn layer0_pooled<I: InputRows + ?Sized>(
        &self,
        input: &I,
        shape: Shape,
        cells: Option<&[u16]>,
        demand: &Demand,
        s: &mut Scratch<'_>,
    ) {
        let (shared, t, l0_at) = (&mut *s.shared, &mut *s.t, &mut *s.l0_at);
        let cin = self.variant.channels();
        let Shape { width, height, .. } = shape;
        let we = shape.we;
        let layer0 = Layer0::new(&self.rec.layers[0], cin);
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
        for r in 0..shape.hh {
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
                layer0.row(rows, fl, we, |x| demand.layer0(y, x), out);
            }
            pool_rows(l0rows, t, r, shape, demand);
            keep_cells(l0rows, l0_at, r, shape, cells);
        }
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
}

/// Check [`Int8Net::run`]'s buffers for a `width × height` grid (`wh`)
/// and `C_in = cin`: the cells on the grid, `q` and the scratch long
/// enough. Returns the number of outputs (the cells, or every grid cell).
fn check_buffers(
    cin: usize,
    (width, height): (usize, usize),
    scratch: usize,
    cells: Option<&[u16]>,
    q: usize,
) -> Result<usize, EngineError> {
    if width == 0 || height == 0 {
        return Err(EngineError::EmptyGrid);
    }
    let n = width * height;
    let ncells = cells.map_or(n, |c| c.len());
    if q < ncells || cells.is_some_and(|c| c.iter().any(|&c| c as usize >= n)) {
        return Err(EngineError::BadBuffer);
    }
    if scratch < scratch_len(cin, width, height, ncells) {
        return Err(EngineError::ScratchTooSmall);
    }
    Ok(ncells)
}

/// The sizes of a forward pass: the grid `width × height`, the even canvas
/// `we × he` layer 0 writes, and the half-resolution `hw × hh` of layers
/// 1–5.
#[derive(Clone, Copy)]
struct Shape {
    width: usize,
    height: usize,
    we: usize,
    he: usize,
    hw: usize,
    hh: usize,
}

impl Shape {
    fn new(width: usize, height: usize) -> Self {
        let (we, he) = canvas(width, height);
        Shape {
            width,
            height,
            we,
            he,
            hw: we / 2,
            hh: he / 2,
        }
    }
}

/// The scratch of [`Int8Net::run`], in order: `T`, then the region that is
/// layer 0's (input row, split rows, flags, two output rows) and
/// afterwards the dilation ring's, then layer 0 at the cells.
struct Scratch<'s> {
    /// The half-resolution activations, `CM` bytes per pixel.
    t: &'s mut [i8],
    /// Layer 0's buffers, then the dilation ring.
    shared: &'s mut [i8],
    /// Layer 0 at the cells, `C0` bytes per cell.
    l0_at: &'s mut [i8],
}

impl<'s> Scratch<'s> {
    /// Split `scratch` (at least [`scratch_len`] bytes) for `ncells`
    /// outputs.
    fn split(scratch: &'s mut [i8], cin: usize, shape: Shape, ncells: usize) -> Self {
        let (t, rest) = scratch.split_at_mut(CM * shape.hw * shape.hh);
        let (shared, rest) = rest.split_at_mut(shared_len(cin, shape.width, shape.height));
        let l0_at = &mut rest[..C0 * ncells];
        Scratch { t, shared, l0_at }
    }
}

/// The 2×2 max-pool of layer 0's two canvas rows `l0rows` (rows `2r` and
/// `2r + 1`) into row `r` of `T`, at the pooled pixels `demand` asks for.
fn pool_rows(l0rows: &[i8], t: &mut [i8], r: usize, shape: Shape, demand: &Demand) {
    let (we, hw) = (shape.we, shape.hw);
    for c in 0..hw {
        if !demand.pooled(r, c) {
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
}

/// Keep layer 0's output at the cells of canvas rows `2r` and `2r + 1`
/// (`l0rows`) in `l0_at`: output `i` at `C0 · i` (the cells, or every grid
/// cell when `cells` is `None`).
fn keep_cells(l0rows: &[i8], l0_at: &mut [i8], r: usize, shape: Shape, cells: Option<&[u16]>) {
    let Shape { width, height, .. } = shape;
    let we = shape.we;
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
