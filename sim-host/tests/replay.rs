//! `objsearch replay` (issue 15): the GIF / APNG has one frame per kept step
//! of the protocol episode, exactly that episode's steps, at the size the
//! layout gives.

mod common;
use common::{fails, root, scratch, succeeds};
use objsearch_sim::episode::setup::SetupOptions;
use objsearch_sim::eval::methods::MethodName;
use objsearch_sim::eval::setup::EpisodeSetup;
use objsearch_sim::viz::animation::{stream, AnimationError, Column, FrameSink};
use objsearch_sim::viz::render::Canvas;

/// Heap bytes live and their peak, per thread (a test's own allocations,
/// whatever the other tests running beside it do).
mod heap {
    use std::alloc::{GlobalAlloc, Layout, System};
    use std::cell::Cell;

    thread_local! {
        static LIVE: Cell<isize> = const { Cell::new(0) };
        static PEAK: Cell<isize> = const { Cell::new(0) };
    }

    pub struct Counting;

    fn add(n: isize) {
        // `try_with`: no counting while a thread's locals are torn down.
        let _ = LIVE.try_with(|l| {
            l.set(l.get() + n);
            let _ = PEAK.try_with(|p| p.set(p.get().max(l.get())));
        });
    }

    unsafe impl GlobalAlloc for Counting {
        unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
            add(layout.size() as isize);
            unsafe { System.alloc(layout) }
        }
        unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
            add(-(layout.size() as isize));
            unsafe { System.dealloc(ptr, layout) }
        }
        unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new: usize) -> *mut u8 {
            add(new as isize - layout.size() as isize);
            unsafe { System.realloc(ptr, layout, new) }
        }
    }

    /// Start measuring: the peak from here on is relative to the bytes live now.
    pub fn reset() -> isize {
        let live = LIVE.with(Cell::get);
        PEAK.with(|p| p.set(live));
        live
    }

    /// The most bytes live on this thread since [`reset`].
    pub fn peak() -> isize {
        PEAK.with(Cell::get)
    }
}

#[global_allocator]
static HEAP: heap::Counting = heap::Counting;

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
    // Too large a frame: the size, the limit and the largest that fits the
    // 33 x 20 office (67 x 108 by 20 x 108 + 51 px is 15.9 Mpx).
    fails(
        &["replay", "--cell-px", "1000"],
        &["--cell-px 1000: a frame of 67000 x 20051 px is over the 16 Mpx limit; at most 108 for this map"],
    );
    fails(
        &["replay", "--cell-px", "109"],
        &["--cell-px 109: a frame of 7303 x 2231 px", "at most 108"],
    );
    // Two methods share the width.
    fails(
        &[
            "replay",
            "--method",
            "pcss",
            "--method",
            "bbums",
            "--cell-px",
            "100",
        ],
        &["at most 75 for this map with 2 methods"],
    );
    // No overflow, no hang: refused at once.
    fails(
        &["replay", "--cell-px", "18446744073709551615"],
        &["--cell-px 18446744073709551615: a frame of", "at most 108"],
    );
    // Negative numbers are values of the option, refused naming it.
    for (opt, v) in [
        ("--cell-px", "-1"),
        ("--every", "-1"),
        ("--delay-ms", "-5"),
        ("--index", "-1"),
        ("--seed", "-1"),
        ("--record-every", "-1"),
    ] {
        fails(
            &["replay", opt, v],
            &[&format!("invalid value '{v}' for '{opt}")],
        );
    }
    fails(
        &["replay", "--delay-ms", "0"],
        &["'--delay-ms", "10..=60000"],
    );
    fails(
        &["replay", "--delay-ms", "60001"],
        &["'--delay-ms", "10..=60000"],
    );
    fails(
        &["replay", "--every", "100001"],
        &["'--every", "1..=100000"],
    );
    fails(
        &["replay", "--record-every", "0"],
        &["'--record-every", "1..=100000"],
    );
    fails(&["episode", "--record-every", "0"], &["'--record-every"]);
    fails(
        &["render", "--step", "-1"],
        &["invalid value '-1' for '--step"],
    );
}

