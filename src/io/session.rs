//! Sessions: one directory per acquisition, written so that a crash or a full disk loses at most
//! the last second.
//!
//! - `session.toml`: sensor, serial, calibration used, plan, notes, counts; always replaced
//!   atomically, so it is either the old or the new version.
//! - `samples.csv`: `t,x,y,z` raw nT, append-only. A writer thread formats the samples, hands them
//!   to the OS at least every 250 ms and fsyncs at least every second; the caller never waits for
//!   the disk.
//! - `events.csv`: `t,kind,detail` (warm-up, spin start/stop, calibration accepted, strip start/end,
//!   markers, source lost/back, resumed).
//!
//! [`Session::resume`] repairs a torn last line (cuts the file back to its last newline; nothing
//! before it is touched) and appends again. When a write fails (disk full) the file is cut back to
//! the end of the last complete write, so what was written stays whole, and every later call
//! returns the error.

use crate::sample::Sample;
use serde::{Deserialize, Serialize};
use std::fs::{File, OpenOptions};
use std::io::{ErrorKind, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

pub const META_FILE: &str = "session.toml";
pub const SAMPLES_FILE: &str = "samples.csv";
pub const EVENTS_FILE: &str = "events.csv";
pub const SAMPLES_HEADER: &str = "t,x,y,z";
pub const EVENTS_HEADER: &str = "t,kind,detail";

/// Samples are handed to the OS at least this often.
pub const FLUSH_EVERY: Duration = Duration::from_millis(250);
/// And made durable (fsync) at least this often.
pub const SYNC_EVERY: Duration = Duration::from_secs(1);
/// A buffer this large is written at once, without waiting for the flush tick.
const WRITE_AT_BYTES: usize = 256 * 1024;

/// What a session is about, and how much it holds (`session.toml`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct SessionMeta {
    /// RFC 3339 UTC time the session was created.
    pub created_utc: String,
    /// Sensor profile name (`mag649`) or path.
    pub sensor: String,
    #[serde(default)]
    pub sensor_model: String,
    #[serde(default)]
    pub sensor_serial: String,
    /// The calibration profile used (path), if any.
    #[serde(default)]
    pub calibration: Option<String>,
    /// The source spec (`serial:/dev/ttyUSB0?baud=115200`).
    #[serde(default)]
    pub source: String,
    /// Rate stamped on lines without time, Hz.
    #[serde(default)]
    pub rate_hz: Option<f64>,
    /// The survey plan, as its own TOML table.
    #[serde(default)]
    pub plan: Option<toml::Table>,
    #[serde(default)]
    pub notes: String,
    #[serde(default)]
    pub fluxmap_version: String,
    /// RFC 3339 UTC of the last rewrite of this file.
    #[serde(default)]
    pub updated_utc: String,
    /// How many times the session was resumed after a crash or a stop.
    #[serde(default)]
    pub resumed: u32,
    #[serde(default)]
    pub counts: SessionCounts,
}

/// Counts kept in `session.toml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct SessionCounts {
    /// Samples in `samples.csv`.
    pub samples: u64,
    /// Events in `events.csv`.
    pub events: u64,
    pub malformed: u64,
    pub partial: u64,
    pub non_finite: u64,
    pub saturated: u64,
    pub dropped: u64,
    /// Torn last lines cut off by resumes.
    #[serde(default)]
    pub torn_lines_repaired: u64,
}

pub use crate::event_kind::EventKind;

/// A session that cannot be written or read; always names the file.
#[derive(Clone, Debug, thiserror::Error, PartialEq)]
pub enum SessionError {
    #[error("{path}: cannot {action}: {reason}")]
    Io {
        path: PathBuf,
        action: &'static str,
        kind: ErrorKind,
        reason: String,
    },
    #[error("{path}: {reason}")]
    Invalid { path: PathBuf, reason: String },
    #[error("session {0}: the writer has stopped")]
    WriterGone(PathBuf),
}

impl SessionError {
    fn io(path: &Path, action: &'static str, e: &std::io::Error) -> SessionError {
        let reason = if e.kind() == ErrorKind::StorageFull {
            format!("disk full ({e})")
        } else {
            e.to_string()
        };
        SessionError::Io {
            path: path.to_path_buf(),
            action,
            kind: e.kind(),
            reason,
        }
    }

