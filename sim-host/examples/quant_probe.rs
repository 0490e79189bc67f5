//! Where int8 error comes from: top-1 agreement of the float network with
//! (a) the same network with int8-rounded weights (per output channel, the
//! input scales folded in as `quantize` does) and float activations, and
//! (b) the int8 engine. `cargo run --release -p objsearch-sim --example
//! quant_probe -- WORLD [WEIGHTS_DIR]`.

use objsearch_core::nn::{scratch_len, shapes, Variant, LAYERS};
use objsearch_sim::episode::EpisodeConfig;
use objsearch_sim::learn::quant::{activation_ranges, quantize, sample_states};
use objsearch_sim::net::store::WeightsStore;
use objsearch_sim::world::World;
use std::sync::Arc;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let world = World::builtin(args.get(1).map_or("apartment", |s| s.as_str()))
        .expect("office or apartment");
    let dir = args.get(2).map_or("weights", |s| s.as_str());
    let store = WeightsStore::new(dir);
    let net = store.load_float(&world, Variant::Paper).unwrap();
    let base = EpisodeConfig::default();
    let t = world.eval_target;
    let worlds = vec![(world.clone(), t)];
    let samples = sample_states(&worlds, &[Arc::new(net.clone())], 120, 0x9a11, &base).unwrap();
    let (w, h) = (world.grid.width() as usize, world.grid.height() as usize);
    let states: Vec<Vec<u8>> = samples.iter().map(|s| s.state.clone()).collect();
    let ranges = activation_ranges(&net, &states, w, h);
    // (a) weights rounded to int8 at their folded scale, then dequantised.
    let sh = shapes(net.channels);
    let mut wq = net.clone();
    let s_in = |l: usize| -> Vec<f64> {
        let ch = |l: usize| {
            ranges.0[l]
                .iter()
                .map(|&r| (r as f64).max(1e-6) / 127.0)
                .collect::<Vec<f64>>()
        };
        match l {
            0 => vec![1.0 / 255.0; sh[0].cin],
            6 => ch(0).into_iter().chain(ch(5)).collect(),
            _ => ch(l - 1),
        }
    };
    for (l, &s) in sh.iter().enumerate() {
        let per = s.cin * s.k * s.k;
        let si = s_in(l);
        for o in 0..s.cout {
            let blk = &mut wq.w[l][o * per..(o + 1) * per];
            let eff: Vec<f64> = blk
                .iter()
                .enumerate()
                .map(|(j, &x)| x as f64 * si[j / (s.k * s.k)])
                .collect();
            let sc = eff.iter().fold(0.0f64, |m, x| m.max(x.abs())) / 127.0;
            for (j, x) in blk.iter_mut().enumerate() {
                *x = ((eff[j] / sc).round() * sc / si[j / (s.k * s.k)]) as f32;
            }
        }
    }
    // Per layer: only that layer's weights rounded.
    let mut per_layer = Vec::new();
    for only in 0..LAYERS {
        let mut one = net.clone();
        one.w[only] = wq.w[only].clone();
        let mut agree = 0;
        let mut m = 0;
        for s in &samples {
            if s.admissible.len() < 2 {
                continue;
            }
            m += 1;
            let arg = |q: &dyn Fn(usize) -> f64| {
                s.admissible
                    .iter()
                    .copied()
                    .max_by(|&a, &b| q(a as usize).total_cmp(&q(b as usize)))
            };
            let qf = net.forward(&s.state, w, h, None);
            let qo = one.forward(&s.state, w, h, None);
            agree += (arg(&|c| qf[c] as f64) == arg(&|c| qo[c] as f64)) as usize;
        }
        per_layer.push(format!("{only}: {:.4}", agree as f64 / m.max(1) as f64));
    }
    println!("weights of one layer only: {}", per_layer.join(", "));
    let bytes = quantize(&net, &ranges, world.trained_for()).unwrap();
    let q8 = objsearch_core::nn::Int8Net::from_bytes(&bytes).unwrap();
    let mut scratch = vec![0i8; scratch_len(net.channels, w, h, w * h)];
    let mut acc = vec![0i32; w * h];
    let (mut agree_w, mut agree_8, mut n) = (0, 0, 0);
    let mut gaps = Vec::new();
    for s in &samples {
        if s.admissible.len() < 2 {
            continue;
        }
        n += 1;
        let arg = |q: &dyn Fn(usize) -> f64| {
            s.admissible
                .iter()
                .copied()
                .max_by(|&a, &b| q(a as usize).total_cmp(&q(b as usize)))
        };
        let qf = net.forward(&s.state, w, h, None);
        let qw = wq.forward(&s.state, w, h, None);
        q8.forward(&s.state, w, h, &mut scratch, &mut acc).unwrap();
        let top = arg(&|c| qf[c] as f64);
        agree_w += (arg(&|c| qw[c] as f64) == top) as usize;
        let top8 = arg(&|c| acc[c] as f64);
        agree_8 += (top8 == top) as usize;
        if top8 != top {
            let (a, b) = (top.unwrap() as usize, top8.unwrap() as usize);
            let (lo, hi) = s
                .admissible
                .iter()
                .fold((f64::MAX, f64::MIN), |(l, h), &c| {
                    (l.min(qf[c as usize] as f64), h.max(qf[c as usize] as f64))
                });
            let ties = s
                .admissible
                .iter()
                .filter(|&&c| acc[c as usize] == acc[b])
                .count();
            gaps.push(format!(
                "{:.1e}/{:.1e} int-ties {ties} n {}",
                qf[a] as f64 - qf[b] as f64,
                hi - lo,
                s.admissible.len()
            ));
        }
    }
    println!("float gap / range of disagreements: {}", gaps.join("; "));
    println!(
        "{}: {n} states with 2+ goals; top-1 vs float: int8 weights only {:.4}, int8 engine {:.4}",
        world.name,
        agree_w as f64 / n as f64,
        agree_8 as f64 / n as f64
    );
}
