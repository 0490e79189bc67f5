//! PNG files: an RGB picture written as an 8-bit PNG, with errors that name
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
    /// The PNG encoder failed (while writing the file).
    #[error("{}: PNG: {error}", path.display())]
    Png {
        /// The file.
        path: PathBuf,
        /// The encoder's reason.
        error: png::EncodingError,
    },
}

/// Write an RGB image (`w × h` pixels, row-major from the top-left) as a PNG
/// file.
pub fn write_png(path: &Path, w: usize, h: usize, px: &[[u8; 3]]) -> Result<(), PngError> {
    let file = std::fs::File::create(path).map_err(|e| FileError::io(path, e))?;
    let png_err = |error| PngError::Png {
        path: path.to_path_buf(),
        error,
    };
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w as u32, h as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut wr = enc.write_header().map_err(png_err)?;
    let data: Vec<u8> = px.iter().flatten().copied().collect();
    wr.write_image_data(&data).map_err(png_err)
}
