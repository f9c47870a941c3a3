//! Bytes to samples: the line decoder (framing, units, time stamps, counts of bad lines) and the
//! emitter that batches samples into the channel and counts what the consumer had no room for.

use super::{Shared, SourceEvent, SourceOptions, SourceStats};
use crate::io::line::{LineError, parse_line};
use crate::profile::{ProfileError, SensorProfile};
use crate::sample::Sample;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::mpsc::{self, error::TrySendError};

/// A line longer than this is junk (no newline in a binary stream): counted as malformed.
pub const MAX_LINE_BYTES: usize = 1024;

/// Counts of the lines a decoder has seen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LineCounts {
    pub lines: u64,
    pub malformed: u64,
    pub partial: u64,
    pub non_finite: u64,
    pub saturated: u64,
}

/// Cuts a byte stream into lines and turns them into samples in nT.
#[derive(Clone, Debug)]
pub struct LineDecoder {
    pending: Vec<u8>,
    /// Throw away everything up to the next newline (a fragment of a line, or an overlong line).
    skipping: Option<SkipReason>,
    to_nt: f64,
    range_nt: Option<f64>,
    rate_hz: Option<f64>,
    time_offset_s: f64,
    /// Lines stamped from the rate so far.
    stamped: u64,
    /// Whether the stream carries a time column, fixed by its first good line: a later line
    /// with one field fewer was cut short (a torn `t,x,y,z` would otherwise pass as `x,y,z`).
    has_time: Option<bool>,
    counts: LineCounts,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum SkipReason {
    Fragment,
    Overlong,
}

impl LineDecoder {
    /// A decoder with the profile's units and range, stamping at `options.rate_hz` or the
    /// profile's default rate.
    pub fn for_profile(
        profile: &SensorProfile,
        options: &SourceOptions,
    ) -> Result<LineDecoder, ProfileError> {
        let to_nt = profile.units.to_nt_factor(profile.scaling_mv_per_ut)?;
        let rate_hz = options.rate_hz.or(profile.default_rate_hz);
        if let Some(r) = rate_hz
            && !(r.is_finite() && r > 0.0)
        {
            return Err(ProfileError::Field {
                field: "rate_hz".into(),
                reason: format!("must be a positive number, got {r}"),
            });
        }
        Ok(LineDecoder::new(
            to_nt,
            profile.range_nt,
            rate_hz,
            options.time_offset_s,
        ))
    }

    /// `to_nt` multiplies the stream's values; readings with |value| ≥ `range_nt` are saturated.
    pub fn new(
        to_nt: f64,
        range_nt: Option<f64>,
        rate_hz: Option<f64>,
        time_offset_s: f64,
    ) -> LineDecoder {
        LineDecoder {
            pending: Vec::with_capacity(MAX_LINE_BYTES),
            skipping: None,
            to_nt,
            range_nt,
            rate_hz,
            time_offset_s,
            stamped: 0,
            has_time: None,
            counts: LineCounts::default(),
        }
    }

    pub fn counts(&self) -> LineCounts {
        self.counts
    }

    /// Decodes a chunk of the stream; `arrival_s` (seconds since the source started) stamps
    /// lines without time when there is no rate. Good samples are appended to `out`.
    pub fn push(&mut self, mut bytes: &[u8], arrival_s: f64, out: &mut Vec<Sample>) {
        while let Some(nl) = bytes.iter().position(|&b| b == b'\n') {
            let (head, rest) = bytes.split_at(nl);
            bytes = &rest[1..];
            if let Some(reason) = self.skipping.take() {
                self.count_skipped(reason);
                self.pending.clear();
                continue;
            }
            if self.pending.is_empty() {
                self.take_line(head, arrival_s, out);
            } else {
                let mut line = std::mem::take(&mut self.pending);
                line.extend_from_slice(head);
                self.take_line(&line, arrival_s, out);
                line.clear();
                self.pending = line;
            }
        }
        if self.skipping.is_none() {
            self.pending.extend_from_slice(bytes);
            if self.pending.len() > MAX_LINE_BYTES {
                self.pending.clear();
                self.skipping = Some(SkipReason::Overlong);
            }
        }
    }

