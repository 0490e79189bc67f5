//! Maps as input (convention 5): map YAML faults, PGM faults, objects-file
//! faults, `--world` values. Many are the loader's existing regression cases
//! (`sim-host/tests/cli.rs`, `tests/tests/fixture_maps.rs`) run through the
//! probe's checks; the rest are new.

use crate::fixtures::{fifo, hall, hall_pgm, junk, link, put, HALL_YAML};
use crate::harness::{argv, Case};
use std::path::Path;

const MAP: &[&str] = &["episode", "--world", "map.yaml"];

/// The YAML with line `line` (1-based) replaced by `text`.
fn yaml_line(line: usize, text: &str) -> String {
    let mut lines: Vec<String> = HALL_YAML.lines().map(String::from).collect();
    lines[line - 1] = text.to_string();
    lines.join("\n") + "\n"
}

/// A case on `map.yaml` = `yaml` (the hall's image beside it).
fn yaml_case(name: &str, yaml: String, needles: &[&str]) -> Case {
    Case::refused(format!("map/yaml/{name}"), argv(MAP), needles).setup(move |d| hall(d, &yaml))
}

/// YAML structure faults: missing keys, empty, lists, duplicates.
fn yaml_shape_cases() -> Vec<Case> {
    let y = yaml_line;
    vec![
        yaml_case(
            "image-without-space",
            y(1, "image:hall.pgm"),
            &["map.yaml", "map.yaml:1"],
        ),
        yaml_case(
            "no-image",
            "resolution: 0.1\norigin: [0, 0, 0]\n".into(),
            &["map.yaml", "image"],
        ),
        yaml_case(
            "no-resolution",
            "image: hall.pgm\norigin: [0, 0, 0]\n".into(),
            &["map.yaml", "resolution"],
        ),
        yaml_case(
            "no-origin",
            "image: hall.pgm\nresolution: 0.1\n".into(),
            &["map.yaml", "origin"],
        ),
        yaml_case("empty", String::new(), &["map.yaml"]),
        yaml_case("only-comments", "# nothing\n# here\n".into(), &["map.yaml"]),
        yaml_case(
            "list-style",
            "- image: hall.pgm\n- resolution: 0.1\n".into(),
            &["map.yaml"],
        ),
        yaml_case(
            "duplicate-key",
            format!("{HALL_YAML}origin: [1, 1, 0]\n"),
            &["map.yaml", "map.yaml:4"],
        ),
        yaml_case(
            "empty-image",
            y(1, "image: \"\""),
            &["map.yaml", "map.yaml:1"],
        ),
    ]
}

/// YAML field faults: the image, negate, mode, thresholds, origin.
fn yaml_field_cases() -> Vec<Case> {
    let y = yaml_line;
    vec![
        yaml_case(
            "missing-image-file",
            y(1, "image: nothere.pgm"),
            &["nothere.pgm"],
        ),
        yaml_case(
            "image-is-folder",
            y(1, "image: ."),
            &["map.yaml", "map.yaml:1"],
        ),
        yaml_case(
            "image-dev-zero",
            y(1, "image: /dev/zero"),
            &["/dev/zero", "not a regular file"],
        ),
        yaml_case(
            "negate-2",
            format!("{HALL_YAML}negate: 2\n"),
            &["map.yaml", "map.yaml:4"],
        ),
        yaml_case(
            "negate-text",
            format!("{HALL_YAML}negate: yes\n"),
            &["map.yaml", "map.yaml:4"],
        ),
        yaml_case(
            "mode-bogus",
            format!("{HALL_YAML}mode: bogus\n"),
            &["map.yaml", "map.yaml:4"],
        ),
        yaml_case(
            "free-above-occupied",
            format!("{HALL_YAML}occupied_thresh: 0.3\nfree_thresh: 0.6\n"),
            &["map.yaml", "free_thresh"],
        ),
        yaml_case(
            "junk-line",
            format!("{HALL_YAML}this is not yaml\n"),
            &["map.yaml", "map.yaml:4"],
        ),
        yaml_case(
            "four-origin-numbers",
            y(3, "origin: [0, 0, 0, 0]"),
            &["map.yaml", "map.yaml:3"],
        ),
        yaml_case(
            "two-origin-numbers",
            y(3, "origin: [0, 0]"),
            &["map.yaml", "map.yaml:3"],
        ),
        yaml_case(
            "origin-text",
            y(3, "origin: abc"),
            &["map.yaml", "map.yaml:3"],
        ),
        yaml_case(
            "resolution-with-unit",
            y(2, "resolution: 0.1 m"),
            &["map.yaml", "map.yaml:2"],
        ),
    ]
}

