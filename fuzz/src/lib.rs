//! Fuzz targets for objsearch's input parsers, built with cargo-afl.
//!
//! Each module has a `check(&[u8])` that runs one input through a parser
//! and asserts its invariants (a panic or abort is a crash for AFL), and a
//! `seeds()` list that `write-corpus` stores under `corpus/<target>/`.
//! The binaries in `src/bin/` wrap `check` in `afl::fuzz!`; the tests in
//! `tests/corpus.rs` replay the committed corpus without AFL.

pub mod alloc;
#[cfg(feature = "sim")]
pub mod checkpoint;
#[cfg(feature = "sim")]
pub mod rosmap;
pub mod weights;
pub mod wire;

/// A named fuzz target.
pub struct Target {
    /// Folder name under `corpus/` and binary name.
    pub name: &'static str,
    /// One input through the parser, asserting its invariants.
    pub check: fn(&[u8]),
    /// The seed corpus.
    pub seeds: fn() -> Vec<(String, Vec<u8>)>,
}

/// Every target built with the enabled features.
pub fn targets() -> Vec<Target> {
    #[cfg_attr(not(feature = "sim"), allow(unused_mut))]
    let mut t = vec![
        Target {
            name: "wire",
            check: wire::check,
            seeds: wire::seeds,
        },
        Target {
            name: "weights",
            check: weights::check,
            seeds: weights::seeds,
        },
    ];
    #[cfg(feature = "sim")]
    t.extend([
        Target {
            name: "rosmap",
            check: rosmap::check,
            seeds: rosmap::seeds,
        },
        Target {
            name: "checkpoint",
            check: checkpoint::check,
            seeds: checkpoint::seeds,
        },
    ]);
    t
}
