//! The board folders, `firmware/boards/<name>/`, read and checked: the one
//! place that knows what a board folder holds (`docs/design/boards.md`).
//!
//! std only, so that three crates share this one file: the firmware's
//! build script `build/main.rs` (as `mod boards`; it generates the
//! firmware's per-board code from the folders), and through `#[path]`
//! `xtask` (`cargo xtask check` lists and checks them) and
//! `firmware/tests/boards.rs` (its tests).
//!
//! A folder is a board if it is a directory under `firmware/boards/`; its
//! name (`[a-z][a-z0-9]*`) is the board's name (`--board`, the feature
//! `board-<name>`, the driver type `<NAME>` in upper case). It must hold
//! [`REQUIRED`]: `board.toml` (the facts, [`Facts`]), `memory.x` (the
//! linker's memory regions, of which `FLASH` and `RAM` are read) and
//! `mod.rs` (the drivers: a type `<NAME>` implementing the firmware's
//! `board::Board`).

// Each includer uses a part of it.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The files every board folder holds.
pub const REQUIRED: [&str; 3] = ["board.toml", "memory.x", "mod.rs"];

/// One value of `board.toml`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Value {
    /// A basic string (`"..."`).
    Str(String),
    /// A non-negative integer (decimal or `0x` hex, `_` allowed).
    Int(u64),
    /// `true` or `false`.
    Bool(bool),
}

/// A memory region of `memory.x`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Region {
    /// Its first address.
    pub origin: u64,
    /// Its size in bytes.
    pub length: u64,
}

/// The facts of `board.toml`, every key checked.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Facts {
    /// One line: the part and its memories (docs, `--board` help).
    pub description: String,
    /// How the budget tables name it ("the STM32F405").
    pub title: String,
    /// A note after its memories in the budget tables ("CCM unused").
    pub memory_note: Option<String>,
    /// Whether it is the firmware's default board (exactly one is: its
    /// feature is in the default features, its ELF in `target/`).
    pub default: bool,
    /// The QEMU machine that emulates it (`-machine`).
    pub qemu_machine: String,
    /// Which of QEMU's `-serial` ports (0 = the first) is the host link;
    /// the ones before it are `-serial null`.
    pub qemu_serial: u64,
    /// Side of the largest square map: `side²` grid cells, and BBDPS on
    /// sides up to it.
    pub grid_side: u64,
    /// Candidate cells (belief slots).
    pub candidates: u64,
    /// Cluster work-ahead units per step, per decision and at the reset.
    pub ahead: [u64; 3],
    /// SRAM the budget keeps free beyond the statics for the stack, bytes.
    pub stack_reserve: u64,
}

/// One board folder, read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BoardDir {
    /// The folder's name.
    pub name: String,
    /// The folder.
    pub dir: PathBuf,
    /// Its `board.toml`.
    pub facts: Facts,
    /// `memory.x`'s `FLASH`.
    pub flash: Region,
    /// `memory.x`'s `RAM`.
    pub ram: Region,
}

impl BoardDir {
    /// Its cargo feature, `board-<name>`.
    pub fn feature(&self) -> String {
        format!("board-{}", self.name)
    }

    /// The type its `mod.rs` defines, the name in upper case (`F405`).
    pub fn type_name(&self) -> String {
        self.name.to_uppercase()
    }

    /// A file of the folder.
    pub fn file(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }
}

/// Every board folder under `boards` (e.g. `firmware/boards`), sorted by
/// name; an error names the first folder that is not a board, or says that
/// there is none, or that not exactly one is the default.
pub fn read_all(boards: &Path) -> Result<Vec<BoardDir>, String> {
    let entries = std::fs::read_dir(boards).map_err(|e| format!("{}: {e}", boards.display()))?;
    let mut dirs = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| format!("{}: {e}", boards.display()))?;
        if entry.path().is_dir() {
            dirs.push(entry.path());
        }
    }
    dirs.sort();
    let all = dirs
        .iter()
        .map(|d| read(d))
        .collect::<Result<Vec<_>, _>>()?;
    if all.is_empty() {
        return Err(format!("{}: no board folders", boards.display()));
    }
    let defaults: Vec<&str> = all
        .iter()
        .filter(|b| b.facts.default)
        .map(|b| b.name.as_str())
        .collect();
    if defaults.len() != 1 {
        return Err(format!(
            "{}: exactly one board has `default = true` in its board.toml, not {} ({})",
            boards.display(),
            defaults.len(),
            defaults.join(", ")
        ));
    }
    Ok(all)
}