/// YAML values out of range, and 100 KB values that must not be echoed.
fn yaml_value_cases() -> Vec<Case> {
    let y = yaml_line;
    let mut v = Vec::new();
    for x in [
        "-1", "0", "nan", ".nan", "inf", ".inf", "-.inf", "1e300", "1e-300", "abc", "\"\"",
    ] {
        v.push(yaml_case(
            &format!("resolution={x}"),
            y(2, &format!("resolution: {x}")),
            &["map.yaml", "map.yaml:2"],
        ));
    }
    for x in ["1e300", "nan", ".nan", "-inf", ".inf", "1e20"] {
        v.push(yaml_case(
            &format!("origin-x={x}"),
            y(3, &format!("origin: [{x}, 0, 0]")),
            &["map.yaml", "map.yaml:3"],
        ));
    }
    v.push(yaml_case(
        "origin-yaw-nan",
        y(3, "origin: [0, 0, .nan]"),
        &["map.yaml", "map.yaml:3"],
    ));
    for (k, x) in [
        ("occupied_thresh", "2"),
        ("occupied_thresh", "-1"),
        ("occupied_thresh", ".nan"),
        ("free_thresh", "-0.5"),
        ("free_thresh", "1e300"),
    ] {
        v.push(yaml_case(
            &format!("{k}={x}"),
            format!("{HALL_YAML}{k}: {x}\n"),
            &["map.yaml", k],
        ));
    }
    // A 100 KB line, and a 100 KB image path, must not be echoed whole.
    let long = "x".repeat(100_000);
    v.push(
        yaml_case(
            "100kb-junk-line",
            format!("{HALL_YAML}{long}\n"),
            &["map.yaml"],
        )
        .small_stderr(),
    );
    v.push(
        yaml_case(
            "100kb-image-path",
            y(1, &format!("image: {long}.pgm")),
            &["map.yaml"],
        )
        .small_stderr(),
    );
    v.push(
        yaml_case(
            "100kb-resolution",
            y(2, &format!("resolution: {}", "9".repeat(100_000))),
            &["map.yaml"],
        )
        .small_stderr(),
    );
    v
}

/// Special files and links as the YAML or its image.
fn special_cases() -> Vec<Case> {
    let img = |name: &str, needles: &'static [&'static str], f: fn(&Path)| {
        Case::refused(format!("map/image/{name}"), argv(MAP), needles).setup(move |d| {
            put(d, "map.yaml", yaml_line(1, "image: pic.pgm"));
            f(d);
        })
    };
    let world = |name: &str, w: &str, needles: &'static [&'static str], f: fn(&Path)| {
        Case::refused(
            format!("map/world/{name}"),
            argv(&["episode", "--world", w]),
            needles,
        )
        .setup(f)
    };
    vec![
        img("fifo", &["pic.pgm", "not a regular file"], |d| {
            fifo(d, "pic.pgm")
        }),
        img("dangling-link", &["pic.pgm"], |d| {
            link(d, "gone.pgm", "pic.pgm")
        }),
        img("looping-link", &["pic.pgm"], |d| {
            link(d, "pic.pgm", "pic.pgm")
        }),
        img(
            "link-to-dev-zero",
            &["pic.pgm", "not a regular file"],
            |d| link(d, "/dev/zero", "pic.pgm"),
        ),
        img("junk", &["pic.pgm"], |d| put(d, "pic.pgm", junk(4096))),
        world("yaml-is-folder", "adir.yaml", &["adir.yaml"], |d| {
            std::fs::create_dir(d.join("adir.yaml")).unwrap()
        }),
        world("yaml-missing", "nothere.yaml", &["nothere.yaml"], |_| {}),
        world("yaml-dangling-link", "dl.yaml", &["dl.yaml"], |d| {
            link(d, "gone.yaml", "dl.yaml")
        }),
        world("yaml-looping-link", "loop.yaml", &["loop.yaml"], |d| {
            link(d, "loop.yaml", "loop.yaml")
        }),
        world(
            "yaml-fifo",
            "f.yaml",
            &["f.yaml", "not a regular file"],
            |d| fifo(d, "f.yaml"),
        ),
        world("yaml-junk", "j.yaml", &["j.yaml"], |d| {
            put(d, "j.yaml", junk(3000))
        }),
        world("yaml-2mb", "big.yaml", &["big.yaml", "limit"], |d| {
            put(d, "big.yaml", "#".repeat(2 << 20))
        }),
        world("yaml-under-file", "plain/map.yaml", &["plain"], |d| {
            put(d, "plain", "x")
        }),
    ]
}

