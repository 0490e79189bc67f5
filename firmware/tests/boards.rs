//! The board folders are the boards: `build/boards.rs` (what `build/main.rs` and
//! `cargo xtask check` read them with) lists the real folders as the
//! firmware's table has them, picks up a new folder, and refuses a folder
//! that misses a required file or a feature.

#[path = "../build/boards.rs"]
mod boards;

use std::fs;
use std::path::{Path, PathBuf};

fn firmware() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

/// A scratch copy of `firmware/boards/` (and `Cargo.toml`), removed on drop.
struct Scratch(PathBuf);

impl Scratch {
    fn new(tag: &str) -> Self {
        let dir =
            std::env::temp_dir().join(format!("objsearch-boards-{tag}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        for b in boards::read_all(&firmware().join("boards")).unwrap() {
            let to = dir.join("boards").join(&b.name);
            fs::create_dir_all(&to).unwrap();
            for f in fs::read_dir(&b.dir).unwrap() {
                let f = f.unwrap().path();
                fs::copy(&f, to.join(f.file_name().unwrap())).unwrap();
            }
        }
        Scratch(dir)
    }

    fn boards(&self) -> PathBuf {
        self.0.join("boards")
    }

    /// A third board, a copy of the m7's folder named `name`.
    fn add(&self, name: &str) -> PathBuf {
        let to = self.boards().join(name);
        fs::create_dir_all(&to).unwrap();
        for f in fs::read_dir(self.boards().join("m7")).unwrap() {
            let f = f.unwrap().path();
            fs::copy(&f, to.join(f.file_name().unwrap())).unwrap();
        }
        to
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

fn manifest() -> String {
    fs::read_to_string(firmware().join("Cargo.toml")).unwrap()
}

#[test]
fn the_folders_are_the_firmwares_boards() {
    let all = boards::read_all(&firmware().join("boards")).unwrap();
    let names: Vec<&str> = all.iter().map(|b| b.name.as_str()).collect();
    let table: Vec<&str> = objsearch_firmware::boards::ALL
        .iter()
        .map(|s| s.name)
        .collect();
    assert_eq!(names, table);
    assert!(
        names.contains(&"f405") && names.contains(&"m7"),
        "{names:?}"
    );
    boards::check_features(&all, &manifest()).unwrap();
    for (dir, spec) in all.iter().zip(objsearch_firmware::boards::ALL) {
        assert_eq!(dir.facts.default, spec.default, "{}", dir.name);
        assert_eq!(dir.facts.qemu_machine, spec.qemu_machine);
        assert_eq!(dir.facts.qemu_serial as usize, spec.qemu_serial);
        assert_eq!(dir.ram.length, spec.ram.length as u64);
        assert_eq!(dir.flash.origin, spec.flash.origin as u64);
        assert_eq!(
            (dir.facts.grid_side * dir.facts.grid_side) as usize,
            spec.capacity.cells
        );
        assert_eq!(dir.facts.candidates as usize, spec.capacity.candidates);
    }
    let f405 = &all[names.iter().position(|&n| n == "f405").unwrap()];
    assert_eq!(
        f405.flash,
        boards::Region {
            origin: 0x0800_0000,
            length: 1024 * 1024
        }
    );
    assert_eq!(f405.ram.length, 128 * 1024);
    assert_eq!(f405.type_name(), "F405");
}

#[test]
fn a_new_folder_is_a_new_board() {
    let s = Scratch::new("new");
    let dir = s.add("h7");
    let text = fs::read_to_string(dir.join("board.toml")).unwrap();
    fs::write(
        dir.join("board.toml"),
        text.replace("grid_side = 200", "grid_side = 100"),
    )
    .unwrap();
    let all = boards::read_all(&s.boards()).unwrap();
    let names: Vec<&str> = all.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(names, ["f405", "h7", "m7"]);
    assert_eq!(all[1].facts.grid_side, 100);
    assert_eq!(all[1].feature(), "board-h7");
    // Its feature is missing from the manifest until it is added.
    let e = boards::check_features(&all, &manifest()).unwrap_err();
    assert!(e.contains("no feature `board-h7`"), "{e}");
    let with = manifest().replace("board-m7 = []", "board-m7 = []\nboard-h7 = []");
    boards::check_features(&all, &with).unwrap();
}

#[test]
fn a_folder_missing_a_required_file_is_an_error() {
    for missing in boards::REQUIRED {
        let s = Scratch::new(&format!("missing-{}", missing.replace('.', "-")));
        let dir = s.add("h7");
        fs::remove_file(dir.join(missing)).unwrap();
        let e = boards::read_all(&s.boards()).unwrap_err();
        assert!(e.contains(&format!("board h7 has no {missing}")), "{e}");
    }
}

#[test]
fn a_bad_board_folder_is_named_in_the_error() {
    let s = Scratch::new("bad");
    let dir = s.add("h7");
    let toml = dir.join("board.toml");
    let text = fs::read_to_string(&toml).unwrap();
    let cases = [
        (
            text.replace("default = false", "default = true"),
            "exactly one board",
        ),
        (
            text.replace("qemu_serial = 0", "qemu_serial = \"0\""),
            "`qemu_serial` is not an integer",
        ),
        (text.replace("grid_side = 200\n", ""), "no `grid_side`"),
        (
            format!("{text}\ngrid_sides = 3\n"),
            "unknown key `grid_sides`",
        ),
        (format!("{text}\n[table]\n"), "line"),
    ];
    for (bad, want) in cases {
        fs::write(&toml, bad).unwrap();
        let e = boards::read_all(&s.boards()).unwrap_err();
        assert!(e.contains(want), "{want}: {e}");
    }
    fs::write(&toml, &text).unwrap();
    fs::write(
        dir.join("memory.x"),
        "MEMORY { FLASH : ORIGIN = 0, LENGTH = 2M }",
    )
    .unwrap();
    let e = boards::read_all(&s.boards()).unwrap_err();
    assert!(e.contains("no RAM region"), "{e}");
    fs::rename(&dir, s.boards().join("H-7")).unwrap();
    let e = boards::read_all(&s.boards()).unwrap_err();
    assert!(e.contains("[a-z][a-z0-9]*"), "{e}");
    // A feature without a folder, and a default that is not the default board.
    let all = boards::read_all(&firmware().join("boards")).unwrap();
    let extra = manifest().replace("board-m7 = []", "board-m7 = []\nboard-h7 = []");
    let e = boards::check_features(&all, &extra).unwrap_err();
    assert!(e.contains("`board-h7` has no board folder"), "{e}");
    let swapped = manifest().replace("\"board-f405\"]", "\"board-m7\"]");
    let e = boards::check_features(&all, &swapped).unwrap_err();
    assert!(e.contains("only `board-f405`"), "{e}");
}

#[test]
fn board_toml_is_the_toml_subset_and_memory_x_the_linker_syntax() {
    use boards::Value;
    let t = boards::parse_toml(
        "# c\nname = \"a \\\"b\\\" # c\" # d\nn = 20_000\nh = 0x10\nyes = true\n",
    )
    .unwrap();
    assert_eq!(t["name"], Value::Str("a \"b\" # c".into()));
    assert_eq!(t["n"], Value::Int(20_000));
    assert_eq!(t["h"], Value::Int(16));
    assert_eq!(t["yes"], Value::Bool(true));
    assert!(boards::parse_toml("a = 1\na = 2\n").is_err());
    assert!(boards::parse_toml("a = [1]\n").is_err());
    let m = boards::parse_memory(
        "/* FLASH : ORIGIN = 1, LENGTH = 1 */\nMEMORY\n{\n  FLASH (rx) : ORIGIN = 0x08000000, LENGTH = 1024K\n  RAM : ORIGIN = 0x20000000, LENGTH = 1M\n}\n",
    )
    .unwrap();
    assert_eq!(m["FLASH"].origin, 0x0800_0000);
    assert_eq!(m["FLASH"].length, 1 << 20);
    assert_eq!(m["RAM"].length, 1 << 20);
}
