//! One DQN gradient step with burn (Sec. III-C d): Double-DQN targets,
//! the Huber loss of `Q(s, a)`, the gradients, clipping, and Adam.

use crate::episode::env::State;
use crate::learn::buffer::Transition;
use crate::learn::train::{Adam, TrainConfig};
use crate::net::qnet::{burn_forward, burn_input, burn_params, FloatNet};
use burn::tensor::{Device, Tensor, TensorData};
use objsearch_core::nn::canvas;

/// Double-DQN targets `y = r + γ Q_target(s', argmax_{a' ∈ U(s')} Q(s', a'))`
/// of a batch (`y = r` for terminal transitions), without gradients.
fn targets(
    online: &FloatNet,
    target: &FloatNet,
    batch: &[&Transition],
    width: usize,
    height: usize,
    gamma: f32,
) -> Vec<f32> {
    let device = Device::default();
    let (we, he) = canvas(width, height);
    let mut y: Vec<f32> = batch.iter().map(|t| t.reward).collect();
    let nexts: Vec<(usize, &State)> = batch
        .iter()
        .enumerate()
        .filter_map(|(i, t)| t.next.as_deref().map(|n| (i, n)))
        .collect();
    if nexts.is_empty() {
        return y;
    }
    let states: Vec<&[u8]> = nexts.iter().map(|(_, n)| n.tensor.as_slice()).collect();
    let x = burn_input(&states, online.channels, width, height, &device);
    let q_of = |net: &FloatNet, x: Tensor<4>| -> Vec<f32> {
        burn_forward(&burn_params(net, &device, false), x)
            .into_data()
            .try_to_vec::<f32>()
            .unwrap_or_default()
    };
    let (qo, qt) = (q_of(online, x.clone()), q_of(target, x));
    for (k, (i, n)) in nexts.iter().enumerate() {
        let at = |c: u16| k * we * he + (c as usize / width) * we + c as usize % width;
        let best = n
            .admissible
            .iter()
            .copied()
            .max_by(|&a, &b| qo[at(a)].total_cmp(&qo[at(b)]));
        // A short result (a failed forward pass) bootstraps from 0.
        let boot = best.and_then(|a| qt.get(at(a)).copied()).unwrap_or(0.0);
        y[*i] += gamma * boot;
    }
    y
}

/// A gradient's values (empty if there is none).
fn flat<const D: usize>(g: Option<Tensor<D>>) -> Vec<f32> {
    g.and_then(|t| t.into_data().try_to_vec::<f32>().ok())
        .unwrap_or_default()
}

/// Gradients of `loss` for `params`, per layer: weights first, then biases.
fn gradients(params: &[(Tensor<4>, Tensor<1>)], loss: Tensor<1>) -> Vec<Vec<f32>> {
    let grads = loss.backward();
    let mut g: Vec<Vec<f32>> = params.iter().map(|(w, _)| flat(w.grad(&grads))).collect();
    g.extend(params.iter().map(|(_, b)| flat(b.grad(&grads))));
    g
}

/// One gradient step on a batch: Huber loss (δ = 1) of `Q(s, a)` against the
/// Double-DQN targets, the global gradient norm clipped at 10, Adam. Returns
/// the mean loss.
pub fn train_step(
    online: &mut FloatNet,
    target: &FloatNet,
    adam: &mut Adam,
    batch: &[&Transition],
    width: usize,
    height: usize,
    cfg: &TrainConfig,
) -> f32 {
    let device = Device::default();
    let (we, he) = canvas(width, height);
    let bsz = batch.len();
    let y = targets(online, target, batch, width, height, cfg.gamma);
    // Online forward with gradients; pick Q(s, a) with a one-hot mask.
    let params = burn_params(online, &device, true);
    let states: Vec<&[u8]> = batch.iter().map(|t| t.state.tensor.as_slice()).collect();
    let x = burn_input(&states, online.channels, width, height, &device);
    let q = burn_forward(&params, x).reshape([bsz, we * he]);
    let mut mask = vec![0.0f32; bsz * we * he];
    for (i, t) in batch.iter().enumerate() {
        let (r, c) = (t.action as usize / width, t.action as usize % width);
        mask[i * we * he + r * we + c] = 1.0;
    }
    let mask = Tensor::<2>::from_data(TensorData::new(mask, [bsz, we * he]), &device);
    let qa = (q * mask).sum_dim(1).reshape([bsz]);
    let yt = Tensor::<1>::from_data(TensorData::new(y, [bsz]), &device);
    let d = (qa - yt).abs();
    let small = d.clone().clamp_max(1.0);
    let loss = (small.clone() * small.clone() * 0.5 + (d - small)).mean();
    let loss_v: f32 = loss
        .clone()
        .into_data()
        .try_to_vec::<f32>()
        .ok()
        .and_then(|v| v.first().copied())
        .unwrap_or(f32::NAN);
    let mut g = gradients(&params, loss);
    let norm: f32 = g.iter().flatten().map(|x| x * x).sum::<f32>().sqrt();
    if norm.is_finite() && norm > 10.0 {
        let s = 10.0 / norm;
        g.iter_mut().flatten().for_each(|x| *x *= s);
    }
    let shapes_match = g
        .iter()
        .zip(online.w.iter().chain(online.b.iter()))
        .all(|(a, b)| a.len() == b.len());
    if norm.is_finite() && shapes_match {
        adam.step(online, &g, cfg.lr);
    }
    loss_v
}