/// The board of folder `dir`.
pub fn read(dir: &Path) -> Result<BoardDir, String> {
    let name = dir
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| format!("{}: not a board folder name", dir.display()))?
        .to_string();
    let mut chars = name.chars();
    let valid = chars.next().is_some_and(|c| c.is_ascii_lowercase())
        && chars.all(|c| c.is_ascii_lowercase() || c.is_ascii_digit());
    if !valid {
        return Err(format!(
            "{}: a board folder's name is [a-z][a-z0-9]* (it names the feature `board-<name>` and the type `<NAME>`)",
            dir.display()
        ));
    }
    if let Some(missing) = REQUIRED.iter().find(|f| !dir.join(f).is_file()) {
        return Err(format!(
            "{}: board {name} has no {missing} (a board folder holds {})",
            dir.display(),
            REQUIRED.join(", ")
        ));
    }
    let text = |file: &str| {
        let path = dir.join(file);
        std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))
    };
    let at = |file: &str, e: String| format!("{}: {e}", dir.join(file).display());
    let facts = facts(&parse_toml(&text("board.toml")?).map_err(|e| at("board.toml", e))?)
        .map_err(|e| at("board.toml", e))?;
    let memory = parse_memory(&text("memory.x")?).map_err(|e| at("memory.x", e))?;
    let region = |r: &str| {
        memory
            .get(r)
            .copied()
            .ok_or_else(|| at("memory.x", format!("no {r} region in MEMORY")))
    };
    Ok(BoardDir {
        flash: region("FLASH")?,
        ram: region("RAM")?,
        name,
        dir: dir.to_path_buf(),
        facts,
    })
}

/// The typed facts of a parsed `board.toml`; unknown keys are errors.
pub fn facts(toml: &BTreeMap<String, Value>) -> Result<Facts, String> {
    const KEYS: [&str; 12] = [
        "description",
        "title",
        "memory_note",
        "default",
        "qemu_machine",
        "qemu_serial",
        "grid_side",
        "candidates",
        "ahead_per_step",
        "ahead_per_decision",
        "ahead_at_reset",
        "stack_reserve",
    ];
    if let Some(k) = toml.keys().find(|k| !KEYS.contains(&k.as_str())) {
        return Err(format!("unknown key `{k}` (the keys: {})", KEYS.join(", ")));
    }
    let missing = |k: &str| format!("no `{k}`");
    let wrong = |k: &str, what: &str| format!("`{k}` is not {what}");
    let string = |k: &str| match toml.get(k) {
        Some(Value::Str(s)) => Ok(Some(s.clone())),
        Some(_) => Err(wrong(k, "a string")),
        None => Ok(None),
    };
    let int = |k: &str| match toml.get(k) {
        Some(Value::Int(i)) => Ok(*i),
        Some(_) => Err(wrong(k, "an integer")),
        None => Err(missing(k)),
    };
    Ok(Facts {
        description: string("description")?.ok_or_else(|| missing("description"))?,
        title: string("title")?.ok_or_else(|| missing("title"))?,
        memory_note: string("memory_note")?,
        default: match toml.get("default") {
            Some(Value::Bool(b)) => *b,
            Some(_) => return Err(wrong("default", "true or false")),
            None => false,
        },
        qemu_machine: string("qemu_machine")?.ok_or_else(|| missing("qemu_machine"))?,
        qemu_serial: int("qemu_serial")?,
        grid_side: int("grid_side")?,
        candidates: int("candidates")?,
        ahead: [
            int("ahead_per_step")?,
            int("ahead_per_decision")?,
            int("ahead_at_reset")?,
        ],
        stack_reserve: int("stack_reserve")?,
    })
}

