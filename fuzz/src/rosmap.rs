//! Fuzz target 3: the ROS `map_server` loader (YAML + PGM/PNG), in memory.
//!
//! The input is the YAML text, one `0x00`, then the image bytes (a YAML file
//! holds no NUL byte). Non-UTF-8 text is read lossily, so the fuzzer keeps
//! reaching the parser. The steps are the loader's own public functions, in
//! the order `load_fine` calls them: `parse_yaml`, then `decode_png` for
//! bytes starting with the PNG signature and `decode_pgm` for the rest,
//! `classify` per pixel, and `resample` to the 0.30 m search grid.
//!
//! Invariants asserted:
//! - no panic and no single allocation above [`crate::alloc::LIMIT`] (a
//!   header must be checked against the data before its size is allocated);
//! - accepted metadata is in range: resolution finite and > 0, thresholds in
//!   `[0, 1]` with `free_thresh <= occupied_thresh`, a finite origin;
//! - a decoded image holds exactly `width × height × channels` bytes with
//!   1-4 channels and a non-empty size;
//! - a resampled grid has cells within the host capacity.

use objsearch_core::map::grid::DEFAULT_RESOLUTION;
use objsearch_core::CellState;
use objsearch_sim::maps::rosmap::{classify, decode_pgm, decode_png, parse_yaml, resample, FineMap};
use objsearch_sim::HOST_CELLS;
use std::path::Path;

/// The YAML path errors are reported against (never opened).
const YAML: &str = "fuzz/map.yaml";

/// Split an input into YAML text and image bytes.
pub fn split(data: &[u8]) -> (String, &[u8]) {
    let cut = data.iter().position(|&b| b == 0).unwrap_or(data.len());
    let text = String::from_utf8_lossy(&data[..cut]).into_owned();
    (text, data.get(cut + 1..).unwrap_or(&[]))
}

/// The fuzz target: see the module docs.
pub fn check(data: &[u8]) {
    let (text, image) = split(data);
    let yaml = Path::new(YAML);
    let Ok(meta) = parse_yaml(yaml, &text) else {
        return;
    };
    assert!(
        meta.resolution.is_finite() && meta.resolution > 0.0,
        "accepted resolution {}",
        meta.resolution
    );
    assert!(
        meta.origin.iter().all(|o| o.is_finite()),
        "accepted origin {:?}",
        meta.origin
    );
    assert!(
        (0.0..=1.0).contains(&meta.free_thresh)
            && (0.0..=1.0).contains(&meta.occupied_thresh)
            && meta.free_thresh <= meta.occupied_thresh,
        "accepted thresholds free {} occupied {}",
        meta.free_thresh,
        meta.occupied_thresh
    );
    let decoded = if image.starts_with(b"\x89PNG") {
        decode_png(&meta.image, image)
    } else {
        decode_pgm(&meta.image, image)
    };
    let Ok(img) = decoded else {
        return;
    };
    assert!((1..=4).contains(&img.channels), "{} channels", img.channels);
    assert!(img.width > 0 && img.height > 0, "empty image accepted");
    assert_eq!(
        img.data.len(),
        img.width * img.height * img.channels,
        "image buffer does not match its size"
    );
    let mut cells = vec![CellState::Unknown; img.width * img.height];
    for (k, px) in img.data.chunks_exact(img.channels).enumerate() {
        let (i, j) = (k % img.width, k / img.width);
        cells[(img.height - 1 - j) * img.width + i] = classify(px, &meta);
    }
    let fine = FineMap {
        meta,
        width: img.width,
        height: img.height,
        cells,
    };
    if let Ok(r) = resample(&fine, DEFAULT_RESOLUTION as f64, yaml) {
        let grid = r.grid;
        let n = grid.width() as usize * grid.height() as usize;
        assert!(n > 0 && n <= HOST_CELLS, "grid of {n} cells");
    }
}

/// A binary PGM (P5) of `w × h` with the given pixel function.
fn pgm(w: usize, h: usize, px: impl Fn(usize, usize) -> u8) -> Vec<u8> {
    let mut v = format!("P5\n# fuzz seed\n{w} {h}\n255\n").into_bytes();
    for j in 0..h {
        for i in 0..w {
            v.push(px(i, j));
        }
    }
    v
}

/// A room: walls (0) around free floor (254), an unknown (205) corner.
fn room(i: usize, j: usize, w: usize, h: usize) -> u8 {
    if i == 0 || j == 0 || i + 1 == w || j + 1 == h {
        0
    } else if i > w - 4 && j < 3 {
        205
    } else {
        254
    }
}

