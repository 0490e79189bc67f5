//! Cortex-M4F firmware (skeleton; issue 6). On the host this builds as an
//! empty binary so that `cargo test --workspace` stays green.
fn main() {}
