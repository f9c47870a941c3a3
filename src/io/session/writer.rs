//! The writer thread: formats the samples and events it is sent, hands them to the OS at
//! least every [`FLUSH_EVERY`] and fsyncs at least every [`SYNC_EVERY`]; on a failed write it
//! cuts the file back to its last whole write and stops writing.

use super::error::SessionError;
use super::meta::EventKind;
use crate::io::decimal::{push_fixed, push_shortest};
use crate::sample::Sample;
use std::fs::File;
use std::io::Write;
use std::path::PathBuf;
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Samples are handed to the OS at least this often.
pub const FLUSH_EVERY: Duration = Duration::from_millis(250);
/// And made durable (fsync) at least this often.
pub const SYNC_EVERY: Duration = Duration::from_secs(1);
/// A buffer this large is written at once, without waiting for the flush tick.
const WRITE_AT_BYTES: usize = 256 * 1024;

pub(super) enum Command {
    Samples(Vec<Sample>),
    Event(String),
    /// Formatted `rejects.csv` rows.
    Rejects(String),
    Flush(mpsc::SyncSender<Result<(), SessionError>>),
    Close,
}

/// What the writer thread did.
#[derive(Debug, Default)]
pub(super) struct WriterReport {
    pub(super) samples_written: u64,
    pub(super) events_written: u64,
}

/// How a session writes its numbers: text, compact, and nothing the sensor gave lost.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleText {
    /// The shortest text that reads back to the same number: for a sensor's readings (a serial
    /// or TCP line, a file), whose values were parsed from the digits received, this is those
    /// digits (trailing zeros dropped; a reading scaled from other units keeps every bit).
    Exact,
    /// A fixed resolution: times to 1 µs, fields to 0.001 nT (trailing zeros dropped), for
    /// values whose last digits are arithmetic, not the sensor's (the simulator's, derived
    /// ones). A 3 kHz session grows ~410 MB an hour instead of ~700.
    Fixed,
}

/// Places kept of a time (1 µs) and of a field (0.001 nT) at [`SampleText::Fixed`].
pub const FIXED_TIME_DECIMALS: u32 = 6;
pub const FIXED_FIELD_DECIMALS: u32 = 3;

impl SampleText {
    /// How the session of a source writes: fixed for the simulator, exact for a sensor's.
    pub fn for_source(spec: &str) -> SampleText {
        match crate::io::source::SourceSpec::parse(spec) {
            Ok(crate::io::source::SourceSpec::Sim) => SampleText::Fixed,
            _ => SampleText::Exact,
        }
    }

    pub(super) fn push_time(self, buf: &mut Vec<u8>, t: f64) {
        match self {
            SampleText::Exact => push_shortest(buf, t),
            SampleText::Fixed => push_fixed(buf, t, FIXED_TIME_DECIMALS),
        }
    }

    fn push_field(self, buf: &mut Vec<u8>, v: f64) {
        match self {
            SampleText::Exact => push_shortest(buf, v),
            SampleText::Fixed => push_fixed(buf, v, FIXED_FIELD_DECIMALS),
        }
    }
}

/// One `samples.csv` row, as `text` writes numbers. Non-finite values are written as `Display`
/// writes them (`NaN`), as they always were.
fn format_sample(buf: &mut Vec<u8>, s: &Sample, text: SampleText) {
    text.push_time(buf, s.t);
    for v in s.raw {
        buf.push(b',');
        text.push_field(buf, v);
    }
    buf.push(b'\n');
}

/// One `events.csv` row; the detail is quoted when it holds a comma or a quote.
/// Its time is written as the samples' are, so an event at a sample's time reads back at that
/// sample's time.
pub(super) fn format_event(t: f64, kind: EventKind, detail: &str, text: SampleText) -> String {
    let detail: String = detail
        .chars()
        .map(|c| if c == '\n' || c == '\r' { ' ' } else { c })
        .collect();
    let mut time = Vec::with_capacity(24);
    text.push_time(&mut time, t);
    format!(
        "{},{},{}\n",
        String::from_utf8_lossy(&time),
        kind.as_str(),
        csv_field(&detail)
    )
}

/// A CSV field: as it is, or quoted (quotes doubled) when it holds a comma, a quote or a line
/// break.
pub(super) fn csv_field(text: &str) -> std::borrow::Cow<'_, str> {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\"")).into()
    } else {
        text.into()
    }
}

/// An append-only file with a buffer, that knows how much of it is whole on disk.
struct Appender {
    file: File,
    path: PathBuf,
    buf: Vec<u8>,
    /// Bytes of the file known to be complete (everything written before the last failure).
    good_len: u64,
    unsynced: bool,
}

impl Appender {
    fn new(file: File, path: PathBuf) -> Appender {
        let good_len = file.metadata().map(|m| m.len()).unwrap_or(0);
        Appender {
            file,
            path,
            buf: Vec::with_capacity(WRITE_AT_BYTES * 2),
            good_len,
            unsynced: false,
        }
    }

