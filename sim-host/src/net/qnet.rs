//! The float Q-network on the host: weights, the reference forward pass (the
//! "float policy" that `quant-check` compares the int8 engine against), the
//! same network in burn for training, and the network holders the host
//! policies use.
//!
//! The architecture is `objsearch_core::nn`'s; this module mirrors it op for
//! op: zero-padded 3×3 convolutions with dilation, ReLU, 2×2 max-pool on the
//! even canvas, nearest 2× upsample, concat, two 1×1 layers.

#[cfg(feature = "train")]
use burn::tensor::module::{conv2d, max_pool2d};
#[cfg(feature = "train")]
use burn::tensor::ops::{ConvOptions, MaxPoolOptions};
#[cfg(feature = "train")]
use burn::tensor::{Device, Tensor, TensorData};
use objsearch_core::nn::format::TrainedFor;
use objsearch_core::nn::{
    canvas, shapes, EngineError, Int8Net, Variant, C0, CM, DILATIONS, LAYERS,
};
use objsearch_core::nn::{scratch_len, InputRows, QNetwork};
use objsearch_core::util::rng::Rng;
use objsearch_core::util::streams;
use serde::{Deserialize, Serialize};

/// Why float weights do not fit the architecture.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NetError {
    /// `channels` is not a variant's.
    #[error("channels {0} is not 4 or 5")]
    Channels(usize),
    /// Not one weight and one bias array per layer.
    #[error("expected {LAYERS} layers, found {weights} weight and {biases} bias arrays")]
    Layers {
        /// Weight arrays.
        weights: usize,
        /// Bias arrays.
        biases: usize,
    },
    /// A layer's array has the wrong length.
    #[error("layer {layer}: {array} has {found} values, not {expected}")]
    Size {
        /// Layer index.
        layer: usize,
        /// `w` or `b`.
        array: &'static str,
        /// Its length.
        found: usize,
        /// The architecture's.
        expected: usize,
    },
    /// A layer holds NaN or an infinity.
    #[error("layer {0}: non-finite weight")]
    NonFinite(usize),
}

/// Why the host network could not compute a Q-map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ForwardError {
    /// [`HostNet::None`]: there is no network.
    #[error("no network")]
    NoNetwork,
    /// The int8 engine refused its buffers.
    #[error("int8 engine: {0:?}")]
    Int8(EngineError),
}

/// What a float network was trained for: the owned form of the weights
/// file's [`TrainedFor`] (a world's weights name and, for a per-map network,
/// the map digest).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Eq)]
pub struct TrainedForBuf {
    /// The world's weights name (`office`, `map-<stem>`, `general`).
    pub world: String,
    /// The map digest, or `None` for a network meant for any map.
    pub map_digest: Option<u32>,
}

impl TrainedForBuf {
    /// The borrowed form the weights file records.
    pub fn as_core(&self) -> TrainedFor<'_> {
        TrainedFor {
            world: &self.world,
            map_digest: self.map_digest,
        }
    }
}

impl From<TrainedFor<'_>> for TrainedForBuf {
    fn from(t: TrainedFor<'_>) -> Self {
        Self {
            world: t.world.to_string(),
            map_digest: t.map_digest,
        }
    }
}

/// Float weights: per layer, `w[cout][cin][k][k]` and `b[cout]`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct FloatNet {
    /// Input channels (4 or 5).
    pub channels: usize,
    /// What the network was trained for (set by `train`; `None` for a
    /// fresh network). The weights store refuses a float file without it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trained_for: Option<TrainedForBuf>,
    /// Weights per layer.
    pub w: Vec<Vec<f32>>,
    /// Biases per layer.
    pub b: Vec<Vec<f32>>,
}

/// Largest activation of each layer's output, per output channel (for int8
/// calibration: every channel gets its own scale).
#[derive(Clone, Debug, PartialEq)]
pub struct ActivationMax(pub Vec<Vec<f32>>);

impl ActivationMax {
    /// All zeros, shaped for a network of `channels` input channels.
    pub fn zeros(channels: usize) -> Self {
        Self::uniform(channels, 0.0)
    }

    /// Every channel of every layer at `v`.
    pub fn uniform(channels: usize, v: f32) -> Self {
        ActivationMax(
            objsearch_core::nn::shapes(channels)
                .iter()
                .map(|s| vec![v; s.cout])
                .collect(),
        )
    }

