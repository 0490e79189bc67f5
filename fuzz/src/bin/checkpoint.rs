//! AFL entry point for the `checkpoint` target (see `objsearch_fuzz::checkpoint`).

fn main() {
    afl::fuzz!(|data: &[u8]| {
        objsearch_fuzz::checkpoint::check(data);
    });
}
