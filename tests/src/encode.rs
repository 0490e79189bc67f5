//! Image writers for the map fixtures: PGM (binary P5 at 8 or 16 bits, ASCII
//! P2) and PNG. Written here rather than with the loader's `png` crate, so the
//! fixtures check the loader against an independent encoder.
//!
//! The PNG writer compresses with deflate's fixed Huffman codes, using only
//! literals and matches at a distance of one byte or one pixel: maps are long
//! runs of a few colours, so this keeps the committed files small.

/// A PGM comment line naming the generator.
const PGM_COMMENT: &str = "# drawn by objsearch-tests (tests/src/fixtures.rs)";

/// Binary PGM (P5) with 8-bit samples, rows from the top.
pub fn pgm_p5(width: usize, height: usize, samples: &[u8]) -> Vec<u8> {
    assert_eq!(samples.len(), width * height);
    let mut out = format!("P5\n{PGM_COMMENT}\n{width} {height}\n255\n").into_bytes();
    out.extend_from_slice(samples);
    out
}

/// Binary PGM (P5) with 16-bit big-endian samples (maxval 65535).
pub fn pgm_p5_16(width: usize, height: usize, samples: &[u16]) -> Vec<u8> {
    assert_eq!(samples.len(), width * height);
    let mut out = format!("P5\n{PGM_COMMENT}\n{width} {height}\n65535\n").into_bytes();
    out.extend(samples.iter().flat_map(|s| s.to_be_bytes()));
    out
}

/// ASCII PGM (P2), 8-bit, lines of at most 70 characters as the format asks.
pub fn pgm_p2(width: usize, height: usize, samples: &[u8]) -> Vec<u8> {
    assert_eq!(samples.len(), width * height);
    let mut out = format!("P2\n{PGM_COMMENT}\n{width} {height}\n255\n");
    for row in samples.chunks(width) {
        let mut line = String::new();
        for s in row {
            let v = s.to_string();
            if !line.is_empty() && line.len() + 1 + v.len() > 70 {
                out.push_str(&line);
                out.push('\n');
                line.clear();
            }
            if !line.is_empty() {
                line.push(' ');
            }
            line.push_str(&v);
        }
        out.push_str(&line);
        out.push('\n');
    }
    out.into_bytes()
}

/// PNG colour types used by the fixtures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PngColour {
    /// One grey sample per pixel.
    Grey,
    /// Red, green, blue, alpha.
    Rgba,
}

impl PngColour {
    fn code(self) -> u8 {
        match self {
            Self::Grey => 0,
            Self::Rgba => 6,
        }
    }

    /// Bytes per pixel at 8 bits a sample.
    pub fn channels(self) -> usize {
        match self {
            Self::Grey => 1,
            Self::Rgba => 4,
        }
    }
}

/// PNG with 8-bit samples, rows from the top, no filtering.
pub fn png(width: usize, height: usize, colour: PngColour, samples: &[u8]) -> Vec<u8> {
    let stride = width * colour.channels();
    assert_eq!(samples.len(), stride * height);
    let mut raw = Vec::with_capacity((stride + 1) * height);
    for row in samples.chunks(stride) {
        raw.push(0); // filter type: none
        raw.extend_from_slice(row);
    }
    let mut ihdr = Vec::new();
    ihdr.extend((width as u32).to_be_bytes());
    ihdr.extend((height as u32).to_be_bytes());
    ihdr.extend([8, colour.code(), 0, 0, 0]); // depth, colour, deflate, filter, no interlace
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    chunk(&mut out, b"IHDR", &ihdr);
    chunk(&mut out, b"IDAT", &zlib(&raw, colour.channels()));
    chunk(&mut out, b"IEND", &[]);
    out
}

fn chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
    out.extend((data.len() as u32).to_be_bytes());
    let start = out.len();
    out.extend_from_slice(kind);
    out.extend_from_slice(data);
    let crc = crc32(&out[start..]);
    out.extend(crc.to_be_bytes());
}

