//! The sensor's own clock for lines that carry no time: the rate measured from when the lines
//! arrive, and sample times on a smooth clock locked to the arrivals.
//!
//! A serial sensor sends at its own rate (a Mag-649 set to 500 Hz is not the profile's
//! 3,000 Hz), and a USB link delivers its lines in bursts: several at once, then nothing for a
//! few milliseconds. Stamping each line with its arrival would put the jitter of the reads into
//! every step; stamping by a counter at a guessed rate puts a wrong rate into every turn rate
//! and turns an unplug into a jump of the wrong length. So:
//!
//! - [`RateEstimator`]: the median of the rates over overlapping one-second blocks of the last
//!   ten seconds of arrivals. A burst, or a stall followed by the lines it held back, moves only
//!   the few blocks that end inside it; the median does not follow them.
//! - [`ArrivalClock`]: steps of one period of that rate, slewed by at most half a percent to stay
//!   locked to the earliest arrivals, so times neither drift from the wall clock nor jitter.
//!   A silence the lines cannot account for (an unplug, a paused logger) re-locks the clock at
//!   the next arrival: a gap stays a gap of its true length.
//!
//! Pure: times come in as arguments (seconds on the reader's monotonic clock).

use crate::numeric::robust::median_in_place;
use std::collections::VecDeque;

/// Arrivals the rate is measured over, s.
pub const RATE_WINDOW_S: f64 = 10.0;
/// Length of one block whose rate is a vote, s; also how long the first lines are held before
/// the clock starts (a rate must be known to stamp them).
pub const RATE_BLOCK_S: f64 = 1.0;
/// Silence beyond what the lines of a read account for, s, after which the clock re-locks.
pub const GAP_S: f64 = 0.5;
/// Largest share by which a step may differ from one period to keep the clock locked.
pub const MAX_SLEW: f64 = 0.005;
/// Time over which a phase error is worked off, s.
const SLEW_TAU_S: f64 = 2.0;
/// A phase error beyond this (stamps lagging the arrivals), s, is re-locked at once.
const RELOCK_S: f64 = 0.25;
/// The phase error is the smallest over this much of the latest arrivals, s (the read that
/// waited least says best when the lines were sent).
const PHASE_WINDOW_S: f64 = 1.0;
/// Arrivals closer than this share one checkpoint, s (bounds the work at high rates).
const CHECKPOINT_EVERY_S: f64 = 0.01;
/// The rate is re-estimated at most this often, s of arrivals.
const ESTIMATE_EVERY_S: f64 = 0.1;

/// The rate of lines measured from their arrivals: a robust estimate over a sliding window.
#[derive(Clone, Debug, Default)]
pub struct RateEstimator {
    /// (arrival, lines received up to and with that read).
    checkpoints: VecDeque<(f64, u64)>,
    lines: u64,
    rate_hz: Option<f64>,
    estimated_at: Option<f64>,
}

impl RateEstimator {
    pub fn new() -> RateEstimator {
        RateEstimator::default()
    }

    /// A read delivered `lines` lines at `arrival_s`.
    pub fn push(&mut self, arrival_s: f64, lines: u64) {
        if !arrival_s.is_finite() {
            return;
        }
        self.lines += lines;
        if let Some(&(last, _)) = self.checkpoints.back() {
            if arrival_s < last {
                // The clock went back (it never should): measure afresh.
                self.checkpoints.clear();
            } else if arrival_s - last < CHECKPOINT_EVERY_S {
                return;
            }
        }
        self.checkpoints.push_back((arrival_s, self.lines));
        while self
            .checkpoints
            .front()
            .is_some_and(|&(t, _)| t < arrival_s - RATE_WINDOW_S)
        {
            self.checkpoints.pop_front();
        }
        let due = self
            .estimated_at
            .is_none_or(|t| arrival_s - t >= ESTIMATE_EVERY_S || self.rate_hz.is_none());
        if due {
            self.estimate();
            self.estimated_at = Some(arrival_s);
        }
    }

