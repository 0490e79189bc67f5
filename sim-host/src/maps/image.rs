//! Map images: PGM (P2 or P5, 8 or 16 bit) and PNG decoded to 8-bit
//! channels, the format told by the first bytes, not the name; other formats
//! are named and refused. An image may have at most [`MAX_PIXELS`] pixels,
//! checked in the PGM or PNG header before any pixel is decoded.

use super::error::{err, MapError};
use std::path::Path;

/// Most pixels a map image may have.
pub const MAX_PIXELS: usize = 100_000_000;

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
    // A sample over maxval is a broken file, not a value to clamp.
    let over = |i: usize, v: usize| {
        bad(&format!(
            "pixel ({}, {}) is {v}, over the maxval {maxval}",
            i % width,
            i / width
        ))
    };
    let scale = |i: usize, v: usize| match v <= maxval {
        true => Ok(((v * 255 + maxval / 2) / maxval) as u8),
        false => Err(over(i, v)),
    };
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
        for (i, c) in body.chunks(bpp).enumerate() {
            let v = c.iter().fold(0usize, |v, &b| (v << 8) | b as usize);
            data.push(scale(i, v)?);
        }
    } else {
        for i in 0..width * height {
            let v = num(&mut pos, "pixel")?;
            data.push(scale(i, v)?);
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

#[cfg(test)]
mod tests {
    use super::*;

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
        // Samples over maxval are refused, in P2 and P5 (1 and 2 bytes).
        let e = decode_pgm(p, b"P2\n2 1\n100\n5 101\n").unwrap_err();
        assert!(
            e.message
                .contains("pixel (1, 0) is 101, over the maxval 100"),
            "{e}"
        );
        let e = decode_pgm(p, b"P5\n1 1\n100\n\xc8").unwrap_err();
        assert!(e.message.contains("is 200, over the maxval 100"), "{e}");
        let e = decode_pgm(p, b"P5\n1 1\n1000\n\x03\xe9").unwrap_err();
        assert!(e.message.contains("is 1001, over the maxval 1000"), "{e}");
        let ok = decode_pgm(p, b"P5\n1 1\n1000\n\x03\xe8").unwrap();
        assert_eq!(ok.data, vec![255]);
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
}
