//! One smooth piece of the sensor's motion: a hold, a turn or a walk, with minimum-jerk
//! timing so the angular velocity is continuous and zero at each way-point.

use super::state::OrientationState;
use crate::numeric::min_jerk;
use nalgebra::{Unit, UnitQuaternion, Vector3};

/// How a segment's position moves from start to end.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Timing {
    /// Smooth start and stop (a side-step while turning).
    MinJerk,
    /// A walk whose pace varies: d(τ) = τ + c·τ(1−τ)(1−2τ), monotone for −1 < c < 2.
    Paced { c: f64 },
    /// Constant rate from start to end, turn and position alike (the study's "linearly spaced
    /// points" between two random orientations: the angular velocity jumps at each one).
    Linear,
}

/// One smooth piece of motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Segment {
    pub(super) t0_s: f64,
    /// Length of the segment's timing, s.
    pub(super) duration_s: f64,
    /// When the segment stops being active: its end, or earlier when a new activity cut it.
    pub(super) until_s: f64,
    pub(super) q0: UnitQuaternion<f64>,
    /// Rotation during the segment, about a sensor-frame axis.
    pub(super) axis: Unit<Vector3<f64>>,
    pub(super) angle_rad: f64,
    pub(super) p0: [f64; 3],
    pub(super) p1: [f64; 3],
    pub(super) timing: Timing,
    pub(super) state: OrientationState,
    pub(super) strip: u32,
    /// Held in a hand (wobbles) rather than spun or resting on a table.
    pub(super) handheld: bool,
}

impl Segment {
    pub(super) fn hold(
        t0_s: f64,
        q: UnitQuaternion<f64>,
        p: [f64; 3],
        state: OrientationState,
    ) -> Segment {
        Segment {
            t0_s,
            duration_s: f64::INFINITY,
            until_s: f64::INFINITY,
            q0: q,
            axis: Vector3::z_axis(),
            angle_rad: 0.0,
            p0: p,
            p1: p,
            timing: Timing::MinJerk,
            state,
            strip: 0,
            handheld: false,
        }
    }

    pub(super) fn with_duration(mut self, duration_s: f64) -> Segment {
        self.duration_s = duration_s;
        self.until_s = self.t0_s + duration_s;
        self
    }

    pub(super) fn handheld(mut self, yes: bool) -> Segment {
        self.handheld = yes;
        self
    }

    /// A rotation from `q0` to `q1` (the shorter way) over `duration_s`.
    pub(super) fn turn(
        t0_s: f64,
        duration_s: f64,
        q0: UnitQuaternion<f64>,
        q1: UnitQuaternion<f64>,
        p: [f64; 3],
        state: OrientationState,
    ) -> Segment {
        let (axis, angle_rad) = (q0.inverse() * q1)
            .axis_angle()
            .unwrap_or((Vector3::z_axis(), 0.0));
        Segment {
            axis,
            angle_rad,
            ..Segment::hold(t0_s, q0, p, state).with_duration(duration_s)
        }
    }

    pub(super) fn end_s(&self) -> f64 {
        self.until_s
    }

    pub(super) fn progress(&self, t_s: f64) -> f64 {
        if self.duration_s.is_finite() && self.duration_s > 0.0 {
            ((t_s - self.t0_s) / self.duration_s).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }

    /// Orientation and position at `t_s` (clamped to the segment).
    #[inline]
    pub(super) fn at(&self, t_s: f64) -> (UnitQuaternion<f64>, [f64; 3]) {
        let tau = self.progress(t_s);
        // A turn is smooth unless the segment is linear; a paced walk never turns.
        let turned = match self.timing {
            Timing::Linear => tau,
            Timing::MinJerk | Timing::Paced { .. } => min_jerk(tau),
        };
        let q = if self.angle_rad == 0.0 {
            self.q0
        } else {
            self.q0 * UnitQuaternion::from_axis_angle(&self.axis, self.angle_rad * turned)
        };
        let d = match self.timing {
            Timing::MinJerk => min_jerk(tau),
            Timing::Paced { c } => tau + c * tau * (1.0 - tau) * (1.0 - 2.0 * tau),
            Timing::Linear => tau,
        };
        let p = std::array::from_fn(|i| self.p0[i] + (self.p1[i] - self.p0[i]) * d);
        (q, p)
    }

    /// Pose at the segment's end.
    pub(super) fn end(&self) -> (UnitQuaternion<f64>, [f64; 3]) {
        self.at(self.end_s())
    }

    pub(super) fn is_turning_at(&self, t_s: f64) -> bool {
        self.angle_rad != 0.0 && t_s < self.end_s()
    }
}
