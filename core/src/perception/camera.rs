//! Pinhole camera geometry (Sec. III-A): a detection's box-centre pixel and its
//! depth become a 3-D point in the camera frame, then a world point through the
//! camera mount and the robot pose `P_t`.
//!
//! Frames:
//! - camera: `x` right, `y` down, `z` forward (optical axis);
//! - robot: `x` forward, `y` left, `z` up, origin on the floor under the robot
//!   centre;
//! - world: the map frame, yaw counter-clockwise from world `x`.
//!
//! Depth is z-depth along the optical axis, as a depth image (Habitat's
//! included) reports it. The camera looks horizontally (no pitch), along the
//! robot's heading.

use crate::map::pose::Pose;

/// Image geometry of a pinhole camera with square pixels and the principal
/// point at the image centre.
#[derive(Clone, Copy, PartialEq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Intrinsics {
    /// Horizontal field of view, radians. Default 90° (Sec. IV-A).
    pub hfov: f32,
    /// Image width, pixels. Default 1024 (Sec. IV-A).
    pub width: u16,
    /// Image height, pixels. Default 576 (Sec. IV-A).
    pub height: u16,
}

impl Intrinsics {
    /// The defaults: the paper's values where it gives them (see the
    /// fields). A `const`, so that firmware statics can be built at compile
    /// time.
    pub const DEFAULT: Self = Self {
        hfov: core::f32::consts::FRAC_PI_2,
        width: 1024,
        height: 576,
    };
}

impl Default for Intrinsics {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl Intrinsics {
    /// Focal length in pixels: `f = (W/2) / tan(hfov/2)`.
    pub fn focal(&self) -> f32 {
        0.5 * self.width as f32 / libm::tanf(0.5 * self.hfov)
    }
    /// Principal point `(c_x, c_y)`, the image centre.
    pub fn principal(&self) -> (f32, f32) {
        (0.5 * self.width as f32, 0.5 * self.height as f32)
    }
    /// Whether the parameters make a camera (positive size, 0 < hfov < π).
    pub fn is_valid(&self) -> bool {
        self.width > 0
            && self.height > 0
            && self.hfov.is_finite()
            && self.hfov > 0.0
            && self.hfov < core::f32::consts::PI
    }
}

/// Where the camera sits on the robot, in the robot frame (metres).
#[derive(Clone, Copy, PartialEq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct CameraMount {
    /// Forward offset from the robot centre.
    pub forward: f32,
    /// Leftward offset from the robot centre.
    pub left: f32,
    /// Height above the floor. Default 0.88 m, Habitat's ObjectNav sensor
    /// height for a 1.0 m robot (Sec. IV-A gives the robot height).
    pub height: f32,
}

impl CameraMount {
    /// The defaults: the paper's values where it gives them (see the
    /// fields). A `const`, so that firmware statics can be built at compile
    /// time.
    pub const DEFAULT: Self = Self {
        forward: 0.0,
        left: 0.0,
        height: 0.88,
    };
}

impl Default for CameraMount {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Why a pixel could not be projected.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ProjectionError {
    /// Depth is NaN, infinite, zero or negative.
    BadDepth,
    /// The pixel is NaN or outside `[0, width) × [0, height)`.
    PixelOutsideImage,
    /// The pose is not finite.
    BadPose,
}

impl core::fmt::Display for ProjectionError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            ProjectionError::BadDepth => "depth is not a finite positive number",
            ProjectionError::PixelOutsideImage => "the pixel is outside the image",
            ProjectionError::BadPose => "the pose is not finite",
        })
    }
}

impl core::error::Error for ProjectionError {}

/// A camera: intrinsics, mount, and the range beyond which it reports nothing.
#[derive(Clone, Copy, PartialEq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Camera {
    /// Image geometry.
    pub intrinsics: Intrinsics,
    /// Mount on the robot.
    pub mount: CameraMount,
    /// Maximum range for visibility and detections, metres. Default 5.0 m: a
    /// 1024-px YOLO sees a laptop-sized object (~0.35 m) at 5 m as ~36 px,
    /// about the smallest box it detects reliably; the paper states no range.
    pub max_range: f32,
}

impl Camera {
    /// The defaults: the paper's values where it gives them (see the
    /// fields). A `const`, so that firmware statics can be built at compile
    /// time.
    pub const DEFAULT: Self = Self {
        intrinsics: Intrinsics::DEFAULT,
        mount: CameraMount::DEFAULT,
        max_range: 5.0,
    };
}

impl Default for Camera {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl Camera {
    /// World (x, y) of the camera centre for a robot pose.
    pub fn position(&self, pose: &Pose) -> (f32, f32) {
        let (s, c) = (libm::sinf(pose.yaw), libm::cosf(pose.yaw));
        (
            pose.x + c * self.mount.forward - s * self.mount.left,
            pose.y + s * self.mount.forward + c * self.mount.left,
        )
    }

