//! Which candidate cells the camera sees from a pose (Sec. III-B a: the set
//! `G^bg_t` of visible occupied cells).
//!
//! A candidate cell is visible when its centre is within the camera's range
//! ([`crate::Camera::max_range`]) and horizontal field of view, and the
//! segment from the camera to that centre crosses only free cells before it.
//! So walls occlude: along any ray only the first occupied or unknown cell is
//! seen. The segment is walked with an exact grid traversal (Amanatides & Woo,
//! 1987); on a tie at a cell corner it steps in `y` first.
//!
//! The walk visits cells in the bounding box of the range in row-major order
//! and calls back for each visible cell, so it needs no buffer;
//! [`visible_candidates`] collects into a caller slice.

use crate::map::grid::GridRef;
use crate::map::pose::{wrap_angle, Pose};
use crate::perception::camera::Camera;

/// A visible candidate cell and its planar distance `ρ` (m) to the camera.
#[derive(Clone, Copy, PartialEq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct VisibleCell {
    /// Grid cell index.
    pub cell: u16,
    /// Distance from the camera to the cell centre, metres.
    pub rho: f32,
}

/// Call `f(cell, ρ)` for every visible candidate cell, in row-major order.
/// Returns how many were visited. Nothing is visible if the camera is off the
/// map or not in a free cell, or the pose is not finite.
pub fn for_each_visible(
    grid: GridRef<'_>,
    camera: &Camera,
    pose: &Pose,
    mut f: impl FnMut(usize, f32),
) -> usize {
    if !pose.is_finite() || !camera.intrinsics.is_valid() || !(camera.max_range > 0.0) {
        return 0;
    }
    let (cx, cy) = camera.position(pose);
    let Some(cam_cell) = grid.cell_at(cx, cy) else {
        return 0;
    };
    if !grid.is_free(cam_cell) {
        return 0;
    }
    let res = grid.resolution();
    let (ox, oy) = grid.origin();
    let sx = (cx - ox) / res;
    let sy = (cy - oy) / res;
    let range_cells = camera.max_range / res;
    let reach = libm::ceilf(range_cells) as i32 + 1;
    let (c0, r0) = grid.coords(cam_cell);
    let half_fov = 0.5 * camera.intrinsics.hfov;
    let mut n = 0;
    for r in (r0 - reach).max(0)..=(r0 + reach).min(grid.height() as i32 - 1) {
        for c in (c0 - reach).max(0)..=(c0 + reach).min(grid.width() as i32 - 1) {
            let Some(i) = grid.index(c, r) else { continue };
            if !grid.is_candidate(i) {
                continue;
            }
            let tx = c as f32 + 0.5;
            let ty = r as f32 + 0.5;
            let (dx, dy) = (tx - sx, ty - sy);
            let d2 = dx * dx + dy * dy;
            if d2 > range_cells * range_cells {
                continue;
            }
            let bearing = libm::atan2f(dy, dx);
            if libm::fabsf(wrap_angle(bearing - pose.yaw)) > half_fov {
                continue;
            }
            if line_of_sight(grid, sx, sy, c, r) {
                f(i, libm::sqrtf(d2) * res);
                n += 1;
            }
        }
    }
    n
}

/// Collect visible candidates into `out`. Returns `(written, total)`; if
/// `total > out.len()` the rest were not stored.
pub fn visible_candidates(
    grid: GridRef<'_>,
    camera: &Camera,
    pose: &Pose,
    out: &mut [VisibleCell],
) -> (usize, usize) {
    let mut written = 0;
    let total = for_each_visible(grid, camera, pose, |cell, rho| {
        if let Some(slot) = out.get_mut(written) {
            *slot = VisibleCell {
                cell: cell as u16,
                rho,
            };
            written += 1;
        }
    });
    (written, total)
}

