//! AFL entry point for the `rosmap` target (see `objsearch_fuzz::rosmap`).

fn main() {
    afl::fuzz!(|data: &[u8]| {
        objsearch_fuzz::rosmap::check(data);
    });
}
