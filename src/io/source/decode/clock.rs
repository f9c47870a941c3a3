//! The time stamps of lines without a time column: by a counter at the rate given, or from
//! their arrival on a clock at the rate measured from the arrivals ([`ArrivalClock`]).

use super::{ArrivalClock, LineDecoder, StampClock};
use crate::sample::Sample;

impl LineDecoder {
    /// Lines without time are stamped from their arrival, on a clock at the rate measured from
    /// the arrivals ([`ArrivalClock`]), not by a counter at the rate given: for a live sensor
    /// whose rate was not stated. The rate given stays as the fallback of a stream too short to
    /// measure.
    pub fn clocked_by_arrival(mut self) -> LineDecoder {
        self.arrival = Some(ArrivalClock::new());
        self
    }

    /// No line is stamped from its arrival before `open_s` (s since the source started): the
    /// port opened then, and nothing read from it was sent to this recording earlier.
    pub fn not_before(&mut self, open_s: f64) {
        if let Some(c) = self.arrival.as_mut() {
            c.not_before(open_s);
        }
    }

    /// How lines without time are stamped now, and at what rate (None before the first).
    pub fn clock(&self) -> Option<StampClock> {
        if !self.untimed {
            return None;
        }
        Some(match (&self.arrival, self.rate_hz) {
            (Some(c), _) => match c.rate_hz() {
                Some(r) => StampClock::Measured(r),
                None => StampClock::Measuring,
            },
            (None, Some(r)) => StampClock::Counted(r),
            (None, None) => StampClock::Arrival,
        })
    }

    /// Gives the samples waiting for the arrival clock the times it has for them (all of them
    /// or none), in order, into `out`.
    pub(super) fn stamp_from_arrival(
        &mut self,
        arrival_s: f64,
        lines: usize,
        out: &mut Vec<Sample>,
    ) {
        let Some(clock) = self.arrival.as_mut() else {
            return;
        };
        clock.stamp(arrival_s, lines, &mut self.times);
        self.release_stamped(out);
    }

    /// Gives the arrival clock the lines of the latest read put in `unstamped`.
    pub(super) fn clock_pending(&mut self, out: &mut Vec<Sample>) {
        if let Some((arrival_s, lines)) = self.clock_group.take() {
            self.stamp_from_arrival(arrival_s, lines, out);
        }
    }

    /// Moves the samples that have their time into `out`.
    fn release_stamped(&mut self, out: &mut Vec<Sample>) {
        if self.times.is_empty() {
            return;
        }
        let n = self.times.len().min(self.unstamped.len());
        for (mut s, t) in self.unstamped.drain(..n).zip(self.times.drain(..n)) {
            s.t = self.time_offset_s + t;
            out.push(s);
        }
        self.times.clear();
    }

    /// Nothing arrived in a read (at `now_s`): samples held for the first rate are not held
    /// without end when the stream pauses.
    pub fn idle(&mut self, now_s: f64, out: &mut Vec<Sample>) {
        // Lines held for the shape are not held without end either.
        if self
            .early
            .last()
            .is_some_and(|e| now_s - e.arrival_s() >= crate::io::source::arrival::GAP_S)
            || self.held_too_long(now_s)
        {
            self.settle_early(out);
            self.clock_pending(out);
        }
        if self.unstamped.is_empty() {
            return;
        }
        if let Some(clock) = self.arrival.as_mut() {
            clock.idle(now_s, self.rate_hz, &mut self.times);
        }
        self.release_stamped(out);
    }

    /// Stamps every sample still waiting for the arrival clock, with what is known now.
    pub(super) fn flush_arrival(&mut self, out: &mut Vec<Sample>) {
        self.clock_pending(out);
        if self.unstamped.is_empty() {
            return;
        }
        if let Some(clock) = self.arrival.as_mut() {
            clock.flush(self.rate_hz, &mut self.times);
        }
        self.release_stamped(out);
    }

    /// After an outage, rate-stamped time jumps over the gap instead of closing it.
    pub fn resync_clock(&mut self, elapsed_s: f64) {
        if let Some(rate) = self.rate_hz {
            let due = (elapsed_s * rate).floor();
            if due.is_finite() && due > self.stamped as f64 {
                self.stamped = due as u64;
            }
        }
    }
}
