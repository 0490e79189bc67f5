//! The replay's encoders as [`FrameSink`]s: each frame is encoded as it
//! arrives, so a replay holds one frame (and the GIF's previous one), never
//! the whole animation.

use crate::viz::animation::{AnimationError, FrameSink};
use crate::viz::render::Canvas;
use std::io::Write;
use std::path::{Path, PathBuf};

/// An animated GIF being written, looping. After the first, a frame stores
/// only the rectangle that changed (kept over the previous one), each with
/// its own 256-colour palette: most of a search's picture is still between
/// steps.
pub struct GifSink<W: Write> {
    enc: gif::Encoder<W>,
    path: PathBuf,
    prev: Option<Canvas>,
    delay_cs: u16,
}

impl<W: Write> GifSink<W> {
    /// A GIF of `w` x `h` frames (at most 65 535 a side), `delay_ms` per
    /// frame, into `out` (named `path` in errors).
    pub fn new(
        out: W,
        path: &Path,
        w: usize,
        h: usize,
        delay_ms: u32,
    ) -> Result<Self, AnimationError> {
        let err = gif_err(path);
        let (w16, h16) = sides(path, w, h)?;
        let mut enc = gif::Encoder::new(out, w16, h16, &[]).map_err(|e| err(e.to_string()))?;
        enc.set_repeat(gif::Repeat::Infinite)
            .map_err(|e| err(e.to_string()))?;
        Ok(Self {
            enc,
            path: path.to_path_buf(),
            prev: None,
            // GIF counts hundredths of a second.
            delay_cs: (delay_ms / 10).clamp(1, u16::MAX as u32) as u16,
        })
    }

    /// Write the trailer; returns the output.
    pub fn finish(self) -> Result<W, AnimationError> {
        let path = self.path;
        self.enc
            .into_inner()
            .map_err(|e| gif_err(&path)(e.to_string()))
    }
}

impl<W: Write> FrameSink for GifSink<W> {
    fn frame(&mut self, cv: &Canvas) -> Result<(), AnimationError> {
        // The changed rectangle (a 1-pixel one if nothing changed).
        let (x0, y0, x1, y1) = match &self.prev {
            None => (0, 0, cv.w, cv.h),
            Some(p) => changed(p, cv).unwrap_or((0, 0, 1, 1)),
        };
        let mut rgb = Vec::with_capacity((x1 - x0) * (y1 - y0) * 3);
        for y in y0..y1 {
            rgb.extend(cv.px[y * cv.w + x0..y * cv.w + x1].iter().flatten());
        }
        // Sides within 65 535: checked by `new` for the first frame's size.
        let mut frame = gif::Frame::from_rgb_speed((x1 - x0) as u16, (y1 - y0) as u16, &rgb, 10);
        frame.left = x0 as u16;
        frame.top = y0 as u16;
        frame.dispose = gif::DisposalMethod::Keep;
        frame.delay = self.delay_cs;
        self.enc
            .write_frame(&frame)
            .map_err(|e| gif_err(&self.path)(e.to_string()))?;
        match &mut self.prev {
            Some(p) if p.w == cv.w && p.h == cv.h => p.px.copy_from_slice(&cv.px),
            p => *p = Some(cv.clone()),
        }
        Ok(())
    }
}

fn gif_err(path: &Path) -> impl Fn(String) -> AnimationError + '_ {
    move |reason| AnimationError::Gif {
        path: path.to_path_buf(),
        reason,
    }
}

/// `w` and `h` as 16-bit sides, or the encoder's refusal.
fn sides(path: &Path, w: usize, h: usize) -> Result<(u16, u16), AnimationError> {
    match (u16::try_from(w), u16::try_from(h)) {
        (Ok(w), Ok(h)) => Ok((w, h)),
        _ => Err(gif_err(path)(format!(
            "{w} x {h} px is over 65535 px a side"
        ))),
    }
}

/// The bounding box `(x0, y0, x1, y1)` (exclusive ends) of the pixels that
/// differ between two pictures of one size, or `None` if none do.
fn changed(a: &Canvas, b: &Canvas) -> Option<(usize, usize, usize, usize)> {
    let (mut x0, mut y0, mut x1, mut y1) = (b.w, b.h, 0, 0);
    for y in 0..b.h {
        let (ra, rb) = (&a.px[y * b.w..][..b.w], &b.px[y * b.w..][..b.w]);
        let Some(first) = ra.iter().zip(rb).position(|(p, q)| p != q) else {
            continue;
        };
        let last = ra
            .iter()
            .zip(rb)
            .rposition(|(p, q)| p != q)
            .unwrap_or(first);
        x0 = x0.min(first);
        x1 = x1.max(last + 1);
        y0 = y0.min(y);
        y1 = y + 1;
    }
    (x1 > x0).then_some((x0, y0, x1, y1))
}

