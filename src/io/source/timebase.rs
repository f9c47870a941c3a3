//! One increasing time base for a source's samples. A sensor that sends its own `t` and is
//! power-cycled (unplugged and plugged back in) starts again at 0: written as sent, the
//! session's clock would run backwards and every reader after it (resume, `map SESSION`)
//! would merge or split the walk at the step. Its times are moved by an offset so they go on
//! after the last one written plus the wall time the step took; the offset is reported (a
//! [`ClockRestart`]) so the sensor's own times stay recoverable.

use crate::sample::Sample;

/// A step back of at most this much is jitter (a logger rounding, lines reordered by a
/// bridge), kept as sent; more is a clock that restarted, s.
pub const CLOCK_JITTER_S: f64 = 0.1;

/// A source's clock went back: from here on its times are written `offset_s` later.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClockRestart {
    /// The sensor's own time of the newest sample before the step, and of the first after it.
    pub sensor_from_s: f64,
    pub sensor_to_s: f64,
    /// The first sample after the step on the session's clock (its sensor time + `offset_s`).
    pub session_t_s: f64,
    /// Added to the sensor's times from here on (session t = sensor t + offset).
    pub offset_s: f64,
}

impl ClockRestart {
    /// The detail of its `clock-restarted` event: the sensor's time and the offset first, as
    /// `key=value` a reader can take back.
    pub fn detail(&self) -> String {
        format!(
            "sensor_t_s={} offset_s={} (the sensor's clock went back from {} s to {} s: its times from here on are written offset_s later)",
            self.sensor_to_s, self.offset_s, self.sensor_from_s, self.sensor_to_s
        )
    }

    /// What the operator is told.
    pub fn said(&self) -> String {
        format!(
            "sensor clock restarted: its time went back from {} s to {} s; recording goes on at {:.3} s on the session's clock (offset {:.3} s, in events.csv)",
            self.sensor_from_s, self.sensor_to_s, self.session_t_s, self.offset_s
        )
    }
}

/// Keeps a source's times increasing across restarts of its clock.
#[derive(Clone, Debug, Default)]
pub(crate) struct TimeBase {
    offset_s: f64,
    /// The newest time written (session clock), and when (wall, s on the caller's clock).
    last_out: Option<(f64, f64)>,
    /// The sensor's own time of the newest sample.
    last_in_s: Option<f64>,
    /// The latest step forward between two samples, s (the step after a restart within one
    /// read, when no wall time passed).
    step_s: f64,
}

impl TimeBase {
    /// A time base whose clock already reached `floor_s` (a resumed session's; None: a new
    /// one): an own time below it is a clock that restarted.
    pub(crate) fn starting_after(floor_s: Option<f64>, now_s: f64) -> TimeBase {
        TimeBase {
            last_out: floor_s.filter(|t| t.is_finite()).map(|t| (t, now_s)),
            ..TimeBase::default()
        }
    }

    /// Moves `samples` (arrived at `now_s`, wall seconds) onto the increasing time base. Returns
    /// where in `samples` the clock restarted, with what was done, in order.
    pub(crate) fn rebase(
        &mut self,
        samples: &mut [Sample],
        now_s: f64,
    ) -> Vec<(usize, ClockRestart)> {
        let mut restarts = Vec::new();
        for (i, s) in samples.iter_mut().enumerate() {
            if !s.t.is_finite() {
                continue;
            }
            let sensor_t = s.t;
            let mut t = sensor_t + self.offset_s;
            if let Some((last_t, last_wall_s)) = self.last_out
                && t < last_t - CLOCK_JITTER_S
            {
                // The wall time since the last sample, at least one step: a restart seen in one
                // read (a file replayed) still moves on.
                let gap_s = (now_s - last_wall_s).max(self.step_s);
                let session_t_s = last_t + gap_s;
                self.offset_s = session_t_s - sensor_t;
                t = session_t_s;
                restarts.push((
                    i,
                    ClockRestart {
                        sensor_from_s: self.last_in_s.unwrap_or(last_t),
                        sensor_to_s: sensor_t,
                        session_t_s,
                        offset_s: self.offset_s,
                    },
                ));
            } else if let Some((last_t, _)) = self.last_out
                && t > last_t
            {
                self.step_s = t - last_t;
            }
            s.t = t;
            let newest = self.last_out.map_or(t, |(l, _)| l.max(t));
            self.last_out = Some((newest, now_s));
            self.last_in_s = Some(sensor_t);
        }
        restarts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(ts: &[f64]) -> Vec<Sample> {
        ts.iter()
            .map(|&t| Sample {
                t,
                raw: [1.0, 2.0, 3.0],
            })
            .collect()
    }

    #[test]
    fn a_clock_that_restarts_goes_on_after_the_outage() {
        let mut base = TimeBase::default();
        let mut first = at(&[42.0, 43.0, 43.995]);
        assert!(base.rebase(&mut first, 100.0).is_empty());
        // Plugged back in 2 s later: its clock starts again.
        let mut second = at(&[1.885, 1.89]);
        let r = base.rebase(&mut second, 102.0);
        assert_eq!(r.len(), 1);
        let (i, c) = r[0];
        assert_eq!(i, 0);
        assert_eq!((c.sensor_from_s, c.sensor_to_s), (43.995, 1.885));
        assert!((c.session_t_s - 45.995).abs() < 1e-9, "{c:?}");
        assert!((second[0].t - 45.995).abs() < 1e-9);
        assert!((second[1].t - second[0].t - 0.005).abs() < 1e-9);
        assert!(
            (second[1].t - c.offset_s - 1.89).abs() < 1e-9,
            "recoverable"
        );
        // Later times keep the offset.
        let mut third = at(&[2.0]);
        assert!(base.rebase(&mut third, 102.2).is_empty());
        assert!((third[0].t - (2.0 + c.offset_s)).abs() < 1e-9);
    }

    #[test]
    fn jitter_and_a_clock_that_goes_on_are_kept_as_sent() {
        let mut base = TimeBase::default();
        let mut s = at(&[10.0, 10.05, 10.02, 50.0]);
        assert!(base.rebase(&mut s, 0.0).is_empty());
        assert_eq!(
            s.iter().map(|s| s.t).collect::<Vec<_>>(),
            [10.0, 10.05, 10.02, 50.0]
        );
    }

    #[test]
    fn a_restart_within_one_read_moves_on_by_a_step_and_a_resume_floor_counts() {
        let mut base = TimeBase::starting_after(Some(5.0), 0.0);
        let mut s = at(&[0.0, 0.01, 0.02]);
        let r = base.rebase(&mut s, 0.0);
        assert_eq!(r.len(), 1);
        assert_eq!(s[0].t, 5.0);
        let mut base = TimeBase::default();
        let mut s = at(&[0.0, 1.0, 2.0, 0.0, 1.0]);
        let r = base.rebase(&mut s, 0.0);
        assert_eq!(r.len(), 1);
        assert_eq!(r[0].0, 3);
        let t: Vec<f64> = s.iter().map(|s| s.t).collect();
        assert!(t.windows(2).all(|w| w[1] > w[0]), "{t:?}");
    }
}
