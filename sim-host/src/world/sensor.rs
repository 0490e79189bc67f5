//! The simulated RGB-D camera and YOLO-like detector.
//!
//! **Camera.** The core's pinhole model (HFOV 90°, 1024 × 576, mount height
//! 0.88 m, range 5 m). Depth at a pixel is ray-cast against the grid: the
//! distance to the first occupied or unknown cell along the pixel's bearing,
//! pushed a quarter cell into that cell (the surface of an object sits inside
//! its cell), as z-depth, times `1 + N(0, depth_noise)`.
//!
//! **Detector.** Each object whose cell is in the field of view and range is
//! sampled at five points (centre and ±0.1 m); the fraction `v` of points with
//! a clear line of sight is its visibility. It is detected with probability
//! `(1 - η) · v · exp(-max(0, d - 1 m) / decay)`, so detections fall with
//! distance and occlusion, and are missed at rate `η` in full view. Its class
//! evidence has a *quality* `m = m_max · v · (1 - drop · d / range) · U(0.8, 1)`:
//! far or half-hidden objects give weak, ambiguous detections (the paper's
//! failure modes, Sec. V-e).
//!
//! **Logits.** For true class `c`, draw `z ~ N(μ_c, I)` over the 80 classes
//! with `μ_c = m e_c + a e_π(c)`, where `π` pairs each class with a look-alike
//! (tv/laptop, couch/chair, potted plant/vase, …) and `a = confusion · m`.
//! Under a uniform class prior the exact posterior is then
//! `softmax(s)` with `s_j = m z_j + a z_π(j)`: `s` are perfectly calibrated
//! logits. The detector reports `T* · s` with a hidden `T* = 1.6`: over-
//! confident, as real detectors are, and `objsearch calibrate` must find
//! `T ≈ T*`.
//!
//! **False positives.** With probability `fp_rate` per frame, one random
//! visible candidate cell without an object yields a detection of a uniformly
//! random class with low quality `U(fp_quality)`.

use crate::world::World;
use objsearch_core::map::pose::wrap_angle;
use objsearch_core::perception::classes::NUM_COCO;
use objsearch_core::perception::visibility::for_each_visible;
use objsearch_core::util::rng::Rng;
use objsearch_core::{Camera, Detection, Pose};

/// Simulator sensor parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorConfig {
    /// The camera (shared with the searcher's perception).
    pub camera: Camera,
    /// Hidden over-confidence temperature `T*`. Default 1.6.
    pub true_temperature: f32,
    /// Miss rate `η` in full view. Default 0.1 (the core's default η).
    pub miss_rate: f32,
    /// Detection-probability decay length beyond 1 m, metres. Default 4.
    pub detect_decay: f32,
    /// Class-evidence quality at zero range, full view. Default 5.5.
    pub max_quality: f32,
    /// Fraction of quality lost at the camera's range. Default 0.5.
    pub quality_drop: f32,
    /// Look-alike strength `a / m`. Default 0.25.
    pub confusion: f32,
    /// False-positive detections per frame. Default 0.2.
    pub fp_rate: f32,
    /// Quality range of false positives. Default (0.5, 1.5).
    pub fp_quality: (f32, f32),
    /// Relative depth noise (std). Default 0.02.
    pub depth_noise: f32,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            camera: Camera::default(),
            true_temperature: 1.6,
            miss_rate: 0.1,
            detect_decay: 4.0,
            max_quality: 5.5,
            quality_drop: 0.5,
            confusion: 0.25,
            fp_rate: 0.2,
            fp_quality: (0.5, 1.5),
            depth_noise: 0.02,
        }
    }
}

/// One detection with its ground truth.
#[derive(Clone, Copy, Debug)]
pub struct SimDetection {
    /// What the searcher receives.
    pub detection: Detection,
    /// The true object class, or `None` for a false positive.
    pub truth: Option<u8>,
    /// The cell the detection came from.
    pub source_cell: usize,
}

