//! Regression tests of bad input on the built `objsearch` binary (issue 13):
//! each case must exit with code 1 (never a panic's 101, never a hang) and a
//! message naming the file, line or option at fault.

use std::path::Path;
use std::process::Command;

mod common;
use common::{fails, root, run, scratch, succeeds};

/// A 10 x 8 m room at 0.1 m/pixel: walls round the edge and two pillars, as
/// a P5 PGM (254 free, 0 occupied).
fn room_pgm() -> Vec<u8> {
    let (w, h) = (100usize, 80usize);
    let mut px = vec![254u8; w * h];
    for j in 0..h {
        for i in 0..w {
            let edge = i < 3 || j < 3 || i >= w - 3 || j >= h - 3;
            let pillar = (30..36).contains(&i) && (30..50).contains(&j)
                || (65..71).contains(&i) && (20..40).contains(&j);
            if edge || pillar {
                px[j * w + i] = 0;
            }
        }
    }
    let mut out = format!("P5\n{w} {h}\n255\n").into_bytes();
    out.extend(px);
    out
}

/// Write `yaml` and the room image `image` in `dir`; returns the YAML path.
fn map(dir: &Path, image: &str, yaml: &str) -> String {
    std::fs::write(dir.join(image), room_pgm()).unwrap();
    let y = dir.join("map.yaml");
    std::fs::write(&y, yaml).unwrap();
    y.display().to_string()
}

const YAML: &str = "image: room.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n";

#[test]
fn huge_episode_index_is_refused_not_a_panic() {
    let max = u64::MAX.to_string();
    fails(&["episode", "--index", &max], &["--index", "must be below"]);
    fails(&["render", "--index", &max], &["--index", "must be below"]);
}

#[test]
fn render_step_beyond_the_episode_is_refused() {
    let d = scratch("render");
    let out = d.join("r.png").display().to_string();
    let e = fails(
        &["render", "--step", "100000", "--out", &out],
        &["--step 100000", "the episode ends after"],
    );
    assert!(!d.join("r.png").exists(), "{e}");
    succeeds(&["render", "--step", "3", "--out", &out]);
    assert!(d.join("r.png").exists());
}

#[test]
fn special_files_are_refused_without_reading_them() {
    let d = scratch("special");
    // The image is /dev/zero, or a FIFO (which would block a reader).
    let y = map(
        &d,
        "room.pgm",
        "image: /dev/zero\nresolution: 0.1\norigin: [0, 0, 0]\n",
    );
    fails(
        &["episode", "--world", &y],
        &[
            "map.yaml:1: field `image`",
            "/dev/zero",
            "not a regular file",
        ],
    );
    let fifo = d.join("fifo.pgm");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    std::fs::write(&y, "image: fifo.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n").unwrap();
    fails(
        &["episode", "--world", &y],
        &["fifo.pgm", "not a regular file"],
    );
    // The YAML itself, and the calibration file.
    let zy = d.join("zero.yaml");
    std::os::unix::fs::symlink("/dev/zero", &zy).unwrap();
    fails(
        &["episode", "--world", &zy.display().to_string()],
        &["zero.yaml", "not a regular file"],
    );
    fails(
        &["episode", "--calibration", "/dev/zero"],
        &["/dev/zero", "not a regular file"],
    );
    // A YAML over the cap.
    let big = d.join("big.yaml");
    std::fs::write(&big, "#".repeat(2 << 20)).unwrap();
    fails(
        &["episode", "--world", &big.display().to_string()],
        &["big.yaml", "more than the 1048576-byte limit"],
    );
}

#[test]
fn image_size_and_format_are_checked_before_decoding() {
    let d = scratch("image");
    let y = map(
        &d,
        "room.pgm",
        "image: m.png\nresolution: 0.1\norigin: [0, 0, 0]\n",
    );
    // A 1 x 1 PNG whose header is patched to declare 100000 x 100000.
    let mut png = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png, 1, 1);
        enc.set_color(png::ColorType::Grayscale);
        enc.write_header().unwrap().write_image_data(&[0]).unwrap();
    }
    png[16..24].copy_from_slice(&[0, 1, 0x86, 0xa0, 0, 1, 0x86, 0xa0]);
    let crc = objsearch_core::util::crc::crc32(&png[12..29]);
    png[29..33].copy_from_slice(&crc.to_be_bytes());
    assert!(png.len() < 100, "{} bytes", png.len());
    std::fs::write(d.join("m.png"), &png).unwrap();
    fails(
        &["episode", "--world", &y],
        &["m.png", "100000 x 100000 pixels is more than"],
    );
    // A JPEG named .png.
    std::fs::write(d.join("m.png"), b"\xff\xd8\xff\xe0\x00\x10JFIF\x00").unwrap();
    let e = fails(
        &["episode", "--world", &y],
        &["m.png", "JPEG is not supported; use PGM or PNG"],
    );
    assert!(!e.contains("PGM:"), "{e}");
}

