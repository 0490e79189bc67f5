//! Fuzz target 2: the int8 weights parser and engine.
//!
//! `data[0]` is a control byte: bit 0 set appends the CRC-32 of the rest, so
//! mutations get past the CRC into the postcard structure and the shape and
//! range checks; bits 1 and 2 give the grid width and height (1 or 2: the even
//! canvas is 2 × 2 either way, which keeps an execution short). The
//! rest is the file.
//!
//! Invariants asserted:
//! - no panic, whatever the bytes;
//! - a refused file yields nothing but its typed error (`Int8Net::from_bytes`
//!   returns a network only after `parse` checked everything), so no
//!   half-built network can exist;
//! - an accepted file re-validates to the same variant, its CRC is the
//!   trailer, and re-encoding its record decodes to the same record;
//! - the forward pass on a small grid (through `Int8Q::new` + `q_cells` at
//!   every cell, from input rows) runs and equals the reference pass and the
//!   per-cell pass bit for bit, and `q_cells` is the accumulators times the
//!   Q scale;
//! - too-small buffers and an empty grid are typed errors.

use objsearch_core::nn::format::{encode, validate, WeightsRecord};
use objsearch_core::nn::{
    reference_scratch_len, scratch_len, EngineError, Int8Net, Int8Q, Planes, QNetwork,
};
use objsearch_core::util::crc::crc32;

/// The shipped office weights (seeds).
static OFFICE: &[u8] = include_bytes!("../../weights/office.bin");

/// The file bytes and grid size an input stands for.
pub fn file_and_grid(data: &[u8]) -> Option<(Vec<u8>, usize, usize)> {
    let (&ctl, rest) = data.split_first()?;
    let mut file = rest.to_vec();
    if ctl & 1 == 1 {
        file.extend_from_slice(&crc32(rest).to_le_bytes());
    }
    let w = 1 + ((ctl >> 1) & 1) as usize;
    let h = 1 + ((ctl >> 2) & 1) as usize;
    Some((file, w, h))
}

/// A deterministic input tensor on a `w × h` grid.
fn input(channels: usize, w: usize, h: usize, seed: u32) -> Vec<u8> {
    let mut x = seed | 1;
    (0..channels * w * h)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            (x >> 24) as u8
        })
        .collect()
}

/// Run an accepted network through every entry point and compare them: the
/// dense pass (through `Int8Q`, the engine with caller scratch), the
/// reference pass, and the per-cell pass at one cell (two and a bit passes
/// per input keep the run fast).
fn exercise(net: &Int8Net<'_>, w: usize, h: usize, seed: u32) {
    let ch = net.variant().channels();
    let x = input(ch, w, h, seed);
    let n = w * h;
    let all: Vec<u16> = (0..n as u16).collect();
    let mut scratch = vec![0i8; scratch_len(ch, w, h, n)];
    let mut acc = vec![0i32; n];
    let mut qf = vec![0f32; n];
    let planes = Planes::new(&x, w, h, ch).expect("sized input");
    let mut wrapped = Int8Q::new(*net, &mut scratch, &mut acc);
    wrapped
        .q_cells(&planes, w as u16, h as u16, &all, &mut qf)
        .expect("q_cells with sized buffers");
    let q = wrapped.accumulators().to_vec();
    for (f, a) in qf.iter().zip(&q) {
        assert_eq!(*f, *a as f32 * net.q_scale(), "q_cells is not acc x scale");
    }
    let mut r = vec![0i32; n];
    let mut ref_scratch = vec![0i8; reference_scratch_len(w, h)];
    net.forward_reference(&x, w, h, &mut ref_scratch, &mut r)
        .expect("reference forward with sized buffers");
    assert_eq!(r, q, "forward differs from the reference pass");
    let cell = (seed as usize % (w * h)) as u16;
    let mut qc = [0i32; 1];
    net.forward_cells(&x, w, h, &mut scratch, &[cell], &mut qc)
        .expect("per-cell forward with sized buffers");
    assert_eq!(
        qc[0], q[cell as usize],
        "per-cell pass differs at cell {cell}"
    );
    // Buffers that are too small and an empty grid are errors, not panics.
    let mut small = vec![0i8; scratch_len(ch, w, h, n) - 1];
    assert!(net.forward(&x, w, h, &mut small, &mut r).is_err());
    let mut short_q = vec![0i32; w * h - 1];
    let mut ok_scratch = vec![0i8; scratch_len(ch, w, h, n)];
    assert_eq!(
        net.forward(&x, w, h, &mut ok_scratch, &mut short_q),
        Err(EngineError::BadBuffer)
    );
    assert!(net
        .forward(&x[..x.len() - 1], w, h, &mut ok_scratch, &mut r)
        .is_err());
    assert!(net.forward(&x, 0, h, &mut ok_scratch, &mut r).is_err());
}

