//! Files the cases put in their sandboxes: a small ROS map, copies of the
//! committed weights, a checkpoint, junk bytes, links and FIFOs.

use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// The repository root (where `weights/` and `config/` are).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The map YAML every map case starts from (image `hall.pgm`).
pub const HALL_YAML: &str = "image: hall.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n";

/// A 7.2 x 5.6 m hall at 0.1 m/pixel as a P5 PGM: an outer wall, a wall
/// across the middle with a doorway, and a box in the lower half.
pub fn hall_pgm() -> Vec<u8> {
    let (w, h) = (72usize, 56usize);
    let mut out = format!("P5\n# probe hall\n{w} {h}\n255\n").into_bytes();
    for y in 0..h {
        for x in 0..w {
            let outer = x < 2 || y < 2 || x + 2 >= w || y + 2 >= h;
            let middle = (27..29).contains(&y) && !(30..42).contains(&x);
            let boxed = (10..20).contains(&x) && (38..46).contains(&y);
            out.push(if outer || middle || boxed { 0 } else { 254 });
        }
    }
    out
}

/// Write `rel` under `dir` (creating folders).
pub fn put(dir: &Path, rel: &str, bytes: impl AsRef<[u8]>) {
    let p = dir.join(rel);
    if let Some(parent) = p.parent() {
        std::fs::create_dir_all(parent).unwrap();
    }
    std::fs::write(p, bytes).unwrap();
}

/// The hall's image and `map.yaml` with `yaml`.
pub fn hall(dir: &Path, yaml: &str) {
    put(dir, "hall.pgm", hall_pgm());
    put(dir, "map.yaml", yaml);
}

/// A symbolic link `rel` -> `target`.
pub fn link(dir: &Path, target: &str, rel: &str) {
    let p = dir.join(rel);
    if let Some(parent) = p.parent() {
        std::fs::create_dir_all(parent).unwrap();
    }
    std::os::unix::fs::symlink(target, p).unwrap();
}

/// A FIFO `rel` (a reader of it blocks until a writer comes).
pub fn fifo(dir: &Path, rel: &str) {
    let c = std::ffi::CString::new(dir.join(rel).display().to_string()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(
        unsafe { libc::mkfifo(c.as_ptr(), 0o644) },
        0,
        "mkfifo {rel}"
    );
}

/// `n` bytes of deterministic junk (not UTF-8, not JSON, not TOML).
pub fn junk(n: usize) -> Vec<u8> {
    let mut x = 0x9e37_79b9_u32;
    (0..n)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            (x >> 24) as u8 | 0x80
        })
        .collect()
}

/// Copy the committed weights into `dir/sub`.
pub fn weights(dir: &Path, sub: &str) {
    let to = dir.join(sub);
    std::fs::create_dir_all(&to).unwrap();
    for e in std::fs::read_dir(root().join("weights")).unwrap().flatten() {
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
}

/// The committed file `rel` of the repository.
pub fn committed(rel: &str) -> Vec<u8> {
    std::fs::read(root().join(rel)).unwrap()
}

/// A checkpoint of the office after `episode` episodes, shaped as `train`
/// writes it: the committed float network as online and target network,
/// zero Adam moments, and the configuration of a tiny run (2 episodes,
/// batch 4, warmup 4).
pub fn checkpoint(episode: usize) -> Value {
    let net: Value = serde_json::from_slice(&committed("weights/office.float.json")).unwrap();
    let zeros = |v: &Value| -> Vec<Vec<f32>> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|a| vec![0.0; a.as_array().unwrap().len()])
            .collect()
    };
    let mut moments = zeros(&net["w"]);
    moments.extend(zeros(&net["b"]));
    json!({
        "world": "office",
        "config": {
            "channels": 4, "episodes": 2, "gamma": 0.99, "lr": 0.001, "batch": 4,
            "buffer": 50000, "target_update": 2000, "eps_start": 1.0, "eps_end": 0.05,
            "eps_fraction": 0.6, "train_every": 8, "warmup": 4, "collect": 4,
            "checkpoint_every": 250, "seed": 1
        },
        "episode": episode,
        "steps": 1,
        "transitions": 8,
        "syncs": 0,
        "online": net.clone(),
        "target": net,
        "adam": { "m": moments.clone(), "v": moments, "t": 1 },
        "curve": [[episode, 1.0, -0.7, 1.0, null]],
        "wall_s": 0.1
    })
}

/// `value` with the field at the dotted `path` set to `v`.
pub fn with_field(mut value: Value, path: &str, v: Value) -> Value {
    let mut at = &mut value;
    for part in path.split('.') {
        at = match part.parse::<usize>() {
            Ok(i) => &mut at[i],
            Err(_) => &mut at[part],
        };
    }
    *at = v;
    value
}

/// Whether this process can write into a folder with mode 0555 (root can:
/// the read-only cases are skipped then).
pub fn root_ignores_modes() -> bool {
    use std::os::unix::fs::PermissionsExt;
    let d = std::env::temp_dir().join(format!("objsearch-probe-ro-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&d);
    std::fs::set_permissions(&d, std::fs::Permissions::from_mode(0o555)).unwrap();
    let writable = std::fs::write(d.join("x"), "x").is_ok();
    std::fs::set_permissions(&d, std::fs::Permissions::from_mode(0o755)).unwrap();
    let _ = std::fs::remove_dir_all(&d);
    writable
}

/// Make `dir/rel` a read-only folder.
pub fn read_only(dir: &Path, rel: &str) {
    use std::os::unix::fs::PermissionsExt;
    let p = dir.join(rel);
    std::fs::create_dir_all(&p).unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o555)).unwrap();
}
