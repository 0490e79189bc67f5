//! ROS `map_server` maps: YAML + PGM or PNG, loaded with `map_server`'s
//! semantics (ROS 1 `map_server/image_loader`, ROS 2 `nav2_map_server`), then
//! resampled to the 0.30 m search grid and cropped to the building.
//!
//! **YAML fields.** `image` (path relative to the YAML file), `resolution`
//! (m/pixel, > 0), `origin` (`[x, y, yaw]` of the lower-left pixel; yaw is
//! ignored, as most consumers of `map_server` do), `negate` (0/1, default 0),
//! `occupied_thresh` (default 0.65), `free_thresh` (default 0.196), `mode`
//! (`trinary` default, `scale`, `raw`). The YAML is a flat mapping, in
//! block style (`key: value` lines) or flow style (`{key: value, ...}`), as
//! `map_server`'s YAML parser reads it; a UTF-8 byte-order mark is skipped,
//! `#` starts a comment only outside quotes, a key given twice is refused
//! (naming both lines), and unknown keys are ignored. `resolution` must be in
//! [[`MIN_RESOLUTION`], [`MAX_RESOLUTION`]] m/pixel and each origin
//! coordinate within ±[`MAX_ORIGIN`] m. The YAML may be at most
//! [`MAX_YAML_BYTES`] and the image [`MAX_IMAGE_BYTES`] bytes and
//! [`MAX_PIXELS`] pixels (PGM and PNG sizes are checked in their headers
//! before any pixel is decoded); only regular files are read. The image's
//! format is told by its first bytes, not its name.
//!
//! **Per pixel** (0-255, the mean of the colour channels; in `trinary` mode,
//! or without alpha, the mean includes every channel, as `map_server` does):
//! - `negate` flips the value (`v := 255 - v`);
//! - `raw`: `v` is the occupancy value itself: 255 (= -1) or > 100 unknown,
//!   `v ≥ 100·occupied_thresh` occupied, `v ≤ 100·free_thresh` free, else
//!   unknown;
//! - otherwise `p = (255 - v)/255`: `p > occupied_thresh` occupied,
//!   `p < free_thresh` free, else unknown. In `scale` mode `map_server` would
//!   publish a graded value for the in-between pixels (and unknown for
//!   transparent ones); a three-state grid has no grades, so they are unknown
//!   too.
//!
//! **Resampling to 0.30 m.** Each coarse cell collects the pixels whose
//! centres fall in it. Any occupied pixel makes it occupied (a wall must not
//! vanish). Otherwise it is free if at least half its pixels are free, else
//! unknown (SLAM maps leave scattered unknown pixels inside rooms; a cell that
//! is mostly unobserved is not trusted as floor). A cell with no pixel centre
//! (maps coarser than 0.30 m) takes the pixel under its centre.
//!
//! **Cropping.** The grid is the bounding box of all known (free or occupied)
//! pixels, plus one unknown cell of margin, aligned to the pixel grid.

use crate::io::files::{self, FileError};
use crate::world::{Object, World};
use crate::{HostGrid, HOST_CELLS};
use objsearch_core::map::grid::DEFAULT_RESOLUTION;
use objsearch_core::nn::format::MAX_WORLD_NAME;
use objsearch_core::perception::classes::coco_id;
use objsearch_core::util::rng::Rng;
use objsearch_core::{CellState, Grid};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// A map loading error: which file, which line, which field, and what.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{}{}: {message}", file.display(), at_line(line), in_field(field))]
pub struct MapError {
    /// The file at fault.
    pub file: PathBuf,
    /// 1-based line, if known.
    pub line: Option<usize>,
    /// The YAML field, if any.
    pub field: Option<String>,
    /// What is wrong.
    pub message: String,
}

/// `:<line>` when the line is known.
fn at_line(line: &Option<usize>) -> String {
    line.map_or(String::new(), |l| format!(":{l}"))
}

/// `: field `<name>`` when a field is at fault.
fn in_field(field: &Option<String>) -> String {
    field
        .as_ref()
        .map_or(String::new(), |f| format!(": field `{f}`"))
}

fn err(file: &Path, line: Option<usize>, field: Option<&str>, msg: impl Into<String>) -> MapError {
    MapError {
        file: file.to_path_buf(),
        line,
        field: field.map(str::to_string),
        message: msg.into(),
    }
}

/// Largest map YAML read, in bytes.
pub const MAX_YAML_BYTES: u64 = 1 << 20;
/// Largest map image read, in bytes (a 16-bit PGM of [`MAX_PIXELS`]).
pub const MAX_IMAGE_BYTES: u64 = 2 * MAX_PIXELS as u64 + 4096;
/// Most pixels a map image may have.
pub const MAX_PIXELS: usize = 100_000_000;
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