    /// The stream broke: an unfinished line is counted as partial and thrown away.
    pub fn end_of_stream(&mut self) {
        if let Some(reason) = self.skipping.take() {
            self.count_skipped(reason);
        } else if !self.pending.iter().all(|b| b.is_ascii_whitespace()) {
            self.counts.lines += 1;
            self.counts.partial += 1;
        }
        self.pending.clear();
    }

    /// A device opened with data already waiting: the first bytes are most likely the tail of a
    /// line, so everything up to the first newline is dropped (and counted as partial).
    pub fn skip_to_next_line(&mut self) {
        self.pending.clear();
        self.skipping = Some(SkipReason::Fragment);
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

    fn count_skipped(&mut self, reason: SkipReason) {
        self.counts.lines += 1;
        match reason {
            SkipReason::Fragment => self.counts.partial += 1,
            SkipReason::Overlong => self.counts.malformed += 1,
        }
    }

    fn take_line(&mut self, line: &[u8], arrival_s: f64, out: &mut Vec<Sample>) {
        if line.len() > MAX_LINE_BYTES {
            // The same verdict however the stream was cut into chunks.
            self.count_skipped(SkipReason::Overlong);
            return;
        }
        match parse_line(line) {
            Ok(parsed) => {
                self.counts.lines += 1;
                let has_time = *self.has_time.get_or_insert(parsed.t.is_some());
                if has_time != parsed.t.is_some() {
                    if has_time {
                        self.counts.partial += 1;
                    } else {
                        self.counts.malformed += 1;
                    }
                    return;
                }
                let raw = parsed.values.map(|v| v * self.to_nt);
                if let Some(range) = self.range_nt
                    && raw.iter().any(|v| v.abs() >= range)
                {
                    self.counts.saturated += 1;
                    return;
                }
                if !raw.iter().all(|v| v.is_finite()) {
                    self.counts.non_finite += 1;
                    return;
                }
                let t = match (parsed.t, self.rate_hz) {
                    (Some(t), _) => t,
                    (None, Some(rate)) => {
                        let t = self.time_offset_s + self.stamped as f64 / rate;
                        self.stamped += 1;
                        t
                    }
                    (None, None) => self.time_offset_s + arrival_s,
                };
                out.push(Sample { t, raw });
            }
            Err(e) if e.is_ignorable() => {}
            Err(e) => {
                self.counts.lines += 1;
                match e {
                    LineError::Partial { .. } => self.counts.partial += 1,
                    LineError::NonFinite { .. } => self.counts.non_finite += 1,
                    _ => self.counts.malformed += 1,
                }
            }
        }
    }
}

/// Largest batch sent at once.
const BATCH_MAX: usize = 4096;
/// A batch is sent when it is this old even if small, so screens stay live.
const BATCH_AGE: Duration = Duration::from_millis(20);
/// How often counters are published.
const STATUS_EVERY: Duration = Duration::from_millis(250);

/// The reader's end of the channel: batches, counts, drops and status.
pub(crate) struct Emitter {
    tx: mpsc::Sender<SourceEvent>,
    shared: Arc<Shared>,
    /// Live sources drop when the channel is full; a file replay waits.
    live: bool,
    batch: Vec<Sample>,
    stats: SourceStats,
    last_batch: Instant,
    last_status: Instant,
    samples_at_status: u64,
    /// The consumer is gone: the reader should end.
    closed: bool,
}

impl Emitter {
    pub(crate) fn new(tx: mpsc::Sender<SourceEvent>, shared: Arc<Shared>, live: bool) -> Emitter {
        let now = Instant::now();
        Emitter {
            tx,
            shared,
            live,
            batch: Vec::with_capacity(BATCH_MAX),
            stats: SourceStats::default(),
            last_batch: now,
            last_status: now,
            samples_at_status: 0,
            closed: false,
        }
    }

