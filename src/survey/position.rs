//! Positions along and across the strips.
//!
//! x = spacing × (strip − 1) (mirrored when the survey starts on the right). Along the strip,
//! either the study's pace rule, y = (t − t_start) × v (its l = (|g| − 1)/f · v), or — when the
//! strip length is known — each strip stretched between its start and its end, which absorbs a
//! pace that was steady but not the planned one. Zig-zag strips reverse direction.

use super::plan::Plan;
use serde::{Deserialize, Serialize};

/// How y is found along a strip.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PositionMode {
    /// Stretch between the ends when the length is known, pace otherwise.
    #[default]
    Auto,
    /// y = time since the strip started × pace.
    Pace,
    /// Each strip stretched between 0 and the planned length.
    Stretch,
}

/// A strip's walked duration is "cut short" below this share of the planned one.
pub const CUT_SHORT_FRACTION: f64 = 0.8;

/// Where one strip lies: its x, its direction and how its y was found.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StripGeometry {
    /// 0-based strip number in walking order.
    pub index: usize,
    pub x_m: f64,
    pub goes_up: bool,
    /// y of the first sample, m.
    pub y_start_m: f64,
    /// y of the last sample, m.
    pub y_end_m: f64,
    /// True when the strip was positioned by pace although stretching was asked for
    /// (it was cut short).
    pub cut_short: bool,
}

impl StripGeometry {
    /// y at time `t` for a strip that runs from `t0` to `t1`.
    #[inline]
    pub fn y_at(&self, t: f64, t0: f64, t1: f64) -> f64 {
        let span = t1 - t0;
        if span <= 0.0 {
            return self.y_start_m;
        }
        self.y_start_m + (self.y_end_m - self.y_start_m) * ((t - t0) / span)
    }
}

/// A source lost for less than this, s, is no span held still (a batch late, a sample or two
/// dropped): only an outage the walk screen could say "keep still" for counts.
pub const MIN_STILL_S: f64 = 0.5;

/// A span of sensor time the operator held still: the source was lost and the walk screen
/// said "keep still" until it was back. It is not walked, so it does not advance the position
/// along a strip (by pace or stretched between the ends).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StillSpan {
    pub from_t: f64,
    pub to_t: f64,
}

impl StillSpan {
    /// The span from the last sample before an outage to the first after it, when it is one
    /// ([`MIN_STILL_S`] or longer, finite, forwards).
    pub fn between(from_t: f64, to_t: f64) -> Option<StillSpan> {
        (from_t.is_finite() && to_t.is_finite() && to_t - from_t >= MIN_STILL_S)
            .then_some(StillSpan { from_t, to_t })
    }

    /// Seconds of it before `t`.
    fn before(&self, t: f64) -> f64 {
        (t.min(self.to_t) - self.from_t).max(0.0)
    }

    /// Seconds of it between `t0` and `t1`.
    pub fn within(&self, t0: f64, t1: f64) -> f64 {
        (self.before(t1) - self.before(t0)).max(0.0)
    }
}

/// The walking clock at `t`: `t` less the time held still before it (inside a span, its start).
/// Without spans it is `t` itself, to the bit.
#[inline]
pub fn walked_clock(t: f64, still: &[StillSpan]) -> f64 {
    if still.is_empty() {
        return t;
    }
    t - still.iter().map(|s| s.before(t)).sum::<f64>()
}

/// Lays out strip `index` that runs from `t0` to `t1`. `prev_end_y` is the y where the previous
/// strip ended (the study's rule for a down strip of unknown length starts it there).
pub fn strip_geometry(
    plan: &Plan,
    index: usize,
    t0: f64,
    t1: f64,
    mode: PositionMode,
    prev_end_y: Option<f64>,
) -> StripGeometry {
    let goes_up = plan.strip_goes_up(index);
    let walked = ((t1 - t0).max(0.0)) * plan.speed_m_s;
    let stretch_wanted = match mode {
        PositionMode::Pace => false,
        PositionMode::Stretch | PositionMode::Auto => plan.length_m.is_some(),
    };
    let cut_short = stretch_wanted
        && plan
            .length_m
            .is_some_and(|l| walked < CUT_SHORT_FRACTION * l);
    let stretch = stretch_wanted && !cut_short;
    let (y_start_m, y_end_m) = match (stretch, plan.length_m, goes_up) {
        (true, Some(l), true) => (0.0, l),
        (true, Some(l), false) => (l, 0.0),
        (_, Some(_), true) => (0.0, walked),
        (_, Some(l), false) => (l, l - walked),
        (_, None, true) => (0.0, walked),
        (_, None, false) => {
            let s = prev_end_y.unwrap_or(walked);
            (s, s - walked)
        }
    };
    StripGeometry {
        index,
        x_m: plan.strip_x_m(index),
        goes_up,
        y_start_m,
        y_end_m,
        cut_short,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::survey::plan::Plan;

    fn plan(length: Option<f64>) -> Plan {
        Plan {
            strips: 4,
            spacing_m: 0.5,
            length_m: length,
            speed_m_s: 1.0,
            rate_hz: 10.0,
            ..Plan::default()
        }
    }

    #[test]
    fn pace_rule_is_the_studys() {
        // 11 samples at 10 Hz and 1 m/s: l = (|g| − 1)/f · v = 1 m.
        let p = plan(None);
        let g = strip_geometry(&p, 0, 0.0, 1.0, PositionMode::Auto, None);
        assert_eq!((g.y_start_m, g.y_end_m, g.x_m), (0.0, 1.0, 0.0));
        let g2 = strip_geometry(&p, 1, 5.0, 5.9, PositionMode::Auto, Some(1.0));
        assert!(!g2.goes_up);
        assert_eq!(g2.x_m, 0.5);
        assert!((g2.y_end_m - 0.1).abs() < 1e-12);
    }

    #[test]
    fn stretch_between_ends_and_cut_short() {
        let p = plan(Some(20.0));
        let g = strip_geometry(&p, 1, 0.0, 22.0, PositionMode::Auto, None);
        assert_eq!((g.y_start_m, g.y_end_m), (20.0, 0.0));
        assert_eq!(g.y_at(11.0, 0.0, 22.0), 10.0);
        let short = strip_geometry(&p, 2, 0.0, 8.0, PositionMode::Auto, None);
        assert!(short.cut_short);
        assert_eq!((short.y_start_m, short.y_end_m), (0.0, 8.0));
        let pace = strip_geometry(&p, 1, 0.0, 18.0, PositionMode::Pace, None);
        assert_eq!((pace.y_start_m, pace.y_end_m), (20.0, 2.0));
    }

    #[test]
    fn time_held_still_is_not_walked() {
        let still = [StillSpan::between(10.0, 16.0).unwrap()];
        assert_eq!(walked_clock(5.0, &still), 5.0);
        assert_eq!(walked_clock(12.0, &still), 10.0);
        assert_eq!(walked_clock(20.0, &still), 14.0);
        assert_eq!(still[0].within(0.0, 30.0), 6.0);
        assert_eq!(still[0].within(12.0, 30.0), 4.0);
        assert_eq!(walked_clock(7.25, &[]), 7.25);
        assert!(
            StillSpan::between(1.0, 1.2).is_none(),
            "a late batch is no outage"
        );
    }
}