#[test]
fn map_yaml_forms_and_faults() {
    let d = scratch("yaml");
    let y = map(&d, "room.pgm", YAML);
    let plain = succeeds(&["episode", "--world", &y]);
    // A byte-order mark, flow style, and `#` inside a quoted path all load
    // the same map.
    std::fs::write(&y, format!("\u{feff}{YAML}")).unwrap();
    assert_eq!(succeeds(&["episode", "--world", &y]), plain);
    std::fs::write(
        &y,
        "{image: room.pgm, resolution: 0.1,\n origin: [0, 0, 0]}\n",
    )
    .unwrap();
    assert_eq!(succeeds(&["episode", "--world", &y]), plain);
    map(
        &d,
        "room #2.pgm",
        "image: \"room #2.pgm\" # the room\nresolution: 0.1\norigin: [0, 0, 0]\n",
    );
    assert_eq!(succeeds(&["episode", "--world", &y]), plain);
    // A duplicated key names both lines.
    std::fs::write(&y, format!("{YAML}resolution: 0.05\n")).unwrap();
    fails(
        &["episode", "--world", &y],
        &[
            "map.yaml:4: field `resolution`",
            "given twice, on lines 2 and 4",
        ],
    );
    // A huge origin is the origin's fault; resolution 1e300 is out of range.
    std::fs::write(
        &y,
        "image: room.pgm\nresolution: 0.1\norigin: [1e300, 0, 0]\n",
    )
    .unwrap();
    fails(
        &["episode", "--world", &y],
        &["map.yaml:3: field `origin`", "within"],
    );
    std::fs::write(
        &y,
        "image: room.pgm\nresolution: 1e300\norigin: [0, 0, 0]\n",
    )
    .unwrap();
    fails(
        &["episode", "--world", &y],
        &[
            "map.yaml:2: field `resolution`",
            "must be in [0.001, 10] m/pixel",
        ],
    );
}

#[test]
fn a_ros_map_in_a_folder_named_office_is_not_the_office() {
    let d = scratch("office").join("office");
    std::fs::create_dir_all(&d).unwrap();
    let y = map(&d, "room.pgm", YAML);
    // Without weights of its own the map gets the general network, never
    // the office's, and says so.
    let o = run(&["episode", "--world", &y, "--method", "bbdps"]);
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{e}");
    assert!(
        e.contains("using the general network <built-in>/weights/general.bin"),
        "{e}"
    );
    assert!(!e.contains("weights/office.bin"), "{e}");
    // With a weights directory that holds neither, it is an error naming
    // the map's file.
    let empty = scratch("office-empty");
    fails(
        &[
            "episode",
            "--world",
            &y,
            "--method",
            "bbdps",
            "--weights",
            &empty.display().to_string(),
        ],
        &["map-office-map.bin", "no bbdps network"],
    );
    // Even the office's network under the map's weights name is refused:
    // it records the world it was trained for.
    let wd = scratch("office-weights");
    std::fs::copy(
        root().join("weights/office.bin"),
        wd.join("map-office-map.bin"),
    )
    .unwrap();
    let e = fails(
        &[
            "episode",
            "--world",
            &y,
            "--method",
            "bbdps",
            "--weights",
            &wd.display().to_string(),
        ],
        &[
            "map-office-map.bin",
            "trained for \"office\", not for \"map-office-map\"",
        ],
    );
    assert!(!e.contains("panicked"), "{e}");
}

#[test]
fn mislabelled_and_corrupt_weights_are_refused() {
    let d = scratch("weights");
    let w = d.display().to_string();
    std::fs::copy(
        root().join("weights/office-geodesic5.bin"),
        d.join("office.bin"),
    )
    .unwrap();
    fails(
        &["episode", "--method", "bbdps", "--weights", &w],
        &["office.bin", "channels"],
    );
    // The apartment's network copied over the office's: the file records
    // the world it was trained for.
    std::fs::copy(root().join("weights/apartment.bin"), d.join("office.bin")).unwrap();
    fails(
        &["episode", "--method", "bbdps", "--weights", &w],
        &["office.bin", "trained_for.world", "\"apartment\""],
    );
    // Float weights scaled by 1e30.
    let text = std::fs::read_to_string(root().join("weights/office.float.json")).unwrap();
    let mut net: serde_json::Value = serde_json::from_str(&text).unwrap();
    for layer in net["w"].as_array_mut().unwrap() {
        for x in layer.as_array_mut().unwrap() {
            *x = serde_json::json!(x.as_f64().unwrap() * 1e30);
        }
    }
    std::fs::write(d.join("office.float.json"), net.to_string()).unwrap();
    fails(
        &["episode", "--method", "bbdps-float", "--weights", &w],
        &["office.float.json", "layer 0 field `w`", "beyond"],
    );
}