/// Parse a `map_server` YAML text. `path` is used for errors and to resolve
/// the image.
pub fn parse_yaml(path: &Path, text: &str) -> Result<MapMeta, MapError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut fields = Fields::default();
    for (ln, line) in yaml_items(path, text)? {
        let Some((key, value)) = line.split_once(':') else {
            return Err(err(
                path,
                Some(ln),
                None,
                format!("expected `key: value`, found {line:?}"),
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

/// A decoded image: `channels` bytes per pixel, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Channels per pixel (1-4; 2 and 4 have alpha last).
    pub channels: usize,
    /// Pixel bytes.
    pub data: Vec<u8>,
}

/// Decode a PGM (P2 or P5, 8 or 16 bit; 16-bit values are scaled to 8).
pub fn decode_pgm(path: &Path, bytes: &[u8]) -> Result<Image, MapError> {
    let bad = |m: &str| err(path, None, Some("image"), format!("bad PGM: {m}"));
    let mut pos = 0;
    let token = |pos: &mut usize| -> Option<String> {
        loop {
            while *pos < bytes.len() && bytes[*pos].is_ascii_whitespace() {
                *pos += 1;
            }
            if *pos < bytes.len() && bytes[*pos] == b'#' {
                while *pos < bytes.len() && bytes[*pos] != b'\n' {
                    *pos += 1;
                }
                continue;
            }
            break;
        }
        let start = *pos;
        while *pos < bytes.len() && !bytes[*pos].is_ascii_whitespace() {
            *pos += 1;
        }
        (start < *pos).then(|| bytes[start..*pos].escape_ascii().to_string())
    };
    let magic = token(&mut pos).ok_or_else(|| bad("empty file"))?;
    if magic != "P5" && magic != "P2" {
        return Err(bad(&format!("magic {magic:?}, expected P5 or P2")));
    }
    let num = |pos: &mut usize, what: &str| -> Result<usize, MapError> {
        token(pos)
            .and_then(|t| t.parse::<usize>().ok())
            .ok_or_else(|| bad(&format!("missing or bad {what}")))
    };
    let width = num(&mut pos, "width")?;
    let height = num(&mut pos, "height")?;
    let maxval = num(&mut pos, "maxval")?;
    if width == 0 || height == 0 || maxval == 0 || maxval > 65535 {
        return Err(bad("zero size or maxval out of range"));
    }
    if width.saturating_mul(height) > MAX_PIXELS {
        return Err(bad(&format!(
            "{width} x {height} pixels is more than the {MAX_PIXELS}-pixel limit"
        )));
    }
    let scale = |v: usize| ((v.min(maxval) * 255 + maxval / 2) / maxval) as u8;
    let mut data = Vec::with_capacity(width * height);
    if magic == "P5" {
        pos += 1; // the single whitespace after maxval
        let bpp = if maxval < 256 { 1 } else { 2 };
        let need = width * height * bpp;
        let body = bytes.get(pos..pos + need).ok_or_else(|| {
            bad(&format!(
                "truncated: {} of {need} data bytes",
                bytes.len().saturating_sub(pos)
            ))
        })?;
        if bpp == 1 {
            data.extend(body.iter().map(|&b| scale(b as usize)));
        } else {
            data.extend(
                body.chunks(2)
                    .map(|c| scale(((c[0] as usize) << 8) | c[1] as usize)),
            );
        }
    } else {
        for _ in 0..width * height {
            let v = num(&mut pos, "pixel")?;
            data.push(scale(v));
        }
    }
    Ok(Image {
        width,
        height,
        channels: 1,
        data,
    })
}

/// Decode a PNG to 8-bit channels.
pub fn decode_png(path: &Path, bytes: &[u8]) -> Result<Image, MapError> {
    let bad = |m: String| err(path, None, Some("image"), format!("bad PNG: {m}"));
    let mut dec = png::Decoder::new(std::io::Cursor::new(bytes));
    dec.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = dec.read_info().map_err(|e| bad(e.to_string()))?;
    let (w, h) = (reader.info().width, reader.info().height);
    if (w as usize).saturating_mul(h as usize) > MAX_PIXELS {
        return Err(bad(format!(
            "{w} x {h} pixels is more than the {MAX_PIXELS}-pixel limit"
        )));
    }
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| bad("image too large".into()))?;
    let mut buf = vec![0u8; size];
    let info = reader
        .next_frame(&mut buf)
        .map_err(|e| bad(e.to_string()))?;
    let channels = info.color_type.samples();
    buf.truncate(info.buffer_size());
    Ok(Image {
        width: info.width as usize,
        height: info.height as usize,
        channels,
        data: buf,
    })
}

/// Three-state value of one pixel under `map_server` semantics.
pub fn classify(px: &[u8], meta: &MapMeta) -> CellState {
    let n = px.len();
    let has_alpha = n == 2 || n == 4;
    let avg_n = if meta.mode == Mode::Trinary || !has_alpha {
        n
    } else {
        n - 1
    };
    let sum: u32 = px[..avg_n].iter().map(|&b| b as u32).sum();
    let mut v = sum as f64 / avg_n as f64;
    let alpha = if n == 1 { 255 } else { px[n - 1] };
    if meta.negate {
        v = 255.0 - v;
    }
    if meta.mode == Mode::Raw {
        let v = v.round();
        if v > 100.0 {
            return CellState::Unknown;
        }
        return if v >= 100.0 * meta.occupied_thresh {
            CellState::Occupied
        } else if v <= 100.0 * meta.free_thresh {
            CellState::Free
        } else {
            CellState::Unknown
        };
    }
    let occ = (255.0 - v) / 255.0;
    if occ > meta.occupied_thresh {
        CellState::Occupied
    } else if occ < meta.free_thresh {
        if meta.mode == Mode::Scale && alpha == 0 {
            CellState::Unknown
        } else {
            CellState::Free
        }
    } else {
        CellState::Unknown
    }
}

/// A loaded map at its native resolution: states with row 0 at the bottom.
#[derive(Clone, Debug)]
pub struct FineMap {
    /// Metadata.
    pub meta: MapMeta,
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Pixel states, row-major from the bottom row.
    pub cells: Vec<CellState>,
}

/// The reason of a file error, without the path it starts with.
fn reason(path: &Path, e: &FileError) -> String {
    let text = e.to_string();
    let prefix = format!("{}: ", path.display());
    text.strip_prefix(&prefix).unwrap_or(&text).to_string()
}

/// Decode an image by its first bytes: PNG or PGM; other formats are named
/// and refused.
pub fn decode_image(path: &Path, bytes: &[u8]) -> Result<Image, MapError> {
    let refuse = |what: &str| {
        err(
            path,
            None,
            Some("image"),
            format!("{what} is not supported; use PGM or PNG"),
        )
    };
    match bytes {
        [0x89, b'P', b'N', b'G', ..] => decode_png(path, bytes),
        [b'P', b'2' | b'5', ..] => decode_pgm(path, bytes),
        [0xff, 0xd8, 0xff, ..] => Err(refuse("JPEG")),
        [b'G', b'I', b'F', b'8', ..] => Err(refuse("GIF")),
        [b'B', b'M', ..] => Err(refuse("BMP")),
        [b'I', b'I', 42, 0, ..] | [b'M', b'M', 0, 42, ..] => Err(refuse("TIFF")),
        [b'P', b'1' | b'3' | b'4' | b'6', ..] => Err(refuse("a PBM/PPM (not greyscale PGM) file")),
        _ => Err(err(
            path,
            None,
            Some("image"),
            format!(
                "unknown image format (first bytes \"{}\"); use PGM (P2/P5) or PNG",
                bytes[..bytes.len().min(8)].escape_ascii()
            ),
        )),
    }
}

/// Load the YAML and its image.
pub fn load_fine(yaml: &Path) -> Result<FineMap, MapError> {
    let text = files::read_text_capped(yaml, MAX_YAML_BYTES).map_err(|e| {
        err(
            yaml,
            None,
            None,
            format!("cannot read: {}", reason(yaml, &e)),
        )
    })?;
    let meta = parse_yaml(yaml, &text)?;
    let bytes = files::read_capped(&meta.image, MAX_IMAGE_BYTES).map_err(|e| {
        err(
            yaml,
            meta.image_line,
            Some("image"),
            format!(
                "cannot read {}: {}",
                meta.image.display(),
                reason(&meta.image, &e)
            ),
        )
    })?;
    let img = decode_image(&meta.image, &bytes)?;
    let mut cells = vec![CellState::Unknown; img.width * img.height];
    for j in 0..img.height {
        for i in 0..img.width {
            let o = (j * img.width + i) * img.channels;
            let s = classify(&img.data[o..o + img.channels], &meta);
            cells[(img.height - 1 - j) * img.width + i] = s;
        }
    }
    Ok(FineMap {
        meta,
        width: img.width,
        height: img.height,
        cells,
    })
}

/// A map resampled to the search grid.
#[derive(Clone, Debug)]
pub struct Resampled {
    /// The grid, in map-local metres: its corner is at (0, 0).
    pub grid: HostGrid,
    /// Where the grid's corner is in the map's frame (the YAML's `origin`
    /// frame), metres, kept in `f64` for output.
    pub origin: [f64; 2],
}

/// Resample to `cell` metres and crop to the known area (see module docs).
///
/// **Re-origin.** The grid works in map-local metres, with its corner at
/// (0, 0), and the map-frame position of that corner is returned beside it:
/// an `f32` holds positions to about 1e-7 of their magnitude, so a map whose
/// origin is far from 0 (UTM-referenced maps have origins near [5e5, 5e6])
/// would round every move to 0.5 m in map coordinates.
pub fn resample(fine: &FineMap, cell: f64, yaml: &Path) -> Result<Resampled, MapError> {
    let res = fine.meta.resolution;
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0usize, 0usize);
    for j in 0..fine.height {
        for i in 0..fine.width {
            if fine.cells[j * fine.width + i] != CellState::Unknown {
                x0 = x0.min(i);
                y0 = y0.min(j);
                x1 = x1.max(i);
                y1 = y1.max(j);
            }
        }
    }
    if x0 == usize::MAX {
        return Err(err(
            yaml,
            None,
            Some("image"),
            "the map has no known (free or occupied) pixel",
        ));
    }
    let ext_x = (x1 + 1 - x0) as f64 * res;
    let ext_y = (y1 + 1 - y0) as f64 * res;
    let w = (ext_x / cell).ceil() as usize + 2;
    let h = (ext_y / cell).ceil() as usize + 2;
    if w > u16::MAX as usize || h > u16::MAX as usize || w * h > HOST_CELLS {
        let hint = COARSER
            .iter()
            .find(|&&r| {
                // As `load_world_with` will resample: at the f32 value.
                let r = r as f32 as f64;
                let (cw, ch) = ((ext_x / r).ceil() + 2.0, (ext_y / r).ceil() + 2.0);
                r > cell && cw * ch <= HOST_CELLS as f64
            })
            .map(|r| format!("; try --resolution {r}"))
            .unwrap_or_default();
        return Err(err(
            yaml,
            None,
            Some("image"),
            format!(
                "map has {} cells ({w} x {h} at {cell:.2} m: the building is {ext_x:.1} x {ext_y:.1} m), \
                 more than the compiled capacity of {HOST_CELLS} cells{hint}",
                w * h
            ),
        ));
    }
    // World position of the coarse grid's corner: one cell before the first known pixel.
    let gx = fine.meta.origin[0] + x0 as f64 * res - cell;
    let gy = fine.meta.origin[1] + y0 as f64 * res - cell;
    let mut counts = vec![[0u32; 3]; w * h];
    for j in y0..=y1 {
        for i in x0..=x1 {
            let x = fine.meta.origin[0] + (i as f64 + 0.5) * res - gx;
            let y = fine.meta.origin[1] + (j as f64 + 0.5) * res - gy;
            let (c, r) = ((x / cell).floor() as usize, (y / cell).floor() as usize);
            if c < w && r < h {
                let k = match fine.cells[j * fine.width + i] {
                    CellState::Occupied => 0,
                    CellState::Free => 1,
                    CellState::Unknown => 2,
                };
                counts[r * w + c][k] += 1;
            }
        }
    }
    let mut grid: HostGrid = Grid::new(w as u16, h as u16, cell as f32, (0.0, 0.0))
        .map_err(|e| err(yaml, None, Some("resolution"), e.to_string()))?;
    for r in 0..h {
        for c in 0..w {
            let [o, f, u] = counts[r * w + c];
            let state = if o + f + u == 0 {
                // No pixel centre inside: take the pixel under the cell centre.
                let x = gx + (c as f64 + 0.5) * cell - fine.meta.origin[0];
                let y = gy + (r as f64 + 0.5) * cell - fine.meta.origin[1];
                let (i, j) = ((x / res).floor(), (y / res).floor());
                if i >= 0.0 && j >= 0.0 && (i as usize) < fine.width && (j as usize) < fine.height {
                    fine.cells[j as usize * fine.width + i as usize]
                } else {
                    CellState::Unknown
                }
            } else if o > 0 {
                CellState::Occupied
            } else if 2 * f >= f + u {
                CellState::Free
            } else {
                CellState::Unknown
            };
            grid.set_index(r * w + c, state);
        }
    }
    grid.derive(None).map_err(|e| {
        err(
            yaml,
            None,
            Some("image"),
            format!("no navigable space after resampling: {e}"),
        )
    })?;
    Ok(Resampled {
        grid,
        origin: [gx, gy],
    })
}

/// Coarser grid resolutions suggested when a map is over capacity, metres.
pub const COARSER: [f64; 5] = [0.45, 0.6, 0.9, 1.2, 1.5];

/// Finest `--resolution` accepted for the search grid, metres: below the
/// robot's 0.30 m diameter a cell no longer holds the robot, and the
/// camera's footprint model assumes cells of tens of centimetres.
pub const MIN_GRID_RESOLUTION: f64 = 0.10;
/// Coarsest `--resolution` accepted, metres.
pub const MAX_GRID_RESOLUTION: f64 = 2.0;

/// How a ROS map becomes a world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapOptions {
    /// Seed of the generated objects.
    pub object_seed: u64,
    /// Search-grid resolution, metres (default 0.30, the paper's; used as
    /// the `f32` the grid stores).
    pub resolution: f64,
}

