//! Run the int8 engine's sparse forward pass on the apartment weights (for
//! profiling: `valgrind --tool=callgrind target/release/examples/forward`).
use objsearch_core::nn::{scratch_len, Int8Net};
use objsearch_core::util::rng::Rng;

fn main() {
    let bytes = std::fs::read("weights/apartment.bin").expect("run from the repository root");
    let net = Int8Net::from_bytes(&bytes).expect("valid weights");
    let (w, h) = (46, 46);
    let mut rng = Rng::new(1);
    let input: Vec<u8> = (0..4 * w * h).map(|_| rng.next_u32() as u8).collect();
    let cells: Vec<u16> = (0..60).map(|i| (i * 35) as u16).collect();
    let mut scratch = vec![0i8; scratch_len(4, w, h, cells.len())];
    let mut q = vec![0i32; cells.len()];
    let mut sum = 0i64;
    for _ in 0..5 {
        net.forward_cells(&input, w, h, &mut scratch, &cells, &mut q)
            .unwrap();
        sum += q.iter().map(|&x| x as i64).sum::<i64>();
    }
    println!("{sum}");
}
