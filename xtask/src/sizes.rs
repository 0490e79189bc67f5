//! The size rule of `cargo xtask check`: no non-test source file over
//! [`MAX_FILE_LINES`] lines and no function over [`MAX_FN_LINES`] lines in
//! the product crates ([`ROOTS`]), so that a file keeps one job and a
//! function one step (docs/design/architecture.md).
//!
//! A file's test module (`#[cfg(test)]` followed by `mod`) and everything
//! after it is not counted; nor are `tests/`, `benches/` and `examples/`.
//! A function runs from its `fn` line to the brace that closes its body
//! (braces in strings, character literals and `//` comments are skipped).

use std::path::{Path, PathBuf};

/// The source folders the rule covers.
pub const ROOTS: [&str; 4] = ["core/src", "sim-host/src", "firmware/src", "python/src"];
/// Most lines a non-test source file may have.
pub const MAX_FILE_LINES: usize = 800;
/// Most lines a function may have, its signature and closing brace included.
pub const MAX_FN_LINES: usize = 100;
/// The breaches still to mend, one `path` or `path::fn` a line (`#`
/// comments): the check fails on a breach not listed and on a listed one
/// that is mended, so the list can only shrink.
pub const EXCEPTIONS: &str = "xtask/size-exceptions.txt";

/// What `listed` (the exceptions file's text) does not excuse: breaches
/// not listed, and listed entries that are no longer breaches.
pub fn unexcused(breaches: &[Breach], listed: &str) -> Vec<String> {
    let keys: Vec<String> = breaches.iter().map(Breach::key).collect();
    let entries: Vec<&str> = listed
        .lines()
        .map(|l| l.split('#').next().unwrap_or("").trim())
        .filter(|l| !l.is_empty())
        .collect();
    let mut out: Vec<String> = breaches
        .iter()
        .filter(|b| !entries.contains(&b.key().as_str()))
        .map(|b| b.to_string())
        .collect();
    for e in &entries {
        if !keys.iter().any(|k| k == e) {
            out.push(format!(
                "{e}: listed but within the rule now: remove it from the list"
            ));
        }
    }
    out
}

/// One breach of the rule.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Breach {
    /// The file.
    pub path: PathBuf,
    /// The function's first line (1-based), or `None` for the whole file.
    pub line: Option<usize>,
    /// The function's name (empty for a file).
    pub name: String,
    /// Its length in lines.
    pub lines: usize,
}

impl Breach {
    /// How the exceptions file names it: `path` or `path::fn`.
    pub fn key(&self) -> String {
        let path = self.path.to_string_lossy().replace('\\', "/");
        match self.line {
            None => path,
            Some(_) => format!("{path}::{}", self.name),
        }
    }
}

impl std::fmt::Display for Breach {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.line {
            None => write!(
                f,
                "{}: {} lines (at most {MAX_FILE_LINES})",
                self.path.display(),
                self.lines
            ),
            Some(l) => write!(
                f,
                "{}:{l}: fn {} has {} lines (at most {MAX_FN_LINES})",
                self.path.display(),
                self.name,
                self.lines
            ),
        }
    }
}

/// Every breach under `root`'s [`ROOTS`], sorted by path and line.
pub fn breaches(root: &Path) -> std::io::Result<Vec<Breach>> {
    let mut files = Vec::new();
    for r in ROOTS {
        collect(&root.join(r), &mut files)?;
    }
    files.sort();
    let mut out = Vec::new();
    for path in files {
        let text = std::fs::read_to_string(&path)?;
        let rel = path.strip_prefix(root).unwrap_or(&path).to_path_buf();
        out.extend(scan(&rel, &text));
    }
    Ok(out)
}

fn collect(dir: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    if !dir.is_dir() {
        return Ok(());
    }
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if path.is_dir() {
            if !matches!(name, "tests" | "benches" | "examples") {
                collect(&path, out)?;
            }
        } else if name.ends_with(".rs") {
            out.push(path);
        }
    }
    Ok(())
}

/// The breaches of one file's `text`.
pub fn scan(path: &Path, text: &str) -> Vec<Breach> {
    let lines: Vec<&str> = text.lines().collect();
    let end = lines
        .windows(2)
        .position(|w| w[0].trim_start().starts_with("#[cfg(test)]") && is_mod(w[1]))
        .unwrap_or(lines.len());
    let mut out = Vec::new();
    if end > MAX_FILE_LINES {
        out.push(Breach {
            path: path.to_path_buf(),
            line: None,
            name: String::new(),
            lines: end,
        });
    }
    let mut i = 0;
    while i < end {
        if let Some(name) = fn_name(lines[i]) {
            if let Some(close) = body_end(&lines[i..end]) {
                let n = close + 1;
                if n > MAX_FN_LINES {
                    out.push(Breach {
                        path: path.to_path_buf(),
                        line: Some(i + 1),
                        name,
                        lines: n,
                    });
                }
            }
        }
        i += 1;
    }
    out
}

