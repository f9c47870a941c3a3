//! The survey walk as the simulated operator does it: the plan's geometry
//! ([`crate::survey::plan::Plan`], the same the survey pipeline maps by) with a person's
//! imperfections. `Motion::survey` and `Motion::walk_from` turn it into segments.

use crate::sim::error::{SimError, check_non_negative, check_positive};
use crate::survey::plan::Plan;
use nalgebra::{UnitQuaternion, Vector3};
use std::f64::consts::PI;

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
    /// The strip (0-based) the walk begins at: 0 for a whole walk; later to walk the rest of a
    /// plan again (after an undone strip, or when a walk is resumed).
    pub first_strip: usize,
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
            first_strip: 0,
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
                return Err(SimError::invalid(
                    name,
                    format!("must be finite, got {}", crate::echo::Num(v)),
                ));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::survey::plan::{Pattern, StartCorner};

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
