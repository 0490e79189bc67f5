//! Motion primitives (Sec. IV-A) and steering toward a waypoint.
//!
//! Primitives are Habitat ObjectNav's: `move_forward` 0.25 m, `turn_left` and
//! `turn_right` 30°. Path following turns toward the next waypoint until the
//! heading error is at most half a turn step, then moves forward.

use crate::map::pose::{wrap_angle, Pose};

/// A motion primitive.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Primitive {
    /// Move `forward_step` along the heading.
    MoveForward,
    /// Rotate `turn_step` counter-clockwise.
    TurnLeft,
    /// Rotate `turn_step` clockwise.
    TurnRight,
}

impl Primitive {
    /// All primitives, in RWS's sampling order (an iteration order only: the
    /// wire has its own codes, [`crate::wire::primitive_code`]).
    pub const ALL: [Primitive; 3] = [
        Primitive::MoveForward,
        Primitive::TurnLeft,
        Primitive::TurnRight,
    ];
}

/// Step sizes.
#[derive(Clone, Copy, PartialEq, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct MotionConfig {
    /// Metres per `move_forward`. Default 0.25.
    pub forward_step: f32,
    /// Radians per turn. Default 30°.
    pub turn_step: f32,
}

impl MotionConfig {
    /// The defaults: the paper's values where it gives them (see the
    /// fields). A `const`, so that firmware statics can be built at compile
    /// time.
    pub const DEFAULT: Self = Self {
        forward_step: 0.25,
        turn_step: core::f32::consts::PI / 6.0,
    };
}

impl Default for MotionConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl MotionConfig {
    /// Whether both steps are finite and positive.
    pub fn is_valid(&self) -> bool {
        self.forward_step.is_finite()
            && self.forward_step > 0.0
            && self.turn_step.is_finite()
            && self.turn_step > 0.0
    }
}

/// The pose after a primitive, ignoring collisions.
pub fn apply(pose: &Pose, p: Primitive, cfg: &MotionConfig) -> Pose {
    match p {
        Primitive::MoveForward => Pose {
            x: pose.x + cfg.forward_step * libm::cosf(pose.yaw),
            y: pose.y + cfg.forward_step * libm::sinf(pose.yaw),
            yaw: pose.yaw,
        },
        Primitive::TurnLeft => Pose {
            yaw: wrap_angle(pose.yaw + cfg.turn_step),
            ..*pose
        },
        Primitive::TurnRight => Pose {
            yaw: wrap_angle(pose.yaw - cfg.turn_step),
            ..*pose
        },
    }
}

/// The primitive that steers `pose` toward world point `to`.
pub fn steer(pose: &Pose, to: (f32, f32), cfg: &MotionConfig) -> Primitive {
    let err = wrap_angle(libm::atan2f(to.1 - pose.y, to.0 - pose.x) - pose.yaw);
    if err > 0.5 * cfg.turn_step {
        Primitive::TurnLeft
    } else if err < -0.5 * cfg.turn_step {
        Primitive::TurnRight
    } else {
        Primitive::MoveForward
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steer_turns_then_moves() {
        let cfg = MotionConfig::default();
        let mut p = Pose {
            x: 0.0,
            y: 0.0,
            yaw: 0.0,
        };
        let goal = (0.0, 1.0); // 90° to the left
        let mut turns = 0;
        while steer(&p, goal, &cfg) != Primitive::MoveForward {
            assert_eq!(steer(&p, goal, &cfg), Primitive::TurnLeft);
            p = apply(&p, Primitive::TurnLeft, &cfg);
            turns += 1;
            assert!(turns < 10);
        }
        assert_eq!(turns, 3);
        let q = apply(&p, Primitive::MoveForward, &cfg);
        assert!((q.y - 0.25).abs() < 1e-5 && q.x.abs() < 1e-5);
        assert_eq!(steer(&p, (0.0, -1.0), &cfg), Primitive::TurnRight);
    }
}