/// The look-alike partner `π(c)` of every COCO class (an involution without
/// fixed points).
pub fn partners() -> [u8; NUM_COCO] {
    const PAIRS: [(u8, u8); 8] = [
        (62, 63), // tv, laptop
        (57, 56), // couch, chair
        (58, 75), // potted plant, vase
        (77, 16), // teddy bear, dog
        (61, 71), // toilet, sink
        (59, 60), // bed, dining table
        (41, 45), // cup, bowl
        (66, 73), // keyboard, book
    ];
    let mut p = [u8::MAX; NUM_COCO];
    for (a, b) in PAIRS {
        p[a as usize] = b;
        p[b as usize] = a;
    }
    let mut pending: Option<u8> = None;
    for c in 0..NUM_COCO as u8 {
        if p[c as usize] != u8::MAX {
            continue;
        }
        match pending.take() {
            None => pending = Some(c),
            Some(a) => {
                p[a as usize] = c;
                p[c as usize] = a;
            }
        }
    }
    p
}

/// A standard normal deviate (Box-Muller).
pub fn normal(rng: &mut Rng) -> f32 {
    let u1 = (rng.unit() as f64).max(1e-12);
    let u2 = rng.unit() as f64;
    ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
}

/// Raw logits for true class `class` at quality `m` (see the module docs).
pub fn logits(
    class: u8,
    m: f32,
    cfg: &SensorConfig,
    partner: &[u8; NUM_COCO],
    rng: &mut Rng,
) -> [f32; NUM_COCO] {
    let a = cfg.confusion * m;
    let mut z = [0.0f32; NUM_COCO];
    for v in z.iter_mut() {
        *v = normal(rng);
    }
    z[class as usize] += m;
    z[partner[class as usize] as usize] += a;
    let mut out = [0.0f32; NUM_COCO];
    for j in 0..NUM_COCO {
        let s = m * z[j] + a * z[partner[j] as usize];
        out[j] = cfg.true_temperature * s;
    }
    out
}

/// Whether the segment from `from` to `to` (world metres) reaches `target`
/// through free cells only.
pub fn segment_reaches(world: &World, from: (f32, f32), to: (f32, f32), target: usize) -> bool {
    let g = &world.grid;
    let res = g.resolution();
    let (ox, oy) = g.origin();
    let (sx, sy) = ((from.0 - ox) / res, (from.1 - oy) / res);
    let (ex, ey) = ((to.0 - ox) / res, (to.1 - oy) / res);
    let (dx, dy) = (ex - sx, ey - sy);
    let (mut c, mut r) = (sx.floor() as i32, sy.floor() as i32);
    let (tc, tr) = g.coords(target);
    let step_c = if dx > 0.0 { 1 } else { -1 };
    let step_r = if dy > 0.0 { 1 } else { -1 };
    let (mut tmx, tdx) = if dx != 0.0 {
        let e = if dx > 0.0 { (c + 1) as f32 } else { c as f32 };
        ((e - sx) / dx, 1.0 / dx.abs())
    } else {
        (f32::INFINITY, f32::INFINITY)
    };
    let (mut tmy, tdy) = if dy != 0.0 {
        let e = if dy > 0.0 { (r + 1) as f32 } else { r as f32 };
        ((e - sy) / dy, 1.0 / dy.abs())
    } else {
        (f32::INFINITY, f32::INFINITY)
    };
    for _ in 0..((tc - c).abs() + (tr - r).abs() + 4) {
        if c == tc && r == tr {
            return true;
        }
        if !g.is_free_at(c, r) {
            return false;
        }
        if tmx < tmy {
            c += step_c;
            tmx += tdx;
        } else {
            r += step_r;
            tmy += tdy;
        }
    }
    false
}

/// Ray-cast z-depth along world bearing `bearing` from the camera: distance to
/// the first non-free cell, plus a quarter cell, projected on the optical
/// axis. `None` if nothing is hit within twice the range.
pub fn ray_depth(
    world: &World,
    cam: (f32, f32),
    yaw: f32,
    bearing: f32,
    max_range: f32,
) -> Option<f32> {
    let g = &world.grid;
    let res = g.resolution();
    let step = res / 8.0;
    let (dx, dy) = (bearing.cos(), bearing.sin());
    let mut t = 0.0f32;
    while t < 2.0 * max_range {
        t += step;
        match g.cell_at(cam.0 + dx * t, cam.1 + dy * t) {
            Some(c) if g.is_free(c) => {}
            _ => {
                let hit = t + 0.25 * res;
                return Some(hit * wrap_angle(bearing - yaw).cos());
            }
        }
    }
    None
}

