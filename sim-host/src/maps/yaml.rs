//! The `map_server` YAML subset: the fields of a map's metadata file.
//!
//! **Fields.** `image` (path relative to the YAML file), `resolution`
//! (m/pixel, > 0), `origin` (`[x, y, yaw]` of the lower-left pixel; yaw is
//! ignored, as most consumers of `map_server` do), `negate` (0/1, default 0),
//! `occupied_thresh` (default 0.65), `free_thresh` (default 0.196), `mode`
//! (`trinary` default, `scale`, `raw`). The YAML is a flat mapping, in
//! block style (`key: value` lines) or flow style (`{key: value, ...}`), as
//! `map_server`'s YAML parser reads it; a UTF-8 byte-order mark is skipped,
//! `#` starts a comment only outside quotes, a key given twice is refused
//! (naming both lines), and unknown keys are ignored. `resolution` must be in
//! [[`MIN_RESOLUTION`], [`MAX_RESOLUTION`]] m/pixel and each origin
//! coordinate within ±[`MAX_ORIGIN`] m. (The loader reads at most
//! `rosmap::MAX_YAML_BYTES` of YAML, from a regular file.)

use super::error::{err, MapError};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Finest `resolution` accepted, m/pixel.
pub const MIN_RESOLUTION: f64 = 1e-3;
/// Coarsest `resolution` accepted, m/pixel.
pub const MAX_RESOLUTION: f64 = 10.0;
/// Largest |x| or |y| of `origin`, metres.
pub const MAX_ORIGIN: f64 = 1e8;

/// `map_server`'s interpretation mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Free / occupied / unknown by thresholds.
    Trinary,
    /// Graded occupancy between the thresholds.
    Scale,
    /// Pixel values are occupancy values.
    Raw,
}

/// The YAML metadata.
#[derive(Clone, Debug, PartialEq)]
pub struct MapMeta {
    /// Image path, resolved against the YAML's directory.
    pub image: PathBuf,
    /// The YAML line of `image`, for errors about the image.
    pub image_line: Option<usize>,
    /// Metres per pixel.
    pub resolution: f64,
    /// Lower-left pixel pose `[x, y, yaw]`.
    pub origin: [f64; 3],
    /// Invert black and white.
    pub negate: bool,
    /// Occupied threshold.
    pub occupied_thresh: f64,
    /// Free threshold.
    pub free_thresh: f64,
    /// Mode.
    pub mode: Mode,
}

fn unquote(v: &str) -> &str {
    let v = v.trim();
    if v.len() >= 2
        && ((v.starts_with('"') && v.ends_with('"')) || (v.starts_with('\'') && v.ends_with('\'')))
    {
        &v[1..v.len() - 1]
    } else {
        v
    }
}

/// The YAML fields as read so far, with their defaults.
struct Fields {
    image: Option<String>,
    resolution: Option<f64>,
    origin: Option<[f64; 3]>,
    negate: bool,
    occupied_thresh: f64,
    free_thresh: f64,
    mode: Mode,
    /// The line each key was seen on.
    lines: HashMap<String, usize>,
}

impl Default for Fields {
    fn default() -> Self {
        Self {
            image: None,
            resolution: None,
            origin: None,
            negate: false,
            occupied_thresh: 0.65,
            free_thresh: 0.196,
            mode: Mode::Trinary,
            lines: HashMap::new(),
        }
    }
}

/// One `key: value` line of a YAML file, for error messages.
struct Entry<'a> {
    path: &'a Path,
    line: usize,
    key: &'a str,
    value: &'a str,
}

impl Entry<'_> {
    fn err(&self, msg: impl Into<String>) -> MapError {
        err(self.path, Some(self.line), Some(self.key), msg)
    }

    fn number(&self, v: &str) -> Result<f64, MapError> {
        unquote(v)
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| self.err(format!("expected a number, found {v:?}")))
    }

    fn origin(&self) -> Result<[f64; 3], MapError> {
        let v = self.value.trim();
        let inner = v
            .strip_prefix('[')
            .and_then(|s| s.strip_suffix(']'))
            .ok_or_else(|| self.err(format!("expected [x, y, yaw], found {v:?}")))?;
        let parts: Vec<&str> = inner.split(',').map(str::trim).collect();
        if parts.len() != 3 {
            return Err(self.err(format!("expected 3 numbers, found {}", parts.len())));
        }
        let mut o = [0.0; 3];
        for (k, p) in parts.iter().enumerate() {
            o[k] = self.number(p)?;
        }
        if o[0].abs() > MAX_ORIGIN || o[1].abs() > MAX_ORIGIN {
            return Err(self.err(format!(
                "x and y must be within ±{MAX_ORIGIN} m, found [{}, {}]",
                o[0], o[1]
            )));
        }
        Ok(o)
    }
}