    /// The largest over a layer's channels.
    pub fn layer(&self, l: usize) -> f32 {
        self.0
            .get(l)
            .map_or(0.0, |c| c.iter().fold(0.0f32, |m, &v| m.max(v)))
    }

    /// Channel-wise maximum with `other` (same shape).
    pub fn merge(&mut self, other: &ActivationMax) {
        for (a, b) in self.0.iter_mut().zip(&other.0) {
            for (x, y) in a.iter_mut().zip(b) {
                *x = x.max(*y);
            }
        }
    }
}

impl FloatNet {
    /// He-uniform initialisation from `seed`.
    pub fn new(variant: Variant, seed: u64) -> Self {
        let mut rng = Rng::with_stream(seed, streams::NET_INIT);
        let sh = shapes(variant.channels());
        let mut w: Vec<Vec<f32>> = Vec::new();
        let mut b: Vec<Vec<f32>> = Vec::new();
        for s in sh {
            let fan_in = (s.cin * s.k * s.k) as f32;
            let bound = (6.0 / fan_in).sqrt();
            w.push(
                (0..s.weights())
                    .map(|_| (rng.unit() * 2.0 - 1.0) * bound)
                    .collect(),
            );
            b.push(vec![0.0; s.cout]);
        }
        // A small last layer: initial Q values near 0.
        for v in w[LAYERS - 1].iter_mut() {
            *v *= 0.1;
        }
        Self {
            channels: variant.channels(),
            trained_for: None,
            w,
            b,
        }
    }

    /// The variant.
    pub fn variant(&self) -> Variant {
        Variant::from_channels(self.channels).unwrap_or(Variant::Paper)
    }

    /// Check shapes against the architecture, naming the layer and array.
    pub fn check(&self) -> Result<(), NetError> {
        let v = Variant::from_channels(self.channels).ok_or(NetError::Channels(self.channels))?;
        if self.w.len() != LAYERS || self.b.len() != LAYERS {
            return Err(NetError::Layers {
                weights: self.w.len(),
                biases: self.b.len(),
            });
        }
        for (layer, s) in shapes(v.channels()).iter().enumerate() {
            let (w, b) = (&self.w[layer], &self.b[layer]);
            for (array, found, expected) in [("w", w.len(), s.weights()), ("b", b.len(), s.cout)] {
                if found != expected {
                    return Err(NetError::Size {
                        layer,
                        array,
                        found,
                        expected,
                    });
                }
            }
            if w.iter().chain(b).any(|x| !x.is_finite()) {
                return Err(NetError::NonFinite(layer));
            }
        }
        Ok(())
    }

    /// Dense forward pass: `input` holds `channels` planes of `width ×
    /// height` bytes (`x · 255`); returns Q for every cell. With `stats`,
    /// records each layer's largest output.
    pub fn forward(
        &self,
        input: &[u8],
        width: usize,
        height: usize,
        mut stats: Option<&mut ActivationMax>,
    ) -> Vec<f32> {
        let n = width * height;
        let (we, he) = canvas(width, height);
        let full = we * he;
        let (hw, hh) = (we / 2, he / 2);
        let mut x = vec![0.0f32; self.channels * full];
        for ch in 0..self.channels {
            for r in 0..height {
                for c in 0..width {
                    x[ch * full + r * we + c] = input[ch * n + r * width + c] as f32 / 255.0;
                }
            }
        }
        // Per-channel maxima of a layer's output, laid out `[channel][plane]`.
        let mut note = |l: usize, v: &[f32]| {
            if let Some(s) = stats.as_deref_mut() {
                let per = v.len() / s.0[l].len().max(1);
                for (m, chunk) in s.0[l].iter_mut().zip(v.chunks(per.max(1))) {
                    *m = chunk.iter().fold(*m, |m, &a| m.max(a));
                }
            }
        };
        let a0 = conv3x3_f32(&x, self.channels, he, we, &self.w[0], &self.b[0], C0, 1);
        note(0, &a0);
        let mut p = vec![0.0f32; C0 * hw * hh];
        for ch in 0..C0 {
            for r in 0..hh {
                for c in 0..hw {
                    let g = |dr: usize, dc: usize| a0[ch * full + (2 * r + dr) * we + 2 * c + dc];
                    p[ch * hw * hh + r * hw + c] = g(0, 0).max(g(0, 1)).max(g(1, 0)).max(g(1, 1));
                }
            }
        }
        let mut h = conv3x3_f32(&p, C0, hh, hw, &self.w[1], &self.b[1], CM, DILATIONS[0]);
        note(1, &h);
        for l in 2..=5 {
            h = conv3x3_f32(&h, CM, hh, hw, &self.w[l], &self.b[l], CM, DILATIONS[l - 1]);
            note(l, &h);
        }
        let half = hw * hh;
        let mut q = vec![0.0f32; n];
        let mut f = [0.0f32; C0 + CM];
        let mut h6max = [0.0f32; objsearch_core::nn::CH];
        for r in 0..height {
            for c in 0..width {
                for ch in 0..C0 {
                    f[ch] = a0[ch * full + r * we + c];
                }
                for ch in 0..CM {
                    f[C0 + ch] = h[ch * half + (r / 2) * hw + c / 2];
                }
                let mut out = self.b[7][0];
                for (o, hm) in h6max.iter_mut().enumerate() {
                    let w = &self.w[6][o * (C0 + CM)..(o + 1) * (C0 + CM)];
                    let mut acc = self.b[6][o];
                    for (wi, xi) in w.iter().zip(f.iter()) {
                        acc += wi * xi;
                    }
                    let a = acc.max(0.0);
                    *hm = hm.max(a);
                    out += self.w[7][o] * a;
                }
                q[r * width + c] = out;
            }
        }
        if let Some(s) = stats {
            for (m, v) in s.0[6].iter_mut().zip(h6max) {
                *m = m.max(v);
            }
            s.0[7][0] = s.0[7][0].max(q.iter().fold(0.0f32, |m, &v| m.max(v.abs())));
        }
        q
    }
}

