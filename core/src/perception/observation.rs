//! One camera frame into the belief (Sec. III-A and III-B): calibrate each
//! detection, project it into the grid, snap it to a candidate cell, fuse its
//! evidence, then fuse distance-decayed background evidence into every other
//! visible candidate cell.
//!
//! [`update`] validates the pose and configuration before it touches the
//! belief: on `Err` nothing has changed. A bad detection is not an error: it is
//! dropped and counted by [`DropReason`], and the rest of the frame is used.

use crate::belief::evidence::{Evidence, EvidenceConfig};
use crate::belief::{BeliefError, BeliefMut};
use crate::map::grid::GridRef;
use crate::map::pose::Pose;
use crate::perception::calibration::softmax;
use crate::perception::camera::{Camera, ProjectionError};
use crate::perception::classes::{ClassMap, NUM_COCO};
use crate::perception::visibility::for_each_visible;

/// Most detections fused per frame; further ones are dropped as
/// [`DropReason::OverCapacity`].
pub const MAX_DETECTIONS: usize = 16;

/// One detector output: box-centre pixel, depth there, and raw logits over the
/// 80 COCO classes.
#[derive(Clone, Copy, PartialEq, Debug)]
pub struct Detection {
    /// Box-centre column, pixels.
    pub u: f32,
    /// Box-centre row, pixels.
    pub v: f32,
    /// Depth at (u, v), metres (z-depth).
    pub depth: f32,
    /// Raw (uncalibrated) class logits.
    pub logits: [f32; NUM_COCO],
}

/// Perception parameters shared by every method (Sec. IV-B: "the same
/// perception module").
#[derive(Clone, Copy, PartialEq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct PerceptionConfig {
    /// The camera.
    pub camera: Camera,
    /// Softmax temperature `T` from calibration. Default 1.0 (uncalibrated);
    /// `objsearch calibrate` fits it.
    pub temperature: f32,
    /// How far (in cells, Chebyshev) a detection that lands in free space may
    /// be moved to the nearest candidate cell. Default 2 (0.6 m): depth noise
    /// at 5 m plus half a cell.
    pub snap_radius: u8,
    /// Background evidence parameters.
    pub evidence: EvidenceConfig,
}

impl PerceptionConfig {
    /// The defaults: the paper's values where it gives them (see the
    /// fields). A `const`, so that firmware statics can be built at compile
    /// time.
    pub const DEFAULT: Self = Self {
        camera: Camera::DEFAULT,
        temperature: 1.0,
        snap_radius: 2,
        evidence: EvidenceConfig::DEFAULT,
    };
}

impl Default for PerceptionConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Why a detection was not fused.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum DropReason {
    /// A logit is NaN or infinite.
    NonFiniteLogits = 0,
    /// Depth is NaN, infinite, zero or negative.
    BadDepth = 1,
    /// The pixel is outside the image.
    PixelOutsideImage = 2,
    /// The projected point is off the map.
    OffMap = 3,
    /// No candidate cell within the snap radius.
    NoCandidateNearby = 4,
    /// More than [`MAX_DETECTIONS`] in the frame.
    OverCapacity = 5,
}

impl core::fmt::Display for DropReason {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            DropReason::NonFiniteLogits => "a logit is NaN or infinite",
            DropReason::BadDepth => "depth is not a finite positive number",
            DropReason::PixelOutsideImage => "the box centre is outside the image",
            DropReason::OffMap => "the detection projects off the map",
            DropReason::NoCandidateNearby => "no candidate cell within the snapping radius",
            DropReason::OverCapacity => "more detections in the frame than the per-frame capacity",
        })
    }
}

impl core::error::Error for DropReason {}

/// Number of [`DropReason`] variants.
pub const DROP_REASONS: usize = 6;

/// Counts of dropped detections, indexed by [`DropReason`].
#[derive(Clone, Copy, PartialEq, Eq, Debug, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct DropCounts(pub [u32; DROP_REASONS]);

impl DropCounts {
    /// No drops.
    pub const ZERO: Self = DropCounts([0; DROP_REASONS]);
}

