//! The robot pose in the world (map) frame, and angle wrapping.

/// Robot pose in the world frame: position (m) and yaw (rad).
#[derive(Clone, Copy, PartialEq, Debug, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Pose {
    /// World x, metres.
    pub x: f32,
    /// World y, metres.
    pub y: f32,
    /// Heading, radians, counter-clockwise from world x.
    pub yaw: f32,
}

impl Pose {
    /// Whether every field is finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.yaw.is_finite()
    }
}

/// Wrap an angle to `(-π, π]`.
pub fn wrap_angle(a: f32) -> f32 {
    use core::f32::consts::PI;
    if !a.is_finite() {
        return 0.0;
    }
    let mut r = libm::fmodf(a + PI, 2.0 * PI);
    if r < 0.0 {
        r += 2.0 * PI;
    }
    let out = r - PI;
    if out <= -PI {
        PI
    } else {
        out
    }
}
