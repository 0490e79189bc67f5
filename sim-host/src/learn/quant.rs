//! Post-training int8 quantisation (TFLite style) and the float-vs-int8
//! comparison behind `objsearch quant-check`.
//!
//! Scales: input 1/255 (the input bytes are used as they are); each layer's output scale is
//! its largest activation on a calibration set of belief tensors collected in
//! episodes, divided by 127 (layers 0 and 5 share the larger of the two, so
//! the head's concat needs no rescaling). Weights: per output channel,
//! `s_w = max|w| / 127`, `w_q = round(w / s_w)`. Biases: `round(b / (s_x s_w))`
//! in int32. Requantisation multiplier `s_x s_w / s_y` as `(m, shift)`.

use crate::episode::{Episode, EpisodeConfig};
use crate::eval::{
    episode_seed, evaluate, start_poses, BrainSpec, EvalError, EvalSpec, MethodSpec,
};
use crate::net::qnet::{ActivationMax, FloatNet, HostNet};
use crate::net::store::{StoreError, WeightsStore};
use crate::world::World;
use objsearch_core::nn::format::{encode, LayerRecord, TrainedFor, WeightsRecord, MAGIC, VERSION};
use objsearch_core::nn::{
    quantize_multiplier, scratch_len, shapes, Int8Net, LayerShape, Variant, LAYERS,
};
use objsearch_core::policy::Method;
use serde::Serialize;
use std::path::Path;
use std::sync::Arc;

