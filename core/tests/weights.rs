//! The weights loader refuses every corrupted input with a typed error:
//! every single-byte flip, truncation at every length, a wrong version, a
//! wrong magic, wrong shapes, and bad requantisation parameters.

use objsearch_core::nn::format::{
    encode, parse, LayerRecord, TrainedFor, WeightsError, WeightsRecord, MAGIC, VERSION,
};
use objsearch_core::nn::{scratch_len, shapes, Int8Net, LAYERS};
use objsearch_core::util::crc::crc32;

struct Bufs {
    w: Vec<Vec<u8>>,
    b: Vec<Vec<u8>>,
    m: Vec<Vec<u8>>,
    s: Vec<Vec<u8>>,
}

fn bufs(channels: usize) -> Bufs {
    let sh = shapes(channels);
    let mut x = Bufs {
        w: vec![],
        b: vec![],
        m: vec![],
        s: vec![],
    };
    for (l, s) in sh.iter().enumerate() {
        x.w.push(
            (0..s.weights())
                .map(|i| ((i * 37 + l * 11) % 255) as u8)
                .collect(),
        );
        x.b.push(
            (0..s.cout)
                .flat_map(|o| (o as i32 * 100 - 300).to_le_bytes())
                .collect(),
        );
        x.m.push(
            (0..s.cout)
                .flat_map(|_| (1i32 << 30).to_le_bytes())
                .collect(),
        );
        x.s.push(vec![12; s.cout]);
    }
    x
}

fn record(b: &Bufs, channels: usize) -> WeightsRecord<'_> {
    let sh = shapes(channels);
    WeightsRecord {
        magic: MAGIC,
        version: VERSION,
        channels: channels as u8,
        trained_for: TrainedFor {
            world: "test",
            map_digest: None,
        },
        input_scale: 1.0 / 127.0,
        scales: [0.05; LAYERS],
        layers: core::array::from_fn(|l| LayerRecord {
            cin: sh[l].cin as u16,
            cout: sh[l].cout as u16,
            k: sh[l].k as u8,
            dilation: sh[l].dilation as u8,
            weights: &b.w[l],
            bias: &b.b[l],
            multiplier: &b.m[l],
            shift: &b.s[l],
        }),
    }
}

fn file(rec: &WeightsRecord<'_>) -> Vec<u8> {
    let mut buf = vec![0u8; 32 * 1024];
    encode(rec, &mut buf).unwrap().to_vec()
}

#[test]
fn a_valid_file_parses_and_runs() {
    for ch in [4, 5] {
        let b = bufs(ch);
        let bytes = file(&record(&b, ch));
        let rec = parse(&bytes).unwrap();
        assert_eq!(rec.channels as usize, ch);
        let net = Int8Net::from_bytes(&bytes).unwrap();
        let (w, h) = (7, 5);
        let input: Vec<u8> = (0..ch * w * h).map(|i| (i * 29 % 256) as u8).collect();
        let mut scratch = vec![0i8; scratch_len(ch, w, h, w * h)];
        let mut q = vec![0i32; w * h];
        net.forward(&input, w, h, &mut scratch, &mut q).unwrap();
        // Deterministic.
        let mut q2 = vec![0i32; w * h];
        net.forward(&input, w, h, &mut scratch, &mut q2).unwrap();
        assert_eq!(q, q2);
        let mut small = vec![0i8; 3];
        assert!(net.forward(&input, w, h, &mut small, &mut q).is_err());
    }
}

#[test]
fn every_single_byte_flip_is_refused() {
    let b = bufs(4);
    let bytes = file(&record(&b, 4));
    for i in 0..bytes.len() {
        for mask in [0x01u8, 0x80, 0xFF] {
            let mut c = bytes.clone();
            c[i] ^= mask;
            assert!(parse(&c).is_err(), "flip {mask:#x} at byte {i} accepted");
            assert!(Int8Net::from_bytes(&c).is_err());
        }
    }
}

#[test]
fn every_truncation_is_refused() {
    let b = bufs(5);
    let bytes = file(&record(&b, 5));
    for n in 0..bytes.len() {
        let e = parse(&bytes[..n]).unwrap_err();
        if n < 4 {
            assert_eq!(e, WeightsError::TooShort);
        }
    }
    // Trailing garbage is refused too.
    let mut longer = bytes.clone();
    longer.push(0);
    assert!(parse(&longer).is_err());
}

#[test]
fn wrong_version_magic_shape_and_requant_are_typed_errors() {
    let b = bufs(4);
    let mut r = record(&b, 4);
    r.version = VERSION + 1;
    assert_eq!(
        parse(&file(&r)).unwrap_err(),
        WeightsError::UnsupportedVersion(VERSION + 1)
    );
    let mut r = record(&b, 4);
    r.magic = *b"NOPE";
    assert_eq!(parse(&file(&r)).unwrap_err(), WeightsError::BadMagic);
    let mut r = record(&b, 4);
    r.channels = 7;
    assert_eq!(parse(&file(&r)).unwrap_err(), WeightsError::BadVariant(7));
    for bad in ["", "../office", "office\n"] {
        let mut r = record(&b, 4);
        r.trained_for.world = bad;
        assert_eq!(parse(&file(&r)).unwrap_err(), WeightsError::BadWorldName);
    }
    let mut r = record(&b, 4);
    r.trained_for = TrainedFor {
        world: "map-lab",
        map_digest: Some(0xdead_beef),
    };
    let bytes = file(&r);
    let net = Int8Net::from_bytes(&bytes).unwrap();
    assert_eq!(net.trained_for(), r.trained_for);
    let mut r = record(&b, 4);
    r.layers[3].dilation = 3;
    assert_eq!(parse(&file(&r)).unwrap_err(), WeightsError::LayerShape(3));
    let mut r = record(&b, 4);
    r.layers[2].weights = &b.w[2][..10];
    assert_eq!(parse(&file(&r)).unwrap_err(), WeightsError::LayerLength(2));
    let bad_m: Vec<u8> = (0..12).flat_map(|_| 5i32.to_le_bytes()).collect();
    let mut r = record(&b, 4);
    r.layers[1].multiplier = &bad_m;
    assert_eq!(parse(&file(&r)).unwrap_err(), WeightsError::BadRequant(1));
    // A bias that could overflow an accumulator (found by the fuzzer).
    let big_b: Vec<u8> = (0..64).flat_map(|_| (i32::MAX - 5).to_le_bytes()).collect();
    let mut r = record(&b, 4);
    r.layers[6].bias = &big_b[..4 * r.layers[6].cout as usize];
    assert_eq!(parse(&file(&r)).unwrap_err(), WeightsError::BadBias(6));
    let mut r = record(&b, 4);
    r.scales[0] = f32::NAN;
    assert_eq!(parse(&file(&r)).unwrap_err(), WeightsError::BadScale);
    // A 4-channel file is not a 5-channel one: shapes are checked per variant.
    let b5 = bufs(5);
    let mut r = record(&b5, 5);
    r.channels = 4;
    assert_eq!(parse(&file(&r)).unwrap_err(), WeightsError::LayerShape(0));
    // A correct CRC over garbage is malformed, not a panic.
    let mut junk = vec![0xAAu8; 100];
    let crc = crc32(&junk);
    junk.extend_from_slice(&crc.to_le_bytes());
    assert_eq!(parse(&junk).unwrap_err(), WeightsError::Malformed);
}
