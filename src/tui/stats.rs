//! Bounded, decimated views of the stream for the screens: a trace for sparklines and the
//! warm-up drift. Memory stays flat however long the session runs.

use super::ports::EventKind;
use super::state::{App, Link};
use crate::profile::rate_warning;
use std::collections::VecDeque;

/// Means of a value over fixed buckets of sensor time, the newest `cap` kept.
#[derive(Clone, Debug)]
pub struct Trace {
    bucket_s: f64,
    cap: usize,
    bucket_start: Option<f64>,
    sum: f64,
    n: u32,
    /// (bucket start time, mean)
    points: VecDeque<(f64, f64)>,
}

impl Trace {
    pub fn new(bucket_s: f64, cap: usize) -> Trace {
        Trace {
            bucket_s,
            cap: cap.max(1),
            bucket_start: None,
            sum: 0.0,
            n: 0,
            points: VecDeque::with_capacity(cap.max(1)),
        }
    }

    /// Adds one value at sensor time `t`; non-finite values are ignored.
    pub fn push(&mut self, t: f64, v: f64) {
        if !(t.is_finite() && v.is_finite()) {
            return;
        }
        let start = *self.bucket_start.get_or_insert(t);
        if t - start >= self.bucket_s || t < start {
            if self.n > 0 {
                if self.points.len() == self.cap {
                    self.points.pop_front();
                }
                self.points.push_back((start, self.sum / self.n as f64));
            }
            self.bucket_start = Some(t);
            self.sum = 0.0;
            self.n = 0;
        }
        self.sum += v;
        self.n += 1;
    }

    pub fn clear(&mut self) {
        self.points.clear();
        self.bucket_start = None;
        self.sum = 0.0;
        self.n = 0;
    }