    /// True when the reader should stop: asked to, or nobody listens any more.
    pub(crate) fn should_stop(&self) -> bool {
        self.closed || self.shared.stopped()
    }

    pub(crate) fn add_bytes(&mut self, n: usize) {
        self.stats.bytes += n as u64;
    }

    pub(crate) fn set_line_counts(&mut self, c: LineCounts) {
        self.stats.lines = c.lines;
        self.stats.malformed = c.malformed;
        self.stats.partial = c.partial;
        self.stats.non_finite = c.non_finite;
        self.stats.saturated = c.saturated;
    }

    /// Moves samples into the batch, sending full batches.
    pub(crate) fn push(&mut self, samples: &mut Vec<Sample>) {
        let mut drained = samples.drain(..);
        loop {
            let room = BATCH_MAX - self.batch.len();
            self.batch.extend(drained.by_ref().take(room));
            if self.batch.len() < BATCH_MAX {
                break;
            }
            self.send_batch();
        }
    }

    /// Sends an old batch and due counters.
    pub(crate) fn tick(&mut self) {
        let now = Instant::now();
        if !self.batch.is_empty() && now.duration_since(self.last_batch) >= BATCH_AGE {
            self.send_batch();
        }
        if now.duration_since(self.last_status) >= STATUS_EVERY {
            self.send_status();
        }
    }

    pub(crate) fn send_batch(&mut self) {
        self.last_batch = Instant::now();
        if self.batch.is_empty() {
            return;
        }
        let n = self.batch.len() as u64;
        let batch = std::mem::replace(&mut self.batch, Vec::with_capacity(BATCH_MAX));
        if self.live {
            match self.tx.try_send(SourceEvent::Samples(batch)) {
                Ok(()) => self.stats.samples += n,
                Err(TrySendError::Full(_)) => self.stats.dropped += n,
                Err(TrySendError::Closed(_)) => self.closed = true,
            }
        } else {
            match self.tx.blocking_send(SourceEvent::Samples(batch)) {
                Ok(()) => self.stats.samples += n,
                Err(_) => self.closed = true,
            }
        }
    }

    /// Publishes the counters to the handle and, if there is room, to the channel.
    pub(crate) fn send_status(&mut self) {
        let now = Instant::now();
        let dt = now.duration_since(self.last_status).as_secs_f64();
        if dt > 0.0 {
            self.stats.rate_hz = (self.stats.samples - self.samples_at_status) as f64 / dt;
        }
        self.samples_at_status = self.stats.samples;
        self.last_status = now;
        match self.shared.stats.lock() {
            Ok(mut s) => *s = self.stats.clone(),
            Err(poisoned) => *poisoned.into_inner() = self.stats.clone(),
        }
        // Counters never take the room samples need: sent only while the channel is at least
        // half empty (the handle has them anyway).
        if self.tx.is_closed() {
            self.closed = true;
        } else if self.tx.capacity() * 2 >= self.tx.max_capacity() {
            let _ = self.tx.try_send(SourceEvent::Status(self.stats.clone()));
        }
    }

    /// Opened or lost: the state goes out at once with a status.
    pub(crate) fn set_connected(&mut self, connected: bool) {
        self.stats.connected = connected;
    }

    pub(crate) fn count_reconnect(&mut self) {
        self.stats.reconnects += 1;
    }

    /// `Lost`, `Back` and `Ended` must not be dropped: they wait for room (the data before them
    /// goes first).
    pub(crate) fn control(&mut self, event: SourceEvent) {
        self.send_batch();
        if self.tx.blocking_send(event).is_err() {
            self.closed = true;
        }
        self.send_status();
    }

    /// What the simulated operator does, for the handle.
    pub(crate) fn publish_operator(&mut self, state: crate::sim::OperatorState) {
        match self.shared.operator.lock() {
            Ok(mut o) => *o = Some(state),
            Err(p) => *p.into_inner() = Some(state),
        }
    }

