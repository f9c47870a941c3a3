//! Bytes to samples: the line decoder (framing, layout, units, time stamps, counts of bad lines,
//! and every line that is no sample kept for the session's `rejects.csv`).
//!
//! The layout (`t,x,y,z` or `x,y,z`) is judged line by line, never locked: a header, when the
//! stream sends one, says what the layout is now, as two agreeing lines would; a line whose
//! field count differs from the stream's so far (and the first line after every open, when
//! nothing is known yet) is held until the next line decides. Two agreeing lines are taken (the
//! stream's layout is now theirs); a lone odd line is the torn or stray one and is rejected. So
//! a header-like line in the middle of a stream (a logger restarted, text typed into the port)
//! costs nothing of what follows it.

use super::SourceOptions;
use super::arrival::ArrivalClock;
use crate::io::line::{LineError, ParsedLine, RejectedLine, parse_line};
use crate::profile::{ProfileError, SensorProfile};
use crate::sample::Sample;

/// A line longer than this is junk (no newline in a binary stream): counted as malformed, and
/// only its first this many bytes are kept.
pub const MAX_LINE_BYTES: usize = 1024;

/// Counts of the lines a decoder has seen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LineCounts {
    pub lines: u64,
    pub malformed: u64,
    pub partial: u64,
    pub non_finite: u64,
    pub saturated: u64,
    /// Header lines the stream began with (`t,x,y,z`): its layout, not a reject and not a line
    /// of data (a header-like line after the data began is a reject, where it came).
    pub headers: u64,
}

/// How lines without a time column get their time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StampClock {
    /// By a counter at a rate given (stated with `--rate`, or the profile's for a file), Hz.
    Counted(f64),
    /// From their arrival, at the rate measured from the arrivals, Hz.
    Measured(f64),
    /// From their arrival; the rate is being measured (the first second is held).
    Measuring,
    /// Each at its arrival (no rate known, none measured).
    Arrival,
}

/// A line whose layout the next line decides.
#[derive(Clone, Debug)]
struct Held {
    parsed: ParsedLine,
    line: Vec<u8>,
    arrival_s: f64,
}

/// 4 for `t,x,y,z`, 3 for `x,y,z`.
fn field_count(parsed: &ParsedLine) -> usize {
    if parsed.t.is_some() { 4 } else { 3 }
}

