//! The look-around at a reached goal (beyond the paper, which only looks
//! along the path; [`SearchConfig::look_around`](super::SearchConfig::look_around)):
//! turn in place while a turn brings never-observed candidate cells into
//! view, at most a full circle.

use super::Searcher;
use crate::map::pose::Pose;
use crate::motion::Primitive;
use crate::perception::visibility::for_each_visible;
use crate::policy::Policy;

impl<P, const K: usize, const N: usize, const W: usize, const C: usize, const M: usize>
    Searcher<P, K, N, W, C, M>
where
    P: Policy<K>,
{
    /// Never-observed candidate cells the camera would see from `pose`.
    pub(super) fn unseen_in_view(&self, pose: &Pose) -> usize {
        let belief = self.belief.view();
        let mut n = 0;
        for_each_visible(
            self.grid.view(),
            &self.cfg.perception.camera,
            pose,
            |c, _| {
                if belief.entropy(c) > Self::UNSEEN_ENTROPY {
                    n += 1;
                }
            },
        );
        n
    }

    /// Start a look-around at a reached goal: the turn direction with more
    /// never-observed cells a quarter turn away, and turns for a full circle
    /// (the field of view covers the last quarter). `None` if nothing around
    /// is unseen.
    pub(super) fn scan_start(&self, pose: &Pose) -> Option<(u8, Primitive)> {
        let quarter = core::f32::consts::FRAC_PI_2;
        let at = |dyaw: f32| {
            self.unseen_in_view(&Pose {
                yaw: pose.yaw + dyaw,
                ..*pose
            })
        };
        let (left, right, back) = (at(quarter), at(-quarter), at(2.0 * quarter));
        if left + right + back == 0 {
            return None;
        }
        let turn = if left >= right {
            Primitive::TurnLeft
        } else {
            Primitive::TurnRight
        };
        let step = self.cfg.motion.turn_step;
        let turns = if step > 0.0 {
            libm::ceilf(3.0 * quarter / step).clamp(1.0, 24.0) as u8
        } else {
            0
        };
        (turns > 0).then_some((turns, turn))
    }

    /// Whether turning `turn`-wise from `pose` still brings never-observed
    /// cells into view (a quarter, a half or three quarters round).
    pub(super) fn unseen_ahead(&self, pose: &Pose, turn: Primitive) -> bool {
        let sign = if turn == Primitive::TurnLeft {
            1.0
        } else {
            -1.0
        };
        let quarter = core::f32::consts::FRAC_PI_2;
        (1..=3).any(|q| {
            let p = Pose {
                yaw: pose.yaw + sign * q as f32 * quarter,
                ..*pose
            };
            self.unseen_in_view(&p) > 0
        })
    }
}