impl Default for MapOptions {
    fn default() -> Self {
        Self {
            object_seed: 0,
            resolution: DEFAULT_RESOLUTION as f64,
        }
    }
}

/// Fewest strong viewpoints ([`crate::world::sensor::strong_viewpoints`]) a
/// generated target's cell must have.
pub const MIN_VIEWPOINTS: usize = 12;
/// Range of a strong viewpoint, metres.
pub const VIEW_RANGE: f32 = 3.0;
/// Visible fraction of the object's samples a strong viewpoint sees.
pub const VIEW_MIN_VISIBILITY: f32 = 0.8;

/// Load a ROS map as a world, with objects placed by a seeded generator: one
/// instance of each of the office's targets (potted plant, laptop, teddy bear,
/// tv; tv is the evaluation target) and eight distractors of untracked
/// classes, on distinct occupied candidate cells (unknown ones if too few).
/// Targets go only on cells with at least [`MIN_VIEWPOINTS`] strong
/// viewpoints: reachable cells within [`VIEW_RANGE`] that see at least
/// [`VIEW_MIN_VISIBILITY`] of the detector's occlusion samples. (Counting
/// every cell with a line of sight to the centre, as before, let a target
/// sit on the face of a shelf seen only at grazing angles: on
/// aws_small_warehouse the tv had 35 such cells but 4 from which it can be
/// declared, and every method found it in at most 26% of episodes.)
pub fn load_world(yaml: &Path, object_seed: u64) -> Result<World, MapError> {
    load_world_with(
        yaml,
        &MapOptions {
            object_seed,
            ..MapOptions::default()
        },
    )
}