/// Zero-padded 3×3 convolution with dilation and ReLU, `[cout][h][w]`.
#[allow(clippy::too_many_arguments)]
fn conv3x3_f32(
    input: &[f32],
    cin: usize,
    h: usize,
    w: usize,
    wt: &[f32],
    b: &[f32],
    cout: usize,
    d: usize,
) -> Vec<f32> {
    let plane = h * w;
    let mut out = vec![0.0f32; cout * plane];
    for o in 0..cout {
        let op = &mut out[o * plane..(o + 1) * plane];
        op.iter_mut().for_each(|v| *v = b[o]);
        for ci in 0..cin {
            let ip = &input[ci * plane..(ci + 1) * plane];
            for ky in 0..3 {
                let dy = (ky as isize - 1) * d as isize;
                for kx in 0..3 {
                    let dx = (kx as isize - 1) * d as isize;
                    let wv = wt[((o * cin + ci) * 3 + ky) * 3 + kx];
                    let (c0, c1) = (
                        (-dx).max(0) as usize,
                        (w as isize - dx.max(0)).max(0) as usize,
                    );
                    if c0 >= c1 {
                        continue;
                    }
                    for r in 0..h {
                        let rr = r as isize + dy;
                        if rr < 0 || rr >= h as isize {
                            continue;
                        }
                        let src = &ip[rr as usize * w..(rr as usize + 1) * w];
                        let dst = &mut op[r * w..(r + 1) * w];
                        for c in c0..c1 {
                            dst[c] += wv * src[(c as isize + dx) as usize];
                        }
                    }
                }
            }
        }
        op.iter_mut().for_each(|v| *v = v.max(0.0));
    }
    out
}

#[cfg(feature = "train")]
/// Batched burn forward over `[B, C, H_e, W_e]` inputs (already scaled to
/// `[0, 1]` and padded to the even canvas). `params` are `(w, b)` per layer.
pub fn burn_forward(params: &[(Tensor<4>, Tensor<1>)], x: Tensor<4>) -> Tensor<4> {
    use burn::tensor::activation::relu;
    let a0 = relu(conv2d(
        x,
        params[0].0.clone(),
        Some(params[0].1.clone()),
        ConvOptions::new([1, 1], [1, 1], [1, 1], 1),
    ));
    let mut h = max_pool2d(a0.clone(), MaxPoolOptions::new([2, 2]));
    for l in 1..=5 {
        let d = DILATIONS[l - 1];
        h = relu(conv2d(
            h,
            params[l].0.clone(),
            Some(params[l].1.clone()),
            ConvOptions::new([1, 1], [d, d], [d, d], 1),
        ));
    }
    let [bsz, ch, hh, hw] = h.dims();
    let up: Tensor<4> = h
        .reshape([bsz, ch, hh, 1, hw, 1])
        .expand([bsz, ch, hh, 2, hw, 2])
        .reshape([bsz, ch, 2 * hh, 2 * hw]);
    let cat = Tensor::cat(vec![a0, up], 1);
    let h6 = relu(conv2d(
        cat,
        params[6].0.clone(),
        Some(params[6].1.clone()),
        ConvOptions::new([1, 1], [0, 0], [1, 1], 1),
    ));
    conv2d(
        h6,
        params[7].0.clone(),
        Some(params[7].1.clone()),
        ConvOptions::new([1, 1], [0, 0], [1, 1], 1),
    )
}