/// Why a network could not be quantised, exported or checked.
#[derive(Debug, thiserror::Error)]
pub enum QuantError {
    /// The float network does not have the architecture's shapes.
    #[error("{0}")]
    Network(String),
    /// A requantisation multiplier does not fit `[2^30, 2^31)` with a valid shift.
    #[error("layer {layer} channel {channel}: multiplier out of range")]
    Multiplier {
        /// Layer index.
        layer: usize,
        /// Output channel.
        channel: usize,
    },
    /// The weights record does not fit the encoding buffer.
    #[error("encoding failed: the weights record does not fit {ENCODE_BUFFER} bytes")]
    Encode,
    /// A weights file could not be read or written.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The calibration episodes could not be played (the reason in the
    /// message, not as a source, so that a `{:#}` chain shows it once).
    #[error("calibration episodes: {0}")]
    Calibration(crate::episode::env::EnvError),
    /// Sampling states or the eval comparison failed.
    #[error(transparent)]
    Eval(#[from] EvalError),
}

/// Largest encoded weights file.
const ENCODE_BUFFER: usize = 64 * 1024;

impl From<crate::episode::env::EnvError> for QuantError {
    fn from(e: crate::episode::env::EnvError) -> Self {
        QuantError::Calibration(e)
    }
}

/// Most calibration episodes per export (`--calibration-episodes`; 50
/// times the 200 `train` uses): memory does not grow with them (each
/// episode is folded into the activation maxima as it ends), the time does.
pub const MAX_CALIBRATION_EPISODES: usize = 10_000;

/// Seeds of export calibration episodes: the training seed, on a stream of
/// their own (also the general network's, per world).
pub(crate) const EXPORT_SEED: u64 = 0xca11;

/// Largest activations over a calibration set of tensors.
pub fn activation_ranges(
    net: &FloatNet,
    states: &[Vec<u8>],
    width: usize,
    height: usize,
) -> ActivationMax {
    let mut m = ActivationMax::zeros(net.channels);
    for s in states {
        net.forward(s, width, height, Some(&mut m));
    }
    m
}

/// The input's scale: the input bytes are used as they are.
const INPUT_SCALE: f64 = 1.0 / 255.0;

/// The smallest activation maximum counted (a channel that never fires).
const SCALE_FLOOR: f64 = 1e-6;

/// One layer's quantised arrays, as the file's bytes.
struct LayerBytes {
    weights: Vec<u8>,
    bias: Vec<u8>,
    multiplier: Vec<u8>,
    shift: Vec<u8>,
}

/// Quantise a float network into weights-file bytes that record
/// `trained_for`.
pub fn quantize(
    net: &FloatNet,
    ranges: &ActivationMax,
    trained_for: TrainedFor<'_>,
) -> Result<Vec<u8>, QuantError> {
    net.check()
        .map_err(|e| QuantError::Network(e.to_string()))?;
    let sh = shapes(net.channels);
    if ranges.0.len() != LAYERS || ranges.0.iter().zip(&sh).any(|(r, s)| r.len() != s.cout) {
        return Err(QuantError::Network(
            "activation ranges do not have the network's shape".into(),
        ));
    }
    let out_ch = activation_scales(ranges);
    let mut bufs: Vec<LayerBytes> = Vec::new();
    let mut q_scale = 1.0f64;
    for (l, s) in sh.iter().enumerate() {
        let (bytes, last) = quantize_layer(net, l, s, &input_scales(l, &sh, &out_ch), &out_ch)?;
        if let Some(scale) = last {
            q_scale = scale;
        }
        bufs.push(bytes);
    }
    encode_weights(net.channels, trained_for, &sh, &bufs, &out_ch, q_scale)
}

/// Per layer (but the last) and output channel: the activation scale (ReLU
/// outputs in [0, 127]). A channel's scale is folded into the next layer's
/// weights for that input channel, so the engine needs nothing per channel
/// but the requantisation multipliers it already has.
fn activation_scales(ranges: &ActivationMax) -> Vec<Vec<f64>> {
    (0..LAYERS - 1)
        .map(|l| {
            ranges.0[l]
                .iter()
                .map(|&r| (r as f64).max(SCALE_FLOOR) / 127.0)
                .collect()
        })
        .collect()
}

/// The scales of layer `l`'s input channels.
fn input_scales(l: usize, sh: &[LayerShape], out_ch: &[Vec<f64>]) -> Vec<f64> {
    match l {
        0 => vec![INPUT_SCALE; sh[0].cin],
        // The head reads layer 0's output and layer 5's, concatenated.
        6 => out_ch[0].iter().chain(&out_ch[5]).copied().collect(),
        _ => out_ch[l - 1].clone(),
    }
}

/// Layer `l` (shape `s`, input channel scales `s_in_l`) quantised: its
/// bytes and, for the last layer, the accumulator scale of its (last)
/// output channel, which turns accumulators into Q values.
fn quantize_layer(
    net: &FloatNet,
    l: usize,
    s: &LayerShape,
    s_in_l: &[f64],
    out_ch: &[Vec<f64>],
) -> Result<(LayerBytes, Option<f64>), QuantError> {
    let per = s.cin * s.k * s.k;
    let taps = s.k * s.k;
    let (mut wq, mut bq, mut mq, mut sq) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut q_scale = None;
    #[allow(clippy::needless_range_loop)] // `o` indexes the weights, biases and scales
    for o in 0..s.cout {
        // The weights times their input's scale: int8 weights at one
        // scale per output channel against integer inputs.
        let w: Vec<f64> = net.w[l][o * per..(o + 1) * per]
            .iter()
            .enumerate()
            .map(|(j, &x)| x as f64 * s_in_l[j / taps])
            .collect();
        let acc_scale = w.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(1e-30) / 127.0;
        for &x in &w {
            wq.push(((x / acc_scale).round().clamp(-127.0, 127.0) as i8) as u8);
        }
        let b = (net.b[l][o] as f64 / acc_scale)
            .round()
            .clamp(i32::MIN as f64, i32::MAX as f64) as i32;
        bq.extend_from_slice(&b.to_le_bytes());
        if l + 1 < LAYERS {
            let (m, shift) =
                quantize_multiplier(acc_scale / out_ch[l][o]).ok_or(QuantError::Multiplier {
                    layer: l,
                    channel: o,
                })?;
            mq.extend_from_slice(&m.to_le_bytes());
            sq.push(shift);
        } else {
            q_scale = Some(acc_scale);
            mq.extend_from_slice(&(1i32 << 30).to_le_bytes());
            sq.push(0);
        }
    }
    let bytes = LayerBytes {
        weights: wq,
        bias: bq,
        multiplier: mq,
        shift: sq,
    };
    Ok((bytes, q_scale))
}

/// The weights file of `channels` input channels: the layers' bytes and
/// the per-layer scales, the largest channel's (informational but the
/// last, `q_scale`, which turns accumulators into Q values).
fn encode_weights(
    channels: usize,
    trained_for: TrainedFor<'_>,
    sh: &[LayerShape; LAYERS],
    bufs: &[LayerBytes],
    out_ch: &[Vec<f64>],
    q_scale: f64,
) -> Result<Vec<u8>, QuantError> {
    let mut out_scale = [0f64; LAYERS];
    for l in 0..LAYERS - 1 {
        out_scale[l] = out_ch[l].iter().fold(SCALE_FLOOR / 127.0, |m, &v| m.max(v));
    }
    out_scale[LAYERS - 1] = q_scale;
    let layers: [LayerRecord<'_>; LAYERS] = std::array::from_fn(|l| LayerRecord {
        cin: sh[l].cin as u16,
        cout: sh[l].cout as u16,
        k: sh[l].k as u8,
        dilation: sh[l].dilation as u8,
        weights: &bufs[l].weights,
        bias: &bufs[l].bias,
        multiplier: &bufs[l].multiplier,
        shift: &bufs[l].shift,
    });
    let rec = WeightsRecord {
        magic: MAGIC,
        version: VERSION,
        channels: channels as u8,
        trained_for,
        input_scale: INPUT_SCALE as f32,
        scales: out_scale.map(|x| x as f32),
        layers,
    };
    let mut buf = vec![0u8; ENCODE_BUFFER];
    let bytes = encode(&rec, &mut buf).ok_or(QuantError::Encode)?;
    Ok(bytes.to_vec())
}