impl Fields {
    /// Read one entry; unknown keys are ignored.
    fn read(&mut self, e: &Entry<'_>) -> Result<(), MapError> {
        if let Some(first) = self.lines.insert(e.key.to_string(), e.line) {
            return Err(e.err(format!(
                "key `{}` given twice, on lines {first} and {}",
                e.key, e.line
            )));
        }
        match e.key {
            "image" => {
                let v = unquote(e.value);
                if v.is_empty() {
                    return Err(e.err("empty image path"));
                }
                self.image = Some(v.to_string());
            }
            "resolution" => {
                let r = e.number(e.value)?;
                if !(MIN_RESOLUTION..=MAX_RESOLUTION).contains(&r) {
                    return Err(e.err(format!(
                        "must be in [{MIN_RESOLUTION}, {MAX_RESOLUTION}] m/pixel, found {r}"
                    )));
                }
                self.resolution = Some(r);
            }
            "origin" => self.origin = Some(e.origin()?),
            "negate" => {
                self.negate = match unquote(e.value) {
                    "0" | "false" => false,
                    "1" | "true" => true,
                    other => return Err(e.err(format!("expected 0 or 1, found {other:?}"))),
                }
            }
            "occupied_thresh" => self.occupied_thresh = e.number(e.value)?,
            "free_thresh" => self.free_thresh = e.number(e.value)?,
            "mode" => {
                self.mode = match unquote(e.value) {
                    "trinary" => Mode::Trinary,
                    "scale" => Mode::Scale,
                    "raw" => Mode::Raw,
                    other => {
                        return Err(
                            e.err(format!("unsupported mode {other:?} (trinary, scale, raw)"))
                        )
                    }
                }
            }
            _ => {}
        }
        Ok(())
    }

    /// Check required fields and thresholds; resolve the image path.
    fn finish(self, path: &Path) -> Result<MapMeta, MapError> {
        let image = self
            .image
            .ok_or_else(|| err(path, None, Some("image"), "missing"))?;
        let resolution = self
            .resolution
            .ok_or_else(|| err(path, None, Some("resolution"), "missing"))?;
        let origin = self
            .origin
            .ok_or_else(|| err(path, None, Some("origin"), "missing"))?;
        let (occ, free) = (self.occupied_thresh, self.free_thresh);
        if !(0.0..=1.0).contains(&occ) {
            return Err(err(
                path,
                self.lines.get("occupied_thresh").copied(),
                Some("occupied_thresh"),
                "must be in [0, 1]",
            ));
        }
        if !(0.0..=1.0).contains(&free) || free > occ {
            return Err(err(
                path,
                self.lines.get("free_thresh").copied(),
                Some("free_thresh"),
                "must be in [0, occupied_thresh]",
            ));
        }
        let dir = path.parent().unwrap_or(Path::new("."));
        Ok(MapMeta {
            image: dir.join(image),
            image_line: self.lines.get("image").copied(),
            resolution,
            origin,
            negate: self.negate,
            occupied_thresh: occ,
            free_thresh: free,
            mode: self.mode,
        })
    }
}

/// `line` without its comment: `#` at the start or after a blank, outside
/// quotes.
fn strip_comment(line: &str) -> &str {
    let mut quote: Option<char> = None;
    let mut prev_blank = true;
    for (i, c) in line.char_indices() {
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) => {}
            None if c == '"' || c == '\'' => quote = Some(c),
            None if c == '#' && prev_blank => return &line[..i],
            None => {}
        }
        prev_blank = c.is_whitespace();
    }
    line
}

/// The entries of a flow mapping `{k: v, ...}` (its text `body` between the
/// braces, starting at byte `start` of `text`), split at top-level commas
/// (not inside `[...]` or quotes), each with its 1-based line.
fn flow_items<'t>(text: &'t str, start: usize, body: &'t str) -> Vec<(usize, &'t str)> {
    let line_at = |off: usize| text[..off].matches('\n').count() + 1;
    let mut items = Vec::new();
    let (mut depth, mut quote, mut from) = (0i32, None::<char>, 0usize);
    for (i, c) in body.char_indices().chain([(body.len(), ',')]) {
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) => {}
            None if c == '"' || c == '\'' => quote = Some(c),
            None if c == '[' => depth += 1,
            None if c == ']' => depth -= 1,
            None if c == ',' && depth == 0 => {
                let piece = &body[from..i];
                let lead = piece.len() - piece.trim_start().len();
                if !piece.trim().is_empty() {
                    items.push((line_at(start + from + lead), piece.trim()));
                }
                from = i + 1;
            }
            None => {}
        }
    }
    items
}

/// The `(line, text)` entries of a YAML text: the lines of a block mapping,
/// or the items of a flow mapping.
fn yaml_items(path: &Path, text: &str) -> Result<Vec<(usize, String)>, MapError> {
    let stripped: Vec<&str> = text.lines().map(strip_comment).collect();
    let joined = stripped.join("\n");
    let body = joined.trim();
    if let Some(inner) = body.strip_prefix('{') {
        let start = joined.len() - joined.trim_start().len() + 1;
        let Some(inner) = inner.strip_suffix('}') else {
            return Err(err(
                path,
                Some(stripped.len()),
                None,
                "flow mapping `{...}` has no closing `}`",
            ));
        };
        let items = flow_items(&joined, start, inner);
        return Ok(items.into_iter().map(|(l, t)| (l, t.to_string())).collect());
    }
    Ok(stripped
        .iter()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim().to_string()))
        .filter(|(_, l)| !l.is_empty() && l != "---" && l != "...")
        .collect())
}

