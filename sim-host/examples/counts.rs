//! Print grid sizes, |F| and candidate counts of the built-in worlds and the shared maps.
fn main() {
    for w in [
        objsearch_sim::world::office(),
        objsearch_sim::world::apartment(),
    ] {
        println!(
            "{}: {}x{} cells, |F| = {}, candidates = {}",
            w.name,
            w.grid.width(),
            w.grid.height(),
            w.grid.reachable_count(),
            w.grid.candidates().count()
        );
    }
    for a in std::env::args().skip(1) {
        let w = objsearch_sim::rosmap::load_world(std::path::Path::new(&a), 0).unwrap();
        println!(
            "{}: {}x{} cells, |F| = {}, candidates = {}",
            w.name,
            w.grid.width(),
            w.grid.height(),
            w.grid.reachable_count(),
            w.grid.candidates().count()
        );
    }
}