    /// True when the disk (or quota) is full.
    pub fn is_disk_full(&self) -> bool {
        matches!(
            self,
            SessionError::Io {
                kind: ErrorKind::StorageFull | ErrorKind::QuotaExceeded,
                ..
            }
        )
    }
}

enum Command {
    Samples(Vec<Sample>),
    Event(String),
    Flush(mpsc::SyncSender<Result<(), SessionError>>),
    Close,
}

/// What the writer thread did.
#[derive(Debug, Default)]
struct WriterReport {
    samples_written: u64,
    events_written: u64,
}

/// A session being written.
pub struct Session {
    dir: PathBuf,
    meta: SessionMeta,
    tx: mpsc::Sender<Command>,
    writer: Option<JoinHandle<WriterReport>>,
    failure: Arc<Mutex<Option<SessionError>>>,
    last_t: Option<f64>,
}

impl Session {
    /// Creates a new session in `dir` (created if needed; refused if it already holds one).
    pub fn create(dir: &Path, mut meta: SessionMeta) -> Result<Session, SessionError> {
        std::fs::create_dir_all(dir)
            .map_err(|e| SessionError::io(dir, "create the directory", &e))?;
        let samples_path = dir.join(SAMPLES_FILE);
        if samples_path.exists() || dir.join(META_FILE).exists() {
            return Err(SessionError::Invalid {
                path: dir.to_path_buf(),
                reason: "already holds a session (use --resume to continue it)".into(),
            });
        }
        let samples = create_with_header(&samples_path, SAMPLES_HEADER)?;
        let events_path = dir.join(EVENTS_FILE);
        let events = create_with_header(&events_path, EVENTS_HEADER)?;
        if meta.fluxmap_version.is_empty() {
            meta.fluxmap_version = crate::VERSION.to_string();
        }
        meta.counts = SessionCounts::default();
        let mut session = Session::start(dir, meta, samples, events, 0, 0);
        session.save_meta()?;
        Ok(session)
    }

    /// Continues a session: repairs torn last lines, then appends after them.
    pub fn resume(dir: &Path) -> Result<Session, SessionError> {
        let meta_path = dir.join(META_FILE);
        let text = std::fs::read_to_string(&meta_path)
            .map_err(|e| SessionError::io(&meta_path, "read", &e))?;
        let mut meta: SessionMeta = toml::from_str(&text).map_err(|e| SessionError::Invalid {
            path: meta_path.clone(),
            reason: e.to_string(),
        })?;
        let samples_path = dir.join(SAMPLES_FILE);
        let (samples, sample_tail) = open_repaired(&samples_path, SAMPLES_HEADER)?;
        let events_path = dir.join(EVENTS_FILE);
        let (events, event_tail) = open_repaired(&events_path, EVENTS_HEADER)?;
        meta.counts.samples = sample_tail.rows;
        meta.counts.events = event_tail.rows;
        meta.counts.torn_lines_repaired += u64::from(sample_tail.torn) + u64::from(event_tail.torn);
        meta.resumed += 1;
        let last_t = sample_tail.last_t;
        let mut session = Session::start(
            dir,
            meta,
            samples,
            events,
            sample_tail.rows,
            event_tail.rows,
        );
        session.last_t = last_t;
        let detail = if sample_tail.torn {
            "torn last line of samples.csv cut off"
        } else {
            "samples.csv was whole"
        };
        session.event(last_t.unwrap_or(0.0), EventKind::Resumed, detail)?;
        session.save_meta()?;
        Ok(session)
    }

