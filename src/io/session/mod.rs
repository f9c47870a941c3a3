//! Sessions: one directory per acquisition, written so that a crash or a full disk loses at most
//! the last second.
//!
//! - `session.toml`: sensor, serial, calibration used, plan, notes, counts; always replaced
//!   atomically, so it is either the old or the new version.
//! - `samples.csv`: `t,x,y,z` raw nT, append-only, as [`SampleText`] writes numbers (a sensor's
//!   digits; the simulator's at 0.001 nT; a time nobody sent at 1/30 of a sample period). A
//!   writer thread formats the samples, hands them to the OS at least every 250 ms and fsyncs at
//!   least every second; the caller never waits for the disk. Read back row by row
//!   ([`SampleRows`]): nothing reads a day's session whole.
//! - `events.csv`: `t,kind,detail` (warm-up, spin start/stop, calibration accepted, strip start/end,
//!   markers, source lost/back, resumed).
//! - `rejects.csv`: `arrival_s,reason,line`, every line the source sent that is not a sample,
//!   as it came (fed through [`Session::reject_log`]; capped at [`REJECTS_MAX_BYTES`], the rest
//!   counted).
//! - `session.lock`: one writer per session. The process writing it holds an advisory lock on
//!   this file for the session's life and its PID is written in it; a second writer, new or
//!   resuming, is refused naming that PID. The file is removed when the session is closed (or
//!   dropped), while the lock is still held. All files are opened in append mode.
//!
//! A start that fails leaves nothing behind ([`Session::discard`]); a session that holds nothing
//! the sensor sent (a start killed at once) is taken over by the next [`Session::create`].
//!
//! [`Session::resume`] repairs a torn last line (cuts the file back to its last newline; nothing
//! before it is touched) and appends again. When a write fails (disk full) the file is cut back to
//! the end of the last complete write, so what was written stays whole, and every later call
//! returns the error.

mod error;
mod files;
pub mod header;
mod meta;
mod read;
mod recount;
mod rejects;
mod walk;
mod writer;

pub use error::SessionError;
pub use meta::{
    EVENTS_FILE, EVENTS_HEADER, EventKind, GnssMeta, LOCK_FILE, META_FILE, REJECTS_FILE,
    REJECTS_HEADER, RateFrom, SAMPLES_FILE, SAMPLES_HEADER, SessionCounts, SessionMeta,
    SessionStage,
};
pub use read::{RowAt, SampleRows, SessionSamples, read_session_samples};
pub use recount::{
    COUNTS_NOTE, FileCounts, SourceLines, agree_with_files, count_sample_rows, file_counts,
};
pub use rejects::{REJECTS_MAX_BYTES, RejectLog, RejectsSeen};
pub use walk::{
    SessionEvent, SessionWalk, WalkEvents, WalkRows, kept_strips, last_recorded_t,
    read_session_events, read_session_walk, read_walk_events, resumed_clock_s, session_last_t,
};
pub use writer::{FLUSH_EVERY, SYNC_EVERY};

use crate::sample::Sample;
use files::{
    create_with_header, holds_nothing_sent, lock_session, open_repaired, remove_lock_file,
    remove_session_files, write_meta,
};
use rejects::RejectTally;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use writer::{Command, NumberText, Writer, WriterReport, format_event};
pub use writer::{SENSOR_TIME_MAX_DECIMALS, SampleText, time_decimals};

/// A session being written.
pub struct Session {
    dir: PathBuf,
    meta: SessionMeta,
    tx: mpsc::Sender<Command>,
    writer: Option<JoinHandle<WriterReport>>,
    failure: Arc<Mutex<Option<SessionError>>>,
    last_t: Option<f64>,
    /// Wall time from the last write of samples.csv to this resume, s (None: a new session).
    outage_s: Option<f64>,
    rejects: Arc<RejectTally>,
    /// Created by this process in a directory that did not exist before (removed on discard).
    made_dir: bool,
    /// How its numbers are written (fixed for the simulator, exact for a sensor).
    text: NumberText,
    /// The advisory lock: held while this is open (dropped last, its file removed first).
    _lock: files::HeldLock,
}

