//! The survey walk as the simulated operator does it: the plan's geometry
//! ([`crate::survey::plan::Plan`], the same the survey pipeline maps by) with a person's
//! imperfections ([`Walker`]), and the segments of motion that walk it.

use super::segment::{Segment, Timing};
use super::{Motion, OrientationState, Tail, dist};
use crate::sim::error::{SimError, check_non_negative, check_positive};
use crate::survey::plan::{Pattern, Plan};
use nalgebra::{Unit, UnitQuaternion, Vector3};
use rand::Rng;
use rand::rngs::SmallRng;
use std::f64::consts::PI;

/// Seconds of idle before the first strip and after the last.
const LEAD_IN_S: f64 = 3.0;
/// A pause in idle before turning to scan, s.
const IDLE_PAUSE_S: f64 = 0.5;
/// A hand turns the sensor at most this fast when getting ready, rad/s.
const READY_TURN_RATE_RAD_S: f64 = PI / 2.0;

/// A survey as the simulated operator walks it: the plan's geometry, and the pace, hand and
/// turns of a person. Strips run along y (north); strip `i` (0-based) lies where
/// [`Plan::strip_x_m`] puts it and runs the way [`Plan::strip_goes_up`] says.
#[derive(Clone, Debug, PartialEq)]
pub struct Walker {
    /// Strips, spacing, length (the simulator needs one), pace, pattern and start corner. The
    /// plan's `rate_hz` is the survey's business; the simulator samples at its sensor's rate.
    pub plan: Plan,
    /// Pace variation, fraction: each strip's mean pace within ±jitter of the plan's
    /// `speed_m_s`, and the pace along a strip varies by about as much again.
    pub pace_jitter: f64,
    /// Hand wobble, rms degrees about each axis.
    pub wobble_deg: f64,
    /// Time of a 180° turn between scan and idle, s (each turn varies by ±20 %).
    pub turn_s: f64,
    /// Azimuth of the sensor's x axis in the scan orientation, degrees clockwise from north.
    /// 270° is the study's "edge heading left" when walking the first strip north.
    pub scan_azimuth_deg: f64,
    /// Height of the sensor above the plane the target depths are measured from, m.
    pub sensor_height_m: f64,
}

impl Default for Walker {
    /// The example site ([`Plan::example_site`]) walked by a careful person.
    fn default() -> Self {
        Walker {
            plan: Plan::example_site(),
            pace_jitter: 0.05,
            wobble_deg: 1.5,
            turn_s: 1.5,
            scan_azimuth_deg: 270.0,
            sensor_height_m: 0.0,
        }
    }
}

impl Walker {
    /// The plan walked by the default operator (pace jitter, wobble and turns of
    /// [`Walker::default`]).
    pub fn new(plan: Plan) -> Walker {
        Walker {
            plan,
            ..Walker::default()
        }
    }

    /// Checks the plan (its error names the field) and the operator's figures.
    pub fn validate(&self) -> Result<(), SimError> {
        self.plan.validate()?;
        if self.plan.length_m.is_none() {
            return Err(SimError::invalid(
                "length_m",
                "the simulated walk needs a strip length",
            ));
        }
        if !(self.pace_jitter.is_finite() && (0.0..0.5).contains(&self.pace_jitter)) {
            return Err(SimError::invalid(
                "pace_jitter",
                format!("must be from 0 to below 0.5, got {}", self.pace_jitter),
            ));
        }
        check_non_negative("wobble_deg", self.wobble_deg)?;
        check_positive("turn_s", self.turn_s)?;
        for (name, v) in [
            ("scan_azimuth_deg", self.scan_azimuth_deg),
            ("sensor_height_m", self.sensor_height_m),
        ] {
            if !v.is_finite() {
                return Err(SimError::invalid(name, format!("must be finite, got {v}")));
            }
        }
        Ok(())
    }

    /// The sensor held level with its x axis at the scan azimuth.
    pub fn scan_orientation(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_axis_angle(
            &Vector3::z_axis(),
            (90.0 - self.scan_azimuth_deg).to_radians(),
        )
    }

