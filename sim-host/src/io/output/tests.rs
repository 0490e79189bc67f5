use super::*;

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("objsearch-output-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Names in `dir` (sorted), to see that no temporary is left.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn an_existing_file_is_refused_without_force_and_replaced_with_it() {
    let d = scratch("exists");
    let f = d.join("a.json");
    std::fs::write(&f, "old").unwrap();
    let e = Outputs::new(false).file("--out", &f, 0).unwrap_err();
    assert!(matches!(e, OutputError::Exists { .. }), "{e}");
    let msg = e.to_string();
    assert_eq!(msg.matches(&*f.to_string_lossy()).count(), 1, "{msg}");
    assert!(
        msg.starts_with("--out ") && msg.contains("--force"),
        "{msg}"
    );
    let out = Outputs::new(true).file("--out", &f, 0).unwrap();
    out.write(b"new").unwrap();
    assert_eq!(std::fs::read_to_string(&f).unwrap(), "new");
    assert_eq!(names(&d), ["a.json"]);
}

#[test]
fn the_same_path_twice_is_refused_whatever_its_spelling() {
    let d = scratch("twice");
    let mut o = Outputs::new(true);
    o.file("--out", &d.join("x.gif"), 0).unwrap();
    let other = d.join("sub").join("..").join("x.gif");
    let e = o.file("--record", &other, 0).unwrap_err();
    assert!(matches!(e, OutputError::Twice { .. }), "{e}");
    assert!(e.to_string().starts_with("--record ") && e.to_string().contains("--out"));
    // A folder's file and a file option naming the same path.
    let mut o = Outputs::new(false);
    o.folder("--out", &d.join("eval"), &["results.json"], 0)
        .unwrap();
    let e = o
        .file("--plots", &d.join("eval/results.json"), 0)
        .unwrap_err();
    assert!(matches!(e, OutputError::Twice { .. }), "{e}");
}

#[test]
fn directories_special_files_and_files_as_folders_are_refused() {
    let d = scratch("kinds");
    let e = Outputs::new(true).file("--out", &d, 0).unwrap_err();
    assert!(matches!(e, OutputError::NotFile { .. }), "{e}");
    let e = Outputs::new(true)
        .file("--out", Path::new("/dev/null"), 0)
        .unwrap_err();
    assert!(matches!(e, OutputError::NotFile { .. }), "{e}");
    let file = d.join("plain");
    std::fs::write(&file, "x").unwrap();
    let e = Outputs::new(true)
        .file("--out", &file.join("sub/a.png"), 0)
        .unwrap_err();
    assert!(matches!(e, OutputError::NotFolder { .. }), "{e}");
    let e = Outputs::new(true)
        .folder("--out", &file, &["r.json"], 0)
        .unwrap_err();
    assert!(matches!(e, OutputError::NotFolder { .. }), "{e}");
}

#[test]
fn more_bytes_than_the_disk_has_are_refused_before_the_work() {
    let d = scratch("space");
    let e = Outputs::new(false)
        .file("--out", &d.join("huge.bin"), u64::MAX)
        .unwrap_err();
    assert!(matches!(e, OutputError::NoSpace { .. }), "{e}");
    assert!(!d.join("huge.bin").exists());
}

#[test]
fn a_dropped_stream_leaves_no_file_and_a_committed_one_appears_whole() {
    let d = scratch("stream");
    let f = d.join("r.gif");
    std::fs::write(&f, "old").unwrap();
    let out = Outputs::new(true).file("--out", &f, 0).unwrap();
    let mut p = out.create().unwrap();
    p.write_all(b"partial").unwrap();
    let tmp = p.temp_path().to_path_buf();
    assert!(tmp.exists());
    drop(p); // a failure part way
    assert_eq!(std::fs::read_to_string(&f).unwrap(), "old");
    assert_eq!(names(&d), ["r.gif"]);
    let mut p = out.create().unwrap();
    p.write_all(b"whole").unwrap();
    p.commit().unwrap();
    assert_eq!(std::fs::read_to_string(&f).unwrap(), "whole");
    assert_eq!(names(&d), ["r.gif"]);
}

#[test]
fn a_file_that_appears_meanwhile_is_not_replaced_without_force() {
    let d = scratch("meanwhile");
    let f = d.join("a.png");
    let out = Outputs::new(false).file("--out", &f, 0).unwrap();
    std::fs::write(&f, "theirs").unwrap();
    let e = out.write(b"ours").unwrap_err();
    assert!(matches!(e, OutputError::AppearedMeanwhile { .. }), "{e}");
    assert_eq!(std::fs::read_to_string(&f).unwrap(), "theirs");
    assert_eq!(names(&d), ["a.png"]);
}

#[test]
fn a_locked_folder_is_refused_to_a_second_claim() {
    let d = scratch("lock").join("eval");
    let mut first = Outputs::new(false);
    first.folder("--out", &d, &["results.json"], 0).unwrap();
    let e = Outputs::new(false)
        .folder("--out", &d, &["results.json"], 0)
        .unwrap_err();
    assert!(matches!(e, OutputError::Locked { .. }), "{e}");
    drop(first);
    assert!(!d.exists(), "a claimed folder left empty is removed");
    let mut again = Outputs::new(false);
    let f = again.folder("--out", &d, &["results.json"], 0).unwrap();
    f.write_all(&[("results.json", b"{}")]).unwrap();
    drop(again);
    assert!(d.join("results.json").exists());
}

#[test]
fn a_folder_is_written_as_one_step_keeping_its_other_entries() {
    let root = scratch("swap");
    let d = root.join("eval");
    std::fs::create_dir_all(d.join("plots")).unwrap();
    std::fs::write(d.join("plots/sr.png"), "png").unwrap();
    std::fs::write(d.join("notes.txt"), "mine").unwrap();
    std::fs::write(d.join("results.json"), "old r").unwrap();
    std::fs::write(d.join("episodes.csv"), "old e").unwrap();
    let names_ = ["results.json", "episodes.csv"];
    assert!(Outputs::new(false).folder("--out", &d, &names_, 0).is_err());
    let mut o = Outputs::new(true);
    let f = o.folder("--out", &d, &names_, 0).unwrap();
    f.write_all(&[("results.json", b"new r"), ("episodes.csv", b"new e")])
        .unwrap();
    assert_eq!(
        std::fs::read_to_string(d.join("results.json")).unwrap(),
        "new r"
    );
    assert_eq!(
        std::fs::read_to_string(d.join("episodes.csv")).unwrap(),
        "new e"
    );
    assert_eq!(
        std::fs::read_to_string(d.join("notes.txt")).unwrap(),
        "mine"
    );
    assert_eq!(
        std::fs::read_to_string(d.join("plots/sr.png")).unwrap(),
        "png"
    );
    assert_eq!(names(&root), ["eval"], "no staging folder is left");
}

#[test]
fn echo_cuts_long_input_at_80_characters() {
    assert_eq!(echo("short"), "short");
    let long = "é".repeat(1000);
    let e = echo(&long);
    assert_eq!(e.chars().count(), 81);
    assert!(e.ends_with('…'));
}