#[test]
fn outputs_are_checked_before_the_work() {
    let d = scratch("out");
    let file = d.join("file");
    std::fs::write(&file, "keep").unwrap();
    let t0 = std::time::Instant::now();
    fails(
        &["eval", "--out", &file.display().to_string()],
        &["file", "exists and is not a folder"],
    );
    assert!(t0.elapsed().as_secs() < 20, "failed only after the work");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep");
    // export and train never overwrite the committed weights unless --force.
    fails(
        &["export", "--calibration-episodes", "0"],
        &["--calibration-episodes 0", "at least 1"],
    );
    let before = std::fs::read(root().join("weights/office.bin")).unwrap();
    fails(
        &["export", "--out", "weights"],
        &["weights/office.bin exists; pass --force"],
    );
    fails(
        &["train", "--weights", "weights", "--episodes", "1"],
        &["exists; pass --force"],
    );
    assert_eq!(
        std::fs::read(root().join("weights/office.bin")).unwrap(),
        before
    );
}

#[test]
fn calibration_values_are_bounded_and_only_the_temperature_is_needed() {
    let d = scratch("cal");
    let c = d.join("cal.json");
    let cs = c.display().to_string();
    for t in ["1e6", "1e-40", "1e308"] {
        std::fs::write(&c, format!("{{\"temperature\": {t}}}")).unwrap();
        fails(
            &["episode", "--calibration", &cs],
            &["cal.json", "field `temperature`", "must be in [0.05, 100]"],
        );
    }
    std::fs::write(&c, "{\"temperature\": 1.5}").unwrap();
    succeeds(&["episode", "--calibration", &cs]);
    let out = d.join("c.json").display().to_string();
    fails(
        &[
            "calibrate",
            "--samples",
            &u64::MAX.to_string(),
            "--out",
            &out,
        ],
        &["--samples", "must be in [50, 1000000]"],
    );
}

#[test]
fn quant_check_with_no_episodes_is_refused() {
    let d = scratch("qc");
    let out = d.join("q.json").display().to_string();
    fails(
        &["quant-check", "--episodes", "0", "--out", &out],
        &["--episodes 0", "must be 1 to"],
    );
    fails(
        &["quant-check", "--sample-episodes", "0", "--out", &out],
        &["--sample-episodes 0", "must be 1 to"],
    );
    assert!(!d.join("q.json").exists());
}

#[test]
fn a_far_origin_searches_exactly_like_a_near_one() {
    // UTM-like origins: the search works in map-local metres (issue 11), so
    // the episode is the same step for step, printed in the map's frame.
    let d = scratch("origin");
    let near = map(&d, "room.pgm", YAML);
    let far_yaml = d.join("far.yaml");
    std::fs::write(
        &far_yaml,
        "image: room.pgm\nresolution: 0.1\norigin: [500000, 5000000, 0]\n",
    )
    .unwrap();
    let far = far_yaml.display().to_string();
    let run_ep = |y: &str| succeeds(&["episode", "--world", y, "--method", "pcss", "--index", "1"]);
    let (a, b) = (run_ep(&near), run_ep(&far));
    assert_eq!(
        a.lines().last(),
        b.lines().last(),
        "outcome, primitives, distance"
    );
    assert!(a.lines().last().unwrap().starts_with("Success"), "{a}");
    let x_of = |line: &str| -> f64 {
        line.split("x=")
            .nth(1)
            .unwrap()
            .split_whitespace()
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    let (xa, xb) = (
        x_of(a.lines().next().unwrap()),
        x_of(b.lines().next().unwrap()),
    );
    assert!((xb - xa - 500000.0).abs() < 0.02, "{xa} {xb}");
}

#[test]
fn resolution_option_resamples_ros_maps_only() {
    let d = scratch("resolution");
    let y = map(&d, "room.pgm", YAML);
    // No network was trained for it: `weights` names and lists what is missing.
    let o = run(&["weights", "--world", &y, "--resolution", "0.6"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        out.contains("weights name \"map-objsearch-cli-resolution-"),
        "{out}"
    );
    assert!(out.contains("-map.bin"), "{out}");
    fails(
        &["episode", "--world", &y, "--resolution", "0.01"],
        &["--resolution 0.01", "0.1 to 2 m"],
    );
    fails(
        &["episode", "--world", "office", "--resolution", "0.6"],
        &["--resolution 0.6", "built-in world office"],
    );
    let coarse = succeeds(&[
        "episode",
        "--world",
        &y,
        "--method",
        "pcss",
        "--resolution",
        "0.6",
    ]);
    assert!(
        coarse.lines().last().unwrap().contains("primitives"),
        "{coarse}"
    );
}