    /// The scan orientation turned 180° about the vertical.
    pub fn idle_orientation(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), PI) * self.scan_orientation()
    }

    /// Length of every strip, m (0 without one, which [`Walker::validate`] refuses).
    pub fn strip_length_m(&self) -> f64 {
        self.plan.length_m.unwrap_or(0.0)
    }

    /// Where the sensor starts and ends strip `index` (0-based), m.
    pub fn strip_ends_m(&self, index: usize) -> ([f64; 3], [f64; 3]) {
        let x = self.plan.strip_x_m(index);
        let (bottom, top) = (
            [x, 0.0, self.sensor_height_m],
            [x, self.strip_length_m(), self.sensor_height_m],
        );
        if self.plan.strip_goes_up(index) {
            (bottom, top)
        } else {
            (top, bottom)
        }
    }
}

impl Motion {
    /// The survey walk of `walk`, starting idle at the first strip's start.
    pub fn survey(analog_rate_hz: f64, walk: &Walker, rng: SmallRng) -> Motion {
        let start = walk.strip_ends_m(0).0;
        let mut m = Motion::resting(
            analog_rate_hz,
            walk.idle_orientation(),
            start,
            walk.wobble_deg,
            rng,
        );
        m.queue.clear();
        m.tail = Tail::Hold(OrientationState::Idle);
        m.plan_walk(0.0, walk.idle_orientation(), start, walk);
        m
    }

    /// From `t_s` on, walk `walk`; returns when the walk will end.
    pub fn walk_from(&mut self, t_s: f64, walk: &Walker) -> f64 {
        let (cut, q, p) = self.cut_point(t_s);
        self.truncate_at(cut);
        self.tail = Tail::Hold(OrientationState::Static);
        self.plan_walk(cut, q, p, walk)
    }

    /// Appends the segments of a walk starting at `t0_s` from orientation `q` at `p`; returns
    /// the time the walk ends (after the final idle hold).
    fn plan_walk(&mut self, t0_s: f64, q: UnitQuaternion<f64>, p: [f64; 3], walk: &Walker) -> f64 {
        let scan = walk.scan_orientation();
        let idle = walk.idle_orientation();
        let mut t = t0_s;
        let start = walk.strip_ends_m(0).0;
        // Get ready: turn to idle and go to the first strip's start.
        let distance = dist(p, start);
        let angle = q.angle_to(&idle);
        if angle > 1e-6 || distance > 1e-6 {
            let d = (angle / READY_TURN_RATE_RAD_S)
                .max(distance / walk.plan.speed_m_s)
                .max(1.0);
            let mut s = Segment::turn(t, d, q, idle, p, OrientationState::Turning).handheld(true);
            s.p1 = start;
            self.queue.push_back(s);
            t += d;
        }
        self.push_hold(&mut t, LEAD_IN_S, idle, start, OrientationState::Idle);
        let strips = walk.plan.strips;
        let speed_m_s = walk.plan.speed_m_s;
        for i in 0..strips {
            let (a, b) = walk.strip_ends_m(i);
            self.push_turn(&mut t, walk, idle, scan, a);
            let pace = speed_m_s * (1.0 + walk.pace_jitter * self.rng.random_range(-1.0..=1.0));
            let c = walk.pace_jitter * self.rng.random_range(-1.0..=1.0);
            let walk_s = walk.strip_length_m() / pace;
            let mut s = Segment::hold(t, scan, a, OrientationState::Scan)
                .with_duration(walk_s)
                .handheld(true);
            s.p1 = b;
            s.timing = Timing::Paced { c };
            // The truth file numbers strips from 1 (0: not on a strip); the plan caps the count
            // far below u32::MAX.
            s.strip = (i + 1) as u32;
            self.queue.push_back(s);
            t += walk_s;
            self.push_turn(&mut t, walk, scan, idle, b);
            if i + 1 < strips {
                let next = walk.strip_ends_m(i + 1).0;
                let step_s = match walk.plan.pattern {
                    Pattern::ZigZag => (1.5 * walk.plan.spacing_m / speed_m_s).max(1.0),
                    Pattern::Parallel => dist(b, next) / speed_m_s,
                };
                let mut s = Segment::hold(t, idle, b, OrientationState::Idle)
                    .with_duration(step_s)
                    .handheld(true);
                s.p1 = next;
                self.queue.push_back(s);
                t += step_s;
                self.push_hold(&mut t, IDLE_PAUSE_S, idle, next, OrientationState::Idle);
            }
        }
        let end = walk.strip_ends_m(strips.saturating_sub(1)).1;
        self.push_hold(&mut t, LEAD_IN_S, idle, end, OrientationState::Idle);
        t
    }