/// Simulate one camera frame from `pose`.
pub fn observe(
    world: &World,
    pose: &Pose,
    cfg: &SensorConfig,
    partner: &[u8; NUM_COCO],
    rng: &mut Rng,
) -> Vec<SimDetection> {
    let cam = &cfg.camera;
    let (cx, cy) = cam.position(pose);
    let half = 0.5 * cam.intrinsics.hfov;
    let mut out = Vec::new();
    for obj in &world.objects {
        let (ox, oy) = world.grid.center(obj.cell);
        let d = ((ox - cx).powi(2) + (oy - cy).powi(2)).sqrt();
        if d > cam.max_range {
            continue;
        }
        let mut seen = 0;
        for (px, py) in SAMPLES {
            let p = (ox + px, oy + py);
            let b = (p.1 - cy).atan2(p.0 - cx);
            if wrap_angle(b - pose.yaw).abs() <= half
                && segment_reaches(world, (cx, cy), p, obj.cell)
            {
                seen += 1;
            }
        }
        if seen == 0 {
            continue;
        }
        let vis = seen as f32 / 5.0;
        let p_det = (1.0 - cfg.miss_rate) * vis * (-(d - 1.0).max(0.0) / cfg.detect_decay).exp();
        // Draw in a fixed order so the stream does not depend on the outcome.
        let u_det = rng.unit();
        let u_q = rng.unit();
        if u_det >= p_det {
            continue;
        }
        let Some((u, v, _)) = cam.world_to_pixel(pose, (ox, oy, obj.z)) else {
            continue;
        };
        let bearing = (oy - cy).atan2(ox - cx);
        let Some(depth) = ray_depth(world, (cx, cy), pose.yaw, bearing, cam.max_range) else {
            continue;
        };
        let depth = depth * (1.0 + cfg.depth_noise * normal(rng));
        let m = cfg.max_quality
            * vis
            * (1.0 - cfg.quality_drop * d / cam.max_range)
            * (0.8 + 0.2 * u_q);
        out.push(SimDetection {
            detection: Detection {
                u,
                v,
                depth,
                logits: logits(obj.class, m, cfg, partner, rng),
            },
            truth: Some(obj.class),
            source_cell: obj.cell,
        });
    }
    if cfg.fp_rate > 0.0 && rng.unit() < cfg.fp_rate {
        let mut clutter = Vec::new();
        for_each_visible(world.grid.view(), cam, pose, |c, _| {
            if !world.objects.iter().any(|o| o.cell == c) {
                clutter.push(c);
            }
        });
        if !clutter.is_empty() {
            let cell = clutter[rng.below(clutter.len() as u32) as usize];
            let class = rng.below(NUM_COCO as u32) as u8;
            let z = 0.3 + 0.9 * rng.unit();
            let m = cfg.fp_quality.0 + (cfg.fp_quality.1 - cfg.fp_quality.0) * rng.unit();
            let (ox, oy) = world.grid.center(cell);
            if let Some((u, v, _)) = cam.world_to_pixel(pose, (ox, oy, z)) {
                let bearing = (oy - cy).atan2(ox - cx);
                if let Some(depth) = ray_depth(world, (cx, cy), pose.yaw, bearing, cam.max_range) {
                    out.push(SimDetection {
                        detection: Detection {
                            u,
                            v,
                            depth: depth * (1.0 + cfg.depth_noise * normal(rng)),
                            logits: logits(class, m, cfg, partner, rng),
                        },
                        truth: None,
                        source_cell: cell,
                    });
                }
            }
        }
    }
    out
}

/// The points of an object the detector's occlusion test samples (offsets
/// from its cell centre, metres): the visible fraction `vis` scales both the
/// detection probability and the detection's quality in [`observe`].
pub const SAMPLES: [(f32, f32); 5] = [(0.0, 0.0), (0.1, 0.0), (-0.1, 0.0), (0.0, 0.1), (0.0, -0.1)];

/// Fraction of [`SAMPLES`] of object cell `target` with a clear line of
/// sight from `from` (any heading: no field-of-view test).
pub fn sample_visibility(world: &World, from: (f32, f32), target: usize) -> f32 {
    let (tx, ty) = world.grid.center(target);
    let seen = SAMPLES
        .iter()
        .filter(|(px, py)| segment_reaches(world, from, (tx + px, ty + py), target))
        .count();
    seen as f32 / SAMPLES.len() as f32
}

