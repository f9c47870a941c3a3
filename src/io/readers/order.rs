//! The order of a recording's time stamps, row to row: where the time goes backward and where
//! a stamp repeats the row before's (and where the whole row does).
//!
//! The time check ([`crate::survey::times`]) judges rows against the track by the typical
//! step: it tolerates a step back of one typical step (two rows swapped) and takes a repeated
//! stamp as none, since neither moves a position along a strip by more than a step. What takes
//! its turn rates along the rows' times (a calibration's derivatives, an average over seconds)
//! is changed by them all the same, so they are counted here, from one row to the next, and
//! each command decides what they mean for its result (see `cli::time_order`).
//!
//! Fed in row order with O(1) state, so a file read whole and one streamed step by step count
//! the same rows and name the same lines.

use super::Recording;
use crate::echo::Num;

/// The first row of a kind of fault: its line (None: a stream with no lines) and its time and
/// the time of the row before it, s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FirstAt {
    pub line: Option<usize>,
    pub t_s: f64,
    pub before_s: f64,
}

/// How many rows show a fault, and the first of them.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Counted {
    pub count: usize,
    pub first: Option<FirstAt>,
}

impl Counted {
    #[inline]
    fn add(&mut self, at: FirstAt) {
        self.count += 1;
        if self.first.is_none() {
            self.first = Some(at);
        }
    }
}

/// The time order of a recording's rows.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct TimeOrder {
    /// Rows whose time is before the row before's.
    pub backward: Counted,
    /// Rows whose time is the row before's (the duplicated ones among them).
    pub repeated: Counted,
    /// Rows that repeat the row before exactly: stamp and readings.
    pub duplicated: Counted,
    /// Steps judged: pairs of consecutive rows with finite times.
    pub steps: usize,
    last: Option<(f64, [f64; 3])>,
}

/// The share of repeated stamps beyond which seconds cannot be had as rows from the typical
/// spacing (the median of the positive steps, which leaves the repeats out): rows come
/// 1/(1 − share) times as fast as it says, 5 % off at this share. An average asked in seconds
/// (`apply --window`) is refused past it; a few repeats (a logger's hiccup) change nothing.
pub const REPEATED_SHARE_FOR_SECONDS: f64 = 0.05;

impl TimeOrder {
    /// The order of a recording's rows; nothing for one without a time column (its stamps
    /// were made from the rate, in order).
    pub fn of(rec: &Recording) -> TimeOrder {
        let mut order = TimeOrder::default();
        if rec.has_time {
            for (k, s) in rec.samples.iter().enumerate() {
                order.push(s.t, s.raw, rec.lines.line_of(k));
            }
        }
        order
    }

    /// The next row, in the file's order. A time that is not a number is skipped (the time
    /// check names it); the rows either side of it are compared.
    #[inline]
    pub fn push(&mut self, t_s: f64, raw: [f64; 3], line: Option<usize>) {
        if !t_s.is_finite() {
            return;
        }
        if let Some((before_s, before_raw)) = self.last {
            self.steps += 1;
            let at = FirstAt {
                line,
                t_s,
                before_s,
            };
            if t_s < before_s {
                self.backward.add(at);
            } else if t_s == before_s {
                self.repeated.add(at);
                if raw == before_raw {
                    self.duplicated.add(at);
                }
            }
        }
        self.last = Some((t_s, raw));
    }

    /// True when every time is after the one before.
    pub fn is_clean(&self) -> bool {
        self.backward.count == 0 && self.repeated.count == 0
    }

    /// The share of the steps whose stamp repeats the row before's.
    pub fn repeated_share(&self) -> f64 {
        if self.steps == 0 {
            0.0
        } else {
            self.repeated.count as f64 / self.steps as f64
        }
    }

    /// The faults in words, `file` naming the recording: "spin.csv: the time goes backward at
    /// 1 place (first at line 5003: 19.996 s after 20 s); …". None when clean.
    pub fn sentence(&self, file: &str) -> Option<String> {
        if self.is_clean() {
            return None;
        }
        // The file is named once, ahead; each first row by its line.
        let at = |f: &FirstAt| f.line.map_or("a row".to_string(), |l| format!("line {l}"));
        let mut parts = Vec::new();
        if let Some(f) = &self.backward.first {
            let n = self.backward.count;
            let places = if n == 1 { "place" } else { "places" };
            parts.push(format!(
                "the time goes backward at {n} {places} (first at {}: {} s after {} s)",
                at(f),
                Num(f.t_s),
                Num(f.before_s)
            ));
        }
        if let Some(f) = &self.repeated.first {
            let n = self.repeated.count;
            let rows = if n == 1 { "row shares" } else { "rows share" };
            parts.push(format!(
                "{n} {rows} the time stamp of the row before (first at {}, {} s)",
                at(f),
                Num(f.t_s)
            ));
        }
        if let Some(f) = &self.duplicated.first {
            let n = self.duplicated.count;
            let rows = if n == 1 { "row repeats" } else { "rows repeat" };
            parts.push(format!(
                "{n} {rows} the row before them exactly (first at {})",
                at(f)
            ));
        }
        Some(format!("{file}: {}", parts.join("; ")))
    }

    /// The counts and first lines as JSON, for the reports that carry them.
    pub fn to_json(&self) -> serde_json::Value {
        let first = |c: &Counted| c.first.and_then(|f| f.line);
        serde_json::json!({
            "backward_steps": self.backward.count,
            "first_backward_line": first(&self.backward),
            "repeated_stamps": self.repeated.count,
            "first_repeated_line": first(&self.repeated),
            "duplicated_rows": self.duplicated.count,
            "first_duplicated_line": first(&self.duplicated),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn order_of(times: &[f64], raws: impl Fn(usize) -> [f64; 3]) -> TimeOrder {
        let mut o = TimeOrder::default();
        for (i, &t) in times.iter().enumerate() {
            o.push(t, raws(i), Some(i + 2));
        }
        o
    }

    #[test]
    fn a_swap_a_repeat_and_a_duplicate_are_counted_with_their_first_lines() {
        let distinct = |i: usize| [i as f64, 0.0, 0.0];
        let clean = order_of(&[0.0, 0.1, 0.2, 0.3], distinct);
        assert!(clean.is_clean() && clean.sentence("s.csv").is_none());
        assert_eq!(clean.steps, 3);
        let swapped = order_of(&[0.0, 0.2, 0.1, 0.3], distinct);
        assert_eq!(swapped.backward.count, 1);
        assert_eq!(swapped.backward.first.unwrap().line, Some(4));
        let s = swapped.sentence("s.csv").unwrap();
        assert!(
            s.contains(
                "s.csv: the time goes backward at 1 place (first at line 4: 0.1 s after 0.2 s)"
            ),
            "{s}"
        );
        let pairs = order_of(&[0.0, 0.0, 0.2, 0.2, f64::NAN, 0.4], distinct);
        assert_eq!((pairs.repeated.count, pairs.duplicated.count), (2, 0));
        assert_eq!(pairs.steps, 4, "the row without a time is skipped");
        assert!((pairs.repeated_share() - 0.5).abs() < 1e-12);
        let twice = order_of(&[0.0, 0.0, 0.1, 0.1], |i| [(i / 2) as f64, 1.0, 2.0]);
        assert_eq!((twice.repeated.count, twice.duplicated.count), (2, 2));
        let s = twice.sentence("s.csv").unwrap();
        assert!(s.contains("2 rows repeat the row before them exactly (first at line 3)"));
    }
}