/// Cuts a byte stream into lines and turns them into samples in nT.
#[derive(Clone, Debug)]
pub struct LineDecoder {
    /// The line being assembled; while skipping, what is kept of the line being skipped.
    pending: Vec<u8>,
    /// Throw away everything up to the next newline (a fragment of a line, or an overlong line).
    skipping: Option<SkipReason>,
    to_nt: f64,
    range_nt: Option<f64>,
    rate_hz: Option<f64>,
    time_offset_s: f64,
    /// Lines stamped from the rate so far.
    stamped: u64,
    /// Stamps lines without time from their arrival at the measured rate (a live sensor with
    /// no stated rate); `rate_hz` is then only the profile's word, for the last lines of a
    /// stream too short to measure.
    arrival: Option<ArrivalClock>,
    /// Samples waiting for their time from the arrival clock, in order.
    unstamped: Vec<Sample>,
    /// Time stamps the arrival clock has given, not yet set on `unstamped`.
    times: Vec<f64>,
    /// A line without time was taken.
    untimed: bool,
    /// Fields per line of the stream's layout now: named by its latest header or by the lines
    /// taken last.
    learned_fields: Option<usize>,
    /// A line that may be torn or stray, waiting for the next one.
    held: Option<Held>,
    /// A line of data (good or bad) has come: a header from here on is a reject.
    begun: bool,
    counts: LineCounts,
    /// Lines that are no sample, not yet taken by [`LineDecoder::take_rejected`].
    rejected: Vec<RejectedLine>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum SkipReason {
    Fragment,
    Overlong,
}

impl SkipReason {
    fn describe(self) -> &'static str {
        match self {
            SkipReason::Fragment => {
                "fragment: the rest of a line that began before the port opened"
            }
            SkipReason::Overlong => "overlong line: no newline within 1024 bytes (first 1024 kept)",
        }
    }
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
            arrival: None,
            unstamped: Vec::new(),
            times: Vec::new(),
            untimed: false,
            learned_fields: None,
            held: None,
            begun: false,
            counts: LineCounts::default(),
            rejected: Vec::new(),
        }
    }

    pub fn counts(&self) -> LineCounts {
        self.counts
    }

    /// Lines without time are stamped from their arrival, on a clock at the rate measured from
    /// the arrivals ([`ArrivalClock`]), not by a counter at the rate given: for a live sensor
    /// whose rate was not stated. The rate given stays as the fallback of a stream too short to
    /// measure.
    pub fn clocked_by_arrival(mut self) -> LineDecoder {
        self.arrival = Some(ArrivalClock::new());
        self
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
    fn stamp_from_arrival(&mut self, arrival_s: f64, lines: usize, out: &mut Vec<Sample>) {
        let Some(clock) = self.arrival.as_mut() else {
            return;
        };
        clock.stamp(arrival_s, lines, &mut self.times);
        self.release_stamped(out);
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
        if self.unstamped.is_empty() {
            return;
        }
        if let Some(clock) = self.arrival.as_mut() {
            clock.idle(now_s, self.rate_hz, &mut self.times);
        }
        self.release_stamped(out);
    }

    /// Stamps every sample still waiting for the arrival clock, with what is known now.
    fn flush_arrival(&mut self, out: &mut Vec<Sample>) {
        if self.unstamped.is_empty() {
            return;
        }
        if let Some(clock) = self.arrival.as_mut() {
            clock.flush(self.rate_hz, &mut self.times);
        }
        self.release_stamped(out);
    }

    /// The lines rejected since the last call, in order, as they came.
    pub fn take_rejected(&mut self) -> Vec<RejectedLine> {
        std::mem::take(&mut self.rejected)
    }

    /// Decodes a chunk of the stream; `arrival_s` (seconds since the source started) stamps
    /// lines without time when there is no rate. Good samples are appended to `out`.
    pub fn push(&mut self, bytes: &[u8], arrival_s: f64, out: &mut Vec<Sample>) {
        let waiting = self.unstamped.len();
        self.push_lines(bytes, arrival_s, out);
        let arrived = self.unstamped.len().saturating_sub(waiting);
        if arrived > 0 {
            self.stamp_from_arrival(arrival_s, arrived, out);
        }
    }

    fn push_lines(&mut self, mut bytes: &[u8], arrival_s: f64, out: &mut Vec<Sample>) {
        while let Some(nl) = bytes.iter().position(|&b| b == b'\n') {
            let (head, rest) = bytes.split_at(nl);
            bytes = &rest[1..];
            if let Some(reason) = self.skipping.take() {
                self.keep_pending(head);
                let kept = std::mem::take(&mut self.pending);
                self.count_skipped(reason);
                self.reject(&kept, arrival_s, reason.describe().to_string());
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
        if self.skipping.is_some() {
            self.keep_pending(bytes);
        } else {
            self.pending.extend_from_slice(bytes);
            if self.pending.len() > MAX_LINE_BYTES {
                self.pending.truncate(MAX_LINE_BYTES);
                self.skipping = Some(SkipReason::Overlong);
            }
        }
    }

    /// Keeps the first [`MAX_LINE_BYTES`] of a line being skipped.
    fn keep_pending(&mut self, bytes: &[u8]) {
        let room = MAX_LINE_BYTES.saturating_sub(self.pending.len());
        self.pending
            .extend_from_slice(&bytes[..bytes.len().min(room)]);
    }

    /// The stream broke or ended: an unfinished line is counted as partial (and kept), and a
    /// held line is judged alone: taken when nothing was known of the layout, rejected when it
    /// differs from the lines before it. Its sample, if any, goes to `out`.
    pub fn end_of_stream(&mut self, arrival_s: f64, out: &mut Vec<Sample>) {
        let waiting = self.unstamped.len();
        self.judge_rest(arrival_s, out);
        let arrived = self.unstamped.len().saturating_sub(waiting);
        if arrived > 0 {
            self.stamp_from_arrival(arrival_s, arrived, out);
        }
        self.flush_arrival(out);
    }

    fn judge_rest(&mut self, arrival_s: f64, out: &mut Vec<Sample>) {
        let rest = std::mem::take(&mut self.pending);
        if let Some(reason) = self.skipping.take() {
            self.count_skipped(reason);
            self.reject(&rest, arrival_s, reason.describe().to_string());
        } else if !rest.iter().all(|b| b.is_ascii_whitespace()) {
            self.counts.lines += 1;
            self.counts.partial += 1;
            self.reject(
                &rest,
                arrival_s,
                "unfinished line: the stream ended before its newline".into(),
            );
        }
        if let Some(held) = self.held.take() {
            match self.learned_fields {
                None => {
                    self.learned_fields = Some(field_count(&held.parsed));
                    self.accept(held.parsed, &held.line, held.arrival_s, out);
                }
                Some(fields) => self.settle_held(held, fields, "the lines before it", out),
            }
        }
        self.pending = rest;
        self.pending.clear();
    }

    /// A device opened with data already waiting: the first bytes are most likely the tail of a
    /// line, so everything up to the first newline is set aside (counted as partial and kept).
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
            SkipReason::Overlong => {
                // Junk is data gone wrong; a fragment before the port opened is not data yet.
                self.begun = true;
                self.counts.malformed += 1;
            }
        }
    }

    fn reject(&mut self, line: &[u8], arrival_s: f64, reason: String) {
        self.rejected.push(RejectedLine {
            arrival_s: self.time_offset_s + arrival_s,
            reason,
            line: line[..line.len().min(MAX_LINE_BYTES)].to_vec(),
        });
    }

    fn take_line(&mut self, line: &[u8], arrival_s: f64, out: &mut Vec<Sample>) {
        if line.len() > MAX_LINE_BYTES {
            // The same verdict however the stream was cut into chunks.
            self.count_skipped(SkipReason::Overlong);
            self.reject(line, arrival_s, SkipReason::Overlong.describe().to_string());
            return;
        }
        match parse_line(line) {
            Ok(parsed) => {
                self.begun = true;
                self.judge_layout(parsed, line, arrival_s, out);
            }
            Err(LineError::Blank) => {}
            Err(LineError::Header { fields }) => {
                self.learned_fields = Some(fields);
                if let Some(held) = self.held.take() {
                    self.settle_held(held, fields, "the header after it", out);
                }
                if self.begun {
                    // A logger restarted, text typed into the port: kept where it came.
                    let reason = format!(
                        "header after the data began ({fields} columns): the layout from here on"
                    );
                    self.reject(line, arrival_s, reason);
                } else {
                    // The stream's header, as the file readers take a CSV's: its layout.
                    self.counts.headers += 1;
                }
            }
            Err(e @ LineError::Comment) => self.reject(line, arrival_s, e.to_string()),
            Err(e) => {
                self.begun = true;
                self.counts.lines += 1;
                match e {
                    LineError::Partial { .. } => self.counts.partial += 1,
                    LineError::NonFinite { .. } => self.counts.non_finite += 1,
                    _ => self.counts.malformed += 1,
                }
                self.reject(line, arrival_s, e.to_string());
            }
        }
    }

    /// Takes, holds or rejects a line that parsed, by its field count against the header or
    /// against its neighbours.
    fn judge_layout(
        &mut self,
        parsed: ParsedLine,
        line: &[u8],
        arrival_s: f64,
        out: &mut Vec<Sample>,
    ) {
        let fields = field_count(&parsed);
        if let Some(held) = self.held.take() {
            let held_fields = field_count(&held.parsed);
            if held_fields == fields {
                // Two agreeing lines: this is the stream's layout now.
                self.learned_fields = Some(fields);
                self.accept(held.parsed, &held.line, held.arrival_s, out);
                self.accept(parsed, line, arrival_s, out);
                return;
            }
            self.reject_layout(
                held_fields,
                &held.line,
                held.arrival_s,
                fields,
                "the next line",
            );
        }
        if self.learned_fields == Some(fields) {
            self.accept(parsed, line, arrival_s, out);
        } else {
            self.held = Some(Held {
                parsed,
                line: line.to_vec(),
                arrival_s,
            });
        }
    }

    /// Takes a held line whose layout is `fields`, else rejects it.
    fn settle_held(&mut self, held: Held, fields: usize, against: &str, out: &mut Vec<Sample>) {
        let held_fields = field_count(&held.parsed);
        if held_fields == fields {
            self.accept(held.parsed, &held.line, held.arrival_s, out);
        } else {
            self.reject_layout(held_fields, &held.line, held.arrival_s, fields, against);
        }
    }

    /// A line of `fields` fields where `expected` were due: cut short when it has fewer (a torn
    /// `t,x,y,z`), malformed when it has more (a stray line).
    fn reject_layout(
        &mut self,
        fields: usize,
        line: &[u8],
        arrival_s: f64,
        expected: usize,
        against: &str,
    ) {
        self.counts.lines += 1;
        let kind = if fields < expected {
            self.counts.partial += 1;
            "torn"
        } else {
            self.counts.malformed += 1;
            "stray"
        };
        let reason = format!("{kind} line: {fields} fields where {against} has {expected}");
        self.reject(line, arrival_s, reason);
    }

    /// A line of the stream's layout: checked against the range and stamped.
    fn accept(&mut self, parsed: ParsedLine, line: &[u8], arrival_s: f64, out: &mut Vec<Sample>) {
        self.counts.lines += 1;
        let raw = parsed.values.map(|v| v * self.to_nt);
        if let Some(range) = self.range_nt
            && raw.iter().any(|v| v.abs() >= range)
        {
            self.counts.saturated += 1;
            let reason = format!("saturated: a value at or beyond the sensor's range {range} nT");
            self.reject(line, arrival_s, reason);
            return;
        }
        if !raw.iter().all(|v| v.is_finite()) {
            self.counts.non_finite += 1;
            self.reject(line, arrival_s, "not finite once scaled to nT".into());
            return;
        }
        self.untimed |= parsed.t.is_none();
        if parsed.t.is_none() && self.arrival.is_some() {
            // Timed when the read it came in is complete.
            self.unstamped.push(Sample { t: f64::NAN, raw });
            return;
        }
        if parsed.t.is_some() {
            // Lines without time before this one keep their place.
            self.flush_arrival(out);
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

    /// The samples of a whole stream, its end included.
    fn decode_to_end(chunks: &[&[u8]], d: &mut LineDecoder) -> Vec<Sample> {
        let mut out = decode(chunks, d);
        d.end_of_stream(0.0, &mut out);
        out
    }

    /// The reasons and texts of the lines rejected so far.
    fn rejected(d: &mut LineDecoder) -> Vec<(String, String)> {
        d.take_rejected()
            .into_iter()
            .map(|r| (r.reason, String::from_utf8_lossy(&r.line).into_owned()))
            .collect()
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
        let out = decode_to_end(&[text], &mut d);
        assert_eq!(out.len(), 2);
        assert_eq!(out[0], Sample::new(0.5, [1000.0, 2000.0, 3000.0]));
        assert_eq!(out[1], Sample::new(1.0, [-4000.0, 5000.0, 6000.0]));
        let c = d.counts();
        assert_eq!(
            c,
            LineCounts {
                lines: 8,
                malformed: 1,
                partial: 3,
                non_finite: 1,
                saturated: 1,
                headers: 1,
            }
        );
        // Every line but the two samples and the header (the stream's layout, counted) is
        // kept, each as it came; a line of an odd layout is kept once the next line of numbers
        // has judged it (after any line of no numbers between them), each with its own
        // arrival time.
        let kept: Vec<String> = rejected(&mut d).into_iter().map(|(_, l)| l).collect();
        assert_eq!(
            kept,
            [
                "0.6,100,0,0",
                "0.7,nan,1,1",
                "0.9,a,b,c",
                "0.8,1,2",
                "1.2,7",
                "1.1,7,8"
            ]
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
        let out = decode_to_end(&[&junk, &junk, b"\n1,2,3\n"], &mut d);
        assert_eq!(out.len(), 1);
        assert_eq!(d.counts().malformed, 1);
        let kept = d.take_rejected();
        assert_eq!(kept.len(), 1);
        assert_eq!(kept[0].line, vec![0xAAu8; MAX_LINE_BYTES]);
        assert!(kept[0].reason.contains("overlong"), "{}", kept[0].reason);
    }

    #[test]
    fn fragment_after_open_is_skipped_and_clock_jumps_the_gap() {
        let mut d = LineDecoder::new(1.0, None, Some(100.0), 5.0);
        d.skip_to_next_line();
        let out = decode_to_end(&[b"45.6,7,8\n1,2,3\n"], &mut d);
        assert_eq!(out, vec![Sample::new(5.0, [1.0, 2.0, 3.0])]);
        assert_eq!(d.counts().partial, 1);
        let kept = rejected(&mut d);
        assert_eq!(kept.len(), 1);
        assert_eq!(kept[0].1, "45.6,7,8");
        assert!(kept[0].0.starts_with("fragment"), "{kept:?}");
        d.resync_clock(2.0);
        let out = decode(&[b"1,2,3\n"], &mut d);
        assert_eq!(out[0].t, 5.0 + 2.0);
    }

    #[test]
    fn arrival_time_without_rate() {
        let mut d = LineDecoder::new(1.0, None, None, 10.0);
        let mut out = Vec::new();
        d.push(b"1,2,3\n", 0.25, &mut out);
        d.end_of_stream(0.5, &mut out);
        assert_eq!(out[0].t, 10.25);
    }

    /// `n` lines `t,x,y,z` from `t0` (`with_time`) or `x,y,z`.
    fn good_lines(n: usize, with_time: bool) -> String {
        (0..n)
            .map(|i| {
                let xyz = format!("{},-3000,40000", 20000 + i);
                if with_time {
                    format!("{},{xyz}\n", i as f64 * 0.01)
                } else {
                    format!("{xyz}\n")
                }
            })
            .collect()
    }

    #[test]
    fn a_torn_first_line_of_three_fields_costs_only_itself() {
        let mut d = LineDecoder::new(1.0, None, None, 0.0);
        let text = format!("5.2,-20000.5,40000\n{}", good_lines(100, true));
        let out = decode_to_end(&[text.as_bytes()], &mut d);
        assert_eq!(out.len(), 100);
        assert_eq!(out[0].t, 0.0);
        assert_eq!(d.counts().partial, 1);
        let kept = rejected(&mut d);
        assert_eq!(kept.len(), 1);
        assert_eq!(kept[0].1, "5.2,-20000.5,40000");
        assert!(kept[0].0.starts_with("torn line: 3 fields"), "{kept:?}");
    }

    #[test]
    fn a_stray_first_line_of_four_fields_costs_only_itself() {
        let mut d = LineDecoder::new(1.0, None, Some(100.0), 0.0);
        let text = format!("1,2,3,4\n{}", good_lines(100, false));
        let out = decode_to_end(&[text.as_bytes()], &mut d);
        assert_eq!(out.len(), 100);
        assert_eq!((out[0].t, out[99].t), (0.0, 0.99));
        assert_eq!(d.counts().malformed, 1);
        assert!(rejected(&mut d)[0].0.starts_with("stray line: 4 fields"));
    }

    #[test]
    fn a_lone_odd_line_mid_stream_is_rejected_and_a_new_layout_is_taken() {
        let mut d = LineDecoder::new(1.0, None, Some(10.0), 0.0);
        // A t,x,y,z stream with one line that lost its first field, then two in x,y,z: the
        // device switched format.
        let text = b"0,1,2,3\n0.1,1,2,3\n1,2,3\n0.3,1,2,3\n4,5,6\n7,8,9\n";
        let out = decode_to_end(&[text], &mut d);
        let t: Vec<f64> = out.iter().map(|s| s.t).collect();
        assert_eq!(t, [0.0, 0.1, 0.3, 0.0, 0.1]);
        assert_eq!(rejected(&mut d)[0].1, "1,2,3");
        assert_eq!(d.counts().partial, 1);
    }

    #[test]
    fn the_header_decides_the_layout() {
        let mut d = LineDecoder::new(1.0, None, Some(10.0), 0.0);
        let out = decode_to_end(&[b"x,y,z\n1,2,3\n0.1,1,2,3\n4,5,6\n"], &mut d);
        assert_eq!(out.len(), 2);
        let kept = rejected(&mut d);
        assert_eq!(kept.len(), 1, "the header is no reject: {kept:?}");
        assert_eq!(kept[0].1, "0.1,1,2,3");
        assert_eq!(d.counts().malformed, 1);
        assert_eq!(d.counts().headers, 1);
    }

    #[test]
    fn a_header_like_line_mid_stream_costs_nothing_after_it() {
        // A t,x,y,z stream; someone's `x,y,z` (a restarted logger's header) in the middle.
        let mut text = String::new();
        for i in 0..50 {
            text.push_str(&format!("{}.0,1,2,3\n", i));
        }
        text.push_str("x,y,z\n");
        for i in 50..100 {
            text.push_str(&format!("{}.0,1,2,3\n", i));
        }
        let mut d = LineDecoder::new(1.0, None, None, 0.0);
        let out = decode_to_end(&[text.as_bytes()], &mut d);
        assert_eq!(out.len(), 100, "every t,x,y,z line is a sample");
        let kept = rejected(&mut d);
        assert_eq!(kept.len(), 1, "{kept:?}");
        assert_eq!(kept[0].1, "x,y,z");
        assert!(kept[0].0.contains("after the data began"), "{kept:?}");
        assert_eq!(d.counts().headers, 0);
    }

    #[test]
    fn a_header_after_comments_or_a_fragment_is_the_streams() {
        for text in [
            &b"# logger v2
t,x,y,z
0,1,2,3
0.1,1,2,3
"[..],
            b"t,x,y,z
0,1,2,3
0.1,1,2,3
",
        ] {
            let mut d = LineDecoder::new(1.0, None, None, 0.0);
            assert_eq!(decode_to_end(&[text], &mut d).len(), 2);
            assert_eq!(d.counts().headers, 1);
            let kept = rejected(&mut d);
            assert!(kept.iter().all(|(_, l)| !l.contains("t,x,y,z")), "{kept:?}");
        }
        // A port opened mid-line: the fragment is kept, the header after it is the stream's.
        let mut d = LineDecoder::new(1.0, None, None, 0.0);
        d.skip_to_next_line();
        let out = decode_to_end(
            &[b"5,1,2,3
t,x,y,z
0,1,2,3
0.1,1,2,3
"],
            &mut d,
        );
        assert_eq!(out.len(), 2);
        assert_eq!(d.counts().headers, 1);
        assert_eq!(rejected(&mut d).len(), 1, "the fragment");
    }

    #[test]
    fn after_a_reconnect_a_line_of_the_known_layout_is_taken_at_once() {
        let mut d = LineDecoder::new(1.0, None, None, 0.0);
        let mut out = decode(&[b"0,1,2,3\n0.1,1,2,3\n0.2,1"], &mut d);
        d.end_of_stream(0.0, &mut out);
        assert_eq!(out.len(), 2);
        d.push(b"0.3,1,2,3\n", 0.0, &mut out);
        assert_eq!(out.len(), 3, "held although it agrees with the stream");
        assert_eq!(rejected(&mut d)[0].1, "0.2,1");
    }
}