/// The subset of TOML that `board.toml` is written in: `key = value` lines
/// (a string, an integer or a boolean), `#` comments and blank lines; no
/// tables, arrays or dotted keys. Python's `tomllib` reads it the same.
pub fn parse_toml(text: &str) -> Result<BTreeMap<String, Value>, String> {
    let mut out = BTreeMap::new();
    for (i, line) in text.lines().enumerate() {
        let err = |what: &str| format!("line {}: {what}", i + 1);
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let (key, rest) = line
            .split_once('=')
            .ok_or_else(|| err("not `key = value` (tables and arrays are not used here)"))?;
        let key = key.trim();
        if key.is_empty() || !key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(err(&format!("`{key}` is not a bare key")));
        }
        let (value, tail) = value(rest.trim()).map_err(|e| err(&e))?;
        let tail = tail.trim();
        if !(tail.is_empty() || tail.starts_with('#')) {
            return Err(err(&format!("`{tail}` after the value")));
        }
        if out.insert(key.to_string(), value).is_some() {
            return Err(err(&format!("`{key}` again")));
        }
    }
    Ok(out)
}

/// One value at the start of `s`, and the rest of the line.
fn value(s: &str) -> Result<(Value, &str), String> {
    if let Some(body) = s.strip_prefix('"') {
        let mut out = String::new();
        let mut chars = body.char_indices();
        while let Some((i, c)) = chars.next() {
            match c {
                '"' => return Ok((Value::Str(out), &body[i + 1..])),
                '\\' => match chars.next() {
                    Some((_, '"')) => out.push('"'),
                    Some((_, '\\')) => out.push('\\'),
                    _ => return Err("only \\\" and \\\\ escapes are used here".into()),
                },
                c => out.push(c),
            }
        }
        return Err("an unterminated string".into());
    }
    let end = s
        .find(|c: char| c.is_whitespace() || c == '#')
        .unwrap_or(s.len());
    let (word, rest) = s.split_at(end);
    let v = match word {
        "true" => Value::Bool(true),
        "false" => Value::Bool(false),
        _ => Value::Int(integer(word).ok_or_else(|| format!("`{word}` is not a value"))?),
    };
    Ok((v, rest))
}

/// A TOML integer: decimal or `0x` hex, `_` between digits.
fn integer(word: &str) -> Option<u64> {
    let (digits, radix) = match word.strip_prefix("0x") {
        Some(hex) => (hex, 16),
        None => (word, 10),
    };
    if digits.is_empty() || digits.starts_with('_') || digits.ends_with('_') {
        return None;
    }
    u64::from_str_radix(&digits.replace('_', ""), radix).ok()
}

/// The regions of a linker script's `MEMORY { NAME : ORIGIN = o, LENGTH =
/// l }` block (`/* */` comments skipped; numbers decimal or `0x` hex, with
/// an optional `K` or `M`).
pub fn parse_memory(script: &str) -> Result<BTreeMap<String, Region>, String> {
    let mut text = String::new();
    let mut rest = script;
    while let Some(start) = rest.find("/*") {
        text.push_str(&rest[..start]);
        let end = rest[start..]
            .find("*/")
            .ok_or("an unterminated /* comment")?;
        rest = &rest[start + end + 2..];
    }
    text.push_str(rest);
    let start = text.find("MEMORY").ok_or("no MEMORY block")?;
    let body = &text[start + "MEMORY".len()..];
    let open = body.find('{').ok_or("MEMORY without `{`")?;
    let close = body.find('}').ok_or("MEMORY without `}`")?;
    let mut out = BTreeMap::new();
    for entry in body[open + 1..close].lines().map(str::trim) {
        if entry.is_empty() {
            continue;
        }
        let bad = || format!("`{entry}` is not `NAME : ORIGIN = o, LENGTH = l`");
        let (name, spec) = entry.split_once(':').ok_or_else(bad)?;
        let name = name.split('(').next().unwrap_or("").trim();
        let mut origin = None;
        let mut length = None;
        for part in spec.split(',') {
            let (k, v) = part.split_once('=').ok_or_else(bad)?;
            let v = size(v.trim()).ok_or_else(bad)?;
            match k.trim() {
                "ORIGIN" => origin = Some(v),
                "LENGTH" => length = Some(v),
                _ => return Err(bad()),
            }
        }
        let (Some(origin), Some(length)) = (origin, length) else {
            return Err(bad());
        };
        out.insert(name.to_string(), Region { origin, length });
    }
    Ok(out)
}

