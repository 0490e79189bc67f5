//! The BBDPS Q-network (Sec. III-C c) and its int8 inference engine.
//!
//! **Architecture** (fixed; only the input channel count varies by variant).
//! Fully convolutional; the grid is padded with zeros to even height and
//! width (`H_e × W_e`) so that one 2× pooling is exact:
//!
//! | layer | op | channels | resolution | dilation |
//! |---|---|---|---|---|
//! | 0 | 3×3 conv + ReLU | `C_in` → 8 | full | 1 |
//! | – | 2×2 max-pool, stride 2 | 8 | half | – |
//! | 1 | 3×3 conv + ReLU | 8 → 12 | half | 1 |
//! | 2–5 | 3×3 conv + ReLU | 12 → 12 | half | 2, 4, 8, 16 |
//! | – | nearest 2× upsample, concat with layer 0 | 20 | full | – |
//! | 6 | 1×1 conv + ReLU | 20 → 16 | full | – |
//! | 7 | 1×1 conv | 16 → 1 (Q) | full | – |
//!
//! Receptive field: ±(1 + 2·(1+1+2+4+8+16) + 1) ≈ ±66 cells, so a centroid's Q
//! sees the belief and the robot anywhere in the 46 × 46 apartment. MACs for
//! one decision on 46 × 46 (`C_in = 4`): 0.61 M (layer 0) + 0.46 M (layer 1) +
//! 2.74 M (layers 2–5) + 0.71 M (head) = 4.52 M; 4.67 M for `C_in = 5`.
//! Weights: 6 672 (4 ch) or 6 744 (5 ch) int8 bytes, plus biases.
//!
//! **Variants.** [`Variant::Paper`] reads the paper's `T_t = [π̂_κ, H, M, δ]`;
//! [`Variant::Geodesic`] adds a fifth channel, the geodesic distance from the
//! robot normalised by its maximum (1 where unreachable).
//!
//! **Input.** Every channel is in `[0, 1]` and is stored as `u8` (`x · 255`);
//! the float network reads `u8 / 255`, and the int8 engine multiplies the
//! bytes themselves (as unsigned 0–255, input scale 1/255) by layer 0's int8
//! weights, so the input is not quantised a second time.
//!
//! **Quantisation** (TFLite int8 style): symmetric int8 weights, int32
//! biases, ReLU outputs in `[0, 127]`, and requantisation by an integer
//! multiplier `m ∈ [2^30, 2^31)` and right shift per output channel:
//! `y = (acc · m + 2^(s-1)) >> s`. Activation scales are **per channel**:
//! the host's quantiser folds each input channel's scale into the next
//! layer's weights (`w'[o][i] = w[o][i] · s_in[i]`, then one int8 scale per
//! output channel), so the engine runs exactly as with per-tensor scales,
//! and the concat of layer 0's and layer 5's outputs is free whatever their
//! scales. The last layer's i32 accumulators are the Q values (times a
//! scale). No float is touched between the input and the final accumulators.

/// Channels after layer 0.
pub const C0: usize = 8;
/// Channels of the half-resolution trunk.
pub const CM: usize = 12;
/// Channels of the head's hidden layer.
pub const CH: usize = 16;
/// Dilations of layers 1–5.
pub const DILATIONS: [usize; 5] = [1, 2, 4, 8, 16];
/// Number of weight layers.
pub const LAYERS: usize = 8;
/// Most input channels.
pub const MAX_IN: usize = 5;

/// Network variant: the number of input channels.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Variant {
    /// The paper's 4-channel input.
    Paper = 4,
    /// Four channels plus geodesic distance to the robot.
    Geodesic = 5,
}

impl Variant {
    /// Input channels.
    pub fn channels(self) -> usize {
        self as usize
    }
    /// From a channel count.
    pub fn from_channels(c: usize) -> Option<Variant> {
        match c {
            4 => Some(Variant::Paper),
            5 => Some(Variant::Geodesic),
            _ => None,
        }
    }
    /// Name used in files and the CLI.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Paper => "paper4",
            Variant::Geodesic => "geodesic5",
        }
    }
}

