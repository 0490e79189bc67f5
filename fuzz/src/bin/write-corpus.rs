//! Write every target's seed corpus to `corpus/<target>/` (run from `fuzz/`).

use std::path::Path;

fn main() -> std::io::Result<()> {
    for t in objsearch_fuzz::targets() {
        let dir = Path::new("corpus").join(t.name);
        std::fs::create_dir_all(&dir)?;
        for (name, bytes) in (t.seeds)() {
            std::fs::write(dir.join(format!("seed-{name}")), &bytes)?;
        }
        println!("{}: {} seeds", t.name, (t.seeds)().len());
    }
    Ok(())
}
