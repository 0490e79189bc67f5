//! PNG files: an RGB picture encoded as an 8-bit PNG, with errors that name
//! the file. A layer below the pictures that use it (`viz` renders episodes,
//! `eval` plots results, `maps` previews generated plans), so that none of
//! them needs another's module for it.

use crate::io::files::FileError;
use std::path::{Path, PathBuf};

/// Why a PNG file was not written.
#[derive(Debug, thiserror::Error)]
pub enum PngError {
    /// The file could not be created.
    #[error(transparent)]
    File(#[from] FileError),
    /// The PNG encoder failed.
    #[error("{}: PNG: {error}", path.display())]
    Png {
        /// The file.
        path: PathBuf,
        /// The encoder's reason.
        error: png::EncodingError,
    },
}

/// An RGB image (`w × h` pixels, row-major from the top-left) as PNG bytes;
/// `path` is only named in an error.
pub fn encode_png(path: &Path, w: usize, h: usize, px: &[[u8; 3]]) -> Result<Vec<u8>, PngError> {
    let png_err = |error| PngError::Png {
        path: path.to_path_buf(),
        error,
    };
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w as u32, h as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc.write_header().map_err(png_err)?;
        let data: Vec<u8> = px.iter().flatten().copied().collect();
        wr.write_image_data(&data).map_err(png_err)?;
        wr.finish().map_err(png_err)?;
    }
    Ok(out)
}

/// Write an RGB image as a PNG file, through a temporary file and a rename
/// (never half-written; whether it may replace a file is the caller's claim,
/// [`crate::io::output`]).
pub fn write_png(path: &Path, w: usize, h: usize, px: &[[u8; 3]]) -> Result<(), PngError> {
    let bytes = encode_png(path, w, h, px)?;
    Ok(crate::io::files::write_atomic(path, bytes)?)
}