/// The file stem of a weights file: `<world>` for the paper's 4-channel net,
/// `<world>-<variant>` for the others (`apartment`, `office-geodesic5`).
/// The one naming rule shared by the host's weights store, the firmware's
/// build script (which embeds the files) and the scripts; append `.bin`
/// (int8) or `.float.json` (float reference).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub struct WeightsName<'a> {
    /// World (or map) the network was trained for.
    pub world: &'a str,
    /// Input variant.
    pub variant: Variant,
}

impl core::fmt::Display for WeightsName<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self.variant {
            Variant::Paper => f.write_str(self.world),
            other => write!(f, "{}-{}", self.world, other.name()),
        }
    }
}

/// Shape of one weight layer.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct LayerShape {
    /// Input channels.
    pub cin: usize,
    /// Output channels.
    pub cout: usize,
    /// Kernel size (1 or 3).
    pub k: usize,
    /// Dilation.
    pub dilation: usize,
}

impl LayerShape {
    /// Number of weights, `cout · cin · k · k`.
    pub const fn weights(&self) -> usize {
        self.cout * self.cin * self.k * self.k
    }
}

/// The eight layer shapes for `cin` input channels.
pub const fn shapes(cin: usize) -> [LayerShape; LAYERS] {
    [
        LayerShape {
            cin,
            cout: C0,
            k: 3,
            dilation: 1,
        },
        LayerShape {
            cin: C0,
            cout: CM,
            k: 3,
            dilation: DILATIONS[0],
        },
        LayerShape {
            cin: CM,
            cout: CM,
            k: 3,
            dilation: DILATIONS[1],
        },
        LayerShape {
            cin: CM,
            cout: CM,
            k: 3,
            dilation: DILATIONS[2],
        },
        LayerShape {
            cin: CM,
            cout: CM,
            k: 3,
            dilation: DILATIONS[3],
        },
        LayerShape {
            cin: CM,
            cout: CM,
            k: 3,
            dilation: DILATIONS[4],
        },
        LayerShape {
            cin: C0 + CM,
            cout: CH,
            k: 1,
            dilation: 1,
        },
        LayerShape {
            cin: CH,
            cout: 1,
            k: 1,
            dilation: 1,
        },
    ]
}

/// Total weights for `cin` input channels.
pub const fn total_weights(cin: usize) -> usize {
    let s = shapes(cin);
    let mut t = 0;
    let mut i = 0;
    while i < LAYERS {
        t += s[i].weights();
        i += 1;
    }
    t
}

/// Multiply-accumulates for one forward pass on a `width × height` grid
/// (dense Q-map).
pub const fn macs(cin: usize, width: usize, height: usize) -> usize {
    let (we, he) = (width + width % 2, height + height % 2);
    let full = we * he;
    let half = full / 4;
    let s = shapes(cin);
    let mut t = s[0].weights() * full;
    let mut i = 1;
    while i <= 5 {
        t += s[i].weights() * half;
        i += 1;
    }
    t + (s[6].weights() + s[7].weights()) * width * height
}

/// Even canvas size.
pub const fn canvas(width: usize, height: usize) -> (usize, usize) {
    (width + width % 2, height + height % 2)
}

/// Rows of the engine's dilation ring: `d + 1` for the largest dilation,
/// or the half-resolution height if smaller (slot `r mod (d + 1)` is then
/// `r`).
pub const fn ring_rows(half_height: usize) -> usize {
    let d = DILATIONS[DILATIONS.len() - 1] + 1;
    if half_height < d {
        half_height
    } else {
        d
    }
}

/// Bytes of scratch the int8 engine ([`crate::nn::Int8Net::forward_rows`])
/// needs for a `width × height` grid and `cells` requested cells: the
/// half-resolution buffer (`12` bytes per pixel of the even canvas halved,
/// about 3 bytes per grid cell), one region that layer 0 uses first and
/// the dilation ring of layers 1–5 afterwards ([`shared_len`]), and layer
/// 0's output at the cells (8 bytes each). About `3 N + 204 ⌈w/2⌉ + 8
/// cells` bytes: the in-place trunk replaced one that held layer 0's output
/// and two half-resolution buffers (`14 N`).
pub const fn scratch_len(cin: usize, width: usize, height: usize, cells: usize) -> usize {
    let (we, he) = canvas(width, height);
    let (hw, hh) = (we / 2, he / 2);
    CM * hw * hh + shared_len(cin, width, height) + C0 * cells
}

