//! The layout of each line (`t,x,y,z` or `x,y,z`), judged against the header or the lines
//! around it (see the parent module's notes), and the taking of a line of the layout.

use super::shape::Verdict;
use super::{LineDecoder, MAX_LINE_BYTES, SkipReason};
use crate::io::line::{ColumnOrder, LineError, ParsedLine, parse_line};
use crate::sample::Sample;

/// A line whose layout the next line decides.
#[derive(Clone, Debug)]
pub(super) struct Held {
    parsed: ParsedLine,
    line: Vec<u8>,
    arrival_s: f64,
}

/// 4 for `t,x,y,z`, 3 for `x,y,z`.
fn field_count(parsed: &ParsedLine) -> usize {
    if parsed.t.is_some() { 4 } else { 3 }
}

impl LineDecoder {
    pub(super) fn take_line(&mut self, line: &[u8], arrival_s: f64, out: &mut Vec<Sample>) {
        if line.len() > MAX_LINE_BYTES {
            // The same verdict however the stream was cut into chunks.
            self.count_skipped(SkipReason::Overlong);
            self.reject(line, arrival_s, SkipReason::Overlong.describe().to_string());
            return;
        }
        match parse_line(line) {
            Ok(_) if self.refusing.is_some() => {
                self.begun = true;
                self.counts.lines += 1;
                self.counts.malformed += 1;
                let reason = self.refusing.clone().unwrap_or_default();
                self.reject(line, arrival_s, reason);
            }
            Ok(parsed) => {
                self.begun = true;
                self.judge_layout(parsed, line, arrival_s, out);
            }
            Err(LineError::Blank) => {}
            Err(LineError::Header { fields }) => {
                self.learned_fields = Some(fields);
                // Its columns are mapped by name; a header whose columns cannot be is refused
                // with every line after it, never read in another order.
                match crate::io::line::header_order(line) {
                    Ok(order) => {
                        self.refusing = None;
                        self.header_order =
                            (order != ColumnOrder::plain(fields)).then_some((fields, order));
                    }
                    Err(why) => {
                        self.header_order = None;
                        self.refusing = Some(format!(
                            "after the header '{}', which cannot be applied: {why} (its lines are refused, never read in another order)",
                            String::from_utf8_lossy(line).trim()
                        ));
                    }
                }
                // A header says a logger (re)started: its lines may be printed anew. Those
                // held for the shape before it are judged by what they showed.
                self.settle_early(out);
                self.shape = super::shape::LineShape::default();
                if let Some(held) = self.held.take() {
                    self.settle_held(held, fields, "the header after it", out);
                }
                if let Some(why) = self.refusing.clone() {
                    let reason = format!("header that cannot be applied: {why}");
                    self.reject(line, arrival_s, reason);
                } else if self.begun {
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

    /// The stream ended with a line held: judged alone, taken when nothing was known of the
    /// layout, else by the lines before it.
    pub(super) fn settle_held_at_end(&mut self, out: &mut Vec<Sample>) {
        if let Some(held) = self.held.take() {
            match self.learned_fields {
                None => {
                    self.learned_fields = Some(field_count(&held.parsed));
                    self.accept(held.parsed, &held.line, held.arrival_s, out);
                }
                Some(fields) => self.settle_held(held, fields, "the lines before it", out),
            }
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
    fn accept(&mut self, plain: ParsedLine, line: &[u8], arrival_s: f64, out: &mut Vec<Sample>) {
        self.counts.lines += 1;
        // In the order the header named (the shape is judged on the line as it stands).
        let parsed = match self.header_order {
            Some((fields, order)) if fields == field_count(&plain) => order.apply(plain),
            _ => plain,
        };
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
        let mut fields = [0.0; 4];
        let n = plain
            .t
            .into_iter()
            .chain(plain.values)
            .zip(&mut fields)
            .map(|(v, f)| *f = v)
            .count();
        if n != self.shape.fields() {
            // The shape of another layout is learned afresh: the lines held for this one first.
            self.settle_early(out);
        }
        match self.shape.judge(line, &fields[..n]) {
            Verdict::Sample => self.take_sample(parsed.t, raw, arrival_s, out),
            Verdict::Torn(reason) => self.reject_torn(line, arrival_s, reason),
            Verdict::Learning => {
                self.early.push(Early {
                    t: parsed.t,
                    raw,
                    fields,
                    n,
                    line: line.to_vec(),
                    arrival_s,
                });
                if self.shape.learned_enough() || self.held_too_long(arrival_s) {
                    self.settle_early(out);
                }
            }
        }
    }

    /// The lines held while the stream's shape is learned are judged by what is learned now
    /// (the shape is learned, the stream paused or ended, a new layout or header came): each
    /// is a sample or a torn line's reject, in order, at its own arrival. The rejects come
    /// after those of other lines that came meanwhile.
    pub(super) fn settle_early(&mut self, out: &mut Vec<Sample>) {
        if self.early.is_empty() {
            return;
        }
        let early = std::mem::take(&mut self.early);
        let lines: Vec<(&[u8], &[f64])> = early
            .iter()
            .map(|e| (&e.line[..], &e.fields[..e.n]))
            .collect();
        let verdicts = self.shape.settle(&lines);
        for (e, verdict) in early.into_iter().zip(verdicts) {
            match verdict {
                Some(reason) => self.reject_torn(&e.line, e.arrival_s, reason),
                None => self.take_sample(e.t, e.raw, e.arrival_s, out),
            }
        }
    }

    /// Whether the lines held for the shape have waited [`EARLY_HOLD_MAX_S`] by `now_s`: a slow
    /// sensor (10 Hz: 256 lines are 25 s) is not kept off the screen while its shape is learned.
    pub(super) fn held_too_long(&self, now_s: f64) -> bool {
        self.early
            .first()
            .is_some_and(|e| now_s - e.arrival_s() >= EARLY_HOLD_MAX_S)
    }

    /// A line torn inside a field: cut short, as a line with a field missing is.
    fn reject_torn(&mut self, line: &[u8], arrival_s: f64, reason: String) {
        self.counts.partial += 1;
        self.reject(line, arrival_s, reason);
    }

    /// A line judged a sample: stamped (`t`, else by the rate, the arrival clock or its
    /// arrival) into `out`, or held for the arrival clock.
    fn take_sample(
        &mut self,
        t: Option<f64>,
        raw: [f64; 3],
        arrival_s: f64,
        out: &mut Vec<Sample>,
    ) {
        self.untimed |= t.is_none();
        if t.is_none() && self.arrival.is_some() {
            // Timed with the other lines that arrived with it, in one read.
            self.unstamped.push(Sample { t: f64::NAN, raw });
            match &mut self.clock_group {
                Some((a, lines)) if *a == arrival_s => *lines += 1,
                _ => {
                    self.clock_pending(out);
                    self.clock_group = Some((arrival_s, 1));
                }
            }
            return;
        }
        if t.is_some() {
            // Lines without time before this one keep their place.
            self.flush_arrival(out);
        }
        let t = match (t, self.rate_hz) {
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

/// The longest a line is held for the stream's shape, s (its arrival to the settling): the
/// lines held by then are judged if enough came (at 1–3 kHz they are), else taken as before.
pub(super) const EARLY_HOLD_MAX_S: f64 = 1.0;

/// A line of the stream's layout held while the stream's shape is learned.
#[derive(Clone, Debug)]
pub(super) struct Early {
    t: Option<f64>,
    /// In nT.
    raw: [f64; 3],
    /// The line's numbers as the shape judges them (the time first, if any).
    fields: [f64; 4],
    n: usize,
    line: Vec<u8>,
    arrival_s: f64,
}

impl Early {
    pub(super) fn arrival_s(&self) -> f64 {
        self.arrival_s
    }
}