    /// The sensor fell silent: no block spans the silence (the estimate so far is kept).
    pub fn gap(&mut self) {
        self.checkpoints.clear();
        self.estimated_at = None;
    }

    /// The rate, Hz, once a block's worth of arrivals is in.
    pub fn rate_hz(&self) -> Option<f64> {
        self.rate_hz
    }

    /// The median of the rates of every block of about [`RATE_BLOCK_S`] that starts at a
    /// checkpoint. A block is a fixed number of checkpoints, not the first checkpoint past a
    /// time: choosing its end by time would favour late reads and bias the rate low.
    fn estimate(&mut self) {
        let pts = &self.checkpoints;
        let (Some(&(first, _)), Some(&(last, _))) = (pts.front(), pts.back()) else {
            return;
        };
        let span = last - first;
        if span < RATE_BLOCK_S {
            return;
        }
        let k = (((pts.len() - 1) as f64 * RATE_BLOCK_S / span).round() as usize).max(1);
        let mut rates: Vec<f64> = (0..pts.len().saturating_sub(k))
            .filter_map(|i| {
                let ((ti, ci), (tj, cj)) = (pts[i], pts[i + k]);
                (tj > ti).then(|| (cj - ci) as f64 / (tj - ti))
            })
            .collect();
        if !rates.is_empty() {
            let r = median_in_place(&mut rates);
            if r.is_finite() && r > 0.0 {
                self.rate_hz = Some(r);
            }
        }
    }
}

/// Sample times for lines without time: a smooth clock at the measured rate, locked to the
/// arrivals.
#[derive(Clone, Debug, Default)]
pub struct ArrivalClock {
    rate: RateEstimator,
    /// Lines waiting for the first rate, and when the first of them arrived.
    held: usize,
    held_since: Option<f64>,
    /// Time stamped on the newest line, s.
    last_t: Option<f64>,
    last_arrival: Option<f64>,
    /// (arrival, arrival − time stamped on the read's last line) of the latest reads.
    phase: VecDeque<(f64, f64)>,
    /// The next read starts the clock afresh at its arrival.
    relock: bool,
    /// Share by which the steps are lengthened (positive: the clock catches up).
    slew: f64,
    relocks: u64,
    /// No line is stamped before this (the open of the port), s.
    floor_s: Option<f64>,
}

impl ArrivalClock {
    pub fn new() -> ArrivalClock {
        ArrivalClock::default()
    }

    /// The measured rate, Hz.
    pub fn rate_hz(&self) -> Option<f64> {
        self.rate.rate_hz()
    }

    /// No line is stamped before `open_s`: lines that came in the first reads after an open are
    /// not stamped back, a period apart, to before it (a burst of more lines than the time since
    /// the open holds: a port that held them, or a jittery first read).
    pub fn not_before(&mut self, open_s: f64) {
        if open_s.is_finite() {
            self.floor_s = Some(open_s);
        }
    }

    /// Times the clock was re-locked after a silence (the first start not counted).
    pub fn relocks(&self) -> u64 {
        self.relocks
    }

    /// `lines` lines arrived together at `arrival_s`: appends the times of every line not yet
    /// stamped (those held before, then these), or nothing while the first rate is not known
    /// (they are held; the caller keeps them in order).
    pub fn stamp(&mut self, arrival_s: f64, lines: usize, times: &mut Vec<f64>) {
        if lines == 0 || !arrival_s.is_finite() {
            return;
        }
        if let (Some(prev), Some(rate)) = (self.last_arrival, self.rate.rate_hz()) {
            // Time the silence before this read that its lines do not account for.
            let silence = arrival_s - prev - lines as f64 / rate;
            if silence > GAP_S {
                self.rate.gap();
                self.relock = true;
            }
        }
        self.rate.push(arrival_s, lines as u64);
        self.last_arrival = Some(arrival_s);
        self.held += lines;
        self.held_since.get_or_insert(arrival_s);
        let Some(rate) = self.rate.rate_hz() else {
            return;
        };
        self.release(arrival_s, rate, times);
    }