/// A linker-script number: `0x08000000`, `1024K`, `2M`, `4096`.
fn size(s: &str) -> Option<u64> {
    let (digits, scale) = match s.as_bytes().last()? {
        b'K' | b'k' => (&s[..s.len() - 1], 1024),
        b'M' | b'm' => (&s[..s.len() - 1], 1024 * 1024),
        _ => (s, 1),
    };
    let v = match digits
        .strip_prefix("0x")
        .or_else(|| digits.strip_prefix("0X"))
    {
        Some(hex) => u64::from_str_radix(hex, 16).ok()?,
        None => digits.parse().ok()?,
    };
    v.checked_mul(scale)
}

/// The `board-*` features that `firmware/Cargo.toml`'s `[features]` table
/// declares, and its `default` list (each line `name = [...]`).
pub fn cargo_features(manifest: &str) -> Result<(Vec<String>, Vec<String>), String> {
    let mut in_features = false;
    let mut boards = Vec::new();
    let mut default = None;
    for line in manifest.lines().map(str::trim) {
        if line.starts_with('[') {
            in_features = line == "[features]";
            continue;
        }
        let Some((key, value)) = line.split_once('=').filter(|_| in_features) else {
            continue;
        };
        let key = key.trim();
        if key.starts_with("board-") {
            boards.push(key.to_string());
        } else if key == "default" {
            let list = value.trim().trim_start_matches('[').trim_end_matches(']');
            default = Some(
                list.split(',')
                    .map(|f| f.trim().trim_matches('"').to_string())
                    .filter(|f| !f.is_empty())
                    .collect(),
            );
        }
    }
    let default = default.ok_or("no one-line `default = [...]` in [features]")?;
    Ok((boards, default))
}

/// That the firmware manifest has a feature for every board folder, a
/// folder for every `board-*` feature, and the default board's feature,
/// only it, among the default features: Cargo.toml cannot be generated, so
/// this is the bridge between it and the folders.
pub fn check_features(boards: &[BoardDir], manifest: &str) -> Result<(), String> {
    let (features, default) = cargo_features(manifest)?;
    let names: Vec<String> = boards.iter().map(BoardDir::feature).collect();
    if let Some(b) = boards.iter().find(|b| !features.contains(&b.feature())) {
        return Err(format!(
            "firmware/Cargo.toml has no feature `{}` for the folder {} (add `{} = []` to [features])",
            b.feature(),
            b.dir.display(),
            b.feature()
        ));
    }
    if let Some(f) = features.iter().find(|f| !names.contains(f)) {
        return Err(format!(
            "firmware/Cargo.toml's feature `{f}` has no board folder firmware/boards/{}/",
            &f["board-".len()..]
        ));
    }
    let defaults: Vec<&String> = default.iter().filter(|f| names.contains(f)).collect();
    let want = boards
        .iter()
        .find(|b| b.facts.default)
        .map(BoardDir::feature)
        .unwrap_or_default();
    if defaults != [&want] {
        return Err(format!(
            "firmware/Cargo.toml's default features have the board features {defaults:?}; \
             they must have only `{want}`, the board with `default = true`"
        ));
    }
    Ok(())
}
