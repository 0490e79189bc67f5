//! AFL entry point for the `weights` target (see `objsearch_fuzz::weights`).

fn main() {
    afl::fuzz!(|data: &[u8]| {
        objsearch_fuzz::weights::check(data);
    });
}