/// Run `objsearch args` with `OBJSEARCH_FONT` set to `font`; stderr.
fn with_font(font: &std::path::Path, args: &[&str]) -> (Option<i32>, String) {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_objsearch"))
        .args(args)
        .env("OBJSEARCH_FONT", font)
        .current_dir(root())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // A FIFO read would block forever: give up after a minute.
    let t0 = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > std::time::Duration::from_secs(60) {
            child.kill().unwrap();
            panic!("{args:?} with {} hangs", font.display());
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let o = child.wait_with_output().unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn the_font_is_a_regular_file_of_bounded_size() {
    let dir = scratch("font");
    let gif = dir.join("r.gif");
    let args = ["replay", "--out", gif.to_str().unwrap()];
    let fifo = dir.join("fifo");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    let mut specials = vec![std::path::PathBuf::from("/dev/zero")];
    if made.is_ok_and(|s| s.success()) {
        specials.push(fifo);
    }
    for font in &specials {
        let (code, err) = with_font(font, &args);
        assert_eq!(code, Some(1), "{err}");
        assert!(err.contains("not a regular file"), "{err}");
        assert!(err.contains(&font.display().to_string()), "{err}");
    }
    // A (sparse) file over the cap is refused without being read.
    let big = dir.join("big.ttf");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(objsearch_sim::viz::text::MAX_FONT_BYTES + 1)
        .unwrap();
    let (code, err) = with_font(&big, &args);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains(&format!(
            "more than the {}-byte limit for a font",
            objsearch_sim::viz::text::MAX_FONT_BYTES
        )),
        "{err}"
    );
    assert_eq!(err.matches("big.ttf").count(), 1, "the path once: {err}");
    assert!(!gif.exists());
}

/// The office's protocol episode `index` of `method`.
fn office_setup(method: MethodName, index: usize) -> EpisodeSetup {
    let opts = SetupOptions::default();
    let store = objsearch_sim::net::store::WeightsStore::from_option(None);
    EpisodeSetup::new(&opts, "office", method, index, 2024, &store).unwrap()
}

fn column<'s>(s: &'s EpisodeSetup, name: &str, px: usize) -> Column<'s> {
    let ep =
        objsearch_sim::episode::Episode::new(&s.world, s.method, s.target, s.start, s.seed, &s.cfg);
    Column::new(ep, name, 1, px).unwrap()
}

/// Counts frames and their bytes; keeps none.
struct Counter {
    frames: usize,
    bytes: usize,
}

impl FrameSink for Counter {
    fn frame(&mut self, cv: &Canvas) -> Result<(), AnimationError> {
        self.frames += 1;
        self.bytes = cv.px.len() * 3;
        Ok(())
    }
}

/// Keeps every frame (for short comparisons only).
struct Keep(Vec<Canvas>);

impl FrameSink for Keep {
    fn frame(&mut self, cv: &Canvas) -> Result<(), AnimationError> {
        self.0.push(cv.clone());
        Ok(())
    }
}

#[test]
fn a_streamed_replay_holds_a_few_frames_however_long() {
    let s = office_setup(MethodName::Pcss, 2);
    let mut columns = [column(&s, "pcss", 4)];
    let before = heap::reset();
    let mut sink = Counter {
        frames: 0,
        bytes: 0,
    };
    let n = stream(&mut columns, &mut sink).unwrap();
    let held = heap::peak() - before;
    assert_eq!(n, sink.frames);
    // Holding the frames would be n of them; the stream holds the frame
    // being composed, the shot and its caption strip, and a step's scratch.
    assert!(n > 40, "a long enough episode: {n} frames");
    let frame = sink.bytes as isize;
    assert!(
        held < 6 * frame,
        "{held} bytes held at the peak for {n} frames of {frame} bytes"
    );
}

#[test]
fn the_columns_play_in_lockstep_and_hold_their_last_shot() {
    let (a, b) = (
        office_setup(MethodName::Pcss, 2),
        office_setup(MethodName::Bbums, 2),
    );
    let alone = |s: &EpisodeSetup, name: &str| {
        let mut keep = Keep(Vec::new());
        stream(&mut [column(s, name, 4)], &mut keep).unwrap();
        keep.0
    };
    let (fa, fb) = (alone(&a, "pcss"), alone(&b, "bbums"));
    let mut both = Keep(Vec::new());
    stream(
        &mut [column(&a, "pcss", 4), column(&b, "bbums", 4)],
        &mut both,
    )
    .unwrap();
    assert_eq!(both.0.len(), fa.len().max(fb.len()));
    assert_ne!(fa.len(), fb.len(), "the two episodes differ in length");
    for (f, cv) in both.0.iter().enumerate() {
        let (l, r) = (&fa[f.min(fa.len() - 1)], &fb[f.min(fb.len() - 1)]);
        let gap = objsearch_sim::viz::animation::GAP;
        assert_eq!(cv.w, l.w + gap + r.w);
        for y in 0..cv.h {
            let row = &cv.px[y * cv.w..][..cv.w];
            assert_eq!(&row[..l.w], &l.px[y * l.w..][..l.w], "frame {f} row {y}");
            assert_eq!(
                &row[l.w + gap..],
                &r.px[y * r.w..][..r.w],
                "frame {f} row {y}"
            );
        }
    }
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
            "--force",
        ],
        &["--plots", "is not a folder"],
    );
}