/// The session's three CSV files, open for appending.
struct Files {
    samples: File,
    events: File,
    rejects: File,
}

impl Session {
    /// Creates a new session in `dir` (created if needed). Refused while another process writes
    /// `dir`, and when it already holds a session with anything the sensor sent in it (one with
    /// nothing, left by a failed start, is replaced).
    pub fn create(dir: &Path, mut meta: SessionMeta) -> Result<Session, SessionError> {
        let made_dir = !dir.exists();
        std::fs::create_dir_all(dir)
            .map_err(|e| SessionError::io(dir, "create the directory", &e))?;
        let lock = lock_session(dir)?;
        let samples_path = dir.join(SAMPLES_FILE);
        if samples_path.exists() || dir.join(META_FILE).exists() {
            if !holds_nothing_sent(dir) {
                return Err(SessionError::Invalid {
                    path: dir.to_path_buf(),
                    reason: "already holds a session (use --resume to continue it)".into(),
                });
            }
            remove_session_files(dir)?;
        }
        let files = Files {
            samples: create_with_header(&samples_path, SAMPLES_HEADER)?,
            events: create_with_header(&dir.join(EVENTS_FILE), EVENTS_HEADER)?,
            rejects: create_with_header(&dir.join(REJECTS_FILE), REJECTS_HEADER)?,
        };
        if meta.fluxmap_version.is_empty() {
            meta.fluxmap_version = crate::VERSION.to_string();
        }
        meta.counts = SessionCounts::default();
        let mut session = Session::start(dir, meta, files, (0, 0), lock);
        session.made_dir = made_dir;
        session.save_meta()?;
        Ok(session)
    }

    /// Continues a session: repairs torn last lines, then appends after them. Refused while
    /// another process writes it.
    pub fn resume(dir: &Path) -> Result<Session, SessionError> {
        let mut meta = SessionMeta::read(dir)?;
        // Nothing is touched before the lock is held.
        let lock = lock_session(dir)?;
        let samples_path = dir.join(SAMPLES_FILE);
        // Read before a repair can write the file: how long the session was not recording.
        let outage_s = wall_since_written(&samples_path);
        let (samples, sample_tail) = open_repaired(&samples_path, SAMPLES_HEADER)?;
        let events_path = dir.join(EVENTS_FILE);
        let (events, event_tail) = open_repaired(&events_path, EVENTS_HEADER)?;
        let rejects_path = dir.join(REJECTS_FILE);
        let (rejects, reject_tail) = open_repaired(&rejects_path, REJECTS_HEADER)?;
        // The files win over `session.toml` (stale after a kill, zeros without `[counts]`),
        // and each count they change is said in the `resumed` event.
        let files = recount::FileCounts {
            samples: sample_tail.rows,
            events: Some(event_tail.rows),
            ..recount::count_rejects(dir)?
        };
        let recounted = recount::agree_with_files(&mut meta.counts, &files);
        meta.counts.torn_lines_repaired +=
            u64::from(sample_tail.torn) + u64::from(event_tail.torn) + u64::from(reject_tail.torn);
        meta.resumed += 1;
        let last_t = sample_tail.last_t;
        let files = Files {
            samples,
            events,
            rejects,
        };
        let rows_before = (sample_tail.rows, event_tail.rows);
        let mut session = Session::start(dir, meta, files, rows_before, lock);
        let rejects_bytes = std::fs::metadata(&rejects_path).map_or(0, |m| m.len());
        session.rejects = Arc::new(RejectTally::starting_at(
            rejects_bytes,
            reject_tail.rows,
            session.meta.counts.rejects_cut,
        ));
        session.last_t = last_t;
        session.outage_s = outage_s;
        let mut detail = resume_detail(&sample_tail);
        if let Some(gap) = outage_s {
            detail.push_str(&format!(
                "; outage_s={gap:.3} (wall time since samples.csv was last written: the clock goes on after it)"
            ));
        }
        if !recounted.is_empty() {
            detail.push_str(&format!("; {COUNTS_NOTE}: {}", recounted.join(", ")));
        }
        keep_torn_lines(
            &mut session.reject_log(),
            last_t.unwrap_or(0.0),
            [
                (SAMPLES_FILE, &sample_tail),
                (EVENTS_FILE, &event_tail),
                (REJECTS_FILE, &reject_tail),
            ],
        );
        session.event(last_t.unwrap_or(0.0), EventKind::Resumed, &detail)?;
        session.save_meta()?;
        Ok(session)
    }