/// `key: value` split at the first colon followed by a space or the line's
/// end, as YAML reads a mapping (`image:map.pgm` is one scalar, not a key).
fn split_key(line: &str) -> Option<(&str, &str)> {
    let at = line
        .char_indices()
        .find(|&(i, c)| c == ':' && line[i + 1..].chars().next().is_none_or(char::is_whitespace))?;
    Some((&line[..at.0], &line[at.0 + 1..]))
}

/// Parse a `map_server` YAML text. `path` is used for errors and to resolve
/// the image.
pub fn parse_yaml(path: &Path, text: &str) -> Result<MapMeta, MapError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut fields = Fields::default();
    for (ln, line) in yaml_items(path, text)? {
        let Some((key, value)) = split_key(&line) else {
            return Err(err(
                path,
                Some(ln),
                None,
                format!(
                    "expected `key: value` (a space after the colon), found {:?}",
                    crate::io::echo(&line)
                ),
            ));
        };
        fields.read(&Entry {
            path,
            line: ln,
            key: unquote(key),
            value: value.trim(),
        })?;
    }
    fields.finish(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaml_errors_name_line_and_field() {
        let p = Path::new("/maps/m.yaml");
        let e = parse_yaml(p, "image: a.pgm\nresolution: -1\norigin: [0, 0, 0]\n").unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (Some(2), Some("resolution")));
        assert!(
            e.to_string()
                .starts_with("/maps/m.yaml:2: field `resolution`"),
            "{e}"
        );
        let e = parse_yaml(p, "resolution: 0.05\norigin: [0, 0, 0]\n").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("image"));
        let e = parse_yaml(
            p,
            "image: a.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nmode: fancy\n",
        )
        .unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (Some(4), Some("mode")));
        let e = parse_yaml(p, "image: a.pgm\nresolution: 0.05\norigin: [0, 0]\n").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("origin"));
        let e = parse_yaml(p, "image a.pgm\n").unwrap_err();
        assert_eq!(e.line, Some(1));
        let e = parse_yaml(p, "image:map.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n").unwrap_err();
        assert_eq!(e.line, Some(1));
        assert!(e.to_string().contains("a space after the colon"), "{e}");
        let junk = format!("{}\n", "x".repeat(100_000));
        let e = parse_yaml(p, &junk).unwrap_err();
        assert!(
            e.to_string().len() < 300,
            "the junk line is cut: {} bytes",
            e.to_string().len()
        );
        let ok = parse_yaml(
            p,
            "image: \"a b.pgm\" # comment\nresolution: 0.05\norigin: [-1.5, 2, 0.0]\nnegate: 1\n",
        )
        .unwrap();
        assert_eq!(ok.image, PathBuf::from("/maps/a b.pgm"));
        assert_eq!(ok.origin, [-1.5, 2.0, 0.0]);
        assert!(ok.negate);
    }

    #[test]
    fn yaml_forms_and_hostile_values() {
        let p = Path::new("/maps/m.yaml");
        let want = parse_yaml(p, "image: a.pgm\nresolution: 0.05\norigin: [1, 2, 0]\n").unwrap();
        // A byte-order mark, and the flow style map_server also reads.
        let bom = parse_yaml(
            p,
            "\u{feff}image: a.pgm\nresolution: 0.05\norigin: [1, 2, 0]\n",
        );
        assert_eq!(bom.unwrap(), want);
        let flow = parse_yaml(
            p,
            "# c\n{image: a.pgm, resolution: 0.05,\n origin: [1, 2, 0]} # end\n",
        );
        let with_line = |l| MapMeta {
            image_line: Some(l),
            ..want.clone()
        };
        assert_eq!(flow.unwrap(), with_line(2));
        let e = parse_yaml(p, "{image: a.pgm,\n resolution: x, origin: [1, 2, 0]}").unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (Some(2), Some("resolution")));
        // `#` inside quotes is part of the path.
        let q = parse_yaml(
            p,
            "image: 'a #1.pgm' # c\nresolution: 0.05\norigin: [1, 2, 0]\n",
        );
        assert_eq!(q.unwrap().image, PathBuf::from("/maps/a #1.pgm"));
        // A key given twice names both lines.
        let e = parse_yaml(p, "image: a.pgm\nresolution: 0.05\nimage: b.pgm\n").unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (Some(3), Some("image")));
        assert!(e.message.contains("given twice, on lines 1 and 3"), "{e}");
        // A huge origin is the origin's fault; a huge resolution is refused.
        let e =
            parse_yaml(p, "image: a.pgm\nresolution: 0.05\norigin: [1e300, 0, 0]\n").unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (Some(3), Some("origin")));
        assert!(e.message.contains("within"), "{e}");
        let e = parse_yaml(p, "image: a.pgm\nresolution: 1e300\norigin: [0, 0, 0]\n").unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (Some(2), Some("resolution")));
        assert!(e.message.contains("m/pixel"), "{e}");
    }
}