/// A lossless animated PNG (APNG) being written. Its `acTL` chunk declares
/// the frame count before the first frame, so the count is an argument
/// ([`crate::viz::animation::count_shots`] gives it without drawing).
pub struct ApngSink<W: Write> {
    wr: png::Writer<W>,
    path: PathBuf,
    frames: u32,
    written: u32,
    rgb: Vec<u8>,
}

impl<W: Write> ApngSink<W> {
    /// An APNG of `frames` frames of `w` x `h`, `delay_ms` per frame, into
    /// `out` (named `path` in errors).
    pub fn new(
        out: W,
        path: &Path,
        (w, h): (usize, usize),
        frames: u32,
        delay_ms: u32,
    ) -> Result<Self, AnimationError> {
        let err = png_err(path);
        let (w32, h32) = match (u32::try_from(w), u32::try_from(h)) {
            (Ok(w), Ok(h)) => (w, h),
            _ => return Err(err(png::EncodingError::LimitsExceeded)),
        };
        let bytes = w.checked_mul(h).and_then(|n| n.checked_mul(3));
        let bytes = bytes.ok_or_else(|| err(png::EncodingError::LimitsExceeded))?;
        let mut enc = png::Encoder::new(out, w32, h32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_animated(frames, 0).map_err(&err)?;
        enc.set_frame_delay(delay_ms.min(u16::MAX as u32) as u16, 1000)
            .map_err(&err)?;
        let wr = enc.write_header().map_err(&err)?;
        Ok(Self {
            wr,
            path: path.to_path_buf(),
            frames,
            written: 0,
            rgb: Vec::with_capacity(bytes),
        })
    }

    /// Close the file; refused unless exactly the declared frames came.
    pub fn finish(self) -> Result<(), AnimationError> {
        if self.written != self.frames {
            return Err(AnimationError::FrameCount {
                expected: self.frames as usize,
                got: self.written as usize,
            });
        }
        self.wr.finish().map_err(png_err(&self.path))
    }
}

impl<W: Write> FrameSink for ApngSink<W> {
    fn frame(&mut self, cv: &Canvas) -> Result<(), AnimationError> {
        if self.written == self.frames {
            return Err(AnimationError::FrameCount {
                expected: self.frames as usize,
                got: self.written as usize + 1,
            });
        }
        self.rgb.clear();
        self.rgb.extend(cv.px.iter().flatten());
        self.wr
            .write_image_data(&self.rgb)
            .map_err(png_err(&self.path))?;
        self.written += 1;
        Ok(())
    }
}

fn png_err(path: &Path) -> impl Fn(png::EncodingError) -> AnimationError + '_ {
    move |e| AnimationError::Png {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn canvas(w: usize, h: usize, dot: Option<(usize, usize)>) -> Canvas {
        let mut cv = Canvas::new(w, h);
        if let Some((x, y)) = dot {
            cv.px[y * w + x] = [0, 0, 0];
        }
        cv
    }

    #[test]
    fn the_changed_box_bounds_every_difference() {
        let a = canvas(10, 8, None);
        assert_eq!(changed(&a, &a), None);
        let mut b = canvas(10, 8, Some((2, 3)));
        b.px[6 * 10 + 7] = [1, 2, 3];
        assert_eq!(changed(&a, &b), Some((2, 3, 8, 7)));
    }

    #[test]
    fn a_gif_stream_decodes_to_its_frames() {
        let path = Path::new("mem.gif");
        let mut out = Vec::new();
        let mut sink = GifSink::new(&mut out, path, 10, 8, 100).unwrap();
        for dot in [None, Some((1, 1)), Some((1, 1)), Some((9, 7))] {
            sink.frame(&canvas(10, 8, dot)).unwrap();
        }
        sink.finish().unwrap();
        let mut opts = gif::DecodeOptions::new();
        opts.set_color_output(gif::ColorOutput::RGBA);
        let mut d = opts.read_info(out.as_slice()).unwrap();
        let mut rects = Vec::new();
        while let Some(f) = d.read_next_frame().unwrap() {
            assert_eq!(f.delay, 10);
            rects.push((f.left, f.top, f.width, f.height));
        }
        // The whole first frame, the dot, nothing (1 px), the two dots' box.
        assert_eq!(
            rects,
            [(0, 0, 10, 8), (1, 1, 1, 1), (0, 0, 1, 1), (1, 1, 9, 7)]
        );
    }

    #[test]
    fn an_apng_refuses_another_frame_count() {
        let path = Path::new("mem.png");
        let mut out = Vec::new();
        let mut sink = ApngSink::new(&mut out, path, (4, 4), 2, 100).unwrap();
        sink.frame(&canvas(4, 4, None)).unwrap();
        let e = sink.finish().err().unwrap().to_string();
        assert!(e.contains("has 1 frames, 2 were counted"), "{e}");
        let mut out = Vec::new();
        let mut sink = ApngSink::new(&mut out, path, (4, 4), 1, 100).unwrap();
        sink.frame(&canvas(4, 4, None)).unwrap();
        assert!(sink.frame(&canvas(4, 4, None)).is_err());
    }
}