/// A decision state sampled from an episode.
#[derive(Clone, Debug)]
pub struct Sample {
    /// World index.
    pub world: usize,
    /// Input bytes.
    pub state: Vec<u8>,
    /// The centroid cells BBDPS asked Q for (the selectable clusters').
    pub admissible: Vec<u16>,
}

/// Decision states from `episodes` episodes per world, run with BBDPS on the
/// float network `nets[w]` (eval protocol start poses, stream `seed`).
pub fn sample_states(
    worlds: &[(World, u8)],
    nets: &[Arc<FloatNet>],
    episodes: usize,
    seed: u64,
    base: &EpisodeConfig,
) -> Result<Vec<Sample>, EvalError> {
    let mut out = Vec::new();
    for (wi, (w, t)) in worlds.iter().enumerate() {
        let starts = start_poses(w, *t, episodes, seed, base)?;
        // The float network records every input BBDPS hands it, with the
        // selectable centroids it asks about.
        let log = Arc::new(std::sync::Mutex::new(Vec::new()));
        let mut cfg = base.clone();
        cfg.net = HostNet::Logging(nets[wi].clone(), log.clone());
        for (e, s) in starts.iter().enumerate() {
            let mut ep = Episode::new(w, Method::Bbdps, *t, *s, episode_seed(seed, wi, e), &cfg);
            while ep.advance().is_some() {}
        }
        let states = std::mem::take(&mut *log.lock().expect("no thread panicked holding the log"));
        out.extend(states.into_iter().map(|(state, admissible)| Sample {
            world: wi,
            state,
            admissible,
        }));
    }
    Ok(out)
}

/// Float vs int8 on sampled states.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Agreement {
    /// States compared.
    pub states: usize,
    /// Fraction whose top-1 admissible goal is the same.
    pub top1: f64,
    /// Mean over states of max |Q_f − Q_q| / (Q_f range over admissible goals).
    pub rel_err_mean: f64,
    /// Largest such relative error.
    pub rel_err_max: f64,
}

/// Compare a float and an int8 network on samples of one world.
pub fn compare(
    float: &FloatNet,
    int8: &Int8Net<'_>,
    samples: &[&Sample],
    width: usize,
    height: usize,
) -> Agreement {
    let mut agree = 0usize;
    let mut rel = Vec::new();
    let mut scratch = vec![0i8; scratch_len(float.channels, width, height, width * height)];
    let mut acc = vec![0i32; width * height];
    for s in samples {
        if s.admissible.is_empty() {
            continue;
        }
        let qf = float.forward(&s.state, width, height, None);
        if int8
            .forward(&s.state, width, height, &mut scratch, &mut acc)
            .is_err()
        {
            rel.push(f64::INFINITY);
            continue;
        }
        let qs = int8.q_scale() as f64;
        let arg = |f: &dyn Fn(usize) -> f64| {
            s.admissible
                .iter()
                .copied()
                .max_by(|&a, &b| f(a as usize).total_cmp(&f(b as usize)))
        };
        let (af, ai) = (arg(&|c| qf[c] as f64), arg(&|c| acc[c] as f64 * qs));
        agree += (af == ai) as usize;
        let (mut lo, mut hi, mut err) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
        for &c in &s.admissible {
            let (f, q) = (qf[c as usize] as f64, acc[c as usize] as f64 * qs);
            lo = lo.min(f);
            hi = hi.max(f);
            err = err.max((f - q).abs());
        }
        rel.push(if hi > lo { err / (hi - lo) } else { 0.0 });
    }
    let n = rel.len().max(1) as f64;
    Agreement {
        states: rel.len(),
        top1: agree as f64 / n,
        rel_err_mean: rel.iter().sum::<f64>() / n,
        rel_err_max: rel.iter().fold(0.0f64, |m, &x| m.max(x)),
    }
}