    fn start(
        dir: &Path,
        meta: SessionMeta,
        files: Files,
        (samples_before, events_before): (u64, u64),
        lock: files::HeldLock,
    ) -> Session {
        let (tx, rx) = mpsc::channel();
        let failure = Arc::new(Mutex::new(None));
        let text = NumberText {
            rule: SampleText::for_source(&meta.source),
            time_decimals: time_decimals(meta.rate_hz),
        };
        let writer = Writer::new(
            (files.samples, dir.join(SAMPLES_FILE)),
            (files.events, dir.join(EVENTS_FILE)),
            (files.rejects, dir.join(REJECTS_FILE)),
            Arc::clone(&failure),
            samples_before,
            events_before,
            text,
        );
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
            outage_s: None,
            rejects: Arc::new(RejectTally::default()),
            made_dir: false,
            text,
            _lock: lock,
        }
    }

    /// The lines its sources have rejected since the session was opened (None: none).
    pub fn rejects_seen(&self) -> Option<RejectsSeen> {
        self.rejects.seen()
    }

    /// Where a source puts the lines that are no sample: this session's `rejects.csv`.
    pub fn reject_log(&self) -> RejectLog {
        RejectLog {
            tx: self.tx.clone(),
            tally: Arc::clone(&self.rejects),
        }
    }

    /// Undoes a start that failed: a session created by this process that holds nothing the
    /// sensor sent is removed (its directory too, when this process made it), so the next start
    /// finds the directory as it was. Anything else is closed as usual.
    pub fn discard(mut self) -> Result<(), SessionError> {
        let empty = self.meta.resumed == 0
            && self.meta.counts.samples == 0
            && self.rejects.rows() == 0
            && self.rejects.cut() == 0;
        if !empty {
            return self.close().map(|_| ());
        }
        self.stop_writer();
        remove_session_files(&self.dir)?;
        if self.made_dir {
            // The lock file goes with the directory it locks; the lock is still held meanwhile.
            remove_lock_file(&self.dir);
            let _ = std::fs::remove_dir(&self.dir);
        }
        Ok(())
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

    /// A resumed session: the wall time from the last write of samples.csv to the resume, s
    /// (the outage the resumed clock carries).
    pub fn outage_s(&self) -> Option<f64> {
        self.outage_s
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
        self.send(Command::Event(format_event(t, kind, detail, self.text)))?;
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
        self.meta.counts.rejects = self.rejects.rows();
        self.meta.counts.rejects_cut = self.rejects.cut();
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

/// The torn last lines a resume cut off, kept in `rejects.csv` with the file they ended.
fn keep_torn_lines(log: &mut RejectLog, t: f64, tails: [(&str, &files::Tail); 3]) {
    use crate::io::source::RejectSink;
    let lines: Vec<crate::io::line::RejectedLine> = tails
        .iter()
        .filter(|(_, tail)| !tail.torn_bytes.is_empty())
        .map(|(name, tail)| crate::io::line::RejectedLine {
            arrival_s: t,
            reason: format!(
                "torn last line of {name}, cut off on resume (the program stopped mid-write)"
            ),
            line: tail.torn_bytes.clone(),
        })
        .collect();
    if !lines.is_empty() {
        log.reject(&lines);
    }
}

/// What a resume found in `samples.csv`: torn or whole, and whether its time ever runs back.
/// Wall time since `path` was last written, s (None when it cannot be told; 0 for a time in
/// the future, a clock set back).
pub fn wall_since_written(path: &Path) -> Option<f64> {
    let written = std::fs::metadata(path).and_then(|m| m.modified()).ok()?;
    let since = std::time::SystemTime::now()
        .duration_since(written)
        .map_or(0.0, |d| d.as_secs_f64());
    Some(since)
}

fn resume_detail(tail: &files::Tail) -> String {
    let state = if tail.torn {
        "torn last line of samples.csv cut off (kept in rejects.csv)"
    } else if tail.completed {
        "the last line of samples.csv had lost its newline: ended and kept"
    } else {
        "samples.csv was whole"
    };
    match tail.backwards {
        (0, _) => state.to_string(),
        (n, first) => format!(
            "{state}; its time runs backwards at {n} row(s), first at line {}",
            first.unwrap_or(0)
        ),
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        // A session dropped without close still gets everything queued onto the disk.
        self.stop_writer();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs::OpenOptions;
    use std::io::Write;

    fn meta() -> SessionMeta {
        SessionMeta {
            created_utc: "2026-12-13T07:00:00Z".into(),
            sensor: "mag649".into(),
            // A sensor's session: its numbers are written exactly (the simulator's to a fixed
            // resolution: tests/io/session_text.rs).
            source: "serial:/dev/ttyUSB0?baud=115200".into(),
            ..SessionMeta::default()
        }
    }

    fn samples(n: usize, t0: f64) -> Vec<Sample> {
        (0..n)
            .map(|i| {
                // As a sensor sends it (ms digits), not as a sum computes it.
                let t = (t0 * 1000.0 + i as f64) / 1000.0;
                Sample::new(t, [48_000.123456789 + i as f64, -0.000123, 1e-9 * i as f64])
            })
            .collect()
    }

    /// A temporary directory holding a session of one sample, closed.
    fn closed_session() -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        let mut s = Session::create(dir.path(), meta()).unwrap();
        s.append(&samples(1, 0.0)).unwrap();
        s.close().unwrap();
        dir
    }

    /// The message of a session that could not be opened.
    fn refusal(opened: Result<Session, SessionError>) -> String {
        opened.err().unwrap().to_string()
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

    /// A strip's end names its first sample's time; read back, that time must be the sample's
    /// as `samples.csv` holds it (the simulator's session rounds times to 10 µs at 3 kHz), or
    /// the re-map leaves the strip's first sample out.
    #[test]
    fn a_strip_ends_start_reads_back_as_its_first_samples_time() {
        use crate::event_kind::StripEndDetail;
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path().join("s1");
        let sim = SessionMeta {
            source: "sim".into(),
            rate_hz: Some(3000.0),
            ..meta()
        };
        let mut s = Session::create(&d, sim).unwrap();
        let walk: Vec<Sample> = (0..3000)
            .map(|k| Sample::new(10_000.0 + k as f64 / 3000.0, [1.0, 2.0, 3.0]))
            .collect();
        s.append(&walk).unwrap();
        let (first, last) = (walk[1].t, walk[2999].t);
        let detail = StripEndDetail {
            strip: 1,
            start_t_s: Some(first),
        };
        s.event(walk[0].t, EventKind::StripStart, "1").unwrap();
        s.event(last, EventKind::StripEnd, &detail.to_detail())
            .unwrap();
        s.close().unwrap();
        let back = read_session_samples(&d).unwrap();
        let events = read_session_events(&d).unwrap();
        let (strips, _, exact) = kept_strips(&events);
        assert!(exact, "{events:?}");
        assert_eq!(strips, vec![(back.samples[1].t, back.samples[2999].t)]);
        let text = std::fs::read_to_string(d.join(EVENTS_FILE)).unwrap();
        assert!(text.contains("start_s=10000.00033\n"), "{text}");
    }

    #[test]
    fn create_refuses_an_existing_session() {
        let dir = closed_session();
        let e = refusal(Session::create(dir.path(), meta()));
        assert!(e.contains("--resume"), "{e}");
    }

    #[test]
    fn resume_keeps_a_whole_last_row_that_lost_its_newline() {
        // Seen: a complete row the crash left without its newline was deleted, kept nowhere.
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let mut s = Session::create(d, meta()).unwrap();
        s.append(&samples(10, 0.0)).unwrap();
        s.close().unwrap();
        let mut f = OpenOptions::new()
            .append(true)
            .open(d.join(SAMPLES_FILE))
            .unwrap();
        f.write_all(b"0.0115,-7297.25,4949.875,-44417.5").unwrap();
        drop(f);
        let s = Session::resume(d).unwrap();
        assert_eq!(s.meta().counts.samples, 11);
        assert_eq!(s.meta().counts.torn_lines_repaired, 0);
        assert_eq!(s.last_t(), Some(0.0115));
        s.close().unwrap();
        let text = std::fs::read_to_string(d.join(SAMPLES_FILE)).unwrap();
        assert!(
            text.ends_with("0.0115,-7297.25,4949.875,-44417.5\n"),
            "{text}"
        );
        let events = std::fs::read_to_string(d.join(EVENTS_FILE)).unwrap();
        assert!(
            events.contains("lost its newline: ended and kept"),
            "{events}"
        );
    }

    #[test]
    fn resume_cuts_a_last_row_torn_inside_its_last_field() {
        // Seen: kill -9 mid-write left `2.748,0.276,22500.332,-389` (z was -38970.856); every
        // field parsed, so it was ended and kept as a sample 38,000 nT off.
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let mut s = Session::create(d, meta()).unwrap();
        let rows: Vec<Sample> = (0..10)
            .map(|i| Sample::new(i as f64 / 1000.0, [0.276, 22_500.332, -38_970.856]))
            .collect();
        s.append(&rows).unwrap();
        s.close().unwrap();
        let mut f = OpenOptions::new()
            .append(true)
            .open(d.join(SAMPLES_FILE))
            .unwrap();
        f.write_all(b"0.01,0.276,22500.332,-389").unwrap();
        drop(f);
        let s = Session::resume(d).unwrap();
        assert_eq!(s.meta().counts.samples, 10);
        assert_eq!(s.meta().counts.torn_lines_repaired, 1);
        s.close().unwrap();
        let text = std::fs::read_to_string(d.join(SAMPLES_FILE)).unwrap();
        assert!(!text.contains(",-389\n"), "{text}");
        let rejects = std::fs::read_to_string(d.join(REJECTS_FILE)).unwrap();
        assert!(rejects.contains("-389"), "{rejects}");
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
        // The torn bytes are kept, as a reject naming the file they ended.
        let rejects = std::fs::read_to_string(d.join(REJECTS_FILE)).unwrap();
        assert!(
            rejects.contains("torn last line of samples.csv")
                && rejects.contains("0.011,48000.5,-0.0"),
            "{rejects}"
        );
    }

    #[test]
    fn resume_refuses_a_foreign_file_and_names_it() {
        let dir = closed_session();
        std::fs::write(dir.path().join(SAMPLES_FILE), "a,b\n1,2\n").unwrap();
        let e = refusal(Session::resume(dir.path()));
        assert!(e.contains("samples.csv") && e.contains("header"), "{e}");
        let e = refusal(Session::resume(&dir.path().join("nope")));
        assert!(e.contains("session.toml"), "{e}");
    }

    #[test]
    fn a_second_writer_is_refused_naming_the_first() {
        let dir = closed_session();
        let first = Session::resume(dir.path()).unwrap();
        for second in [
            Session::resume(dir.path()),
            Session::create(dir.path(), meta()),
        ] {
            let e = refusal(second);
            assert!(e.contains(&format!("PID {}", std::process::id())), "{e}");
        }
        let lock = std::fs::read_to_string(dir.path().join(LOCK_FILE)).unwrap();
        assert_eq!(lock.trim(), std::process::id().to_string());
        first.close().unwrap();
        // Free again once the first has closed.
        Session::resume(dir.path()).unwrap().close().unwrap();
    }

    #[test]
    fn a_clean_close_leaves_no_lock_file() {
        // Seen: `session.lock` stayed in the session directory after a clean quit.
        let dir = closed_session();
        assert!(!dir.path().join(LOCK_FILE).exists());
        let s = Session::resume(dir.path()).unwrap();
        assert!(dir.path().join(LOCK_FILE).exists(), "held while open");
        s.close().unwrap();
        assert!(!dir.path().join(LOCK_FILE).exists());
        // A start refused (the directory holds a session) leaves none either.
        let _ = refusal(Session::create(dir.path(), meta()));
        assert!(!dir.path().join(LOCK_FILE).exists());
        // A lock file that was removed from under an opener is not taken for the lock: two
        // writers never both hold one.
        let first = Session::resume(dir.path()).unwrap();
        let e = refusal(Session::resume(dir.path()));
        assert!(e.contains("PID"), "{e}");
        drop(first);
        assert!(!dir.path().join(LOCK_FILE).exists());
    }

    #[test]
    fn a_discarded_start_leaves_the_directory_as_it_was() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path().join("new");
        Session::create(&d, meta()).unwrap().discard().unwrap();
        assert!(!d.exists());
        // In a directory that was there, only the session's files go.
        Session::create(dir.path(), meta())
            .unwrap()
            .discard()
            .unwrap();
        let left: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert!(left.is_empty(), "{left:?}");
        // A session with samples is kept by discard.
        let mut s = Session::create(&d, meta()).unwrap();
        s.append(&samples(2, 0.0)).unwrap();
        s.discard().unwrap();
        assert_eq!(read_session_samples(&d).unwrap().samples.len(), 2);
    }

    #[test]
    fn a_session_with_nothing_sent_is_taken_over() {
        let dir = tempfile::tempdir().unwrap();
        // Killed straight after its start: the files with their headers only.
        drop(Session::create(dir.path(), meta()).unwrap());
        let mut s = Session::create(dir.path(), meta()).unwrap();
        s.append(&samples(3, 0.0)).unwrap();
        assert_eq!(s.close().unwrap().counts.samples, 3);
    }

    #[test]
    fn rejected_lines_are_kept_and_counted_across_a_resume() {
        use crate::io::line::{RejectSink, RejectedLine};
        let dir = tempfile::tempdir().unwrap();
        let line = |text: &[u8]| RejectedLine {
            arrival_s: 0.25,
            reason: "torn line: 3 fields where the next line has 4".into(),
            line: text.to_vec(),
        };
        let s = Session::create(dir.path(), meta()).unwrap();
        s.reject_log().reject(&[line(b"3.2,-20000.5,4")]);
        assert_eq!(s.close().unwrap().counts.rejects, 1);
        let s = Session::resume(dir.path()).unwrap();
        s.reject_log().reject(&[line(b"\xff")]);
        assert_eq!(s.close().unwrap().counts.rejects, 2);
        let text = std::fs::read_to_string(dir.path().join(REJECTS_FILE)).unwrap();
        assert_eq!(
            text,
            "arrival_s,reason,line\n\
             0.25,torn line: 3 fields where the next line has 4,\"3.2,-20000.5,4\"\n\
             0.25,torn line: 3 fields where the next line has 4,\\xff\n"
        );
    }

    #[test]
    fn a_resume_says_where_time_runs_backwards() {
        let dir = closed_session();
        // What two writers at once once left: rows of one spliced among the other's.
        let mut f = OpenOptions::new()
            .append(true)
            .open(dir.path().join(SAMPLES_FILE))
            .unwrap();
        f.write_all(b"0.5,1,2,3\n0.25,1,2,3\n0.75,1,2,3\n").unwrap();
        drop(f);
        Session::resume(dir.path()).unwrap().close().unwrap();
        let events = std::fs::read_to_string(dir.path().join(EVENTS_FILE)).unwrap();
        assert!(
            events.contains(
                "samples.csv was whole; its time runs backwards at 1 row(s), first at line 4"
            ),
            "{events}"
        );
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
}