/// A case on `map.yaml` whose image `hall.pgm` is `pgm`.
fn pgm_case(name: &str, pgm: Vec<u8>) -> Case {
    pgm_case_naming(name, pgm, "hall.pgm")
}

/// A PGM case whose refusal names `key` (the YAML's `image` field for an
/// image that decodes but holds no usable map).
fn pgm_case_naming(name: &str, pgm: Vec<u8>, key: &'static str) -> Case {
    Case::refused(format!("map/pgm/{name}"), argv(MAP), &[key]).setup(move |d| {
        put(d, "map.yaml", HALL_YAML);
        put(d, "hall.pgm", &pgm);
    })
}

/// The hall as a P2 (text) PGM with header maxval `max` (free pixels are
/// 254, above a `max` below 254).
fn p2_hall(max: u32) -> Vec<u8> {
    let hall = hall_pgm();
    let body = &hall[hall.len() - 72 * 56..];
    let mut t = format!("P2\n72 56\n{max}\n");
    for row in body.chunks(72) {
        let px: Vec<String> = row.iter().map(|p| p.to_string()).collect();
        t.push_str(&px.join(" "));
        t.push('\n');
    }
    t.into_bytes()
}

/// A P5 of `w` x `h` with header maxval `max` and every pixel `px`.
fn p5(w: &str, h: &str, max: &str, px: u8, n: usize) -> Vec<u8> {
    let mut b = format!("P5\n{w} {h}\n{max}\n").into_bytes();
    b.extend(std::iter::repeat_n(px, n));
    b
}

