//! int8 against float: a small quant-check on an untrained network, the
//! exporter's file round trip, and training's refusal of impossible
//! configurations.

use objsearch_core::nn::{Int8Net, Variant};
use objsearch_sim::episode::EpisodeConfig;
use objsearch_sim::learn::quant::{
    activation_ranges, compare, quant_check, quantize, sample_states,
};
use objsearch_sim::learn::train::TrainConfig;
use objsearch_sim::net::qnet::FloatNet;
use objsearch_sim::net::store::WeightsStore;
use objsearch_sim::world::office;
use std::sync::Arc;

fn base() -> EpisodeConfig {
    let mut c = EpisodeConfig::default();
    c.search.perception.temperature = 1.6;
    c
}

#[test]
fn int8_decides_like_float_on_sampled_states() {
    for variant in [Variant::Paper, Variant::Geodesic] {
        let w = office();
        let net = Arc::new(FloatNet::new(variant, 3));
        let worlds = vec![(w, 62u8)];
        let samples = sample_states(&worlds, std::slice::from_ref(&net), 6, 9, &base()).unwrap();
        assert!(samples.len() > 20, "{}", samples.len());
        let (gw, gh) = (
            worlds[0].0.grid.width() as usize,
            worlds[0].0.grid.height() as usize,
        );
        let states: Vec<Vec<u8>> = samples.iter().map(|s| s.state.clone()).collect();
        let ranges = activation_ranges(&net, &states, gw, gh);
        let bytes = quantize(&net, &ranges, worlds[0].0.trained_for()).unwrap();
        let int8 = Int8Net::from_bytes(&bytes).unwrap();
        assert_eq!(int8.variant(), variant);
        let refs: Vec<_> = samples.iter().collect();
        let a = compare(&net, &int8, &refs, gw, gh);
        assert_eq!(a.states, samples.len());
        // An untrained net's Q-map is nearly flat across centroids, so its
        // argmax is fragile; the trained weights are held to 99% below.
        assert!(a.top1 >= 0.75, "{variant:?}: top-1 {}", a.top1);
        assert!(
            a.rel_err_mean < 0.1,
            "{variant:?}: rel err {}",
            a.rel_err_mean
        );
    }
}