    fn push_hold(
        &mut self,
        t: &mut f64,
        duration_s: f64,
        q: UnitQuaternion<f64>,
        p: [f64; 3],
        state: OrientationState,
    ) {
        self.queue.push_back(
            Segment::hold(*t, q, p, state)
                .with_duration(duration_s)
                .handheld(true),
        );
        *t += duration_s;
    }

    /// A 180° turn about the vertical from `from` to `to` (the hand turns the same way each
    /// time, as people do), lasting the plan's turn time ±20 %.
    fn push_turn(
        &mut self,
        t: &mut f64,
        walk: &Walker,
        from: UnitQuaternion<f64>,
        to: UnitQuaternion<f64>,
        p: [f64; 3],
    ) {
        let d = walk.turn_s * self.rng.random_range(0.8..=1.2);
        let axis = Unit::new_normalize(from.inverse_transform_vector(&Vector3::z()));
        let mut s = Segment::turn(*t, d, from, to, p, OrientationState::Turning).handheld(true);
        s.axis = axis;
        s.angle_rad = PI;
        self.queue.push_back(s);
        *t += d;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::survey::plan::StartCorner;

    #[test]
    fn strip_ends_follow_the_plans_corner_and_pattern() {
        let w = Walker {
            sensor_height_m: 0.2,
            ..Walker::new(Plan {
                strips: 3,
                spacing_m: 2.0,
                length_m: Some(5.0),
                ..Plan::example_site()
            })
        };
        assert_eq!(w.strip_ends_m(0), ([0.0, 0.0, 0.2], [0.0, 5.0, 0.2]));
        assert_eq!(w.strip_ends_m(1), ([2.0, 5.0, 0.2], [2.0, 0.0, 0.2]));
        assert_eq!(w.strip_ends_m(2), ([4.0, 0.0, 0.2], [4.0, 5.0, 0.2]));
        let w = Walker::new(Plan {
            start: StartCorner::TopRight,
            pattern: Pattern::Parallel,
            ..w.plan
        });
        assert_eq!(w.strip_ends_m(0), ([4.0, 5.0, 0.0], [4.0, 0.0, 0.0]));
        assert_eq!(w.strip_ends_m(2), ([0.0, 5.0, 0.0], [0.0, 0.0, 0.0]));
    }

    #[test]
    fn validation_names_the_field_of_the_plan_or_the_operator() {
        let field = |w: Walker| match w.validate() {
            Err(SimError::Invalid { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        Walker::default().validate().unwrap();
        let no_length = Walker::new(Plan {
            length_m: None,
            ..Plan::example_site()
        });
        assert_eq!(field(no_length), "length_m");
        let too_many = Walker::new(Plan {
            strips: 10_001,
            ..Plan::example_site()
        });
        assert_eq!(field(too_many), "strips");
        let too_fast = Walker::new(Plan {
            speed_m_s: -1.0,
            ..Plan::example_site()
        });
        assert_eq!(field(too_fast), "speed_m_s");
        let shaky = Walker {
            pace_jitter: 0.7,
            ..Walker::default()
        };
        assert_eq!(field(shaky), "pace_jitter");
    }
}