/// Messages per topic, and each topic's schema name, of an MCAP file (read
/// with the crate that wrote it).
fn mcap_topics(path: &std::path::Path) -> std::collections::BTreeMap<String, (String, usize)> {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    // Foxglove seeks by the chunk indexes: compressed chunks, each indexed
    // per channel, and the statistics' count is every message.
    assert!(!summary.chunk_indexes.is_empty());
    for c in &summary.chunk_indexes {
        assert_eq!(c.compression, "zstd");
        assert!(c.compressed_size < c.uncompressed_size, "{c:?}");
        assert!(!c.message_index_offsets.is_empty());
    }
    let stats = summary.stats.expect("statistics");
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
    let total: usize = out.values().map(|v| v.1).sum();
    assert_eq!(stats.message_count as usize, total);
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
        "--record-every",
        "1",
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
    // The default rate: grids at the start, every 10 steps and the last;
    // poses and detections every step.
    let every = objsearch_sim::viz::record::DEFAULT_GRID_EVERY;
    let grids = (steps - 1) / every + 1 + usize::from(!(steps - 1).is_multiple_of(every));
    assert!(grids < steps);
    assert_eq!(topics["/bbums/belief/target"].1, grids);
    assert_eq!(topics["/bbums/belief/entropy"].1, grids);
    assert_eq!(topics["/bbums/detections"].1, steps);
    assert_eq!(topics["/bbums/robot/trajectory"].1, traj);
    // --record-every 7 on the episode: grids every 7 steps, trajectory every 10.
    let seven = dir.join("seven.mcap");
    succeeds(&[
        "episode",
        "--world",
        "office",
        "--method",
        "bbums",
        "--index",
        "1",
        "--record",
        seven.to_str().unwrap(),
        "--record-every",
        "7",
    ]);
    let topics = mcap_topics(&seven);
    let grids = (steps - 1) / 7 + 1 + usize::from(!(steps - 1).is_multiple_of(7));
    assert_eq!(topics["/bbums/belief/target"].1, grids);
    assert_eq!(topics["/bbums/robot/trajectory"].1, traj);
    assert_eq!(topics["/bbums/robot/pose"].1, steps);
}

/// The folder's entries (to see that no temporary file is left behind).
fn entries(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn outputs_are_claimed_first_and_never_half_written() {
    let dir = scratch("outputs");
    let gif = dir.join("r.gif");
    let mcap = dir.join("r.mcap");
    let png = dir.join("r.png");
    let (g, m, p) = (
        gif.to_str().unwrap(),
        mcap.to_str().unwrap(),
        png.to_str().unwrap(),
    );
    // The same file twice in one command.
    fails(
        &["replay", "--out", g, "--record", g],
        &["--record", "the same file as --out"],
    );
    assert!(entries(&dir).is_empty());
    for f in [&gif, &mcap, &png] {
        std::fs::write(f, b"old").unwrap();
    }
    // Existing files are refused without --force, before any work.
    fails(&["replay", "--out", g], &["--out", "exists; pass --force"]);
    fails(
        &["replay", "--out", &format!("{g}.new"), "--record", m],
        &["--record", "exists; pass --force"],
    );
    fails(
        &["episode", "--record", m],
        &["--record", "exists; pass --force"],
    );
    fails(&["render", "--out", p], &["--out", "exists; pass --force"]);
    // A run that fails after its claims leaves the old file and no temporary.
    fails(
        &["replay", "--out", g, "--force", "--cell-px", "1000"],
        &["over the 16 Mpx limit"],
    );
    assert_eq!(std::fs::read(&gif).unwrap(), b"old");
    assert_eq!(entries(&dir), ["r.gif", "r.mcap", "r.png"]);
    // With --force each is replaced by a complete file.
    succeeds(&[
        "replay", "--out", g, "--record", m, "--every", "50", "--force",
    ]);
    assert!(gif_frames(&gif).0 > 1);
    assert!(mcap_topics(&mcap).contains_key("/bbums/robot/pose"));
    succeeds(&["render", "--out", p, "--step", "3", "--force"]);
    let r = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png).unwrap()));
    assert!(r.read_info().is_ok());
    succeeds(&["episode", "--record", m, "--force"]);
    assert!(mcap_topics(&mcap)["/bbums/robot/pose"].1 > 1);
    assert_eq!(entries(&dir), ["r.gif", "r.mcap", "r.png"]);
}