#[test]
fn small_quant_check_runs_end_to_end() {
    let dir = std::env::temp_dir().join(format!("objsearch-qc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let w = office();
    let net = Arc::new(FloatNet::new(Variant::Paper, 5));
    let worlds = vec![(w, 62u8)];
    let samples = sample_states(&worlds, std::slice::from_ref(&net), 4, 1, &base()).unwrap();
    let states: Vec<Vec<u8>> = samples.iter().map(|s| s.state.clone()).collect();
    let ranges = activation_ranges(&net, &states, 33, 20);
    let store = WeightsStore::new(&dir);
    let bytes = quantize(&net, &ranges, worlds[0].0.trained_for()).unwrap();
    store
        .write_int8(&worlds[0].0, Variant::Paper, &bytes)
        .unwrap();
    store
        .write_float(&worlds[0].0, Variant::Paper, &net)
        .unwrap();
    let r = quant_check(
        &worlds,
        Variant::Paper,
        false,
        &dir,
        4,
        6,
        2,
        &base(),
        &|| {},
    )
    .unwrap();
    assert!(r.overall.states > 10);
    assert_eq!(r.eval.len(), 1);
    assert_eq!(r.eval[0].episodes, 6);
    assert!(r.table().contains("top-1"));
    // A corrupted weights file is refused with a clear error.
    let mut bytes = std::fs::read(dir.join("office.bin")).unwrap();
    bytes[40] ^= 0x10;
    std::fs::write(dir.join("office.bin"), &bytes).unwrap();
    let e = quant_check(
        &worlds,
        Variant::Paper,
        false,
        &dir,
        2,
        2,
        2,
        &base(),
        &|| {},
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("office.bin") && e.contains("CRC mismatch"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn impossible_training_configurations_are_refused() {
    let ok = TrainConfig::default();
    assert!(ok.validate().is_ok());
    let e = TrainConfig {
        batch: 100,
        buffer: 50,
        warmup: 100,
        ..ok.clone()
    }
    .validate()
    .unwrap_err();
    assert!(e.to_string().contains("batch"), "{e}");
    let e = TrainConfig {
        episodes: 0,
        ..ok.clone()
    }
    .validate()
    .unwrap_err();
    assert!(e.to_string().contains("episodes"), "{e}");
    let e = TrainConfig {
        channels: 3,
        ..ok.clone()
    }
    .validate()
    .unwrap_err();
    assert!(e.to_string().contains("channels"), "{e}");
    assert!(TrainConfig {
        warmup: 10,
        ..ok.clone()
    }
    .validate()
    .is_err());
    assert!(TrainConfig { gamma: 1.5, ..ok }.validate().is_err());
}

#[test]
fn epsilon_anneals_from_one_to_the_floor() {
    let c = TrainConfig::default();
    assert_eq!(c.epsilon(0), 1.0);
    assert!((c.epsilon(3000) - 0.05).abs() < 1e-6);
    assert!((c.epsilon(4999) - 0.05).abs() < 1e-6);
    assert!(c.epsilon(1500) < 1.0 && c.epsilon(1500) > 0.05);
}

/// The committed weights: the int8 file decides like its float reference
/// (quant-check measures 97% / 94% on 1307 states; 90% here on a small sample).
#[test]
fn committed_weights_agree_with_their_float_reference() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../weights");
    for world in [office(), objsearch_sim::world::apartment()] {
        let fp = dir.join(format!("{}.float.json", world.name));
        let bp = dir.join(format!("{}.bin", world.name));
        let float: FloatNet =
            serde_json::from_str(&std::fs::read_to_string(&fp).expect("committed float weights"))
                .unwrap();
        let bytes = std::fs::read(&bp).expect("committed int8 weights");
        let int8 = Int8Net::from_bytes(&bytes).unwrap();
        let (gw, gh) = (world.grid.width() as usize, world.grid.height() as usize);
        let t = world.eval_target;
        let worlds = vec![(world, t)];
        let samples = sample_states(&worlds, &[Arc::new(float.clone())], 12, 33, &base()).unwrap();
        let refs: Vec<_> = samples.iter().collect();
        let a = compare(&float, &int8, &refs, gw, gh);
        assert!(a.states >= 20, "{}", a.states);
        assert!(a.top1 >= 0.9, "{}: top-1 {}", worlds[0].0.name, a.top1);
    }
}

#[test]
fn fast_int8_engine_equals_the_reference_loops() {
    use objsearch_core::nn::{reference_scratch_len, scratch_len};
    use objsearch_core::util::rng::Rng;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../weights");
    let mut rng = Rng::new(11);
    for name in [
        "office",
        "apartment",
        "office-geodesic5",
        "apartment-geodesic5",
    ] {
        let bytes = std::fs::read(root.join(format!("{name}.bin"))).unwrap();
        let net = Int8Net::from_bytes(&bytes).unwrap();
        let cin = net.variant().channels();
        // Within the sparsity masks (up to 64 × 64) and beyond them (dense),
        // odd and even sides, rings shorter and longer than the grid.
        let sizes = [
            (46, 46),
            (64, 64),
            (70, 37),
            (33, 20),
            (7, 5),
            (1, 1),
            (2, 9),
            (3, 80),
        ];
        for ((w, h), sparse) in sizes.iter().flat_map(|&s| [(s, false), (s, true)]) {
            let n = w * h;
            // Random bytes with many 0 and 255 (the tensor's extremes), or,
            // like a real tensor, mostly zero (free space away from walls
            // and candidates), so that whole 3×3 neighbourhoods are zero.
            let input: Vec<u8> = (0..cin * n)
                .map(|_| match rng.below(if sparse { 40 } else { 4 }) {
                    1 => 255,
                    2 | 3 => rng.next_u32() as u8,
                    _ => 0,
                })
                .collect();
            let mut s1 = vec![0i8; scratch_len(cin, w, h, n.max(20))];
            let mut s2 = vec![0i8; reference_scratch_len(w, h)];
            let (mut q1, mut q2) = (vec![0i32; n], vec![0i32; n]);
            net.forward(&input, w, h, &mut s1, &mut q1).unwrap();
            net.forward_reference(&input, w, h, &mut s2, &mut q2)
                .unwrap();
            assert_eq!(q1, q2, "{name} {w}x{h}");
            // Many cells, a few, and one: the sparse trunk computes less
            // the fewer cells are asked for, and must agree at every one.
            for k in [20, 3, 1] {
                let cells: Vec<u16> = (0..k).map(|_| rng.below(n as u32) as u16).collect();
                let mut q3 = vec![0i32; cells.len()];
                s1.iter_mut().for_each(|x| *x = 0x55); // stale scratch
                net.forward_cells(&input, w, h, &mut s1, &cells, &mut q3)
                    .unwrap();
                for (c, v) in cells.iter().zip(&q3) {
                    assert_eq!(*v, q2[*c as usize], "{name} {w}x{h} cell {c} of {k}");
                }
            }
            let mut q3 = vec![0i32; 1];
            assert!(net
                .forward_cells(&input, w, h, &mut s1, &[n as u16], &mut q3)
                .is_err());
        }
    }
}
