//! Print grid sizes, |F| and candidate counts of the built-in worlds and of
//! the ROS maps given as arguments (the numbers in `memory-budget.md`).
fn main() {
    let mut worlds = vec![
        objsearch_sim::world::office(),
        objsearch_sim::world::apartment(),
    ];
    for a in std::env::args().skip(1) {
        match objsearch_sim::maps::rosmap::load_world(std::path::Path::new(&a), 0) {
            Ok(w) => worlds.push(w),
            Err(e) => eprintln!("{e}"),
        }
    }
    for w in worlds {
        let g = &w.grid;
        println!(
            "{}: {}x{} cells, |F| = {}, candidates = {}",
            w.name,
            g.width(),
            g.height(),
            g.reachable_count(),
            g.candidates().count()
        );
    }
}
