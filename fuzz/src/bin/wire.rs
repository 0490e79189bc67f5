//! AFL entry point for the `wire` target (see `objsearch_fuzz::wire`).

fn main() {
    afl::fuzz!(|data: &[u8]| {
        objsearch_fuzz::wire::check(data);
    });
}