/// CRC-32 (ISO 3309, reflected polynomial 0xEDB88320), as PNG chunks use.
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                (c >> 1) ^ 0xEDB8_8320
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// A zlib stream (RFC 1950) holding one fixed-Huffman deflate block, with
/// matches at distance 1 (runs of a byte) or `pixel` (runs of a pixel of
/// `pixel` bytes, 1-4).
fn zlib(data: &[u8], pixel: usize) -> Vec<u8> {
    assert!((1..=4).contains(&pixel));
    let mut w = BitWriter::default();
    w.bits(1, 1); // final block
    w.bits(1, 2); // fixed Huffman codes
    let run = |i: usize, d: usize| {
        if i < d {
            return 0;
        }
        (i..data.len().min(i + 258))
            .take_while(|&k| data[k] == data[k - d])
            .count()
    };
    let mut i = 0;
    while i < data.len() {
        let (len, dist) = [1, pixel]
            .into_iter()
            .map(|d| (run(i, d), d))
            .max()
            .unwrap();
        if len >= 3 {
            w.length(len);
            w.code(dist as u32 - 1, 5); // distance codes 0-3 are distances 1-4
            i += len;
        } else {
            w.literal(data[i] as u16);
            i += 1;
        }
    }
    w.literal(256); // end of block
    let mut out = vec![0x78, 0x01];
    out.extend(w.finish());
    out.extend(adler32(data).to_be_bytes());
    out
}

/// Adler-32 (RFC 1950).
fn adler32(data: &[u8]) -> u32 {
    let (mut a, mut b) = (1u32, 0u32);
    for &x in data {
        a = (a + x as u32) % 65521;
        b = (b + a) % 65521;
    }
    (b << 16) | a
}

/// Deflate's bit order: values least significant bit first, Huffman codes
/// most significant bit first.
#[derive(Default)]
struct BitWriter {
    out: Vec<u8>,
    acc: u32,
    n: u32,
}

/// Deflate length codes 257..=285: (base length, extra bits).
const LENGTHS: [(usize, u32); 29] = [
    (3, 0),
    (4, 0),
    (5, 0),
    (6, 0),
    (7, 0),
    (8, 0),
    (9, 0),
    (10, 0),
    (11, 1),
    (13, 1),
    (15, 1),
    (17, 1),
    (19, 2),
    (23, 2),
    (27, 2),
    (31, 2),
    (35, 3),
    (43, 3),
    (51, 3),
    (59, 3),
    (67, 4),
    (83, 4),
    (99, 4),
    (115, 4),
    (131, 5),
    (163, 5),
    (195, 5),
    (227, 5),
    (258, 0),
];

impl BitWriter {
    /// `n` bits of `v`, least significant first.
    fn bits(&mut self, v: u32, n: u32) {
        for k in 0..n {
            self.acc |= ((v >> k) & 1) << self.n;
            self.n += 1;
            if self.n == 8 {
                self.out.push(self.acc as u8);
                self.acc = 0;
                self.n = 0;
            }
        }
    }

    /// A Huffman code of `n` bits, most significant first.
    fn code(&mut self, code: u32, n: u32) {
        for k in (0..n).rev() {
            self.bits((code >> k) & 1, 1);
        }
    }

    /// A literal/length symbol in the fixed code (RFC 1951, 3.2.6).
    fn literal(&mut self, sym: u16) {
        let s = sym as u32;
        match sym {
            0..=143 => self.code(0x30 + s, 8),
            144..=255 => self.code(0x190 + s - 144, 9),
            256..=279 => self.code(s - 256, 7),
            _ => self.code(0xC0 + s - 280, 8),
        }
    }

    /// A match length (3..=258) as its length symbol and extra bits.
    fn length(&mut self, len: usize) {
        let k = LENGTHS.iter().rposition(|&(base, _)| base <= len).unwrap();
        let (base, extra) = LENGTHS[k];
        self.literal(257 + k as u16);
        self.bits((len - base) as u32, extra);
    }

    fn finish(mut self) -> Vec<u8> {
        if self.n > 0 {
            self.out.push(self.acc as u8);
        }
        self.out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc_and_adler_match_known_values() {
        // Check values from the CRC catalogue and RFC 1950's example.
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(adler32(b"Wikipedia"), 0x11E6_0398);
    }

    #[test]
    fn p2_lines_stay_short() {
        let p = pgm_p2(40, 1, &[255; 40]);
        let text = String::from_utf8(p).unwrap();
        assert!(text.lines().all(|l| l.len() <= 70), "{text}");
        let count: usize = text.lines().skip(4).map(|l| l.split(' ').count()).sum();
        assert_eq!(count, 40);
    }
}