/// [`load_world`] with a search-grid resolution of choice. A file
/// `<stem>.objects.json` beside the YAML (as `objsearch generate` writes)
/// gives the objects; without one they are placed by `opts.object_seed`.
pub fn load_world_with(yaml: &Path, opts: &MapOptions) -> Result<World, MapError> {
    let cell = grid_cell(yaml, opts)?;
    let fine = load_fine(yaml)?;
    let objects_path = objects_path(yaml);
    let objects = if objects_path.exists() {
        Some(files::read_json::<ObjectsFile>(&objects_path).map_err(|e| {
            err(
                &objects_path,
                json_line(&e),
                None,
                reason(&objects_path, &e),
            )
        })?)
    } else {
        None
    };
    let resampled = resample(&fine, cell, yaml)?;
    // Named by its path, so that a map in a folder called `office` is never
    // taken for (nor given the weights of) the built-in office.
    let name = yaml.display().to_string();
    match objects {
        Some(file) => world_with_objects(resampled, &file, &objects_path, name, weights_name(yaml)),
        None => {
            world_with_seeded_objects(resampled, opts.object_seed, yaml, name, weights_name(yaml))
        }
    }
}

/// The line of a JSON error, if it is one.
fn json_line(e: &FileError) -> Option<usize> {
    match e {
        FileError::Json { line, .. } => Some(*line),
        _ => None,
    }
}