impl DropCounts {
    /// Count one drop.
    pub fn add(&mut self, r: DropReason) {
        self.0[r as usize] = self.0[r as usize].saturating_add(1);
    }
    /// Drops for one reason.
    pub fn get(&self, r: DropReason) -> u32 {
        self.0[r as usize]
    }
    /// All drops.
    pub fn total(&self) -> u32 {
        self.0.iter().fold(0u32, |a, &b| a.saturating_add(b))
    }
    /// Add another set of counts.
    pub fn merge(&mut self, other: &DropCounts) {
        for (a, b) in self.0.iter_mut().zip(other.0) {
            *a = a.saturating_add(b);
        }
    }
}

/// A fused detection.
#[derive(Clone, Copy, PartialEq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FusedDetection {
    /// The candidate cell it was fused into.
    pub cell: u16,
    /// Calibrated probability of the target class (0 if none was given).
    pub target_confidence: f32,
}

/// What one frame did.
#[derive(Clone, Debug)]
pub struct FrameReport {
    fused: [FusedDetection; MAX_DETECTIONS],
    fused_len: usize,
    /// Dropped detections by reason.
    pub dropped: DropCounts,
    /// Visible candidate cells that received background evidence.
    pub background_cells: u16,
}

impl Default for FrameReport {
    fn default() -> Self {
        Self {
            fused: [FusedDetection {
                cell: 0,
                target_confidence: 0.0,
            }; MAX_DETECTIONS],
            fused_len: 0,
            dropped: DropCounts::default(),
            background_cells: 0,
        }
    }
}

impl FrameReport {
    /// Detections fused, in input order.
    pub fn fused(&self) -> &[FusedDetection] {
        &self.fused[..self.fused_len]
    }

    fn push(&mut self, d: FusedDetection) {
        if let Some(slot) = self.fused.get_mut(self.fused_len) {
            *slot = d;
            self.fused_len += 1;
        }
    }

    /// The fused detection with the highest target confidence (first on ties).
    pub fn best_target(&self) -> Option<FusedDetection> {
        let mut best: Option<FusedDetection> = None;
        for d in self.fused() {
            if best.is_none_or(|b| d.target_confidence > b.target_confidence) {
                best = Some(*d);
            }
        }
        best
    }
}

/// Why a frame was refused. The belief is unchanged.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum UpdateError {
    /// A pose field is NaN or infinite.
    BadPose,
    /// The pose is off the map.
    PoseOffMap,
    /// The pose is inside an occupied or unknown cell.
    PoseNotFree,
    /// Temperature, camera or evidence parameters are out of range.
    BadConfig,
    /// The belief rejected an observation (cannot happen with valid config).
    Belief(BeliefError),
}

impl core::fmt::Display for UpdateError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            UpdateError::BadPose => f.write_str("the pose is not finite"),
            UpdateError::PoseOffMap => f.write_str("the pose is off the map"),
            UpdateError::PoseNotFree => f.write_str("the pose is not in a free cell"),
            UpdateError::BadConfig => f.write_str("a perception setting is out of range"),
            UpdateError::Belief(e) => write!(f, "belief: {e}"),
        }
    }
}

impl core::error::Error for UpdateError {}

/// Check a pose against the grid: finite, on the map, in a free cell.
pub fn check_pose(grid: GridRef<'_>, pose: &Pose) -> Result<usize, UpdateError> {
    if !pose.is_finite() {
        return Err(UpdateError::BadPose);
    }
    let cell = grid
        .cell_at(pose.x, pose.y)
        .ok_or(UpdateError::PoseOffMap)?;
    if !grid.is_free(cell) {
        return Err(UpdateError::PoseNotFree);
    }
    Ok(cell)
}

/// Calibrated 80-class probabilities of a detection.
pub fn calibrate(det: &Detection, temperature: f32) -> Result<[f32; NUM_COCO], DropReason> {
    let mut p = [0.0f32; NUM_COCO];
    softmax(&det.logits, temperature, &mut p).map_err(|_| DropReason::NonFiniteLogits)?;
    Ok(p)
}