#[cfg(feature = "train")]
/// Burn tensors of a float net's parameters; `grad` makes them autodiff leaves.
pub fn burn_params(net: &FloatNet, device: &Device, grad: bool) -> Vec<(Tensor<4>, Tensor<1>)> {
    shapes(net.channels)
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let w = Tensor::<4>::from_data(
                TensorData::new(net.w[i].clone(), [s.cout, s.cin, s.k, s.k]),
                device,
            );
            let b = Tensor::<1>::from_data(TensorData::new(net.b[i].clone(), [s.cout]), device);
            if grad {
                (w.autodiff().require_grad(), b.autodiff().require_grad())
            } else {
                (w, b)
            }
        })
        .collect()
}

#[cfg(feature = "train")]
/// Inputs for burn: `states` (each `channels × width × height` bytes) to a
/// `[B, C, H_e, W_e]` tensor.
pub fn burn_input(
    states: &[&[u8]],
    channels: usize,
    width: usize,
    height: usize,
    device: &Device,
) -> Tensor<4> {
    let (we, he) = canvas(width, height);
    let n = width * height;
    let mut v = vec![0.0f32; states.len() * channels * we * he];
    for (bi, s) in states.iter().enumerate() {
        for ch in 0..channels {
            let base = (bi * channels + ch) * we * he;
            for r in 0..height {
                for c in 0..width {
                    v[base + r * we + c] = s[ch * n + r * width + c] as f32 / 255.0;
                }
            }
        }
    }
    Tensor::<4>::from_data(TensorData::new(v, [states.len(), channels, he, we]), device)
}

/// Parse int8 weights from bytes as a `'static` borrow: the bytes are kept
/// for the process, one copy per distinct content (loading the same file
/// again does not grow the process). For a network freed with its last
/// user, use [`OwnedInt8`].
pub fn int8_from_bytes(
    bytes: Vec<u8>,
) -> Result<Int8Net<'static>, objsearch_core::nn::format::WeightsError> {
    static KEPT: std::sync::Mutex<Vec<&'static [u8]>> = std::sync::Mutex::new(Vec::new());
    Int8Net::from_bytes(&bytes)?;
    let mut kept = KEPT.lock().unwrap_or_else(|e| e.into_inner());
    let bytes: &'static [u8] = match kept.iter().find(|k| **k == bytes.as_slice()) {
        Some(k) => k,
        None => {
            let k: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            kept.push(k);
            k
        }
    };
    Int8Net::from_bytes(bytes)
}

/// An int8 network that owns its weights-file bytes (freed with it): the
/// bytes are checked once, and [`OwnedInt8::net`] borrows them.
#[derive(Clone, Debug)]
pub struct OwnedInt8 {
    bytes: std::sync::Arc<[u8]>,
}

impl OwnedInt8 {
    /// Check `bytes` as a weights file and keep them.
    pub fn new(
        bytes: impl Into<std::sync::Arc<[u8]>>,
    ) -> Result<Self, objsearch_core::nn::format::WeightsError> {
        let bytes = bytes.into();
        Int8Net::from_bytes(&bytes)?;
        Ok(Self { bytes })
    }

    /// The network, borrowing the bytes (parsed again: a header and a CRC
    /// over a few KiB, small beside one forward pass).
    pub fn net(&self) -> Int8Net<'_> {
        Int8Net::from_bytes(&self.bytes).expect("checked in OwnedInt8::new")
    }

    /// The weights-file bytes.
    pub fn bytes(&self) -> &[u8] {
        &self.bytes
    }
}

