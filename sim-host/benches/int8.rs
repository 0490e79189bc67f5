//! Criterion: one int8 forward pass (dense Q-map, and at 30 centroids) on
//! the 46 × 46 apartment grid, against the float reference pass, for both
//! variants.

use criterion::{criterion_group, criterion_main, Criterion};
use objsearch_core::nn::format::TrainedFor;
use objsearch_core::nn::{scratch_len, Int8Net, Variant};
use objsearch_sim::learn::quant::{activation_ranges, quantize};
use objsearch_sim::net::qnet::FloatNet;

fn forward(c: &mut Criterion) {
    let (w, h) = (46usize, 46usize);
    for v in [Variant::Paper, Variant::Geodesic] {
        let ch = v.channels();
        let net = FloatNet::new(v, 1);
        let input: Vec<u8> = (0..ch * w * h).map(|i| (i * 31 % 256) as u8).collect();
        let ranges = activation_ranges(&net, std::slice::from_ref(&input), w, h);
        let general = TrainedFor {
            world: "general",
            map_digest: None,
        };
        let bytes = quantize(&net, &ranges, general).unwrap();
        let q8 = Int8Net::from_bytes(&bytes).unwrap();
        let mut scratch = vec![0i8; scratch_len(ch, w, h, w * h)];
        let mut acc = vec![0i32; w * h];
        c.bench_function(&format!("int8_forward_46x46/{}", v.name()), |b| {
            b.iter(|| q8.forward(&input, w, h, &mut scratch, &mut acc).unwrap())
        });
        // A decision's worth of centroids (the firmware's sparse pass).
        let cells: Vec<u16> = (0..30).map(|i| (i * 67 % (w * h)) as u16).collect();
        let mut q = vec![0i32; cells.len()];
        c.bench_function(&format!("int8_centroids30_46x46/{}", v.name()), |b| {
            b.iter(|| {
                q8.forward_cells(&input, w, h, &mut scratch, &cells, &mut q)
                    .unwrap()
            })
        });
        c.bench_function(&format!("float_forward_46x46/{}", v.name()), |b| {
            b.iter(|| net.forward(&input, w, h, None))
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = forward
}
criterion_main!(benches);
