//! `rejects.csv`: every line the source sent that is not a sample, with its arrival time and the
//! reason, so nothing the sensor sent is ever gone. Capped at [`REJECTS_MAX_BYTES`]; what does
//! not fit is counted (`rejects_cut` in `session.toml`).

use super::writer::{Command, csv_field};
use crate::io::line::{RejectSink, RejectedLine};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};

/// Most bytes `rejects.csv` grows to (64 MiB, about a million typical lines): a source that sends
/// nothing but junk cannot fill the disk the samples need.
pub const REJECTS_MAX_BYTES: u64 = 64 << 20;

/// What has gone into `rejects.csv`, shared by the session and the source's reader thread.
#[derive(Debug, Default)]
pub(super) struct RejectTally {
    pub(super) bytes: AtomicU64,
    pub(super) rows: AtomicU64,
    pub(super) cut: AtomicU64,
    /// The lines rejected since the session was opened, by reason (the first
    /// [`REASONS_KEPT`] reasons named; what the screen says of them).
    pub(super) reasons: Mutex<Vec<(String, u64)>>,
}

/// Distinct reasons a tally names (a source sending junk of every kind cannot grow it).
const REASONS_KEPT: usize = 16;

/// The lines a session has rejected since it was opened, as the screen says them: how many,
/// and the reason most of them had (with how many had it).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RejectsSeen {
    pub lines: u64,
    pub reason: String,
    pub of_reason: u64,
}

impl RejectTally {
    pub(super) fn starting_at(bytes: u64, rows: u64, cut: u64) -> RejectTally {
        RejectTally {
            bytes: AtomicU64::new(bytes),
            rows: AtomicU64::new(rows),
            cut: AtomicU64::new(cut),
            reasons: Mutex::new(Vec::new()),
        }
    }

    /// The lines rejected since the session was opened (None: none).
    pub(super) fn seen(&self) -> Option<RejectsSeen> {
        let reasons = self.reasons.lock().unwrap_or_else(|p| p.into_inner());
        let lines = reasons.iter().map(|(_, n)| n).sum();
        let (reason, of_reason) = reasons.iter().max_by_key(|(_, n)| *n)?;
        Some(RejectsSeen {
            lines,
            reason: reason.clone(),
            of_reason: *of_reason,
        })
    }

    fn count_reasons(&self, lines: &[RejectedLine]) {
        let mut reasons = self.reasons.lock().unwrap_or_else(|p| p.into_inner());
        for line in lines {
            match reasons.iter().position(|(r, _)| *r == line.reason) {
                Some(i) => reasons[i].1 += 1,
                None if reasons.len() < REASONS_KEPT => reasons.push((line.reason.clone(), 1)),
                None => {}
            }
        }
    }

    pub(super) fn rows(&self) -> u64 {
        self.rows.load(Ordering::Relaxed)
    }

    pub(super) fn cut(&self) -> u64 {
        self.cut.load(Ordering::Relaxed)
    }
}

/// A session's `rejects.csv` as a source's [`RejectSink`] ([`super::Session::reject_log`]).
pub struct RejectLog {
    pub(super) tx: mpsc::Sender<Command>,
    pub(super) tally: Arc<RejectTally>,
}

impl RejectSink for RejectLog {
    fn reject(&mut self, lines: &[RejectedLine]) {
        self.tally.count_reasons(lines);
        let mut text = String::new();
        for line in lines {
            let row = format_reject(line);
            let before = self.tally.bytes.load(Ordering::Relaxed);
            if before + row.len() as u64 > REJECTS_MAX_BYTES {
                self.tally.cut.fetch_add(1, Ordering::Relaxed);
                continue;
            }
            self.tally
                .bytes
                .fetch_add(row.len() as u64, Ordering::Relaxed);
            self.tally.rows.fetch_add(1, Ordering::Relaxed);
            text.push_str(&row);
        }
        if !text.is_empty() {
            // A session that has closed takes no more: the lines are counted, nothing else to do.
            let _ = self.tx.send(Command::Rejects(text));
        }
    }
}

/// One `rejects.csv` row: `arrival_s,reason,line`.
pub(super) fn format_reject(r: &RejectedLine) -> String {
    format!(
        "{},{},{}\n",
        r.arrival_s,
        csv_field(&r.reason),
        csv_field(&escape_bytes(&r.line))
    )
}

/// The line as text that reads back to the same bytes: printable ASCII as it is, `\` as `\\`,
/// every other byte as `\xNN`.
pub(super) fn escape_bytes(line: &[u8]) -> String {
    let mut out = String::with_capacity(line.len());
    for &b in line {
        match b {
            b'\\' => out.push_str("\\\\"),
            b' '..=b'~' => out.push(b as char),
            _ => out.push_str(&format!("\\x{b:02x}")),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn any_byte_survives_as_printable_text() {
        assert_eq!(escape_bytes(b"1,2"), "1,2");
        assert_eq!(escape_bytes(b"\x00\xff\\a\r"), "\\x00\\xff\\\\a\\x0d");
    }

    #[test]
    fn rows_are_quoted_where_they_must_be() {
        let r = RejectedLine {
            arrival_s: 1.5,
            reason: "torn line: 3 fields where the next line has 4".into(),
            line: b"3.2,\"a\",5".to_vec(),
        };
        assert_eq!(
            format_reject(&r),
            "1.5,torn line: 3 fields where the next line has 4,\"3.2,\"\"a\"\",5\"\n"
        );
    }

    #[test]
    fn past_the_cap_lines_are_counted_not_kept() {
        let (tx, rx) = mpsc::channel();
        let tally = Arc::new(RejectTally::starting_at(REJECTS_MAX_BYTES - 20, 0, 0));
        let mut log = RejectLog {
            tx,
            tally: Arc::clone(&tally),
        };
        let line = |text: &[u8]| RejectedLine {
            arrival_s: 0.0,
            reason: "x".into(),
            line: text.to_vec(),
        };
        // "0,x,abc\n" is 8 bytes: two fit in 20, the third does not.
        log.reject(&[line(b"abc"), line(b"def"), line(b"ghi")]);
        assert_eq!((tally.rows(), tally.cut()), (2, 1));
        match rx.try_recv() {
            Ok(Command::Rejects(text)) => assert_eq!(text, "0,x,abc\n0,x,def\n"),
            _ => panic!("no rows sent"),
        }
    }
}