    /// Nothing has come for a while (at `now_s`): lines held for the first rate since more
    /// than [`GAP_S`] ago are stamped with what is known (as [`ArrivalClock::flush`]) rather
    /// than held until more come; the clock re-locks at the next arrival.
    pub fn idle(&mut self, now_s: f64, fallback_hz: Option<f64>, times: &mut Vec<f64>) {
        if self.held > 0 && self.last_arrival.is_some_and(|a| now_s - a >= GAP_S) {
            self.flush(fallback_hz, times);
            self.relock = true;
        }
    }

    /// The stream ended: the lines still held get times from what is known (the rate so far,
    /// else their own spread over their arrivals, else `fallback_hz`, else one arrival each).
    pub fn flush(&mut self, fallback_hz: Option<f64>, times: &mut Vec<f64>) {
        if self.held == 0 {
            return;
        }
        let (Some(first), Some(last)) = (self.held_since, self.last_arrival) else {
            return;
        };
        let spread =
            (self.held > 1 && last > first).then(|| (self.held - 1) as f64 / (last - first));
        let rate = self.rate.rate_hz().or(spread).or(fallback_hz);
        match rate {
            Some(r) => self.release(last, r, times),
            None => {
                for _ in 0..self.held {
                    times.push(last);
                }
                self.last_t = Some(last);
                self.held = 0;
                self.held_since = None;
            }
        }
    }

    /// Stamps every held line, the newest at about `arrival_s`.
    fn release(&mut self, arrival_s: f64, rate: f64, times: &mut Vec<f64>) {
        let n = self.held;
        let period = 1.0 / rate;
        match self.last_t {
            Some(last) if !self.relock => {
                let step = period * (1.0 + self.slew);
                for k in 1..=n {
                    times.push(last + step * k as f64);
                }
            }
            _ => {
                // Start (or start again after a silence): the newest line is taken as sent when
                // it arrived, the others one period apart before it, never before the last.
                let mut first = arrival_s - (n - 1) as f64 * period;
                if let Some(floor) = self.floor_s {
                    // The newest then a little after its arrival: the phase lock slews back.
                    first = first.max(floor);
                }
                if let Some(last) = self.last_t {
                    first = first.max(last + period);
                    self.relocks += 1;
                }
                for k in 0..n {
                    times.push(first + period * k as f64);
                }
                self.phase.clear();
                self.slew = 0.0;
                self.relock = false;
            }
        }
        self.held = 0;
        self.held_since = None;
        if let Some(&t) = times.last() {
            self.last_t = Some(t);
            self.lock_phase(arrival_s, arrival_s - t);
        }
    }

