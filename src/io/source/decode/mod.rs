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

//!
//! Its parts: framing and the counts here, the layout of each line in [`layout`], lines torn
//! inside a field in [`shape`], the time stamps of lines without time in [`clock`].

mod clock;
mod layout;
mod shape;
#[cfg(test)]
mod tests;

use super::SourceOptions;
use super::arrival::ArrivalClock;
use crate::io::line::RejectedLine;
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
    /// Lines of data that were waiting in the port when it opened: sent before the open, at
    /// times nobody can know; kept as rejects (counted in `lines`).
    pub before_open: u64,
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

/// Cuts a byte stream into lines and turns them into samples in nT.
#[derive(Clone, Debug)]
pub struct LineDecoder {
    /// The line being assembled; while skipping, what is kept of the line being skipped.
    pending: Vec<u8>,
    /// Throw away everything up to the next newline (a fragment of a line, or an overlong line).
    skipping: Option<SkipReason>,
    /// Bytes of the stream still to come that were waiting in the port when it opened.
    waiting_left: usize,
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
    /// The column order the latest header named, for lines of its field count (None: the
    /// plain `x,y,z` / `t,x,y,z`).
    header_order: Option<(usize, crate::io::line::ColumnOrder)>,
    /// The latest header cannot be applied (why): lines of data are refused until a header
    /// that can, never read in another order.
    refusing: Option<String>,
    /// A line that may be torn or stray, waiting for the next one.
    held: Option<layout::Held>,
    /// A line of data (good or bad) has come: a header from here on is a reject.
    begun: bool,
    /// The shape of the stream's lines (decimals, digits), learned from its first good lines:
    /// a line torn inside a field departs from it.
    shape: shape::LineShape,
    /// Lines held while the shape is learned (at most [`shape::LEARN_LINES`]), to be judged
    /// by it.
    early: Vec<layout::Early>,
    /// Lines of one read (its arrival) put in `unstamped`, not yet given to the arrival clock.
    clock_group: Option<(f64, usize)>,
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
                reason: format!("must be a positive number, got {}", crate::echo::Num(r)),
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
            waiting_left: 0,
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
            header_order: None,
            refusing: None,
            held: None,
            begun: false,
            shape: shape::LineShape::default(),
            early: Vec::new(),
            clock_group: None,
            counts: LineCounts::default(),
            rejected: Vec::new(),
        }
    }

    pub fn counts(&self) -> LineCounts {
        self.counts
    }

    /// The lines rejected since the last call, in order, as they came.
    pub fn take_rejected(&mut self) -> Vec<RejectedLine> {
        std::mem::take(&mut self.rejected)
    }

    /// Decodes a chunk of the stream; `arrival_s` (seconds since the source started) stamps
    /// lines without time when there is no rate. Good samples are appended to `out`.
    pub fn push(&mut self, bytes: &[u8], arrival_s: f64, out: &mut Vec<Sample>) {
        self.push_lines(bytes, arrival_s, out);
        self.clock_pending(out);
    }

    fn push_lines(&mut self, mut bytes: &[u8], arrival_s: f64, out: &mut Vec<Sample>) {
        // A line ends at LF, CR or CRLF: a sensor that ends its lines with a lone CR (some
        // loggers and old firmwares do) would otherwise be read as one endless line, and every
        // reading lost to an "overlong" reject. CRLF's LF then ends a blank line, ignored.
        while let Some(nl) = bytes.iter().position(|&b| b == b'\n' || b == b'\r') {
            let (head, rest) = bytes.split_at(nl);
            bytes = &rest[1..];
            // The line ended before the open: all of it was waiting in the port.
            let waited = self.waiting_left > nl;
            self.waiting_left = self.waiting_left.saturating_sub(nl + 1);
            if let Some(reason) = self.skipping.take() {
                self.keep_pending(head);
                let kept = std::mem::take(&mut self.pending);
                self.count_skipped(reason);
                self.reject(&kept, arrival_s, reason.describe().to_string());
                continue;
            }
            if waited {
                let mut line = std::mem::take(&mut self.pending);
                line.extend_from_slice(head);
                self.take_waiting_line(&line, arrival_s, out);
                line.clear();
                self.pending = line;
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
        self.waiting_left = self.waiting_left.saturating_sub(bytes.len());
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
        self.judge_rest(arrival_s, out);
        self.settle_early(out);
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
        self.settle_held_at_end(out);
        self.pending = rest;
        self.pending.clear();
    }

    /// A device opened with data already waiting: the first bytes are most likely the tail of a
    /// line, so everything up to the first newline is set aside (counted as partial and kept).
    pub fn skip_to_next_line(&mut self) {
        self.pending.clear();
        self.skipping = Some(SkipReason::Fragment);
    }

    /// A device opened with `bytes` already waiting in it (none: nothing to set aside). Its first
    /// line is most likely a fragment ([`LineDecoder::skip_to_next_line`]); the lines of data
    /// that end within the bytes were sent before the open. A sensor sends into a port nobody
    /// reads (the buffer holds the last few kilobytes: a second ago, or an hour), so when is
    /// not known; timing them back from the open at the sensor's period (as they were) puts
    /// them before the recording began, at made-up times, and a surveyor's walk starts when the
    /// port opens. They are kept as rejects saying so, not samples; the line that was
    /// half-waiting, half-sent after the open, is a sample as any other.
    pub fn set_aside_waiting(&mut self, bytes: usize) {
        if bytes > 0 {
            self.skip_to_next_line();
        }
        self.waiting_left = bytes;
    }

    /// A line that ended before the open: a line of data without its own time is kept as a
    /// reject that says so; any other (one with its `t`, which says when it was sent; a header,
    /// a comment, a malformed line) is judged as it would be after the open.
    fn take_waiting_line(&mut self, line: &[u8], arrival_s: f64, out: &mut Vec<Sample>) {
        let untimed = |p: crate::io::line::ParsedLine| p.t.is_none();
        if line.len() <= MAX_LINE_BYTES && crate::io::line::parse_line(line).is_ok_and(untimed) {
            self.counts.lines += 1;
            self.counts.before_open += 1;
            self.reject(
                line,
                arrival_s,
                "waiting in the port when it opened: sent before the open, at a time that cannot be known".into(),
            );
        } else {
            self.take_line(line, arrival_s, out);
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
}