    /// Back-project pixel (`u`, `v`) at z-depth `depth` to a world point
    /// `(x, y, z)`:
    /// `X_c = (u - c_x) d / f`, `Y_c = (v - c_y) d / f`, `Z_c = d`, then
    /// robot frame `(Z_c + fwd, -X_c + left, -Y_c + h)`, then rotate by yaw and
    /// translate by the pose.
    pub fn pixel_to_world(
        &self,
        pose: &Pose,
        u: f32,
        v: f32,
        depth: f32,
    ) -> Result<(f32, f32, f32), ProjectionError> {
        if !pose.is_finite() {
            return Err(ProjectionError::BadPose);
        }
        if !(depth.is_finite() && depth > 0.0) {
            return Err(ProjectionError::BadDepth);
        }
        let iw = self.intrinsics.width as f32;
        let ih = self.intrinsics.height as f32;
        if !(u >= 0.0 && u < iw && v >= 0.0 && v < ih) {
            return Err(ProjectionError::PixelOutsideImage);
        }
        let f = self.intrinsics.focal();
        let (cx, cy) = self.intrinsics.principal();
        let xc = (u - cx) * depth / f;
        let yc = (v - cy) * depth / f;
        let xr = depth + self.mount.forward;
        let yr = -xc + self.mount.left;
        let zr = -yc + self.mount.height;
        let (s, c) = (libm::sinf(pose.yaw), libm::cosf(pose.yaw));
        Ok((pose.x + c * xr - s * yr, pose.y + s * xr + c * yr, zr))
    }

    /// Project a world point to `(u, v, depth)`, or `None` if it is behind the
    /// camera or outside the image.
    pub fn world_to_pixel(&self, pose: &Pose, p: (f32, f32, f32)) -> Option<(f32, f32, f32)> {
        let (s, c) = (libm::sinf(pose.yaw), libm::cosf(pose.yaw));
        let (dx, dy) = (p.0 - pose.x, p.1 - pose.y);
        let xr = c * dx + s * dy - self.mount.forward;
        let yr = -s * dx + c * dy - self.mount.left;
        let zr = p.2 - self.mount.height;
        if !(xr > 1e-6) {
            return None;
        }
        let f = self.intrinsics.focal();
        let (cx, cy) = self.intrinsics.principal();
        let u = cx + f * (-yr) / xr;
        let v = cy + f * (-zr) / xr;
        let iw = self.intrinsics.width as f32;
        let ih = self.intrinsics.height as f32;
        if u >= 0.0 && u < iw && v >= 0.0 && v < ih {
            Some((u, v, xr))
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::pose::wrap_angle;
    use proptest::prelude::*;

    #[test]
    fn focal_for_90_degrees() {
        let i = Intrinsics::default();
        assert!((i.focal() - 512.0).abs() < 1e-3);
    }

    #[test]
    fn centre_pixel_is_straight_ahead() {
        let cam = Camera::default();
        let pose = Pose {
            x: 1.0,
            y: 2.0,
            yaw: core::f32::consts::FRAC_PI_2,
        };
        let (x, y, z) = cam.pixel_to_world(&pose, 512.0, 288.0, 2.0).unwrap();
        assert!((x - 1.0).abs() < 1e-5 && (y - 4.0).abs() < 1e-5 && (z - 0.88).abs() < 1e-5);
        // A pixel left of centre lands to the robot's left (towards -x here).
        let (x2, _, _) = cam.pixel_to_world(&pose, 100.0, 288.0, 2.0).unwrap();
        assert!(x2 < 1.0);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let cam = Camera::default();
        let p = Pose::default();
        assert_eq!(
            cam.pixel_to_world(&p, 1.0, 1.0, 0.0),
            Err(ProjectionError::BadDepth)
        );
        assert_eq!(
            cam.pixel_to_world(&p, 1.0, 1.0, f32::NAN),
            Err(ProjectionError::BadDepth)
        );
        assert_eq!(
            cam.pixel_to_world(&p, 1024.0, 1.0, 1.0),
            Err(ProjectionError::PixelOutsideImage)
        );
        assert_eq!(
            cam.pixel_to_world(&p, f32::NAN, 1.0, 1.0),
            Err(ProjectionError::PixelOutsideImage)
        );
        let bad = Pose {
            x: f32::INFINITY,
            ..p
        };
        assert_eq!(
            cam.pixel_to_world(&bad, 1.0, 1.0, 1.0),
            Err(ProjectionError::BadPose)
        );
    }

    #[test]
    fn wrap() {
        use core::f32::consts::PI;
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-5);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-6);
        assert!((wrap_angle(2.0 * PI + 0.25) - 0.25).abs() < 1e-5);
    }

    proptest! {
        /// A synthetic 3-D point in view projects to a pixel and back to itself.
        #[test]
        fn project_and_back(
            px in -5.0f32..5.0, py in -5.0f32..5.0, yaw in -3.1f32..3.1,
            range in 0.3f32..5.0, bearing in -0.7f32..0.7, z in 0.2f32..1.5,
            fwd in -0.1f32..0.2, left in -0.1f32..0.1,
        ) {
            let cam = Camera { mount: CameraMount { forward: fwd, left, height: 0.88 }, ..Camera::default() };
            let pose = Pose { x: px, y: py, yaw };
            let (cx, cy) = cam.position(&pose);
            let a = yaw + bearing;
            let p = (cx + range * libm::cosf(a), cy + range * libm::sinf(a), z);
            if let Some((u, v, d)) = cam.world_to_pixel(&pose, p) {
                let (x, y, zz) = cam.pixel_to_world(&pose, u, v, d).unwrap();
                prop_assert!((x - p.0).abs() < 1e-3 && (y - p.1).abs() < 1e-3 && (zz - p.2).abs() < 1e-3);
            }
        }
    }
}