/// The whole `quant-check` report.
#[derive(Clone, Debug, Serialize)]
pub struct QuantReport {
    /// Variant checked.
    pub variant: String,
    /// Per world: (name, agreement).
    pub agreement: Vec<(String, Agreement)>,
    /// All worlds together.
    pub overall: Agreement,
    /// Eval with the float and the int8 network (same seeds).
    pub eval: Vec<QuantEval>,
    /// Goals: top-1 ≥ 99.5%, SR within 1 point on every world.
    pub top1_goal_met: bool,
    /// Whether SR differs by at most 0.01 on every world.
    pub sr_goal_met: bool,
}

/// Eval numbers for one world.
#[derive(Clone, Debug, Serialize)]
pub struct QuantEval {
    /// World.
    pub world: String,
    /// Float SR.
    pub float_sr: f64,
    /// int8 SR.
    pub int8_sr: f64,
    /// Float mean actions over its successes.
    pub float_actions: f64,
    /// int8 mean actions over its successes.
    pub int8_actions: f64,
    /// Episodes where the two made any different decision outcome.
    pub episodes: usize,
}

impl QuantReport {
    /// Markdown table.
    pub fn table(&self) -> String {
        let mut s = format!("quant-check ({})\n\n| world | states | top-1 agreement | mean rel. Q error | max rel. Q error |\n|---|---|---|---|---|\n", self.variant);
        for (w, a) in self
            .agreement
            .iter()
            .chain(std::iter::once(&("all".to_string(), self.overall.clone())))
        {
            s.push_str(&format!(
                "| {w} | {} | {:.4} | {:.4} | {:.4} |\n",
                a.states, a.top1, a.rel_err_mean, a.rel_err_max
            ));
        }
        s.push_str("\n| world | episodes | SR float | SR int8 | actions float | actions int8 |\n|---|---|---|---|---|---|\n");
        for e in &self.eval {
            s.push_str(&format!(
                "| {} | {} | {:.2} | {:.2} | {:.1} | {:.1} |\n",
                e.world, e.episodes, e.float_sr, e.int8_sr, e.float_actions, e.int8_actions
            ));
        }
        s.push_str(&format!(
            "\ntop-1 ≥ 99.5%: {}; SR within 1 point: {}\n",
            if self.top1_goal_met { "met" } else { "NOT met" },
            if self.sr_goal_met { "met" } else { "NOT met" }
        ));
        s
    }
}

/// Run the check: load `<dir>/<name>.float.json` and `<dir>/<name>.bin` per
/// world (named as in [`crate::net::store`]; with `general`, the general network
/// for every world), sample states, compare, and evaluate both. `progress`
/// is called once per finished eval episode (`2 · episodes` per world).
#[allow(clippy::too_many_arguments)]
pub fn quant_check(
    worlds: &[(World, u8)],
    variant: Variant,
    general: bool,
    dir: &Path,
    sample_episodes: usize,
    episodes: usize,
    seed: u64,
    base: &EpisodeConfig,
    progress: &(dyn Fn() + Sync),
) -> Result<QuantReport, QuantError> {
    let store = WeightsStore::new(dir);
    let mut floats = Vec::new();
    let mut int8s = Vec::new();
    for (w, _) in worlds {
        if general {
            floats.push(Arc::new(store.load_general_float(variant)?));
            int8s.push(store.load_general_int8(variant)?);
        } else {
            floats.push(Arc::new(store.load_float(w, variant)?));
            int8s.push(store.load_int8(w, variant)?);
        }
    }
    // Sample on a seed stream apart from the eval's.
    let samples = sample_states(worlds, &floats, sample_episodes, seed ^ 0x9a11, base)?;
    let mut agreement = Vec::new();
    for (wi, (w, _)) in worlds.iter().enumerate() {
        let ss: Vec<&Sample> = samples.iter().filter(|s| s.world == wi).collect();
        agreement.push((
            w.name.clone(),
            compare(
                &floats[wi],
                &int8s[wi],
                &ss,
                w.grid.width() as usize,
                w.grid.height() as usize,
            ),
        ));
    }
    let overall = overall_agreement(&agreement);
    let eval = float_vs_int8_eval(worlds, &floats, &int8s, episodes, seed, base, progress)?;
    Ok(QuantReport {
        variant: if general {
            "general".to_string()
        } else {
            variant.name().to_string()
        },
        top1_goal_met: overall.top1 >= 0.995,
        sr_goal_met: eval
            .iter()
            .all(|e| (e.float_sr - e.int8_sr).abs() <= 0.01 + 1e-9),
        agreement,
        overall,
        eval,
    })
}

