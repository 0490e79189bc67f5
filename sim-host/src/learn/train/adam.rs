//! Adam (β₁ = 0.9, β₂ = 0.999, ε = 1e-8) on the plain weight vectors of a
//! [`FloatNet`]: the optimiser state a checkpoint keeps.

use crate::net::qnet::FloatNet;
use serde::{Deserialize, Serialize};

/// Adam state over the flat parameter list.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Adam {
    /// First moments, per layer (w then b).
    pub m: Vec<Vec<f32>>,
    /// Second moments.
    pub v: Vec<Vec<f32>>,
    /// Steps taken.
    pub t: u64,
}

impl Adam {
    /// Zero moments shaped like `net`'s parameters, no steps taken.
    pub fn new(net: &FloatNet) -> Self {
        let shapes: Vec<usize> = net.w.iter().chain(net.b.iter()).map(|x| x.len()).collect();
        Self {
            m: shapes.iter().map(|&n| vec![0.0; n]).collect(),
            v: shapes.iter().map(|&n| vec![0.0; n]).collect(),
            t: 0,
        }
    }

    /// One Adam step of `net` along `grads` (per layer: weights, then
    /// biases) at learning rate `lr`.
    pub fn step(&mut self, net: &mut FloatNet, grads: &[Vec<f32>], lr: f32) {
        let (b1, b2, eps) = (0.9f32, 0.999f32, 1e-8f32);
        self.t += 1;
        let c1 = 1.0 - b1.powi(self.t as i32);
        let c2 = 1.0 - b2.powi(self.t as i32);
        let layers = net.w.len();
        for (k, g) in grads.iter().enumerate() {
            let p = if k < layers {
                &mut net.w[k]
            } else {
                &mut net.b[k - layers]
            };
            let (m, v) = (&mut self.m[k], &mut self.v[k]);
            for i in 0..p.len() {
                let gi = g[i];
                m[i] = b1 * m[i] + (1.0 - b1) * gi;
                v[i] = b2 * v[i] + (1.0 - b2) * gi * gi;
                p[i] -= lr * (m[i] / c1) / ((v[i] / c2).sqrt() + eps);
            }
        }
    }
}