/// The search grid's cell size for `opts`, checked (the grid holds its
/// resolution as `f32`: resample at exactly that).
fn grid_cell(yaml: &Path, opts: &MapOptions) -> Result<f64, MapError> {
    let cell = opts.resolution as f32 as f64;
    if !(MIN_GRID_RESOLUTION..=MAX_GRID_RESOLUTION).contains(&cell) {
        return Err(err(
            yaml,
            None,
            None,
            format!(
                "--resolution {}: the search grid's cells must be {MIN_GRID_RESOLUTION} to {MAX_GRID_RESOLUTION} m",
                opts.resolution
            ),
        ));
    }
    Ok(cell)
}

/// The objects file of a map: `<stem>.objects.json` beside its YAML.
pub fn objects_path(yaml: &Path) -> PathBuf {
    let stem = yaml
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    yaml.with_file_name(format!("{stem}.objects.json"))
}

/// A map's objects, as `objsearch generate` writes them beside the YAML:
/// classes by COCO name, positions in the map's frame (the YAML's
/// `origin` frame), metres.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectsFile {
    /// The held-out evaluation target (a tracked class with one instance).
    pub eval_target: String,
    /// Training targets (tracked classes with one instance each).
    pub training_targets: Vec<String>,
    /// Every object.
    pub objects: Vec<ObjectSpec>,
}

/// One object of an [`ObjectsFile`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// COCO class name.
    pub class: String,
    /// Position in the map frame, metres: inside an occupied or unknown
    /// cell next to free space (a candidate cell).
    pub x: f64,
    /// See `x`.
    pub y: f64,
    /// Height of the object's centre above the floor, metres (0–3).
    pub z: f32,
}

