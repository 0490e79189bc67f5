//! Run files through one target's checks without AFL, to reproduce a crash:
//! `cargo run --bin replay -- <target> <file>...` (a panic is the finding).

fn main() {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_default();
    let targets = objsearch_fuzz::targets();
    let Some(t) = targets.iter().find(|t| t.name == name) else {
        let names: Vec<&str> = targets.iter().map(|t| t.name).collect();
        eprintln!("usage: replay <{}> <file>...", names.join("|"));
        std::process::exit(2);
    };
    for path in args {
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
        eprintln!("{path}: {} bytes", bytes.len());
        (t.check)(&bytes);
        eprintln!("{path}: passes");
    }
}
