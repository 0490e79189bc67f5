//! Shared helpers for the end-to-end tests in `tests/tests/`.

use std::path::PathBuf;

/// The shared ROS maps: `$OBJSEARCH_MAPS`, else `../shared/maps` beside the
/// repository, else `/work/shared/maps` (this workplace's layout). Panics
/// with a clear message if absent: the map tests must not pass silently
/// without their data.
pub fn shared_maps() -> Vec<PathBuf> {
    let beside = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/maps");
    let dir = std::env::var_os("OBJSEARCH_MAPS")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            if beside.is_dir() {
                beside
            } else {
                PathBuf::from("/work/shared/maps")
            }
        });
    let mut out = Vec::new();
    let entries = std::fs::read_dir(&dir).unwrap_or_else(|e| {
        panic!(
            "shared maps not found at {} ({e}); set OBJSEARCH_MAPS",
            dir.display()
        )
    });
    for e in entries.flatten() {
        if e.path().is_dir() {
            for f in std::fs::read_dir(e.path()).into_iter().flatten().flatten() {
                let p = f.path();
                if p.extension().is_some_and(|x| x == "yaml") {
                    out.push(p);
                }
            }
        }
    }
    out.sort();
    assert!(!out.is_empty(), "no map YAML under {}", dir.display());
    out
}