/// The network behind the host's BBDPS policy.
#[derive(Clone)]
pub enum HostNet {
    /// None: BBDPS falls back to the nearest centroid.
    None,
    /// The float reference network.
    Float(std::sync::Arc<FloatNet>),
    /// The int8 engine (scratch is per thread) on `'static` bytes (built
    /// in, or kept for the process).
    Int8(std::sync::Arc<Int8Net<'static>>),
    /// The int8 engine on bytes the network owns.
    Int8Owned(std::sync::Arc<OwnedInt8>),
    /// The float network, keeping every input it is asked about with the
    /// cells asked for (`quant-check`'s decision states).
    Logging(std::sync::Arc<FloatNet>, InputLog),
}

/// Inputs a [`HostNet::Logging`] was asked about: (channel-major planes,
/// the cells asked for), in order.
pub type InputLog = std::sync::Arc<std::sync::Mutex<Vec<(Vec<u8>, Vec<u16>)>>>;

/// The whole input tensor as channel-major planes (what [`FloatNet::forward`]
/// reads), from the rows BBDPS hands its network.
pub fn planes(input: &dyn InputRows, width: usize, height: usize, channels: usize) -> Vec<u8> {
    let mut row = vec![0i8; width * channels];
    let mut out = vec![0u8; channels * width * height];
    let ok = objsearch_core::nn::read_planes(input, width, height, channels, &mut row, &mut out);
    debug_assert!(ok, "buffers sized for the grid");
    out
}

thread_local! {
    static SCRATCH: std::cell::RefCell<(Vec<i8>, Vec<i32>)> = const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
}

impl QNetwork for HostNet {
    type Error = ForwardError;
    fn channels(&self) -> usize {
        match self {
            HostNet::None => 4,
            HostNet::Float(f) | HostNet::Logging(f, _) => f.channels,
            HostNet::Int8(i) => i.variant().channels(),
            HostNet::Int8Owned(i) => i.net().variant().channels(),
        }
    }
    fn q_cells(
        &mut self,
        input: &dyn InputRows,
        width: u16,
        height: u16,
        cells: &[u16],
        q: &mut [f32],
    ) -> Result<(), ForwardError> {
        let (w, h) = (width as usize, height as usize);
        match self {
            HostNet::None => Err(ForwardError::NoNetwork),
            HostNet::Float(f) | HostNet::Logging(f, _) => {
                let x = planes(input, w, h, f.channels);
                let out = f.forward(&x, w, h, None);
                for (o, &c) in q.iter_mut().zip(cells) {
                    *o = out[c as usize];
                }
                if let HostNet::Logging(_, log) = self {
                    log.lock()
                        .expect("no thread panicked holding the log")
                        .push((x, cells.to_vec()));
                }
                Ok(())
            }
            HostNet::Int8(i) => int8_q_cells(**i, input, width, height, cells, q),
            HostNet::Int8Owned(i) => int8_q_cells(i.net(), input, width, height, cells, q),
        }
    }
}

/// Q at `cells` from the int8 engine (scratch per thread), through the
/// core's adapter exactly as the firmware uses it.
pub fn int8_q_cells(
    net: Int8Net<'_>,
    input: &dyn InputRows,
    width: u16,
    height: u16,
    cells: &[u16],
    q: &mut [f32],
) -> Result<(), ForwardError> {
    let (w, h) = (width as usize, height as usize);
    SCRATCH.with(|s| {
        let (scratch, acc) = &mut *s.borrow_mut();
        let need = scratch_len(net.variant().channels(), w, h, cells.len());
        scratch.resize(need, 0);
        acc.resize(cells.len(), 0);
        objsearch_core::nn::Int8Q::new(net, scratch, acc)
            .q_cells(input, width, height, cells, q)
            .map_err(ForwardError::Int8)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shape_errors_name_the_layer_and_array() {
        let net = FloatNet::new(Variant::Paper, 1);
        assert_eq!(net.check(), Ok(()));
        let mut short = net.clone();
        short.b[3].pop();
        let e = short.check().unwrap_err();
        assert!(
            matches!(
                e,
                NetError::Size {
                    layer: 3,
                    array: "b",
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().starts_with("layer 3: b has"), "{e}");
        let mut nan = net.clone();
        nan.w[5][0] = f32::NAN;
        assert_eq!(nan.check(), Err(NetError::NonFinite(5)));
        let mut five = net;
        five.channels = 5;
        assert!(matches!(
            five.check(),
            Err(NetError::Size {
                layer: 0,
                array: "w",
                ..
            })
        ));
        assert_eq!(
            HostNet::None.q_cells(
                &objsearch_core::nn::Planes::new(&[0; 4], 1, 1, 4).unwrap(),
                1,
                1,
                &[0],
                &mut [0.0]
            ),
            Err(ForwardError::NoNetwork)
        );
    }
}
