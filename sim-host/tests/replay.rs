//! `objsearch replay` (issue 15): the GIF / APNG has one frame per kept step
//! of the protocol episode, exactly that episode's steps, at the size the
//! layout gives.

mod common;
use common::{fails, scratch, succeeds};

/// Primitives of each method's protocol episode `index` on the office,
/// from `objsearch eval`'s CSV.
fn primitives(methods: &[&str], index: usize, dir: &std::path::Path) -> Vec<u32> {
    let mut args = vec!["eval", "--world", "office", "--episodes"];
    let n = (index + 1).to_string();
    args.push(&n);
    for m in methods {
        args.extend(["--method", m]);
    }
    let out = dir.join("eval");
    let out_s = out.display().to_string();
    args.extend(["--out", &out_s]);
    succeeds(&args);
    let csv = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    methods
        .iter()
        .map(|m| {
            let row = csv
                .lines()
                .find(|l| l.starts_with(&format!("office,{m},{index},")))
                .expect("the episode's row");
            row.split(',').nth(4).unwrap().parse().unwrap()
        })
        .collect()
}

/// Frames and logical size of a GIF.
fn gif_frames(path: &std::path::Path) -> (usize, u16, u16) {
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::Indexed);
    let mut d = opts
        .read_info(std::fs::File::open(path).unwrap())
        .expect("a GIF");
    let (w, h) = (d.width(), d.height());
    let mut n = 0;
    while let Some(f) = d.read_next_frame().unwrap() {
        assert!(f.left + f.width <= w && f.top + f.height <= h);
        n += 1;
    }
    (n, w, h)
}

/// The picture size: per method two panels of `2 * 33 + 1` cells of the
/// 33 x 20 office, an 8 px gap, and the caption strip under the 20 rows.
fn office_size(methods: usize, px: usize) -> (usize, usize) {
    let strip = objsearch_sim::viz::animation::CAPTION_LINES
        * (objsearch_sim::viz::animation::CAPTION_PX as usize + 2)
        + 6;
    (
        methods * (2 * 33 + 1) * px + 8 * (methods - 1),
        20 * px + strip,
    )
}

#[test]
fn a_replay_has_exactly_the_protocol_episodes_steps() {
    let dir = scratch("replay");
    let prims = primitives(&["pcss", "bbums"], 2, &dir);
    let gif = dir.join("ep.gif");
    let out = succeeds(&[
        "replay",
        "--world",
        "office",
        "--method",
        "pcss",
        "--method",
        "bbums",
        "--index",
        "2",
        "--out",
        gif.to_str().unwrap(),
    ]);
    // Shot k is the state after k frames; an episode of p primitives has
    // p + 1 frames (the last one ends it), so p + 2 shots.
    let longest = *prims.iter().max().unwrap() as usize;
    let (n, w, h) = gif_frames(&gif);
    assert_eq!(n, longest + 2, "{out}");
    assert_eq!((w as usize, h as usize), office_size(2, 6));
    let steps: Vec<String> = prims.iter().map(|p| (p + 1).to_string()).collect();
    assert!(
        out.contains(&format!("steps per method: {}", steps.join(", "))),
        "{out}"
    );

    // --every keeps every N-th step and the last.
    let every = dir.join("every.gif");
    succeeds(&[
        "replay",
        "--world",
        "office",
        "--method",
        "bbums",
        "--index",
        "2",
        "--every",
        "5",
        "--cell-px",
        "4",
        "--out",
        every.to_str().unwrap(),
    ]);
    let frames = prims[1] as usize + 1;
    let kept = 1 + frames / 5 + usize::from(!frames.is_multiple_of(5));
    let (n, w, h) = gif_frames(&every);
    assert_eq!(n, kept);
    assert_eq!((w as usize, h as usize), office_size(1, 4));
}

#[test]
fn the_lossless_replay_is_an_apng_of_the_same_frames() {
    let dir = scratch("replay-apng");
    let prims = primitives(&["pcss"], 0, &dir);
    let png = dir.join("ep.png");
    succeeds(&[
        "replay",
        "--world",
        "office",
        "--method",
        "pcss",
        "--out",
        png.to_str().unwrap(),
    ]);
    let d = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png).unwrap()));
    let r = d.read_info().expect("a PNG");
    let info = r.info();
    let actl = info.animation_control.expect("an animated PNG");
    assert_eq!(actl.num_frames as usize, prims[0] as usize + 2);
    assert_eq!(
        (info.width as usize, info.height as usize),
        office_size(1, 6)
    );
}

#[test]
fn bad_replay_options_are_refused() {
    fails(
        &["replay", "--cell-px", "2"],
        &["--cell-px 2", "at least 4"],
    );
    fails(&["replay", "--every", "0"], &["--every"]);
    fails(&["replay", "--index", "100000"], &["--index"]);
}

