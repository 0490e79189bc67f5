//! The fast int8 engine (in place, demand-driven, with the unrolled
//! kernels and the high-word requantisation) computes the same integers as
//! the plain reference loops, for the committed networks, on grids within
//! the sparsity masks and beyond them, dense and at a few cells. (The same
//! check as `tests/tests/quant.rs`, without the simulator, so that it runs
//! with the core's tests.)

use objsearch_core::nn::{reference_scratch_len, scratch_len, Int8Net};
use objsearch_core::util::rng::Rng;

#[test]
fn fast_engine_equals_the_reference_loops() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../weights");
    let mut rng = Rng::new(7);
    for name in [
        "office",
        "apartment",
        "office-geodesic5",
        "apartment-geodesic5",
    ] {
        let bytes = std::fs::read(root.join(format!("{name}.bin"))).unwrap();
        let net = Int8Net::from_bytes(&bytes).unwrap();
        let cin = net.variant().channels();
        let sizes = [
            (46, 46),
            (64, 64),
            (33, 20),
            (70, 37),
            (47, 45),
            (7, 5),
            (1, 1),
            (2, 9),
            (9, 2),
            (3, 80),
            (80, 3),
        ];
        for ((w, h), sparse) in sizes.iter().flat_map(|&s| [(s, false), (s, true)]) {
            let n = w * h;
            let input: Vec<u8> = (0..cin * n)
                .map(|_| match rng.below(if sparse { 40 } else { 4 }) {
                    1 => 255,
                    2 | 3 => rng.next_u32() as u8,
                    _ => 0,
                })
                .collect();
            let mut s1 = vec![0x33i8; scratch_len(cin, w, h, n.max(20)) + 1];
            let mut s2 = vec![0i8; reference_scratch_len(w, h)];
            let (mut q1, mut q2) = (vec![0i32; n], vec![0i32; n]);
            // Scratch at an odd address, so that no alignment is assumed.
            net.forward(&input, w, h, &mut s1[1..], &mut q1).unwrap();
            net.forward_reference(&input, w, h, &mut s2, &mut q2)
                .unwrap();
            assert_eq!(q1, q2, "{name} {w}x{h}");
            for k in [20, 3, 1] {
                let cells: Vec<u16> = (0..k).map(|_| rng.below(n as u32) as u16).collect();
                let mut q3 = vec![0i32; cells.len()];
                s1.iter_mut().for_each(|x| *x = 0x55); // stale scratch
                let len = scratch_len(cin, w, h, k);
                net.forward_cells(&input, w, h, &mut s1[1..1 + len], &cells, &mut q3)
                    .unwrap();
                for (c, v) in cells.iter().zip(&q3) {
                    assert_eq!(*v, q2[*c as usize], "{name} {w}x{h} cell {c} of {k}");
                }
                assert!(net
                    .forward_cells(&input, w, h, &mut s1[1..len], &cells, &mut q3)
                    .is_err());
            }
        }
    }
}
