//! Text on pictures (replay captions, chart labels), drawn by plotters with
//! a TrueType font read at run time: `$OBJSEARCH_FONT`, else DejaVu Sans
//! where Debian's `fonts-dejavu-core` puts it (`cargo xtask test` installs
//! the package when it is missing). No font is committed to the repository.

use crate::io::files::{self, FileError};
use crate::viz::render::Canvas;
use plotters::prelude::*;
use std::path::PathBuf;
use std::sync::OnceLock;

/// The variable naming a `.ttf` / `.otf` file to draw text with.
pub const FONT_ENV: &str = "OBJSEARCH_FONT";
/// The font used when the variable is unset.
pub const DEFAULT_FONT: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
/// The family name the font is registered under with plotters.
pub const FAMILY: &str = "sans-serif";

/// Why text could not be drawn.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TextError {
    /// No usable font file.
    #[error("{path}: {reason} (text needs a TrueType font: install fonts-dejavu-core, or set {FONT_ENV} to a .ttf file)")]
    Font {
        /// The file tried.
        path: String,
        /// What was wrong with it.
        reason: String,
    },
    /// plotters refused to draw.
    #[error("drawing text: {0}")]
    Draw(String),
}

/// Largest font file read: 32 MiB, above the largest common fonts (a CJK
/// OpenType collection is about 20 MB), so that `/dev/zero` or a huge file
/// named by mistake is refused before it is read.
pub const MAX_FONT_BYTES: u64 = 32 << 20;

/// What was wrong with a font file, without its path (the message names it
/// once).
fn reason(e: FileError) -> String {
    match e {
        FileError::TooLarge { size, cap, .. } => {
            format!("{size} bytes is more than the {cap}-byte limit for a font")
        }
        other => other.reason(),
    }
}

static FONT: OnceLock<Result<(), TextError>> = OnceLock::new();

/// Load and register the font once per process: a regular file of at most
/// [`MAX_FONT_BYTES`] (devices and FIFOs are refused, not read).
pub fn ensure_font() -> Result<(), TextError> {
    FONT.get_or_init(|| {
        let path = std::env::var_os(FONT_ENV)
            .map(PathBuf::from)
            .unwrap_or_else(|| PathBuf::from(DEFAULT_FONT));
        let shown = path.display().to_string();
        let bytes = files::read_capped(&path, MAX_FONT_BYTES).map_err(|e| TextError::Font {
            path: shown.clone(),
            reason: reason(e),
        })?;
        // The font lives as long as the process (plotters keeps `'static`
        // references to it).
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font(FAMILY, FontStyle::Normal, bytes).map_err(|_| {
            TextError::Font {
                path: shown,
                reason: "not a TrueType/OpenType font".into(),
            }
        })
    })
    .clone()
}

/// Draw `lines` onto `cv` from (`x`, `y`) down, `size` pixels high each.
pub fn draw_lines(
    cv: &mut Canvas,
    x: i32,
    y: i32,
    lines: &[String],
    size: u32,
    colour: [u8; 3],
) -> Result<(), TextError> {
    ensure_font()?;
    let mut buf = cv.rgb();
    {
        let root =
            BitMapBackend::with_buffer(&mut buf, (cv.w as u32, cv.h as u32)).into_drawing_area();
        let rgb = RGBColor(colour[0], colour[1], colour[2]);
        let style = TextStyle::from((FAMILY, size as f64).into_font()).color(&rgb);
        for (i, l) in lines.iter().enumerate() {
            root.draw_text(l, &style, (x, y + (i as u32 * (size + 2)) as i32))
                .map_err(|e| TextError::Draw(e.to_string()))?;
        }
        root.present().map_err(|e| TextError::Draw(e.to_string()))?;
    }
    for (p, c) in cv.px.iter_mut().zip(buf.chunks_exact(3)) {
        *p = [c[0], c[1], c[2]];
    }
    Ok(())
}