fn is_mod(line: &str) -> bool {
    let t = line.trim_start();
    t.starts_with("mod ") || t.starts_with("pub mod ") || t.starts_with("pub(crate) mod ")
}

/// The name if `line` starts a function item.
fn fn_name(line: &str) -> Option<String> {
    let code = strip(line);
    let mut words = code.split_whitespace().peekable();
    while let Some(w) = words.next() {
        match w {
            "pub" | "const" | "async" | "unsafe" | "extern" | "default" => continue,
            _ if w.starts_with("pub(") || w.starts_with('"') => continue,
            "fn" => {
                let name: String = words
                    .next()?
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                return (!name.is_empty()).then_some(name);
            }
            _ => return None,
        }
    }
    None
}

/// The index of the line that closes the body opened from `lines[0]`;
/// `None` for a declaration without a body.
fn body_end(lines: &[&str]) -> Option<usize> {
    let mut depth = 0i32;
    let mut opened = false;
    for (k, line) in lines.iter().enumerate() {
        let code = strip(line);
        for ch in code.chars() {
            match ch {
                '{' => {
                    depth += 1;
                    opened = true;
                }
                '}' => depth -= 1,
                ';' if !opened && depth == 0 => return None,
                _ => {}
            }
        }
        if opened && depth <= 0 {
            return Some(k);
        }
    }
    None
}

/// `line` without string and character literals and `//` comments.
fn strip(line: &str) -> String {
    let mut out = String::with_capacity(line.len());
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' => {
                while let Some(d) = chars.next() {
                    match d {
                        '\\' => {
                            chars.next();
                        }
                        '"' => break,
                        _ => {}
                    }
                }
                out.push_str("\"\"");
            }
            '\'' => {
                // A char literal ('x', '\n', '{') or a lifetime ('a).
                let rest: String = chars.clone().take(3).collect();
                let lit = rest.starts_with('\\') || rest.chars().nth(1) == Some('\'');
                if lit {
                    for d in chars.by_ref() {
                        if d == '\'' {
                            break;
                        }
                    }
                }
                out.push('\'');
            }
            '/' if chars.peek() == Some(&'/') => break,
            _ => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn function(name: &str, body_lines: usize) -> String {
        let mut s = format!("pub fn {name}(x: u32) -> u32 {{\n");
        for _ in 0..body_lines {
            s.push_str("    let _ = \"}\"; // }\n");
        }
        s.push_str("    x\n}\n");
        s
    }

    #[test]
    fn a_function_over_the_limit_is_named_with_its_line_and_length() {
        let text = format!("//! doc\n{}{}", function("short", 10), function("long", 98));
        let b = scan(Path::new("a.rs"), &text);
        assert_eq!(b.len(), 1, "{b:?}");
        assert_eq!(b[0].name, "long");
        assert_eq!(b[0].line, Some(15));
        assert_eq!(b[0].lines, 101);
        // 100 lines is allowed.
        assert!(scan(Path::new("a.rs"), &function("edge", 97)).is_empty());
    }

    #[test]
    fn a_long_file_counts_up_to_its_test_module() {
        let body = "const A: u8 = 0;\n".repeat(MAX_FILE_LINES);
        let b = scan(Path::new("b.rs"), &body);
        assert!(b.is_empty(), "{b:?}");
        let long = format!("{body}const B: u8 = 1;\n");
        assert_eq!(scan(Path::new("b.rs"), &long)[0].lines, MAX_FILE_LINES + 1);
        let tests = format!(
            "{body}#[cfg(test)]\nmod tests {{\n{}}}\n",
            function("t", 200)
        );
        assert!(scan(Path::new("b.rs"), &tests).is_empty());
    }

    #[test]
    fn exceptions_excuse_only_listed_breaches_and_must_shrink() {
        let b = scan(Path::new("a.rs"), &function("long", 120));
        assert_eq!(b[0].key(), "a.rs::long");
        assert!(unexcused(&b, "# known\na.rs::long  # to split\n").is_empty());
        assert_eq!(unexcused(&b, "").len(), 1);
        let stale = unexcused(&[], "a.rs::long\n");
        assert!(stale[0].contains("remove it"), "{stale:?}");
    }

    #[test]
    fn declarations_lifetimes_and_char_braces_do_not_confuse_it() {
        let text = "trait T {\n    fn f(&self);\n}\nfn g<'a>(s: &'a str) -> char {\n    let _ = '{';\n    '}'\n}\n";
        assert!(scan(Path::new("c.rs"), text).is_empty());
        assert_eq!(body_end(&["fn g<'a>(s: &'a str) {", "'{'", "}"]), Some(2));
    }
}
