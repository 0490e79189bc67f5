//! The reference forward pass of the Q-network (Sec. III-C c): the
//! architecture of [`crate::nn::arch`] written out plainly, one
//! multiply-accumulate at a time, over whole channel-major planes. It is
//! the definition the fast in-place engine ([`crate::nn::engine`]) is held
//! to: the tests compare their integers on every committed network, dense
//! and at a few cells, within the sparsity masks and beyond them.

use crate::nn::arch::*;
use crate::nn::engine::{EngineError, Int8Net, Planes};
use crate::nn::format::{le_i32, LayerRecord};

impl Int8Net<'_> {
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
        let cin = self.variant().channels();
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
        let l = &self.record().layers;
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
    l: &LayerRecord<'_>,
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