/// The world of a resampled map with the objects of `file` (read from
/// `path`, named in errors with the object's index and field).
pub fn world_with_objects(
    resampled: Resampled,
    file: &ObjectsFile,
    path: &Path,
    name: String,
    weights_name: String,
) -> Result<World, MapError> {
    let Resampled { grid, origin } = resampled;
    let mut objects = Vec::new();
    for (i, o) in file.objects.iter().enumerate() {
        let field = |f: &str| format!("objects[{i}].{f}");
        let class = coco_id(&o.class).ok_or_else(|| {
            err(
                path,
                None,
                Some(&field("class")),
                format!("unknown COCO class {:?}", o.class),
            )
        })?;
        if !(o.z.is_finite() && (0.0..=3.0).contains(&o.z)) {
            return Err(err(
                path,
                None,
                Some(&field("z")),
                format!("height {} is not in 0..3 m", o.z),
            ));
        }
        let (x, y) = (o.x - origin[0], o.y - origin[1]);
        let cell = (x.is_finite() && y.is_finite())
            .then(|| grid.cell_at(x as f32, y as f32))
            .flatten()
            .filter(|&c| grid.is_candidate(c))
            .ok_or_else(|| {
                err(
                    path,
                    None,
                    Some(&field("x")),
                    format!(
                        "({}, {}) is not on an occupied or unknown cell next to free space",
                        o.x, o.y
                    ),
                )
            })?;
        objects.push(Object {
            class,
            cell,
            z: o.z,
        });
    }
    let target = |field: &str, n: &str| -> Result<u8, MapError> {
        let id = coco_id(n)
            .filter(|id| crate::TRACKED.contains(id))
            .ok_or_else(|| {
                err(
                    path,
                    None,
                    Some(field),
                    format!("{n:?} is not a tracked class"),
                )
            })?;
        let count = objects.iter().filter(|o| o.class == id).count();
        if count != 1 {
            return Err(err(
                path,
                None,
                Some(field),
                format!("{n:?} has {count} instances; a target needs exactly 1"),
            ));
        }
        Ok(id)
    };
    let eval_target = target("eval_target", &file.eval_target)?;
    let mut training_targets = Vec::new();
    for (i, n) in file.training_targets.iter().enumerate() {
        training_targets.push(target(&format!("training_targets[{i}]"), n)?);
    }
    Ok(World {
        name,
        weights_name,
        map_origin: origin,
        grid,
        objects,
        training_targets,
        eval_target,
    })
}

/// The world of a resampled map with objects placed by `object_seed` (see
/// [`load_world`]).
fn world_with_seeded_objects(
    resampled: Resampled,
    object_seed: u64,
    yaml: &Path,
    name: String,
    weights_name: String,
) -> Result<World, MapError> {
    let Resampled { grid, origin } = resampled;
    let mut cells: Vec<usize> = grid
        .candidates()
        .iter()
        .filter(|&c| grid.state(c) == CellState::Occupied)
        .collect();
    if cells.len() < 12 {
        cells = grid.candidates().iter().collect();
    }
    if cells.len() < 12 {
        return Err(err(
            yaml,
            None,
            Some("image"),
            format!("only {} candidate cells; need 12 for objects", cells.len()),
        ));
    }
    let mut rng = Rng::with_stream(object_seed, 0x0b1e);
    let classes = [
        "potted plant",
        "laptop",
        "teddy bear",
        "tv",
        "chair",
        "cup",
        "book",
        "bottle",
        "clock",
        "vase",
        "keyboard",
        "bed",
    ];
    let mut objects = Vec::new();
    let shell = World {
        name: String::new(),
        weights_name: String::new(),
        map_origin: origin,
        grid: grid.clone(),
        objects: Vec::new(),
        training_targets: vec![],
        eval_target: 62,
    };
    let camera = objsearch_core::Camera::default();
    let mut i = 0;
    for name in classes.iter() {
        let class =
            coco_id(name).ok_or_else(|| err(yaml, None, None, format!("unknown class {name}")))?;
        let is_target = crate::TRACKED.contains(&class);
        // Draw cells until one qualifies (bounded by the cells left).
        loop {
            if i >= cells.len() {
                return Err(err(
                    yaml,
                    None,
                    Some("image"),
                    format!("no cell left to place a {name}"),
                ));
            }
            let j = i + rng.below((cells.len() - i) as u32) as usize;
            cells.swap(i, j);
            let cell = cells[i];
            i += 1;
            if !is_target
                || crate::world::sensor::strong_viewpoints(
                    &shell,
                    cell,
                    VIEW_RANGE.min(camera.max_range),
                    VIEW_MIN_VISIBILITY,
                )
                .len()
                    >= MIN_VIEWPOINTS
            {
                let z = 0.4 + 0.8 * rng.unit();
                objects.push(Object { class, cell, z });
                break;
            }
        }
    }
    Ok(World {
        name,
        weights_name,
        map_origin: origin,
        grid,
        objects,
        training_targets: vec![58, 63, 77],
        eval_target: 62,
    })
}