/// The fuzz target: see the module docs.
pub fn check(data: &[u8]) {
    let Some((file, w, h)) = file_and_grid(data) else {
        return;
    };
    // A refused file yields only its error: there is nothing else to check,
    // and no second parse (each costs a CRC over the whole file).
    let Ok(net) = Int8Net::from_bytes(&file) else {
        return;
    };
    let rec = net.record();
    assert_eq!(validate(rec), Ok(net.variant()), "re-validation differs");
    let trailer = &file[file.len() - 4..];
    assert_eq!(net.crc().to_le_bytes(), trailer, "crc is not the trailer");
    let mut buf = vec![0u8; file.len() + 64];
    let again = encode(rec, &mut buf).expect("re-encoding fits");
    let (body, _) = again.split_at(again.len() - 4);
    let (decoded, rest): (WeightsRecord<'_>, &[u8]) =
        postcard::take_from_bytes(body).expect("re-encoded record decodes");
    assert!(rest.is_empty(), "re-encoded record has trailing bytes");
    assert_eq!(&decoded, rec, "re-encoded record differs");
    exercise(&net, w, h, net.crc());
}

/// Seed inputs: the shipped weights files, whole (control bytes for several
/// grid sizes), with the CRC stripped (mode 1 re-appends it), truncated, and
/// with a flipped byte.
pub fn seeds() -> Vec<(String, Vec<u8>)> {
    let files: [(&str, &[u8]); 2] = [
        ("office", OFFICE),
        (
            "office-geodesic5",
            include_bytes!("../../weights/office-geodesic5.bin"),
        ),
    ];
    let mut out = Vec::new();
    for (name, f) in files {
        for ctl in [0u8, 0b110, 0b010] {
            let mut v = vec![ctl];
            v.extend_from_slice(f);
            out.push((format!("{name}-ctl{ctl}"), v));
        }
        let mut v = vec![1u8 | 0b100];
        v.extend_from_slice(&f[..f.len() - 4]);
        out.push((format!("{name}-nocrc"), v));
        let mut v = vec![1u8];
        v.extend_from_slice(&f[..f.len() / 2]);
        out.push((format!("{name}-half"), v));
        let mut v = vec![1u8];
        v.extend_from_slice(&f[..f.len() - 4]);
        v[1] ^= 0x40;
        out.push((format!("{name}-badmagic"), v));
        let mut v = vec![1u8 | 0b110];
        v.extend_from_slice(&f[..f.len() - 4]);
        let at = v.len() - 40;
        v[at] ^= 0x11;
        out.push((format!("{name}-edited"), v));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_weights_are_accepted_in_both_modes() {
        for (name, s) in seeds() {
            let (file, _, _) = file_and_grid(&s).unwrap();
            let ok = Int8Net::from_bytes(&file).is_ok();
            let refused = name.ends_with("half") || name.ends_with("badmagic");
            if !name.ends_with("edited") {
                assert_eq!(ok, !refused, "{name}");
            }
            check(&s);
        }
    }
}