/// The candidate cell a detection belongs to (Sec. III-A): the cell of its
/// back-projected point if that is a candidate, else the candidate whose
/// centre is nearest the point within `cfg.snap_radius` cells (first in
/// row-major order on ties).
pub fn locate(
    grid: GridRef<'_>,
    cfg: &PerceptionConfig,
    pose: &Pose,
    det: &Detection,
) -> Result<usize, DropReason> {
    let (x, y, _) = cfg
        .camera
        .pixel_to_world(pose, det.u, det.v, det.depth)
        .map_err(|e| match e {
            ProjectionError::BadDepth => DropReason::BadDepth,
            ProjectionError::PixelOutsideImage | ProjectionError::BadPose => {
                DropReason::PixelOutsideImage
            }
        })?;
    let cell = grid.cell_at(x, y).ok_or(DropReason::OffMap)?;
    if grid.is_candidate(cell) {
        return Ok(cell);
    }
    let (c0, r0) = grid.coords(cell);
    let rad = cfg.snap_radius as i32;
    let mut best: Option<(usize, f32)> = None;
    for r in r0 - rad..=r0 + rad {
        for c in c0 - rad..=c0 + rad {
            if let Some(i) = grid.index(c, r) {
                if grid.is_candidate(i) {
                    let (cx, cy) = grid.center(i);
                    let d2 = (cx - x) * (cx - x) + (cy - y) * (cy - y);
                    if best.is_none_or(|(_, bd)| d2 < bd) {
                        best = Some((i, d2));
                    }
                }
            }
        }
    }
    best.map(|(i, _)| i).ok_or(DropReason::NoCandidateNearby)
}