    pub fn points(&self) -> impl ExactSizeIterator<Item = &(f64, f64)> + DoubleEndedIterator {
        self.points.iter()
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    pub fn last(&self) -> Option<f64> {
        self.points.back().map(|p| p.1)
    }

    /// The newest `n` means, oldest first.
    pub fn tail(&self, n: usize) -> Vec<f64> {
        let skip = self.points.len().saturating_sub(n);
        self.points.iter().skip(skip).map(|p| p.1).collect()
    }

    /// Least-squares slope of the kept means against time, per second; None below 3 points.
    pub fn slope_per_s(&self) -> Option<f64> {
        if self.points.len() < 3 {
            return None;
        }
        let n = self.points.len() as f64;
        let t0 = self.points[0].0;
        let (st, sv) = self
            .points
            .iter()
            .fold((0.0, 0.0), |(a, b), (t, v)| (a + (t - t0), b + v));
        let (mt, mv) = (st / n, sv / n);
        let (mut num, mut den) = (0.0, 0.0);
        for (t, v) in &self.points {
            let dt = t - t0 - mt;
            num += dt * (v - mv);
            den += dt * dt;
        }
        (den > 0.0).then(|| num / den)
    }

    /// Time spanned by the kept means, s.
    pub fn span_s(&self) -> f64 {
        match (self.points.front(), self.points.back()) {
            (Some(a), Some(b)) => b.0 - a.0,
            _ => 0.0,
        }
    }

    /// The time the points' buckets cover, s: from the first one's start to the start of the
    /// bucket being filled (where the last one ended); 0 without points.
    pub fn covered_s(&self) -> f64 {
        match (self.points.front(), self.bucket_start) {
            (Some(a), Some(now)) => (now - a.0).max(0.0),
            _ => 0.0,
        }
    }
}

/// A step between samples longer than this is a gap, s: no window spans it.
pub const RATE_GAP_S: f64 = 0.5;

/// Samples per second of sensor time over windows of at least one second (a window with a gap
/// in it is no measure of the rate: it starts again after the gap).
#[derive(Clone, Debug, Default)]
pub struct RateMeter {
    window_start: Option<f64>,
    last_t: Option<f64>,
    count: u64,
    pub rate_hz: Option<f64>,
}

impl RateMeter {
    pub fn push(&mut self, t: f64) {
        if !t.is_finite() {
            return;
        }
        let gap = self
            .last_t
            .is_some_and(|last| !(0.0..=RATE_GAP_S).contains(&(t - last)));
        self.last_t = Some(t);
        if gap {
            self.window_start = Some(t);
            self.count = 1;
            return;
        }
        let start = *self.window_start.get_or_insert(t);
        self.count += 1;
        let span = t - start;
        if span >= 1.0 {
            self.rate_hz = Some((self.count - 1) as f64 / span);
            self.window_start = Some(t);
            self.count = 1;
        }
    }
}

/// Silence after which the screens say no data come, s.
pub const SILENCE_S: f64 = 2.0;

/// Seconds without data, once they are [`SILENCE_S`] or more (None while data come, before the
/// first, after the source has ended, or while it is lost: that has its own banner).
pub fn silence_s(link: &Link) -> Option<f64> {
    if link.ended || link.lost.is_some() {
        return None;
    }
    let quiet = link.now - link.last_data_at?;
    (quiet >= SILENCE_S).then_some(quiet)
}

/// The source's rate news: noted in the session's description when it is new, and a warning
/// (an event, and the status bar) when it is more than 5 % from the profile's.
/// How close two reports of the source's rate must be to count as the same rate.
const RATE_STEADY_WITHIN: f64 = 0.02;
/// How long the rate must hold before it is warned about, s: longer than the estimator's first
/// window, so the burst of lines a port held before it was opened is not taken for the rate.
const RATE_STEADY_FOR_S: f64 = 3.0;

pub(super) fn note_rate(app: &mut App) {
    let Some(rate) = app.link.status.rate_hz else {
        return;
    };
    let changed = app
        .link
        .rate_noted
        .is_none_or(|r| (r / rate - 1.0).abs() >= 0.005);
    if changed {
        app.link.rate_noted = Some(rate);
        app.recorder.note_rate(rate, app.link.status.rate_measured);
    }
    let now = app.link.now;
    let since = match app.link.rate_steady {
        Some((r, since)) if (r / rate - 1.0).abs() < RATE_STEADY_WITHIN => since,
        _ => {
            app.link.rate_steady = Some((rate, now));
            now
        }
    };
    if app.link.rate_differs_from.is_none()
        && now - since >= RATE_STEADY_FOR_S
        && let Some(p) = app.cfg.profile.rate_differs(rate)
    {
        app.link.rate_differs_from = Some(p);
        app.log_event(
            EventKind::Note,
            &format!("warning: {}", rate_warning(rate, p)),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trace_means_buckets_and_stays_bounded() {
        let mut tr = Trace::new(1.0, 5);
        for i in 0..1000 {
            let t = i as f64 * 0.01; // 10 s at 100 Hz
            tr.push(t, if i % 2 == 0 { 1.0 } else { 3.0 });
        }
        assert_eq!(tr.len(), 5);
        for (_, v) in tr.points() {
            assert!((v - 2.0).abs() < 1e-9);
        }
    }

    #[test]
    fn slope_of_a_ramp() {
        let mut tr = Trace::new(1.0, 60);
        for i in 0..6000 {
            let t = i as f64 * 0.01;
            tr.push(t, 45_000.0 + 0.5 * t); // 0.5 nT/s = 30 nT/min
        }
        let s = tr.slope_per_s().unwrap();
        assert!((s - 0.5).abs() < 1e-6, "{s}");
    }

    #[test]
    fn a_gap_is_no_measure_of_the_rate() {
        let mut m = RateMeter::default();
        for i in 0..1001 {
            m.push(i as f64 / 500.0);
        }
        // 15 s unplugged, then 0.5 s more: the window after the gap is not yet full.
        for i in 0..250 {
            m.push(17.0 + i as f64 / 500.0);
        }
        assert!((m.rate_hz.unwrap() - 500.0).abs() < 1.0, "{:?}", m.rate_hz);
        for i in 250..1000 {
            m.push(17.0 + i as f64 / 500.0);
        }
        assert!((m.rate_hz.unwrap() - 500.0).abs() < 1.0, "{:?}", m.rate_hz);
    }

    #[test]
    fn rate_meter_measures_sensor_rate() {
        let mut m = RateMeter::default();
        for i in 0..3001 {
            m.push(i as f64 / 3000.0);
        }
        assert!((m.rate_hz.unwrap() - 3000.0).abs() < 1.0);
    }
}