/// A PNG of `w × h` pixels of `color` from `bytes`.
fn png(w: u32, h: u32, color: png::ColorType, depth: png::BitDepth, bytes: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, w, h);
    enc.set_color(color);
    enc.set_depth(depth);
    let mut wr = enc.write_header().expect("PNG header");
    wr.write_image_data(bytes).expect("PNG data");
    wr.finish().expect("PNG end");
    out
}

/// One seed: YAML, NUL, image.
fn seed(yaml: &str, image: &[u8]) -> Vec<u8> {
    let mut v = yaml.as_bytes().to_vec();
    v.push(0);
    v.extend_from_slice(image);
    v
}

/// Seed inputs: small fixtures covering trinary, scale and raw modes,
/// negate, thresholds, unknown space, P2/P5 and 16-bit PGM, grey, grey +
/// alpha, RGB and RGBA PNG, comments, quotes and a `---` header.
pub fn seeds() -> Vec<(String, Vec<u8>)> {
    use png::{BitDepth as D, ColorType as C};
    let (w, h) = (12usize, 9usize);
    let grey: Vec<u8> = (0..w * h).map(|k| room(k % w, k / w, w, h)).collect();
    let p5 = pgm(w, h, |i, j| room(i, j, w, h));
    let mut p2 = format!("P2\n{w} {h}\n255\n").into_bytes();
    for v in &grey {
        p2.extend(format!("{v} ").bytes());
    }
    let mut p5_16 = format!("P5\n{w} {h}\n65535\n").into_bytes();
    for v in &grey {
        p5_16.extend((*v as u16 * 257).to_be_bytes());
    }
    let ga: Vec<u8> = grey
        .iter()
        .flat_map(|&v| [v, if v == 205 { 0 } else { 255 }])
        .collect();
    let rgb: Vec<u8> = grey.iter().flat_map(|&v| [v, v, v]).collect();
    let rgba: Vec<u8> = ga
        .chunks(2)
        .flat_map(|p| [p[0], p[0], p[0], p[1]])
        .collect();
    let raw: Vec<u8> = grey
        .iter()
        .map(|&v| match v {
            0 => 100,
            205 => 255,
            _ => 0,
        })
        .collect();
    let png_seed = |name: &str, yaml: &str, color: C, px: &[u8]| {
        (
            name.to_string(),
            seed(yaml, &png(w as u32, h as u32, color, D::Eight, px)),
        )
    };
    let base = "image: map.pgm\nresolution: 0.1\norigin: [-1.0, -2.5, 0.0]\n";
    vec![
        ("trinary-p5".into(), seed(&format!("{base}negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"), &p5)),
        ("p2-comments".into(), seed(&format!("---\n# a map\n{base}mode: trinary  # default\n"), &p2)),
        ("p5-16bit".into(), seed(&format!("{base}negate: 1\n"), &p5_16)),
        png_seed(
            "png-grey-quoted",
            "image: \"map.png\"\nresolution: 0.05\norigin: [0, 0, 0]\nmode: 'trinary'\n",
            C::Grayscale,
            &grey,
        ),
        png_seed(
            "png-grey-alpha-scale",
            "image: map.png\nresolution: 0.3\norigin: [1.5, 0.0, 0.0]\nmode: scale\n",
            C::GrayscaleAlpha,
            &ga,
        ),
        png_seed(
            "png-rgb-thresholds",
            "image: map.png\nresolution: 0.6\norigin: [0.0, 0.0, 1.57]\noccupied_thresh: 0.9\nfree_thresh: 0.1\n",
            C::Rgb,
            &rgb,
        ),
        png_seed(
            "png-rgba-scale",
            "image: map.png\nresolution: 0.15\norigin: [0.0, 0.0, 0.0]\nmode: scale\nnegate: 0\n",
            C::Rgba,
            &rgba,
        ),
        (
            "raw-p5".into(),
            seed(&format!("{base}mode: raw\n"), &pgm(w, h, |i, j| raw[j * w + i])),
        ),
        ("yaml-only".into(), seed(base, b"")),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_seed_yields_a_grid() {
        for (name, s) in seeds() {
            let (text, image) = split(&s);
            let meta = parse_yaml(Path::new(YAML), &text).expect(&name);
            if image.is_empty() {
                continue;
            }
            let img = if image.starts_with(b"\x89PNG") {
                decode_png(&meta.image, image)
            } else {
                decode_pgm(&meta.image, image)
            };
            let img = img.unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!((img.width, img.height), (12, 9), "{name}");
            check(&s);
        }
    }
}