/// Fuse one frame into the belief.
///
/// `target`: the COCO id of the target class `κ`, used only to report each
/// fused detection's calibrated target confidence (for termination, Sec.
/// IV-A). Cells that received a detection this frame get no background
/// evidence this frame.
#[allow(clippy::too_many_arguments)]
pub fn update<const K: usize>(
    mut belief: BeliefMut<'_, K>,
    grid: GridRef<'_>,
    cfg: &PerceptionConfig,
    classes: &ClassMap<K>,
    pose: &Pose,
    detections: &[Detection],
    target: Option<u8>,
) -> Result<FrameReport, UpdateError> {
    if !(cfg.temperature.is_finite() && cfg.temperature > 0.0)
        || !cfg.evidence.is_valid()
        || !cfg.camera.intrinsics.is_valid()
        || !(cfg.camera.max_range.is_finite() && cfg.camera.max_range > 0.0)
    {
        return Err(UpdateError::BadConfig);
    }
    check_pose(grid, pose)?;
    let mut report = FrameReport::default();
    for (n, det) in detections.iter().enumerate() {
        if n >= MAX_DETECTIONS {
            report.dropped.add(DropReason::OverCapacity);
            continue;
        }
        let p = match calibrate(det, cfg.temperature) {
            Ok(p) => p,
            Err(r) => {
                report.dropped.add(r);
                continue;
            }
        };
        let cell = match locate(grid, cfg, pose, det) {
            Ok(c) => c,
            Err(r) => {
                report.dropped.add(r);
                continue;
            }
        };
        let (tracked, untracked) = classes.fold(&p);
        let o = Evidence::from_detection(&tracked, untracked);
        belief.fuse(cell, &o).map_err(UpdateError::Belief)?;
        let target_confidence = target
            .and_then(|t| p.get(t as usize).copied())
            .unwrap_or(0.0);
        // n < MAX_DETECTIONS here, so this fits.
        report.push(FusedDetection {
            cell: cell as u16,
            target_confidence,
        });
    }
    let mut result = Ok(());
    let mut bg = 0u16;
    let fused = report.fused();
    for_each_visible(grid, &cfg.camera, pose, |cell, rho| {
        if result.is_err() || fused.iter().any(|d| d.cell as usize == cell) {
            return;
        }
        let o = Evidence::background(rho, &cfg.evidence);
        match belief.fuse(cell, &o) {
            Ok(true) => bg = bg.saturating_add(1),
            Ok(false) => {}
            Err(e) => result = Err(UpdateError::Belief(e)),
        }
    });
    result?;
    report.background_cells = bg;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belief::Belief;
    use crate::map::grid::CellState;
    use crate::map::grid::Grid;
    use proptest::prelude::*;

    type G = Grid<120, 4>;
    type B = Belief<3, 120, 64>;

    fn room() -> G {
        let mut g = G::new(12, 10, 0.3, (0.0, 0.0)).unwrap();
        for c in 0..12 {
            g.set(c, 0, CellState::Occupied).unwrap();
            g.set(c, 9, CellState::Occupied).unwrap();
        }
        for r in 0..10 {
            g.set(0, r, CellState::Occupied).unwrap();
            g.set(11, r, CellState::Occupied).unwrap();
        }
        g.set(5, 5, CellState::Occupied).unwrap(); // a table
        g.derive(None).unwrap();
        g
    }

    fn classes() -> ClassMap<3> {
        ClassMap::new([62, 63, 58]).unwrap() // tv, laptop, potted plant
    }

    fn det_at(
        cfg: &PerceptionConfig,
        pose: &Pose,
        p: (f32, f32, f32),
        class: usize,
        margin: f32,
    ) -> Detection {
        let (u, v, depth) = cfg.camera.world_to_pixel(pose, p).unwrap();
        let mut logits = [0.0f32; NUM_COCO];
        logits[class] = margin;
        Detection {
            u,
            v,
            depth,
            logits,
        }
    }

    #[test]
    fn detection_lands_in_its_cell_and_is_fused() {
        let g = room();
        let cfg = PerceptionConfig::default();
        let mut b = B::new();
        b.reset(g.view()).unwrap();
        let table = g.index(5, 5).unwrap();
        let (tx, ty) = g.center(table);
        let (x, y) = g.center(g.index(2, 5).unwrap());
        let pose = Pose { x, y, yaw: 0.0 };
        let d = det_at(&cfg, &pose, (tx, ty, 0.75), 62, 12.0);
        let rep = update(
            b.view_mut(),
            g.view(),
            &cfg,
            &classes(),
            &pose,
            &[d],
            Some(62),
        )
        .unwrap();
        assert_eq!(rep.fused().len(), 1);
        assert_eq!(rep.fused()[0].cell as usize, table);
        assert!(rep.fused()[0].target_confidence > 0.99);
        assert!(rep.background_cells > 0);
        assert!(b.posterior(table, 0) > 0.25);
        // Background cells lost object mass.
        let far = g.index(11, 5).unwrap();
        assert!(b.posterior(far, 0) < 0.25 || b.at(far).unwrap() == &crate::Dirichlet::uniform());
    }

    #[test]
    fn free_space_detection_snaps_to_nearest_candidate() {
        let g = room();
        let cfg = PerceptionConfig::default();
        let (x, y) = g.center(g.index(2, 5).unwrap());
        let pose = Pose { x, y, yaw: 0.0 };
        // A point in the free cell (4,5) just in front of the table snaps to it.
        let (fx, fy) = g.center(g.index(4, 5).unwrap());
        let d = det_at(&cfg, &pose, (fx + 0.1, fy, 0.75), 62, 5.0);
        assert_eq!(
            locate(g.view(), &cfg, &pose, &d),
            Ok(g.index(5, 5).unwrap())
        );
        // Far from any candidate with radius 0: dropped.
        let cfg0 = PerceptionConfig {
            snap_radius: 0,
            ..cfg
        };
        let (mx, my) = g.center(g.index(3, 5).unwrap());
        let d = det_at(&cfg0, &pose, (mx, my, 0.8), 62, 5.0);
        assert_eq!(
            locate(g.view(), &cfg0, &pose, &d),
            Err(DropReason::NoCandidateNearby)
        );
    }

    #[test]
    fn bad_frames_are_refused_without_change() {
        let g = room();
        let cfg = PerceptionConfig::default();
        let mut b = B::new();
        b.reset(g.view()).unwrap();
        let before = b.clone();
        let c = classes();
        let wall = Pose {
            x: 0.1,
            y: 0.1,
            yaw: 0.0,
        };
        assert_eq!(
            update(b.view_mut(), g.view(), &cfg, &c, &wall, &[], None).unwrap_err(),
            UpdateError::PoseNotFree
        );
        let off = Pose {
            x: -3.0,
            y: 0.1,
            yaw: 0.0,
        };
        assert_eq!(
            update(b.view_mut(), g.view(), &cfg, &c, &off, &[], None).unwrap_err(),
            UpdateError::PoseOffMap
        );
        let nan = Pose {
            x: f32::NAN,
            y: 0.1,
            yaw: 0.0,
        };
        assert_eq!(
            update(b.view_mut(), g.view(), &cfg, &c, &nan, &[], None).unwrap_err(),
            UpdateError::BadPose
        );
        let badt = PerceptionConfig {
            temperature: 0.0,
            ..cfg
        };
        let ok = Pose {
            x: 1.0,
            y: 1.0,
            yaw: 0.0,
        };
        assert_eq!(
            update(b.view_mut(), g.view(), &badt, &c, &ok, &[], None).unwrap_err(),
            UpdateError::BadConfig
        );
        assert!(b.iter().zip(before.iter()).all(|(x, y)| x == y));
    }

    #[test]
    fn drops_are_counted_by_reason() {
        let g = room();
        let cfg = PerceptionConfig::default();
        let mut b = B::new();
        b.reset(g.view()).unwrap();
        let (x, y) = g.center(g.index(2, 5).unwrap());
        let pose = Pose { x, y, yaw: 0.0 };
        let good = det_at(
            &cfg,
            &pose,
            (g.center(g.index(5, 5).unwrap()).0, y, 0.7),
            62,
            3.0,
        );
        let mut nan = good;
        nan.logits[3] = f32::NAN;
        let mut neg = good;
        neg.depth = -1.0;
        let mut outside = good;
        outside.u = 5000.0;
        let mut offmap = good;
        offmap.depth = 40.0;
        let mut frame = [good; 20];
        frame[0] = nan;
        frame[1] = neg;
        frame[2] = outside;
        frame[3] = offmap;
        let rep = update(
            b.view_mut(),
            g.view(),
            &cfg,
            &classes(),
            &pose,
            &frame,
            Some(62),
        )
        .unwrap();
        assert_eq!(rep.dropped.get(DropReason::NonFiniteLogits), 1);
        assert_eq!(rep.dropped.get(DropReason::BadDepth), 1);
        assert_eq!(rep.dropped.get(DropReason::PixelOutsideImage), 1);
        assert_eq!(rep.dropped.get(DropReason::OffMap), 1);
        assert_eq!(rep.dropped.get(DropReason::OverCapacity), 4);
        assert_eq!(rep.fused().len(), 12);
    }

    fn any_f32() -> impl Strategy<Value = f32> {
        prop_oneof![
            proptest::num::f32::ANY,
            -1e4f32..1e4,
            Just(f32::NAN),
            Just(f32::INFINITY),
            Just(0.0f32),
            Just(f32::MAX),
            Just(f32::MIN_POSITIVE),
        ]
    }

    proptest! {
        /// Random and extreme frames never panic and never put a NaN, an
        /// infinity or a value <= 0 into the belief.
        #[test]
        fn belief_stays_valid_on_any_frame(
            frames in proptest::collection::vec(
                ((any_f32(), any_f32(), any_f32()),
                 proptest::collection::vec((any_f32(), any_f32(), any_f32(), any_f32(), 0usize..80), 0..20)),
                1..8),
            temperature in any_f32(),
        ) {
            let g = room();
            let cfg = PerceptionConfig { temperature, ..PerceptionConfig::default() };
            let mut b = B::new();
            b.reset(g.view()).unwrap();
            for ((x, y, yaw), dets) in frames {
                let pose = Pose { x, y, yaw };
                let mut v: heapless::Vec<Detection, 20> = heapless::Vec::new();
                for (u, vv, depth, l, k) in dets {
                    let mut logits = [0.0f32; NUM_COCO];
                    logits[k] = l;
                    let _ = v.push(Detection { u, v: vv, depth, logits });
                }
                let _ = update(b.view_mut(), g.view(), &cfg, &classes(), &pose, &v, Some(62));
                for (_, beta) in b.iter() {
                    prop_assert!(beta.is_valid());
                }
            }
        }

        /// Plausible frames from random free poses keep the belief valid too.
        #[test]
        fn valid_frames_keep_belief_valid(poses in proptest::collection::vec((1.0f32..3.3, 0.35f32..2.6, -3.2f32..3.2, 0.0f32..30.0), 1..30)) {
            let g = room();
            let cfg = PerceptionConfig::default();
            let mut b = B::new();
            b.reset(g.view()).unwrap();
            let (tx, ty) = g.center(g.index(5, 5).unwrap());
            for (x, y, yaw, m) in poses {
                let pose = Pose { x, y, yaw };
                let dets: heapless::Vec<Detection, 1> = cfg.camera.world_to_pixel(&pose, (tx, ty, 0.7))
                    .map(|(u, v, depth)| { let mut l = [0.0; NUM_COCO]; l[62] = m; Detection { u, v, depth, logits: l } })
                    .into_iter().collect();
                let _ = update(b.view_mut(), g.view(), &cfg, &classes(), &pose, &dets, Some(62));
                for (_, beta) in b.iter() { prop_assert!(beta.is_valid()); }
            }
        }
    }
}