    /// Sets the slew from the smallest phase error of the latest reads.
    fn lock_phase(&mut self, arrival_s: f64, error_s: f64) {
        self.phase.push_back((arrival_s, error_s));
        while self
            .phase
            .front()
            .is_some_and(|&(t, _)| t < arrival_s - PHASE_WINDOW_S)
        {
            self.phase.pop_front();
        }
        let least = self
            .phase
            .iter()
            .map(|&(_, e)| e)
            .fold(f64::INFINITY, f64::min);
        if least > RELOCK_S {
            self.relock = true;
        }
        self.slew = (least / SLEW_TAU_S).clamp(-MAX_SLEW, MAX_SLEW);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reads of a sensor sending at `rate_hz` from `t0` for `seconds`: every `read_every_s` a read
    /// takes what has arrived, delayed by up to `jitter_s` (a fixed pseudo-random pattern).
    fn reads(
        t0: f64,
        seconds: f64,
        rate_hz: f64,
        read_every_s: f64,
        jitter_s: f64,
    ) -> Vec<(f64, usize)> {
        let mut out = Vec::new();
        let mut sent = 0usize;
        let mut k = 0u64;
        loop {
            let nominal = t0 + k as f64 * read_every_s;
            if nominal > t0 + seconds {
                break;
            }
            // A deterministic jitter in [0, jitter_s) (splitmix64: no pattern across reads).
            let mut z = k.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            let j = jitter_s * ((z >> 11) as f64 / (1u64 << 53) as f64);
            let due = ((nominal - t0) * rate_hz).floor() as usize + 1;
            let due = due.min((seconds * rate_hz) as usize);
            if due > sent {
                out.push((nominal + j, due - sent));
                sent = due;
            }
            k += 1;
        }
        out
    }

    fn stamp_all(clock: &mut ArrivalClock, reads: &[(f64, usize)], times: &mut Vec<f64>) {
        for &(a, n) in reads {
            clock.stamp(a, n, times);
        }
    }

    #[test]
    fn rate_of_bursty_reads_is_the_sensors() {
        for (rate, every, jitter) in [
            (500.0, 0.002, 0.0),
            (500.0, 0.016, 0.008),
            (3000.0, 0.010, 0.010),
            (100.0, 0.05, 0.03),
        ] {
            let mut est = RateEstimator::new();
            for (a, n) in reads(0.0, 12.0, rate, every, jitter) {
                est.push(a, n as u64);
            }
            let got = est.rate_hz().unwrap();
            assert!(
                (got / rate - 1.0).abs() < 0.005,
                "{rate} Hz read every {every} s: {got}"
            );
        }
    }

    #[test]
    fn a_stall_and_its_burst_do_not_move_the_rate() {
        let mut est = RateEstimator::new();
        let mut all = reads(0.0, 10.0, 500.0, 0.004, 0.002);
        // 300 ms without a read, then everything held back in one read.
        let (from, to) = (2.0, 2.3);
        let held: usize = all
            .iter()
            .filter(|r| r.0 > from && r.0 <= to)
            .map(|r| r.1)
            .sum();
        all.retain(|r| !(r.0 > from && r.0 <= to));
        let at = all.iter().position(|r| r.0 > to).unwrap();
        all.insert(at, (to, held));
        for (a, n) in all {
            est.push(a, n as u64);
        }
        assert!(
            (est.rate_hz().unwrap() / 500.0 - 1.0).abs() < 0.005,
            "{:?}",
            est.rate_hz()
        );
    }

    #[test]
    fn steps_are_one_period_not_the_jitter_of_reads() {
        let mut clock = ArrivalClock::new();
        let mut times = Vec::new();
        let r = reads(5.0, 20.0, 500.0, 0.016, 0.008);
        let sent: usize = r.iter().map(|x| x.1).sum();
        stamp_all(&mut clock, &r, &mut times);
        clock.flush(None, &mut times);
        assert_eq!(times.len(), sent);
        for w in times.windows(2) {
            let step = w[1] - w[0];
            assert!((step / 0.002 - 1.0).abs() < 0.01, "step {step}");
        }
        // Locked to the arrivals: the last time is within a few reads of the last arrival.
        let last_arrival = r.last().unwrap().0;
        let lag = last_arrival - times.last().unwrap();
        assert!((-0.002..0.05).contains(&lag), "lag {lag}");
        // The first lines were held until the rate was known, then stamped back from it.
        assert!((times[0] - 5.0).abs() < 0.03, "first {}", times[0]);
        assert_eq!(clock.relocks(), 0);
    }

    #[test]
    fn a_silence_stays_a_gap_of_its_length() {
        let mut clock = ArrivalClock::new();
        let mut times = Vec::new();
        let first = reads(0.0, 5.0, 500.0, 0.01, 0.005);
        let n_first: usize = first.iter().map(|x| x.1).sum();
        stamp_all(&mut clock, &first, &mut times);
        // Unplugged for 15 s (from the last line sent), then plugged back in.
        let last_sent = 5.0;
        let second = reads(last_sent + 15.0, 5.0, 500.0, 0.01, 0.005);
        stamp_all(&mut clock, &second, &mut times);
        let gap = times[n_first] - times[n_first - 1];
        assert!((gap - 15.0).abs() < 0.03, "gap {gap}");
        assert_eq!(clock.relocks(), 1);
        for (k, w) in times.windows(2).enumerate() {
            if k + 1 != n_first {
                assert!(
                    ((w[1] - w[0]) / 0.002 - 1.0).abs() < 0.01,
                    "step {k}: {}",
                    w[1] - w[0]
                );
            }
        }
        assert!((clock.rate_hz().unwrap() / 500.0 - 1.0).abs() < 0.005);
    }

    #[test]
    fn a_slightly_slow_sensor_stays_locked_over_an_hour() {
        // 499.2 Hz (a crystal 0.16 % slow) for an hour: the stamps follow the wall clock.
        let mut clock = ArrivalClock::new();
        let mut times = Vec::new();
        let r = reads(0.0, 3600.0, 499.2, 0.02, 0.01);
        stamp_all(&mut clock, &r, &mut times);
        let lag = r.last().unwrap().0 - times.last().unwrap();
        assert!((-0.005..0.05).contains(&lag), "lag {lag}");
        assert_eq!(clock.relocks(), 0);
    }

    #[test]
    fn a_short_burst_is_not_held_for_long() {
        let mut clock = ArrivalClock::new();
        let mut times = Vec::new();
        clock.stamp(1.0, 100, &mut times);
        clock.stamp(1.1, 100, &mut times);
        clock.idle(1.3, Some(3000.0), &mut times);
        assert!(times.is_empty());
        clock.idle(1.7, Some(3000.0), &mut times);
        assert_eq!(times.len(), 200);
        // More later: a new lock at their arrival, after the first.
        clock.stamp(9.0, 1, &mut times);
        clock.flush(None, &mut times);
        assert_eq!(times.len(), 201);
        assert!((times[200] - 9.0).abs() < 1e-9, "{}", times[200]);
    }

    #[test]
    fn a_short_stream_is_stamped_when_it_ends() {
        let mut clock = ArrivalClock::new();
        let mut times = Vec::new();
        clock.stamp(1.0, 3, &mut times);
        clock.stamp(1.2, 2, &mut times);
        assert!(times.is_empty(), "held until a rate is known");
        clock.flush(Some(100.0), &mut times);
        assert_eq!(times.len(), 5);
        assert!(times.windows(2).all(|w| w[1] > w[0]));
        assert!((times[4] - 1.2).abs() < 1e-9);
        let mut lone = ArrivalClock::new();
        let mut t = Vec::new();
        lone.stamp(2.0, 1, &mut t);
        lone.flush(None, &mut t);
        assert_eq!(t, [2.0]);
    }

    #[test]
    fn lines_of_a_burst_at_the_open_are_not_stamped_before_it() {
        // 300 lines in the first read, 5 ms after the open, then a 300 Hz sensor's reads.
        let mut clock = ArrivalClock::new();
        clock.not_before(0.0);
        let mut times = Vec::new();
        clock.stamp(0.005, 300, &mut times);
        stamp_all(
            &mut clock,
            &reads(0.01, 3.0, 300.0, 0.01, 0.002),
            &mut times,
        );
        clock.flush(None, &mut times);
        assert!(times[0] >= 0.0, "first at {}", times[0]);
        assert!(times.windows(2).all(|w| w[1] > w[0]));
        let mut unfloored = ArrivalClock::new();
        let mut t = Vec::new();
        unfloored.stamp(0.005, 300, &mut t);
        stamp_all(
            &mut unfloored,
            &reads(0.01, 3.0, 300.0, 0.01, 0.002),
            &mut t,
        );
        assert!(t[0] < -0.5, "without the floor: {}", t[0]);
    }
}