#[test]
fn eval_plots_writes_the_three_charts() {
    let dir = scratch("plots");
    let plots = dir.join("plots");
    let out = dir.join("eval");
    succeeds(&[
        "eval",
        "--world",
        "office",
        "--method",
        "pcss",
        "--method",
        "bbums",
        "--episodes",
        "5",
        "--out",
        out.to_str().unwrap(),
        "--plots",
        plots.to_str().unwrap(),
    ]);
    for f in ["sr.png", "actions.png", "spl.png"] {
        let d = png::Decoder::new(std::io::BufReader::new(
            std::fs::File::open(plots.join(f)).unwrap(),
        ));
        let r = d.read_info().expect(f);
        let (w, h) = objsearch_sim::eval::plots::SIZE;
        assert_eq!((r.info().width, r.info().height), (w, h), "{f}");
    }
    // A file where the folder should be is refused before the episodes.
    let file = dir.join("file");
    std::fs::write(&file, b"x").unwrap();
    fails(
        &[
            "eval",
            "--episodes",
            "2",
            "--out",
            out.to_str().unwrap(),
            "--plots",
            file.to_str().unwrap(),
        ],
        &["not a directory"],
    );
}

/// Messages per topic, and each topic's schema name, of an MCAP file (read
/// with the crate that wrote it).
fn mcap_topics(path: &std::path::Path) -> std::collections::BTreeMap<String, (String, usize)> {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    let mut out = std::collections::BTreeMap::new();
    for ch in summary.channels.values() {
        let schema = ch
            .schema
            .as_ref()
            .map(|s| s.name.clone())
            .unwrap_or_default();
        assert_eq!(ch.message_encoding, "json");
        out.insert(ch.topic.clone(), (schema, 0));
    }
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let v: serde_json::Value = serde_json::from_slice(&m.data).expect("JSON messages");
        assert_eq!(v["frame_id"], "map");
        out.get_mut(&m.channel.topic).unwrap().1 += 1;
    }
    out
}

#[test]
fn episode_record_writes_an_mcap_with_foxglove_schemas() {
    let dir = scratch("record");
    let prims = primitives(&["bbums"], 1, &dir)[0] as usize;
    let path = dir.join("ep.mcap");
    succeeds(&[
        "episode",
        "--world",
        "office",
        "--method",
        "bbums",
        "--index",
        "1",
        "--record",
        path.to_str().unwrap(),
    ]);
    let topics = mcap_topics(&path);
    let steps = prims + 2; // the start and one per frame
    let expect = |t: &str, schema: &str, n: usize| {
        assert_eq!(
            topics.get(t),
            Some(&(schema.to_string(), n)),
            "{t}: {topics:?}"
        );
    };
    expect("/map", "foxglove.Grid", 1);
    expect("/bbums/belief/target", "foxglove.Grid", steps);
    expect("/bbums/belief/entropy", "foxglove.Grid", steps);
    expect("/bbums/robot/pose", "foxglove.PoseInFrame", steps);
    expect("/bbums/detections", "foxglove.PosesInFrame", steps);
    let traj = (steps - 1) / objsearch_sim::viz::record::TRAJECTORY_EVERY
        + 1
        + usize::from(!(steps - 1).is_multiple_of(10));
    expect("/bbums/robot/trajectory", "foxglove.PosesInFrame", traj);
    let goals = topics["/bbums/goal"].1;
    assert!(goals > 0 && goals <= steps, "{goals}");
    // The map grid holds every cell: 33 x 20 bytes.
    let bytes = std::fs::read(&path).unwrap();
    let map = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .find(|m| m.channel.topic == "/map")
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&map.data).unwrap();
    assert_eq!(v["column_count"], 33);
    let data = v["data"].as_str().unwrap();
    assert_eq!(
        data.len(),
        (33 * 20usize).div_ceil(3) * 4,
        "base64 of 660 bytes"
    );

    // replay --record: one file, each method under its own topics.
    let gif = dir.join("r.gif");
    let rec = dir.join("r.mcap");
    succeeds(&[
        "replay",
        "--world",
        "office",
        "--method",
        "pcss",
        "--method",
        "bbums",
        "--index",
        "1",
        "--every",
        "50",
        "--out",
        gif.to_str().unwrap(),
        "--record",
        rec.to_str().unwrap(),
    ]);
    let topics = mcap_topics(&rec);
    assert_eq!(topics["/bbums/robot/pose"].1, steps);
    assert!(topics.contains_key("/pcss/robot/pose") && topics["/map"].1 == 1);
}