    /// A last event when the consumer may have stopped listening: sent only if there is room.
    pub(crate) fn try_control(&mut self, event: SourceEvent) {
        let _ = self.tx.try_send(event);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decode(chunks: &[&[u8]], d: &mut LineDecoder) -> Vec<Sample> {
        let mut out = Vec::new();
        for c in chunks {
            d.push(c, 0.0, &mut out);
        }
        out
    }

    #[test]
    fn lines_split_anywhere_are_joined() {
        let mut d = LineDecoder::new(1.0, None, Some(10.0), 0.0);
        let out = decode(&[b"1.25,2", b".5,3\n4,5", b",6\n7,8,9", b"\n"], &mut d);
        let raw: Vec<_> = out.iter().map(|s| s.raw).collect();
        assert_eq!(
            raw,
            vec![[1.25, 2.5, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]]
        );
        let t: Vec<_> = out.iter().map(|s| s.t).collect();
        assert_eq!(t, vec![0.0, 0.1, 0.2]);
        assert_eq!(d.counts().lines, 3);
    }

    #[test]
    fn units_range_and_counts() {
        // uT in, range 100 uT
        let mut d = LineDecoder::new(1000.0, Some(100_000.0), None, 0.0);
        let text = b"t,x,y,z\n0.5,1,2,3\n0.6,100,0,0\n0.7,nan,1,1\n0.8,1,2\n0.9,a,b,c\n1.0,-4,5,6\n1.1,7,8\n1.2,7";
        let out = decode(&[text], &mut d);
        assert_eq!(out.len(), 2);
        assert_eq!(out[0], Sample::new(0.5, [1000.0, 2000.0, 3000.0]));
        assert_eq!(out[1], Sample::new(1.0, [-4000.0, 5000.0, 6000.0]));
        d.end_of_stream();
        let c = d.counts();
        assert_eq!(
            c,
            LineCounts {
                lines: 8,
                malformed: 1,
                partial: 3,
                non_finite: 1,
                saturated: 1
            }
        );
    }

    #[test]
    fn volts_are_scaled_by_the_profile() {
        let text = "name = \"v\"\nmodel = \"analogue\"\nunits = \"V\"\nscaling_mv_per_ut = 50.0\nrange_nt = 200000.0\n";
        let profile = SensorProfile::from_toml_str(text, "v.toml").unwrap();
        let mut d = LineDecoder::for_profile(&profile, &SourceOptions::default()).unwrap();
        let mut out = Vec::new();
        // 50 mV/uT: 2.25 V is 45 uT; 10 V is 200 uT, the range.
        d.push(b"0,2.25,-0.5,0.05\n1,10,0,0\n", 0.0, &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].raw, [45_000.0, -10_000.0, 1_000.0]);
        assert_eq!(d.counts().saturated, 1);
    }

    #[test]
    fn overlong_junk_is_one_malformed_line() {
        let mut d = LineDecoder::new(1.0, None, None, 0.0);
        let junk = vec![0xAAu8; 5000];
        let out = decode(&[&junk, &junk, b"\n1,2,3\n"], &mut d);
        assert_eq!(out.len(), 1);
        assert_eq!(d.counts().malformed, 1);
    }

    #[test]
    fn fragment_after_open_is_skipped_and_clock_jumps_the_gap() {
        let mut d = LineDecoder::new(1.0, None, Some(100.0), 5.0);
        d.skip_to_next_line();
        let out = decode(&[b"45.6,7,8\n1,2,3\n"], &mut d);
        assert_eq!(out, vec![Sample::new(5.0, [1.0, 2.0, 3.0])]);
        assert_eq!(d.counts().partial, 1);
        d.resync_clock(2.0);
        let out = decode(&[b"1,2,3\n"], &mut d);
        assert_eq!(out[0].t, 5.0 + 2.0);
    }

    #[test]
    fn arrival_time_without_rate() {
        let mut d = LineDecoder::new(1.0, None, None, 10.0);
        let mut out = Vec::new();
        d.push(b"1,2,3\n", 0.25, &mut out);
        assert_eq!(out[0].t, 10.25);
    }
}
