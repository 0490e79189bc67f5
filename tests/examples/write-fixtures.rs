//! Redraw the map fixtures in `tests/fixtures/maps/` (run by
//! `cargo xtask fixtures`). The folder is replaced: it holds only what the
//! generator in `tests/src/fixtures.rs` draws.

use objsearch_tests::fixtures;

fn main() -> std::io::Result<()> {
    let dir = fixtures::dir();
    if dir.exists() {
        std::fs::remove_dir_all(&dir)?;
    }
    let files = fixtures::files();
    for (rel, bytes) in &files {
        let path = dir.join(rel);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent)?;
        }
        std::fs::write(&path, bytes)?;
    }
    let total: usize = files.iter().map(|(_, b)| b.len()).sum();
    println!(
        "wrote {} files ({} bytes) to {}",
        files.len(),
        total,
        dir.display()
    );
    Ok(())
}