/// The weights name of a ROS map: `map-`, the YAML's folder name and its
/// file stem (`map-aws_bookstore-map`: many maps are all called
/// `map.yaml`), each character outside `[A-Za-z0-9._-]` replaced by `_`,
/// cut to [`MAX_WORLD_NAME`] bytes. Two maps that still share a name get one
/// weights file name; the map digest in the file tells them apart.
pub fn weights_name(yaml: &Path) -> String {
    let part = |p: Option<&std::ffi::OsStr>| p.map(|s| s.to_string_lossy().into_owned());
    let stem = part(yaml.file_stem()).unwrap_or_default();
    let dir = part(yaml.parent().and_then(|d| d.file_name()));
    let raw = match dir {
        Some(d) if !d.is_empty() => format!("{d}-{stem}"),
        _ => stem,
    };
    let mut name = String::from("map-");
    for c in raw.chars() {
        if name.len() >= MAX_WORLD_NAME {
            break;
        }
        name.push(
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') {
                c
            } else {
                '_'
            },
        );
    }
    name
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meta(mode: Mode, negate: bool) -> MapMeta {
        MapMeta {
            image: PathBuf::from("x.pgm"),
            image_line: Some(1),
            resolution: 0.05,
            origin: [0.0; 3],
            negate,
            occupied_thresh: 0.65,
            free_thresh: 0.196,
            mode,
        }
    }

    #[test]
    fn trinary_thresholds() {
        let m = meta(Mode::Trinary, false);
        assert_eq!(classify(&[0], &m), CellState::Occupied); // p = 1
        assert_eq!(classify(&[254], &m), CellState::Free); // p = 0.004
        assert_eq!(classify(&[205], &m), CellState::Unknown); // p = 0.196: not < free_thresh
        assert_eq!(classify(&[206], &m), CellState::Free); // p = 0.192
                                                           // p = (255 - 89)/255 = 0.651 > 0.65; 90 gives 0.647.
        assert_eq!(classify(&[89], &m), CellState::Occupied);
        assert_eq!(classify(&[90], &m), CellState::Unknown);
    }

    #[test]
    fn negate_flips() {
        let m = meta(Mode::Trinary, true);
        assert_eq!(classify(&[255], &m), CellState::Occupied);
        assert_eq!(classify(&[0], &m), CellState::Free);
    }

    #[test]
    fn scale_and_raw_modes() {
        let s = meta(Mode::Scale, false);
        assert_eq!(classify(&[150], &s), CellState::Unknown);
        // Scale: a transparent pixel is unknown; the mean excludes alpha.
        assert_eq!(classify(&[250, 250, 250, 0], &s), CellState::Unknown);
        assert_eq!(classify(&[250, 250, 250, 255], &s), CellState::Free);
        // Trinary averages alpha in, as map_server does: (250*3 + 0)/4 = 187.5 -> p = 0.26 -> unknown.
        let t = meta(Mode::Trinary, false);
        assert_eq!(classify(&[250, 250, 250, 0], &t), CellState::Unknown);
        let r = meta(Mode::Raw, false);
        assert_eq!(classify(&[0], &r), CellState::Free);
        assert_eq!(classify(&[100], &r), CellState::Occupied);
        assert_eq!(classify(&[65], &r), CellState::Occupied);
        assert_eq!(classify(&[40], &r), CellState::Unknown);
        assert_eq!(classify(&[255], &r), CellState::Unknown);
    }

    #[test]
    fn weights_names_are_sanitised_and_never_a_builtin() {
        assert_eq!(
            weights_name(Path::new("../shared/maps/aws_bookstore/map.yaml")),
            "map-aws_bookstore-map"
        );
        assert_eq!(weights_name(Path::new("office.yaml")), "map-office");
        assert_eq!(
            weights_name(Path::new("/x/willow garage (v2).yml")),
            "map-x-willow_garage__v2_"
        );
        let long = format!("/m/{}.yaml", "é".repeat(100));
        let n = weights_name(Path::new(&long));
        assert!(
            n.len() <= MAX_WORLD_NAME && n.starts_with("map-m-___"),
            "{n}"
        );
        assert!(objsearch_core::nn::format::valid_world_name(&n));
    }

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
    fn pgm_p2_p5_and_truncation() {
        let p = Path::new("t.pgm");
        let p2 = decode_pgm(p, b"P2\n# c\n2 2\n255\n0 255\n205 10\n").unwrap();
        assert_eq!(p2.data, vec![0, 255, 205, 10]);
        let mut p5 = b"P5\n2 1\n255\n".to_vec();
        p5.extend([7u8, 9]);
        assert_eq!(decode_pgm(p, &p5).unwrap().data, vec![7, 9]);
        let e = decode_pgm(p, b"P5\n4 4\n255\n\x01\x02").unwrap_err();
        assert!(e.message.contains("truncated"), "{e}");
        assert!(decode_pgm(p, b"P6\n1 1\n255\n\x00").is_err());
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

    #[test]
    fn image_format_is_told_by_its_bytes() {
        let p = Path::new("m.png");
        let e = decode_image(p, &[0xff, 0xd8, 0xff, 0xe0, 0, 0x10, b'J', b'F']).unwrap_err();
        assert!(
            e.message.contains("JPEG is not supported; use PGM or PNG"),
            "{e}"
        );
        let e = decode_image(p, b"\x01\x02garbage").unwrap_err();
        assert!(e.message.contains("unknown image format"), "{e}");
        assert!(e.message.is_ascii(), "{e}");
        // A PNG whose header declares 100000 x 100000 is refused before decoding:
        // a 1 x 1 PNG with its IHDR size patched (and the chunk's CRC redone).
        let mut png = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut png, 1, 1);
            enc.set_color(png::ColorType::Grayscale);
            enc.write_header().unwrap().write_image_data(&[0]).unwrap();
        }
        png[16..20].copy_from_slice(&100_000u32.to_be_bytes());
        png[20..24].copy_from_slice(&100_000u32.to_be_bytes());
        let crc = objsearch_core::util::crc::crc32(&png[12..29]);
        png[29..33].copy_from_slice(&crc.to_be_bytes());
        let e = decode_image(p, &png).unwrap_err();
        assert!(
            e.message.contains("100000 x 100000 pixels is more than"),
            "{e}"
        );
    }

    fn write_map(dir: &Path, img: &[u8], w: usize, h: usize, yaml_extra: &str) -> PathBuf {
        std::fs::create_dir_all(dir).unwrap();
        let mut pgm = format!("P5\n{w} {h}\n255\n").into_bytes();
        pgm.extend_from_slice(img);
        std::fs::write(dir.join("m.pgm"), pgm).unwrap();
        let y = dir.join("m.yaml");
        std::fs::write(
            &y,
            format!("image: m.pgm\nresolution: 0.05\norigin: [-1.0, -2.0, 0.0]\n{yaml_extra}"),
        )
        .unwrap();
        y
    }

    #[test]
    fn resample_any_occupied_pixel_wins_and_crops() {
        // 60 x 60 px (3 x 3 m) of unknown, with a 36 x 36 px room: walls 1 px thick.
        let (w, h) = (60, 60);
        let mut img = vec![205u8; w * h];
        for j in 12..48 {
            for i in 12..48 {
                img[j * w + i] = if i == 12 || i == 47 || j == 12 || j == 47 {
                    0
                } else {
                    254
                };
            }
        }
        let dir = std::env::temp_dir().join(format!("objsearch-rosmap-{}", std::process::id()));
        let y = write_map(&dir, &img, w, h, "");
        let fine = load_fine(&y).unwrap();
        let Resampled { grid: g, origin } = resample(&fine, 0.3, &y).unwrap();
        // 36 px = 1.8 m = 6 cells, plus a margin cell each side.
        assert_eq!((g.width(), g.height()), (8, 8));
        // The 1-px wall makes the whole ring of cells occupied; inside is free.
        let free = (0..g.len()).filter(|&i| g.is_free(i)).count();
        assert_eq!(free, 16);
        assert_eq!(g.reachable_count(), 16);
        // The grid works in map-local metres; the map-frame corner is kept.
        assert_eq!(g.origin(), (0.0, 0.0));
        let [ox, oy] = origin;
        assert!(
            (ox - (-1.0 + 12.0 * 0.05 - 0.3)).abs() < 1e-9
                && (oy - (-2.0 + 12.0 * 0.05 - 0.3)).abs() < 1e-9
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn missing_image_and_too_large_are_errors() {
        let dir = std::env::temp_dir().join(format!("objsearch-rosmap-big-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let y = dir.join("m.yaml");
        std::fs::write(
            &y,
            "image: nothere.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n",
        )
        .unwrap();
        let e = load_fine(&y).unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (Some(1), Some("image")));
        // 1800 x 1800 px of free space = 90 m square: 302 x 302 cells at
        // 0.30 m, above capacity; it fits at 0.45 m, which the error suggests.
        let y = write_map(&dir, &vec![254u8; 1800 * 1800], 1800, 1800, "");
        let e = load_world(&y, 0).unwrap_err();
        assert!(
            e.message
                .contains("map has 91204 cells (302 x 302 at 0.30 m")
                && e.message
                    .contains("capacity of 65536 cells; try --resolution 0.45"),
            "{e}"
        );
        assert_eq!(e.field.as_deref(), Some("image"));
        let coarse = MapOptions {
            resolution: 0.45,
            ..MapOptions::default()
        };
        let w = load_world_with(&y, &coarse).unwrap();
        // 90 m / 0.45 m (as f32, 0.44999998) rounds up to 201, plus margins.
        assert_eq!((w.grid.width(), w.grid.height()), (203, 203));
        assert!((w.grid.resolution() - 0.45).abs() < 1e-6);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn png_loads_like_pgm() {
        let dir = std::env::temp_dir().join(format!("objsearch-rosmap-png-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (w, h) = (40usize, 30usize);
        let mut img = vec![254u8; w * h];
        for j in 0..h {
            for i in 0..w {
                if i == 0 || j == 0 || i == w - 1 || j == h - 1 {
                    img[j * w + i] = 0;
                }
            }
        }
        let f = std::fs::File::create(dir.join("m.png")).unwrap();
        let mut enc = png::Encoder::new(f, w as u32, h as u32);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::Eight);
        enc.write_header().unwrap().write_image_data(&img).unwrap();
        std::fs::write(
            dir.join("m.yaml"),
            "image: m.png\nresolution: 0.05\norigin: [0, 0, 0]\nmode: trinary\n",
        )
        .unwrap();
        let fine = load_fine(&dir.join("m.yaml")).unwrap();
        assert_eq!((fine.width, fine.height), (w, h));
        assert_eq!(fine.cells[0], CellState::Occupied);
        assert_eq!(fine.cells[w + 1], CellState::Free);
        std::fs::remove_dir_all(&dir).ok();
    }
}