    /// Hands the buffer to the OS. On failure the file is cut back to its last whole write.
    fn write_out(&mut self) -> Result<(), SessionError> {
        if self.buf.is_empty() {
            return Ok(());
        }
        match self.file.write_all(&self.buf) {
            Ok(()) => {
                self.good_len += self.buf.len() as u64;
                self.buf.clear();
                self.unsynced = true;
                Ok(())
            }
            Err(e) => {
                let err = SessionError::io(&self.path, "append to", &e);
                // A partial write left part of a line: cut it so the file stays whole.
                let _ = self.file.set_len(self.good_len);
                let _ = self.file.sync_all();
                self.buf.clear();
                Err(err)
            }
        }
    }

    fn sync(&mut self) -> Result<(), SessionError> {
        if !self.unsynced {
            return Ok(());
        }
        self.file
            .sync_data()
            .map_err(|e| SessionError::io(&self.path, "fsync", &e))?;
        self.unsynced = false;
        Ok(())
    }
}

pub(super) struct Writer {
    samples: Appender,
    events: Appender,
    rejects: Appender,
    failure: Arc<Mutex<Option<SessionError>>>,
    report: WriterReport,
    text: SampleText,
}

impl Writer {
    /// A writer appending to the session's open `samples`, `events` and `rejects` files, which
    /// already hold `samples_before` and `events_before` rows; its first failure goes to
    /// `failure`.
    pub(super) fn new(
        (samples, samples_path): (File, PathBuf),
        (events, events_path): (File, PathBuf),
        (rejects, rejects_path): (File, PathBuf),
        failure: Arc<Mutex<Option<SessionError>>>,
        samples_before: u64,
        events_before: u64,
        text: SampleText,
    ) -> Writer {
        Writer {
            samples: Appender::new(samples, samples_path),
            events: Appender::new(events, events_path),
            rejects: Appender::new(rejects, rejects_path),
            failure,
            report: WriterReport {
                samples_written: samples_before,
                events_written: events_before,
            },
            text,
        }
    }

    pub(super) fn run(mut self, rx: mpsc::Receiver<Command>) -> WriterReport {
        let mut last_flush = Instant::now();
        let mut last_sync = Instant::now();
        let mut failed = false;
        let mut pending_samples = 0u64;
        let mut pending_events = 0u64;
        loop {
            let wait = FLUSH_EVERY.saturating_sub(last_flush.elapsed());
            let command = rx.recv_timeout(wait);
            let mut flush_now = false;
            let mut reply = None;
            let mut closing = false;
            match command {
                Ok(Command::Samples(batch)) if !failed => {
                    for s in &batch {
                        format_sample(&mut self.samples.buf, s, self.text);
                    }
                    pending_samples += batch.len() as u64;
                    flush_now = self.samples.buf.len() >= WRITE_AT_BYTES;
                }
                Ok(Command::Event(line)) if !failed => {
                    self.events.buf.extend_from_slice(line.as_bytes());
                    pending_events += 1;
                }
                Ok(Command::Rejects(rows)) if !failed => {
                    self.rejects.buf.extend_from_slice(rows.as_bytes());
                }
                Ok(Command::Samples(_) | Command::Event(_) | Command::Rejects(_)) => {}
                Ok(Command::Flush(r)) => reply = Some(r),
                Ok(Command::Close) | Err(RecvTimeoutError::Disconnected) => closing = true,
                Err(RecvTimeoutError::Timeout) => {}
            }
            let due_flush = last_flush.elapsed() >= FLUSH_EVERY;
            let due_sync = last_sync.elapsed() >= SYNC_EVERY;
            let must_sync = due_sync || reply.is_some() || closing;
            if !failed && (flush_now || due_flush || must_sync) {
                let result = self
                    .samples
                    .write_out()
                    .map(|()| self.report.samples_written += std::mem::take(&mut pending_samples))
                    .and_then(|()| self.events.write_out())
                    .map(|()| self.report.events_written += std::mem::take(&mut pending_events))
                    .and_then(|()| self.rejects.write_out())
                    .and_then(|()| {
                        if must_sync {
                            self.samples.sync()?;
                            self.events.sync()?;
                            self.rejects.sync()?;
                        }
                        Ok(())
                    });
                if due_flush || flush_now {
                    last_flush = Instant::now();
                }
                if must_sync {
                    last_sync = Instant::now();
                }
                if let Err(e) = result {
                    failed = true;
                    pending_samples = 0;
                    pending_events = 0;
                    self.events.buf.clear();
                    self.rejects.buf.clear();
                    match self.failure.lock() {
                        Ok(mut f) => *f = Some(e),
                        Err(p) => *p.into_inner() = Some(e),
                    }
                }
            } else if failed {
                last_flush = Instant::now();
            }
            if let Some(r) = reply {
                let status = match self.failure.lock() {
                    Ok(f) => f.clone(),
                    Err(p) => p.into_inner().clone(),
                };
                let _ = r.send(status.map_or(Ok(()), Err));
            }
            if closing {
                break;
            }
        }
        self.report
    }
}