fn pgm_cases() -> Vec<Case> {
    let hall = hall_pgm();
    let body = hall[hall.len() - 72 * 56..].to_vec();
    let with_header = |h: &str| {
        let mut b = h.as_bytes().to_vec();
        b.extend(&body);
        b
    };
    let full = 72 * 56;
    vec![
        pgm_case("samples-above-maxval", with_header("P5\n72 56\n100\n")),
        pgm_case("maxval-0", with_header("P5\n72 56\n0\n")),
        pgm_case("maxval-70000", with_header("P5\n72 56\n70000\n")),
        pgm_case(
            "maxval-huge",
            with_header("P5\n72 56\n18446744073709551616\n"),
        ),
        pgm_case("truncated", hall[..hall.len() / 2].to_vec()),
        pgm_case("zero-width", with_header("P5\n0 56\n255\n")),
        pgm_case(
            "declares-100000-square",
            with_header("P5\n100000 100000\n255\n"),
        ),
        pgm_case(
            "width-overflows",
            with_header("P5\n18446744073709551615 2\n255\n"),
        ),
        pgm_case("negative-width", with_header("P5\n-72 56\n255\n")),
        pgm_case("magic-p7", with_header("P7\n72 56\n255\n")),
        pgm_case(
            "magic-p6-colour",
            p5("72", "56", "255", 254, 3 * full)
                .into_iter()
                .enumerate()
                .map(|(i, b)| if i == 1 { b'6' } else { b })
                .collect(),
        ),
        pgm_case("p2-words", b"P2\n3 3\n255\n1 2 x\n4 5 6\n7 8 9\n".to_vec()),
        pgm_case("p2-above-maxval", p2_hall(200)),
        pgm_case("empty", Vec::new()),
        pgm_case("header-only", b"P5\n".to_vec()),
        pgm_case_naming("one-pixel", p5("1", "1", "255", 254, 1), "map.yaml"),
        pgm_case_naming("all-walls", p5("72", "56", "255", 0, full), "map.yaml"),
        pgm_case_naming("all-unknown", p5("72", "56", "255", 205, full), "map.yaml"),
        pgm_case(
            "16-bit-odd-length",
            p5("72", "56", "65535", 200, full * 2 - 1),
        ),
        pgm_case("junk", junk(5000)),
        pgm_case("png-named-pgm", b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR".to_vec()),
    ]
}

/// Loads that must work: the loader's accepted forms.
fn good_cases() -> Vec<Case> {
    let ok = |name: &str, yaml: String| {
        Case::ok(format!("map/ok/{name}"), argv(MAP)).setup(move |d| hall(d, &yaml))
    };
    let y = yaml_line;
    vec![
        ok("plain", HALL_YAML.into()),
        ok("bom", format!("\u{feff}{HALL_YAML}")),
        ok("crlf", HALL_YAML.replace('\n', "\r\n")),
        ok(
            "flow",
            "{image: hall.pgm, resolution: 0.1, origin: [0, 0, 0]}\n".into(),
        ),
        ok("comments", format!("# a map\n{HALL_YAML}# end\n")),
        ok("mode-scale", format!("{HALL_YAML}mode: scale\n")),
        ok("far-origin", y(3, "origin: [500000, 5000000, 0]")),
        ok("quoted-image", y(1, "image: \"hall.pgm\" # the hall")),
        ok(
            "full-ros-keys",
            format!("{HALL_YAML}negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"),
        ),
        Case::ok("map/ok/p2-text", argv(MAP)).setup(|d| {
            put(d, "map.yaml", HALL_YAML);
            put(d, "hall.pgm", p2_hall(255));
        }),
        Case::ok("map/ok/header-comment-mid", argv(MAP)).setup(|d| {
            put(d, "map.yaml", HALL_YAML);
            let hall = hall_pgm();
            let mut b = b"P5\n72 # width\n56\n255\n".to_vec();
            b.extend(&hall[hall.len() - 72 * 56..]);
            put(d, "hall.pgm", b);
        }),
    ]
}

/// The `--world` value itself.
fn world_value_cases() -> Vec<Case> {
    let w = |name: &str, value: &str, key: &str| {
        Case::refused(
            format!("map/world-value/{name}"),
            argv(&["episode", "--world", value]),
            &[key],
        )
    };
    let long = "w".repeat(100_000);
    vec![
        w("empty", "", "--world"),
        w("unknown-name", "officee", "officee"),
        w("generated-abc", "generated:abc", "generated:abc"),
        w("generated-negative", "generated:-1", "generated:-1"),
        w("generated-empty", "generated:", "--world"),
        w(
            "generated-overflow",
            "generated:18446744073709551616",
            "generated:18446744073709551616",
        ),
        w("generated-float", "generated:1.5", "generated:1.5"),
        Case::refused(
            "map/world-value/100kb",
            argv(&["episode", "--world", &long]),
            &["--world"],
        )
        .small_stderr(),
        Case::refused(
            "map/world-value/eval-100kb",
            argv(&["eval", "--world", &long, "--episodes", "1", "--out", "ev"]),
            &["--world"],
        )
        .small_stderr(),
        Case::refused(
            "map/world-value/target-100kb",
            argv(&["episode", "--target", &long]),
            &["--target"],
        )
        .small_stderr(),
    ]
}

/// The objects file of a generated map (`g/gen-3.yaml`, written by the
/// binary itself in the set-up), replaced or mutated.
fn objects_cases() -> Vec<Case> {
    let gen = |d: &Path| {
        let st = std::process::Command::new(env!("CARGO_BIN_EXE_objsearch"))
            .args([
                "generate",
                "--seed",
                "3",
                "--count",
                "1",
                "--max-side",
                "30",
                "--out",
                "g",
            ])
            .current_dir(d)
            .output()
            .unwrap();
        assert!(
            st.status.success(),
            "generate: {}",
            String::from_utf8_lossy(&st.stderr)
        );
        let _ = std::fs::remove_file(d.join("g/gen-3.png"));
    };
    let path = "g/gen-3.objects.json";
    let args = argv(&["episode", "--world", "g/gen-3.yaml"]);
    let edit = move |name: &str, f: fn(serde_json::Value) -> serde_json::Value| {
        Case::refused(
            format!("map/objects/{name}"),
            args.clone(),
            &["gen-3.objects.json"],
        )
        .setup(move |d| {
            gen(d);
            let v: serde_json::Value =
                serde_json::from_slice(&std::fs::read(d.join(path)).unwrap()).unwrap();
            std::fs::write(d.join(path), f(v).to_string()).unwrap();
        })
    };
    let file = move |name: &str, f: fn(&Path)| {
        Case::refused(
            format!("map/objects/{name}"),
            argv(&["episode", "--world", "g/gen-3.yaml"]),
            &["gen-3.objects.json"],
        )
        .setup(move |d| {
            gen(d);
            std::fs::remove_file(d.join(path)).unwrap();
            f(d);
        })
        .forbid("absent")
    };
    use serde_json::json;
    vec![
        Case::ok(
            "map/objects/as-generated",
            argv(&["episode", "--world", "g/gen-3.yaml"]),
        )
        .setup(gen),
        edit("unknown-class", |mut v| {
            v["objects"][0]["class"] = json!("unicorn");
            v
        }),
        edit("x-1e300", |mut v| {
            v["objects"][0]["x"] = json!(1e300);
            v
        }),
        edit("x-outside", |mut v| {
            v["objects"][0]["x"] = json!(-50.0);
            v
        }),
        edit("z-negative", |mut v| {
            v["objects"][0]["z"] = json!(-1.0);
            v
        }),
        edit("z-100", |mut v| {
            v["objects"][0]["z"] = json!(100.0);
            v
        }),
        edit("x-text", |mut v| {
            v["objects"][0]["x"] = json!("abc");
            v
        }),
        edit("eval-target-unknown", |mut v| {
            v["eval_target"] = json!("unicorn");
            v
        }),
        edit("eval-target-empty", |mut v| {
            v["eval_target"] = json!("");
            v
        }),
        edit("no-objects", |mut v| {
            v["objects"] = json!([]);
            v
        }),
        edit("unknown-field", |mut v| {
            v["colour"] = json!("red");
            v
        }),
        edit("missing-field", |mut v| {
            v.as_object_mut().unwrap().remove("eval_target");
            v
        }),
        edit("target-twice", |mut v| {
            let first = v["objects"][0].clone();
            v["objects"].as_array_mut().unwrap().push(first);
            v
        }),
        file("junk", |d| put(d, "g/gen-3.objects.json", junk(2000))),
        file("empty", |d| put(d, "g/gen-3.objects.json", "")),
        file("truncated", |d| {
            put(
                d,
                "g/gen-3.objects.json",
                "{\"eval_target\": \"tv\", \"objects\": [",
            )
        }),
        file("dangling-link", |d| {
            link(d, "gone.json", "g/gen-3.objects.json")
        }),
        file("looping-link", |d| {
            link(d, "gen-3.objects.json", "g/gen-3.objects.json")
        }),
        file("folder", |d| {
            std::fs::create_dir(d.join("g/gen-3.objects.json")).unwrap()
        }),
        file("link-to-dev-zero", |d| {
            link(d, "/dev/zero", "g/gen-3.objects.json")
        }),
        file("fifo", |d| fifo(d, "g/gen-3.objects.json")),
    ]
}

/// Every case of this family.
pub fn cases() -> Vec<Case> {
    let mut v = yaml_shape_cases();
    v.extend(yaml_field_cases());
    v.extend(yaml_value_cases());
    v.extend(special_cases());
    v.extend(pgm_cases());
    v.extend(good_cases());
    v.extend(world_value_cases());
    v.extend(objects_cases());
    v
}
