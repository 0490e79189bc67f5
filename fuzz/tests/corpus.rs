//! Replay every committed corpus file (seeds and minimised crashes) through
//! its target's checks, without AFL: a regression test for each. Every
//! failing file is named, not just the first.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

#[test]
fn every_corpus_file_passes_its_checks() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus");
    let mut failed = Vec::new();
    for t in objsearch_fuzz::targets() {
        let dir = root.join(t.name);
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
            let path = entry.unwrap().path();
            let bytes = std::fs::read(&path).unwrap();
            if catch_unwind(AssertUnwindSafe(|| (t.check)(&bytes))).is_err() {
                failed.push(path.display().to_string());
            }
            n += 1;
        }
        assert!(n > 0, "{}: empty corpus", dir.display());
    }
    assert!(
        failed.is_empty(),
        "corpus files that fail their checks:\n{}",
        failed.join("\n")
    );
}