/// The worlds' agreements pooled, weighted by their state counts.
fn overall_agreement(agreement: &[(String, Agreement)]) -> Agreement {
    let total: usize = agreement.iter().map(|a| a.1.states).sum();
    Agreement {
        states: total,
        top1: agreement
            .iter()
            .map(|a| a.1.top1 * a.1.states as f64)
            .sum::<f64>()
            / total.max(1) as f64,
        rel_err_mean: agreement
            .iter()
            .map(|a| a.1.rel_err_mean * a.1.states as f64)
            .sum::<f64>()
            / total.max(1) as f64,
        rel_err_max: agreement
            .iter()
            .map(|a| a.1.rel_err_max)
            .fold(0.0, f64::max),
    }
}

/// The eval protocol with the float and the int8 networks (same seeds).
fn float_vs_int8_eval(
    worlds: &[(World, u8)],
    floats: &[Arc<FloatNet>],
    int8s: &[Int8Net<'static>],
    episodes: usize,
    seed: u64,
    base: &EpisodeConfig,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<QuantEval>, EvalError> {
    let methods = vec![
        MethodSpec {
            name: "float".into(),
            method: Method::Bbdps,
            nets: floats.iter().map(|f| HostNet::Float(f.clone())).collect(),
            ..MethodSpec::plain(Method::Bbdps)
        },
        MethodSpec {
            name: "int8".into(),
            method: Method::Bbdps,
            nets: int8s.iter().map(|n| HostNet::Int8(Arc::new(*n))).collect(),
            ..MethodSpec::plain(Method::Bbdps)
        },
    ];
    let spec = EvalSpec {
        worlds,
        methods: &methods,
        episodes,
        seed,
        cfg: base.clone(),
        brain: BrainSpec::Native,
    };
    let r = evaluate(&spec, progress)?;
    Ok(r.worlds
        .iter()
        .map(|w| QuantEval {
            world: w.name.clone(),
            float_sr: w.methods[0].sr,
            int8_sr: w.methods[1].sr,
            float_actions: w.methods[0].own.actions_mean,
            int8_actions: w.methods[1].own.actions_mean,
            episodes,
        })
        .collect())
}

/// Calibrate on `episodes` greedy training-target episodes (seed stream
/// `seed`) and quantise: the weights-file bytes, and the number of
/// calibration states.
pub fn calibrate_and_quantize(
    world: &World,
    net: &FloatNet,
    episodes: usize,
    seed: u64,
    base: &EpisodeConfig,
) -> Result<(Vec<u8>, usize), QuantError> {
    let (ranges, states) = crate::learn::train::decision_ranges(world, net, episodes, seed, base)?;
    // What the float network records (checked against `world` when it was
    // loaded), else `world` itself.
    let bytes = match &net.trained_for {
        Some(t) => quantize(net, &ranges, t.as_core())?,
        None => quantize(net, &ranges, world.trained_for())?,
    };
    Ok((bytes, states))
}

/// Calibrate the general network on `episodes` greedy training-target
/// episodes on each of `worlds` (activation maxima pooled over all of them)
/// and quantise it as [`crate::net::store::GENERAL_TRAINED_FOR`]: the bytes and
/// the number of calibration states.
pub fn calibrate_general(
    worlds: &[World],
    net: &FloatNet,
    episodes: usize,
    seed: u64,
    base: &EpisodeConfig,
) -> Result<(Vec<u8>, usize), QuantError> {
    let mut ranges = ActivationMax::zeros(net.channels);
    let mut n = 0;
    for (i, w) in worlds.iter().enumerate() {
        let (r, states) = crate::learn::train::decision_ranges(
            w,
            net,
            episodes,
            seed ^ EXPORT_SEED ^ (i as u64) << 20,
            base,
        )?;
        ranges.merge(&r);
        n += states;
    }
    Ok((
        quantize(net, &ranges, crate::net::store::GENERAL_TRAINED_FOR)?,
        n,
    ))
}