    fn start(
        dir: &Path,
        meta: SessionMeta,
        samples: File,
        events: File,
        samples_before: u64,
        events_before: u64,
    ) -> Session {
        let (tx, rx) = mpsc::channel();
        let failure = Arc::new(Mutex::new(None));
        let writer = Writer {
            samples: Appender::new(samples, dir.join(SAMPLES_FILE)),
            events: Appender::new(events, dir.join(EVENTS_FILE)),
            failure: Arc::clone(&failure),
            report: WriterReport {
                samples_written: samples_before,
                events_written: events_before,
            },
        };
        let handle = std::thread::Builder::new()
            .name("fluxmap-session-writer".into())
            .spawn(move || writer.run(rx));
        let (writer, failure) = match handle {
            Ok(h) => (Some(h), failure),
            Err(e) => {
                let f = Arc::new(Mutex::new(Some(SessionError::Io {
                    path: dir.to_path_buf(),
                    action: "start the writer thread",
                    kind: e.kind(),
                    reason: e.to_string(),
                })));
                (None, f)
            }
        };
        Session {
            dir: dir.to_path_buf(),
            meta,
            tx,
            writer,
            failure,
            last_t: None,
        }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn meta(&self) -> &SessionMeta {
        &self.meta
    }

    /// For the counts and notes; written by [`Session::save_meta`] and [`Session::close`].
    pub fn meta_mut(&mut self) -> &mut SessionMeta {
        &mut self.meta
    }

    /// Time of the last sample appended (or found on resume).
    pub fn last_t(&self) -> Option<f64> {
        self.last_t
    }

    /// The first failure of the writer, if any.
    pub fn failure(&self) -> Option<SessionError> {
        match self.failure.lock() {
            Ok(f) => f.clone(),
            Err(p) => p.into_inner().clone(),
        }
    }

    fn check(&self) -> Result<(), SessionError> {
        match self.failure() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    fn send(&self, c: Command) -> Result<(), SessionError> {
        self.tx.send(c).map_err(|_| {
            self.failure()
                .unwrap_or(SessionError::WriterGone(self.dir.clone()))
        })
    }

    /// Queues samples for `samples.csv`; returns at once. An earlier write failure comes back here.
    pub fn append(&mut self, samples: &[Sample]) -> Result<(), SessionError> {
        self.check()?;
        if samples.is_empty() {
            return Ok(());
        }
        self.send(Command::Samples(samples.to_vec()))?;
        self.meta.counts.samples += samples.len() as u64;
        self.last_t = samples.last().map(|s| s.t);
        Ok(())
    }

    /// Queues an event for `events.csv`.
    pub fn event(&mut self, t: f64, kind: EventKind, detail: &str) -> Result<(), SessionError> {
        self.check()?;
        self.send(Command::Event(format_event(t, kind, detail)))?;
        self.meta.counts.events += 1;
        Ok(())
    }

    /// Writes and fsyncs everything queued so far, and waits for it.
    pub fn flush(&mut self) -> Result<(), SessionError> {
        self.check()?;
        let (reply_tx, reply_rx) = mpsc::sync_channel(1);
        self.send(Command::Flush(reply_tx))?;
        reply_rx.recv().map_err(|_| {
            self.failure()
                .unwrap_or(SessionError::WriterGone(self.dir.clone()))
        })?
    }

    /// Rewrites `session.toml` atomically (the old one stays if this fails).
    pub fn save_meta(&mut self) -> Result<(), SessionError> {
        self.meta.updated_utc = crate::io::clock::utc_now_rfc3339();
        write_meta(&self.dir, &self.meta)
    }

    /// Writes everything, fsyncs, stops the writer and saves the final `session.toml`.
    pub fn close(mut self) -> Result<SessionMeta, SessionError> {
        let report = self.stop_writer();
        if let Some(r) = report {
            self.meta.counts.samples = r.samples_written;
            self.meta.counts.events = r.events_written;
        }
        let failure = self.failure();
        // The counts on disk are true even after a failure; the old file stays if this one fails.
        let saved = self.save_meta();
        match failure {
            Some(e) => Err(e),
            None => saved.map(|()| self.meta.clone()),
        }
    }

    fn stop_writer(&mut self) -> Option<WriterReport> {
        let writer = self.writer.take()?;
        let _ = self.tx.send(Command::Close);
        writer.join().ok()
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        // A session dropped without close still gets everything queued onto the disk.
        self.stop_writer();
    }
}

fn write_meta(dir: &Path, meta: &SessionMeta) -> Result<(), SessionError> {
    let path = dir.join(META_FILE);
    let text = toml::to_string_pretty(meta).map_err(|e| SessionError::Invalid {
        path: path.clone(),
        reason: e.to_string(),
    })?;
    crate::io::atomic::write_atomic(&path, text.as_bytes())
        .map_err(|e| SessionError::io(&path, "write", &e))
}

fn create_with_header(path: &Path, header: &str) -> Result<File, SessionError> {
    let mut f = OpenOptions::new()
        .create_new(true)
        .append(true)
        .open(path)
        .map_err(|e| SessionError::io(path, "create", &e))?;
    f.write_all(format!("{header}\n").as_bytes())
        .and_then(|()| f.sync_all())
        .map_err(|e| SessionError::io(path, "write", &e))?;
    Ok(f)
}

/// What a file held at resume.
#[derive(Debug, Default)]
struct Tail {
    /// Data rows (complete lines after the header).
    rows: u64,
    /// A torn last line was cut off.
    torn: bool,
    /// `t` of the last row (samples only).
    last_t: Option<f64>,
}

/// Opens a session file for appending after cutting a torn last line (bytes after the last
/// newline). Nothing before that newline is touched. The file is streamed, never held whole.
fn open_repaired(path: &Path, header: &str) -> Result<(File, Tail), SessionError> {
    let mut f = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .map_err(|e| SessionError::io(path, "open", &e))?;
    let scan = scan_lines(&mut f).map_err(|e| SessionError::io(path, "read", &e))?;
    let keep = scan.last_newline_end;
    let mut tail = Tail {
        torn: keep < scan.len,
        ..Tail::default()
    };
    if tail.torn {
        f.set_len(keep)
            .and_then(|()| f.sync_all())
            .map_err(|e| SessionError::io(path, "repair the torn last line of", &e))?;
    }
    f.seek(SeekFrom::End(0))
        .map_err(|e| SessionError::io(path, "seek in", &e))?;
    if keep == 0 {
        // Crashed before even the header was durable.
        f.write_all(format!("{header}\n").as_bytes())
            .and_then(|()| f.sync_all())
            .map_err(|e| SessionError::io(path, "write", &e))?;
        return Ok((f, tail));
    }
    if scan.first_line != header.as_bytes() {
        return Err(SessionError::Invalid {
            path: path.to_path_buf(),
            reason: format!("does not start with the header '{header}'"),
        });
    }
    tail.rows = scan.newlines.saturating_sub(1);
    if tail.rows > 0 {
        tail.last_t = std::str::from_utf8(&scan.last_line)
            .ok()
            .and_then(|l| l.split(',').next())
            .and_then(|t| t.parse::<f64>().ok());
    }
    Ok((f, tail))
}

/// What a pass over a file found.
#[derive(Debug, Default)]
struct LineScan {
    len: u64,
    newlines: u64,
    /// Offset just after the last newline (0 when there is none).
    last_newline_end: u64,
    first_line: Vec<u8>,
    /// The last complete line, without its newline.
    last_line: Vec<u8>,
}

fn scan_lines(f: &mut File) -> std::io::Result<LineScan> {
    f.seek(SeekFrom::Start(0))?;
    let mut scan = LineScan::default();
    let mut buf = vec![0u8; 1 << 20];
    // The current (not yet ended) line, kept only up to a bounded length.
    let mut current: Vec<u8> = Vec::new();
    const KEEP: usize = 4096;
    loop {
        let n = match f.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        let chunk = &buf[..n];
        let mut start = 0;
        for i in memchr_all(chunk) {
            let piece = &chunk[start..i];
            if current.len() < KEEP {
                current.extend_from_slice(&piece[..piece.len().min(KEEP - current.len())]);
            }
            if scan.newlines == 0 {
                scan.first_line = current.clone();
            }
            scan.newlines += 1;
            scan.last_newline_end = scan.len + i as u64 + 1;
            std::mem::swap(&mut scan.last_line, &mut current);
            current.clear();
            start = i + 1;
        }
        let rest = &chunk[start..];
        if current.len() < KEEP {
            current.extend_from_slice(&rest[..rest.len().min(KEEP - current.len())]);
        }
        scan.len += n as u64;
    }
    Ok(scan)
}

/// Positions of the newlines in a chunk.
fn memchr_all(chunk: &[u8]) -> impl Iterator<Item = usize> + '_ {
    chunk
        .iter()
        .enumerate()
        .filter(|(_, b)| **b == b'\n')
        .map(|(i, _)| i)
}

/// One `samples.csv` row; `f64`'s `Display` is the shortest text that reads back to the same
/// number, so nothing is lost.
fn format_sample(buf: &mut Vec<u8>, s: &Sample) {
    // Writing into a Vec cannot fail.
    let _ = writeln!(buf, "{},{},{},{}", s.t, s.raw[0], s.raw[1], s.raw[2]);
}

/// One `events.csv` row; the detail is quoted when it holds a comma or a quote.
fn format_event(t: f64, kind: EventKind, detail: &str) -> String {
    let detail: String = detail
        .chars()
        .map(|c| if c == '\n' || c == '\r' { ' ' } else { c })
        .collect();
    if detail.contains([',', '"']) {
        format!(
            "{t},{},\"{}\"\n",
            kind.as_str(),
            detail.replace('"', "\"\"")
        )
    } else {
        format!("{t},{},{detail}\n", kind.as_str())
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

struct Writer {
    samples: Appender,
    events: Appender,
    failure: Arc<Mutex<Option<SessionError>>>,
    report: WriterReport,
}

impl Writer {
    fn run(mut self, rx: mpsc::Receiver<Command>) -> WriterReport {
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
                        format_sample(&mut self.samples.buf, s);
                    }
                    pending_samples += batch.len() as u64;
                    flush_now = self.samples.buf.len() >= WRITE_AT_BYTES;
                }
                Ok(Command::Event(line)) if !failed => {
                    self.events.buf.extend_from_slice(line.as_bytes());
                    pending_events += 1;
                }
                Ok(Command::Samples(_)) | Ok(Command::Event(_)) => {}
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
                    .and_then(|()| {
                        if must_sync {
                            self.samples.sync()?;
                            self.events.sync()?;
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

/// What a `samples.csv` holds when read back.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct SessionSamples {
    pub samples: Vec<Sample>,
    /// The file ended in a torn line (left out).
    pub torn_tail: bool,
}

/// Reads a session's `samples.csv` (a torn last line is left out and reported; any other bad
/// row is an error naming its line).
pub fn read_session_samples(dir: &Path) -> Result<SessionSamples, SessionError> {
    let path = dir.join(SAMPLES_FILE);
    let bytes = std::fs::read(&path).map_err(|e| SessionError::io(&path, "read", &e))?;
    let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let mut out = SessionSamples {
        samples: Vec::new(),
        torn_tail: keep < bytes.len(),
    };
    let text = std::str::from_utf8(&bytes[..keep]).map_err(|e| SessionError::Invalid {
        path: path.clone(),
        reason: format!("not text: {e}"),
    })?;
    let mut lines = text.lines();
    if lines.next() != Some(SAMPLES_HEADER) {
        return Err(SessionError::Invalid {
            path,
            reason: format!("line 1: expected the header '{SAMPLES_HEADER}'"),
        });
    }
    for (i, line) in lines.enumerate() {
        let bad = || SessionError::Invalid {
            path: path.clone(),
            reason: format!("line {}: not t,x,y,z: '{line}'", i + 2),
        };
        let mut v = [0.0; 4];
        let mut fields = line.split(',');
        for slot in &mut v {
            *slot = fields.next().and_then(|f| f.parse().ok()).ok_or_else(bad)?;
        }
        if fields.next().is_some() {
            return Err(bad());
        }
        out.samples.push(Sample::new(v[0], [v[1], v[2], v[3]]));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meta() -> SessionMeta {
        SessionMeta {
            created_utc: "2026-12-13T07:00:00Z".into(),
            sensor: "mag649".into(),
            source: "sim".into(),
            ..SessionMeta::default()
        }
    }

    fn samples(n: usize, t0: f64) -> Vec<Sample> {
        (0..n)
            .map(|i| {
                let t = t0 + i as f64 * 0.001;
                Sample::new(t, [48_000.123456789 + i as f64, -0.000123, 1e-9 * i as f64])
            })
            .collect()
    }

    #[test]
    fn writes_reads_back_exactly_and_counts() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path().join("s1");
        let mut s = Session::create(&d, meta()).unwrap();
        let a = samples(1000, 0.0);
        s.append(&a).unwrap();
        s.event(0.5, EventKind::Marker, "stake \"A\", north")
            .unwrap();
        let m = s.close().unwrap();
        assert_eq!(m.counts.samples, 1000);
        assert_eq!(m.counts.events, 1);
        let back = read_session_samples(&d).unwrap();
        assert_eq!(back.samples, a);
        assert!(!back.torn_tail);
        let events = std::fs::read_to_string(d.join(EVENTS_FILE)).unwrap();
        assert_eq!(
            events,
            "t,kind,detail\n0.5,marker,\"stake \"\"A\"\", north\"\n"
        );
        let saved: SessionMeta =
            toml::from_str(&std::fs::read_to_string(d.join(META_FILE)).unwrap()).unwrap();
        assert_eq!(saved.counts.samples, 1000);
        assert_eq!(saved.sensor, "mag649");
    }

    #[test]
    fn create_refuses_an_existing_session() {
        let dir = tempfile::tempdir().unwrap();
        Session::create(dir.path(), meta())
            .unwrap()
            .close()
            .unwrap();
        let e = Session::create(dir.path(), meta())
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("--resume"), "{e}");
    }

    #[test]
    fn resume_cuts_only_the_torn_line_and_appends() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let mut s = Session::create(d, meta()).unwrap();
        let a = samples(10, 0.0);
        s.append(&a).unwrap();
        s.close().unwrap();
        let before = std::fs::read(d.join(SAMPLES_FILE)).unwrap();
        // A crash in the middle of a line.
        let mut f = OpenOptions::new()
            .append(true)
            .open(d.join(SAMPLES_FILE))
            .unwrap();
        f.write_all(b"0.011,48000.5,-0.0").unwrap();
        drop(f);
        assert!(read_session_samples(d).unwrap().torn_tail);

        let mut s = Session::resume(d).unwrap();
        assert_eq!(s.meta().counts.samples, 10);
        assert_eq!(s.meta().counts.torn_lines_repaired, 1);
        assert_eq!(s.meta().resumed, 1);
        assert_eq!(s.last_t(), Some(a[9].t));
        let b = samples(5, 1.0);
        s.append(&b).unwrap();
        let m = s.close().unwrap();
        assert_eq!(m.counts.samples, 15);
        let after = std::fs::read(d.join(SAMPLES_FILE)).unwrap();
        assert_eq!(
            &after[..before.len()],
            &before[..],
            "bytes before the tear changed"
        );
        let back = read_session_samples(d).unwrap();
        assert_eq!(back.samples, [a, b].concat());
        let events = std::fs::read_to_string(d.join(EVENTS_FILE)).unwrap();
        assert!(events.contains(",resumed,torn last line"), "{events}");
    }

    #[test]
    fn resume_refuses_a_foreign_file_and_names_it() {
        let dir = tempfile::tempdir().unwrap();
        Session::create(dir.path(), meta())
            .unwrap()
            .close()
            .unwrap();
        std::fs::write(dir.path().join(SAMPLES_FILE), "a,b\n1,2\n").unwrap();
        let e = Session::resume(dir.path()).err().unwrap().to_string();
        assert!(e.contains("samples.csv") && e.contains("header"), "{e}");
        let e = Session::resume(&dir.path().join("nope"))
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("session.toml"), "{e}");
    }

    #[test]
    fn flush_makes_everything_visible() {
        let dir = tempfile::tempdir().unwrap();
        let mut s = Session::create(dir.path(), meta()).unwrap();
        let a = samples(3, 0.0);
        s.append(&a).unwrap();
        s.flush().unwrap();
        assert_eq!(read_session_samples(dir.path()).unwrap().samples, a);
        s.close().unwrap();
    }

    #[test]
    fn meta_with_a_plan_round_trips() {
        let mut m = meta();
        let plan: toml::Table =
            toml::from_str("strips = 10\nspacing_m = 0.5\npace_m_s = 0.8").unwrap();
        m.plan = Some(plan);
        m.notes = "field 7, north corner".into();
        m.rate_hz = Some(3000.0);
        let text = toml::to_string_pretty(&m).unwrap();
        let back: SessionMeta = toml::from_str(&text).unwrap();
        assert_eq!(back, m);
    }

    #[test]
    fn event_names_round_trip() {
        for k in EventKind::ALL {
            assert_eq!(EventKind::from_name(k.as_str()), Some(k));
        }
        assert_eq!(EventKind::from_name("nap"), None);
    }
}