/// The part of [`scratch_len`] that layer 0 and the dilation ring share:
/// the larger of the ring ([`ring_rows`] half-resolution rows) and layer
/// 0's buffers (one input row, its two output rows, four rows of input lane
/// words with a nonzero flag per pixel, three of them input rows and one
/// of zeros, 3 pixels of padding each, and 3 bytes for word alignment).
pub const fn shared_len(cin: usize, width: usize, height: usize) -> usize {
    let (we, he) = canvas(width, height);
    let (hw, hh) = (we / 2, he / 2);
    let ring = ring_rows(hh) * hw * CM;
    let lanes = if cin <= 4 { 2 } else { 3 };
    let px = width + 3;
    let layer0 = width * cin + 2 * we * C0 + 4 * px + 3 + 4 * 4 * px * lanes;
    if ring > layer0 {
        ring
    } else {
        layer0
    }
}

/// The most scratch ([`scratch_len`]) any grid of at most `max_cells`
/// cells and at most `max_side` columns and rows needs for `cells`
/// requested cells: the largest over every width `w ≤ max_side` of the `w
/// × min(⌊max_cells / w⌋, max_side)` grid (the rows and the dilation ring
/// grow with the width, the half-resolution buffer with the cells). A board
/// sizes its scratch with it, so BBDPS runs on every map of that shape the
/// board holds.
pub const fn max_scratch_len(cin: usize, max_cells: usize, max_side: usize, cells: usize) -> usize {
    let mut best = 0;
    let mut w = 1;
    while w <= max_side && w <= max_cells {
        let h = if max_cells / w < max_side {
            max_cells / w
        } else {
            max_side
        };
        let len = scratch_len(cin, w, h, cells);
        if len > best {
            best = len;
        }
        w += 1;
    }
    best
}

/// Bytes of scratch [`crate::nn::Int8Net::forward_reference`] needs: layer
/// 0's output (8 planes on the even canvas) and two half-resolution
/// 12-plane buffers.
pub const fn reference_scratch_len(width: usize, height: usize) -> usize {
    let (we, he) = canvas(width, height);
    let full = we * he;
    C0 * full + 2 * CM * (full / 4)
}

/// Fixed-point requantisation: `(acc · m + 2^(s-1)) >> s`, saturated to
/// `[lo, hi]`.
#[inline]
pub fn requantize(acc: i32, m: i32, shift: u8, lo: i32, hi: i32) -> i8 {
    let s = shift as u32;
    let prod = acc as i64 * m as i64;
    let r = if s == 0 {
        prod
    } else {
        (prod + (1i64 << (s - 1))) >> s
    };
    r.clamp(lo as i64, hi as i64) as i8
}

/// Express a positive real multiplier `x` as `(m, s)` with
/// `x ≈ m · 2^-s`, `m ∈ [2^30, 2^31)`, `s ≤ 62`. Host-side helper for
/// export; returns `None` for a non-positive or out-of-range `x`.
pub fn quantize_multiplier(x: f64) -> Option<(i32, u8)> {
    if !(x > 0.0 && x.is_finite()) {
        return None;
    }
    let mut s: i32 = 0;
    let mut v = x;
    while v < (1u64 << 30) as f64 {
        v *= 2.0;
        s += 1;
        if s > 62 {
            return None;
        }
    }
    while v >= (1u64 << 31) as f64 {
        v /= 2.0;
        s -= 1;
        if s < 0 {
            return None;
        }
    }
    let m = libm::round(v) as i64;
    let (m, s) = if m >= 1i64 << 31 {
        (m / 2, s - 1)
    } else {
        (m, s)
    };
    if s < 0 {
        return None;
    }
    Some((m as i32, s as u8))
}