/// Whether the segment from grid point (`sx`, `sy`) (in cell units) to the
/// centre of cell (`tc`, `tr`) reaches that cell through free cells only.
pub fn line_of_sight(grid: GridRef<'_>, sx: f32, sy: f32, tc: i32, tr: i32) -> bool {
    let dx = tc as f32 + 0.5 - sx;
    let dy = tr as f32 + 0.5 - sy;
    let mut c = libm::floorf(sx) as i32;
    let mut r = libm::floorf(sy) as i32;
    if c == tc && r == tr {
        return true;
    }
    let step_c = if dx > 0.0 { 1 } else { -1 };
    let step_r = if dy > 0.0 { 1 } else { -1 };
    let (mut t_max_x, t_delta_x) = if dx != 0.0 {
        let edge = if dx > 0.0 { (c + 1) as f32 } else { c as f32 };
        ((edge - sx) / dx, 1.0 / libm::fabsf(dx))
    } else {
        (f32::INFINITY, f32::INFINITY)
    };
    let (mut t_max_y, t_delta_y) = if dy != 0.0 {
        let edge = if dy > 0.0 { (r + 1) as f32 } else { r as f32 };
        ((edge - sy) / dy, 1.0 / libm::fabsf(dy))
    } else {
        (f32::INFINITY, f32::INFINITY)
    };
    let max_steps = (tc - c).abs() + (tr - r).abs() + 2;
    for _ in 0..max_steps {
        if t_max_x < t_max_y {
            c += step_c;
            t_max_x += t_delta_x;
        } else {
            r += step_r;
            t_max_y += t_delta_y;
        }
        if c == tc && r == tr {
            return true;
        }
        if !grid.is_free_at(c, r) {
            return false;
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::grid::CellState;
    use crate::map::grid::Grid;

    /// 12 x 7 room; an internal wall at col 6, rows 1..=3 (door at rows 4..=5).
    fn grid() -> Grid<84, 3> {
        let mut g = Grid::new(12, 7, 0.3, (0.0, 0.0)).unwrap();
        for c in 0..12 {
            g.set(c, 0, CellState::Occupied).unwrap();
            g.set(c, 6, CellState::Occupied).unwrap();
        }
        for r in 0..7 {
            g.set(0, r, CellState::Occupied).unwrap();
            g.set(11, r, CellState::Occupied).unwrap();
        }
        for r in 1..=3 {
            g.set(6, r, CellState::Occupied).unwrap();
        }
        g.derive(None).unwrap();
        g
    }

    #[test]
    fn walls_occlude() {
        let g = grid();
        let cam = Camera::default();
        // Robot at col 2, row 4 looking +x: sees wall cell (6,2), not (11,2).
        let (x, y) = g.center(g.index(2, 4).unwrap());
        let pose = Pose { x, y, yaw: 0.0 };
        let mut buf = [VisibleCell { cell: 0, rho: 0.0 }; 64];
        let (n, total) = visible_candidates(g.view(), &cam, &pose, &mut buf);
        assert_eq!(n, total);
        let seen = |col, row| {
            buf[..n]
                .iter()
                .any(|v| v.cell as usize == g.index(col, row).unwrap())
        };
        assert!(seen(6, 2));
        assert!(seen(6, 1));
        assert!(!seen(11, 2), "far wall behind the internal wall");
        assert!(!seen(0, 2), "behind the camera");
        assert!(seen(11, 5), "through the door");
        // rho is the distance to the cell centre.
        let v = buf[..n]
            .iter()
            .find(|v| v.cell as usize == g.index(6, 2).unwrap())
            .unwrap();
        assert!((v.rho - libm::sqrtf(20.0) * 0.3).abs() < 1e-5);
    }

    #[test]
    fn range_limits() {
        let g = grid();
        let cam = Camera {
            max_range: 0.7,
            ..Camera::default()
        };
        let (x, y) = g.center(g.index(2, 2).unwrap());
        let n = for_each_visible(g.view(), &cam, &Pose { x, y, yaw: 0.0 }, |_, rho| {
            assert!(rho <= 0.7)
        });
        assert_eq!(n, 0, "no candidate within 0.7 m ahead");
        let n = for_each_visible(
            g.view(),
            &cam,
            &Pose {
                x,
                y,
                yaw: -core::f32::consts::FRAC_PI_2,
            },
            |_, rho| assert!(rho <= 0.7),
        );
        assert!(n > 0, "floor wall below is close");
    }

    #[test]
    fn nothing_from_inside_a_wall_or_off_map() {
        let g = grid();
        let cam = Camera::default();
        assert_eq!(
            for_each_visible(
                g.view(),
                &cam,
                &Pose {
                    x: 0.1,
                    y: 0.1,
                    yaw: 0.0
                },
                |_, _| {}
            ),
            0
        );
        assert_eq!(
            for_each_visible(
                g.view(),
                &cam,
                &Pose {
                    x: -5.0,
                    y: 0.1,
                    yaw: 0.0
                },
                |_, _| {}
            ),
            0
        );
        assert_eq!(
            for_each_visible(
                g.view(),
                &cam,
                &Pose {
                    x: f32::NAN,
                    y: 0.1,
                    yaw: 0.0
                },
                |_, _| {}
            ),
            0
        );
    }

    proptest::proptest! {
        /// Every visible cell's centre is reached through free cells only, and
        /// the visible set never includes a non-candidate.
        #[test]
        fn visible_cells_are_unoccluded(col in 1i32..11, row in 1i32..6, yaw in -3.2f32..3.2) {
            let g = grid();
            let i = g.index(col, row).unwrap();
            proptest::prop_assume!(g.is_free(i));
            let (x, y) = g.center(i);
            let cam = Camera::default();
            for_each_visible(g.view(), &cam, &Pose { x, y, yaw }, |cell, _| {
                assert!(g.is_candidate(cell));
                // Dense-sample the segment: every sample before the last cell is free.
                let (tx, ty) = g.center(cell);
                for s in 1..200 {
                    let t = s as f32 / 200.0;
                    let p = (x + (tx - x) * t, y + (ty - y) * t);
                    let c = g.cell_at(p.0, p.1).unwrap();
                    if c == cell { break; }
                    // A sample exactly on a cell corner is in all four cells; the walk picks one.
                    let (fx, fy) = (p.0 / 0.3, p.1 / 0.3);
                    if (fx - libm::roundf(fx)).abs() < 1e-3 && (fy - libm::roundf(fy)).abs() < 1e-3 { continue; }
                    assert!(g.is_free(c), "sample in non-free cell {:?} before target {:?}", g.coords(c), g.coords(cell));
                }
            });
        }
    }
}