/// Where a camera can *declare* object cell `target`, not only glimpse it:
/// reachable cells within `range` metres that see at least `min_visibility`
/// of its [`SAMPLES`]. With the default detector (quality `5.5 · vis · (1 −
/// 0.1 d) · U(0.8, 1)`), a frame from such a cell at `vis ≥ 0.8`, `d ≤ 3 m`
/// reaches the declaration threshold τ = 0.8 with probability about 0.85;
/// at `vis = 0.6` beyond 3 m, about 0.06 (Monte Carlo of [`observe`]'s
/// logits model).
pub fn strong_viewpoints(
    world: &World,
    target: usize,
    range: f32,
    min_visibility: f32,
) -> Vec<usize> {
    let g = &world.grid;
    let (tx, ty) = g.center(target);
    // Only the box of cells within `range` (a map-wide scan per drawn cell
    // made loading slow on maps where few cells qualify).
    let (tc, tr) = g.coords(target);
    let k = (range / g.resolution()).ceil().max(0.0) as i32 + 1;
    let mut out = Vec::new();
    for r in tr - k..=tr + k {
        for c in tc - k..=tc + k {
            let Some(cell) = g.index(c, r) else {
                continue;
            };
            if !g.is_reachable(cell) {
                continue;
            }
            let (x, y) = g.center(cell);
            let d = ((tx - x).powi(2) + (ty - y).powi(2)).sqrt();
            if d <= range && sample_visibility(world, (x, y), target) >= min_visibility {
                out.push(cell);
            }
        }
    }
    out.sort_unstable();
    out
}

/// World cells from which the camera (any heading) sees object cell
/// `target`: free reachable cells within range with a clear line of sight to
/// its centre.
pub fn viewpoints(world: &World, target: usize, camera: &Camera) -> Vec<usize> {
    let g = &world.grid;
    let (tx, ty) = g.center(target);
    (0..g.len())
        .filter(|&c| {
            if !g.is_reachable(c) {
                return false;
            }
            let (x, y) = g.center(c);
            let d = ((tx - x).powi(2) + (ty - y).powi(2)).sqrt();
            d <= camera.max_range && segment_reaches(world, (x, y), (tx, ty), target)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use objsearch_core::perception::calibration::softmax;

    #[test]
    fn partners_are_an_involution_without_fixed_points() {
        let p = partners();
        for c in 0..NUM_COCO {
            assert_ne!(p[c] as usize, c);
            assert_eq!(p[p[c] as usize] as usize, c);
        }
        assert_eq!(p[62], 63);
    }

    #[test]
    fn close_objects_in_view_are_detected_confidently() {
        let w = crate::world::office();
        let tv = w.target(62).unwrap();
        let (tx, ty) = w.grid.center(tv.cell);
        // Stand 1.5 m in front of the tv, facing it.
        let pose = Pose {
            x: tx - 1.5,
            y: ty,
            yaw: 0.0,
        };
        let cfg = SensorConfig::default();
        let partner = partners();
        let mut rng = Rng::new(1);
        let mut hits = 0;
        let mut confident = 0;
        for _ in 0..200 {
            for d in observe(&w, &pose, &cfg, &partner, &mut rng) {
                if d.truth == Some(62) {
                    hits += 1;
                    let mut p = [0.0; NUM_COCO];
                    softmax(&d.detection.logits, cfg.true_temperature, &mut p).unwrap();
                    if p[62] >= 0.8 {
                        confident += 1;
                    }
                    // The depth projects back near the tv's cell.
                    let (x, y, _) = cfg
                        .camera
                        .pixel_to_world(&pose, d.detection.u, d.detection.v, d.detection.depth)
                        .unwrap();
                    assert!(
                        (x - tx).abs() < 0.4 && (y - ty).abs() < 0.2,
                        "{x} {y} vs {tx} {ty}"
                    );
                }
            }
        }
        assert!(hits > 140 && hits < 200, "{hits}");
        assert!(confident > hits / 2, "{confident}/{hits}");
    }
}
