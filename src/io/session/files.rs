//! The session's files on disk: `session.toml` replaced atomically, the CSV files created
//! with their header, and a torn last line repaired on resume.

use super::error::SessionError;
use super::meta::{
    EVENTS_FILE, LOCK_FILE, META_FILE, REJECTS_FILE, REJECTS_HEADER, SAMPLES_FILE, SAMPLES_HEADER,
    SessionMeta,
};
use std::fs::{File, OpenOptions, TryLockError};
use std::io::{ErrorKind, Read, Seek, SeekFrom, Write};
use std::path::Path;

/// Takes the session's lock for this process (held while the returned file is open) and writes
/// the PID into it, or says which process holds it. A file system without locks (some network
/// mounts) is written without one, with a warning.
///
/// A session closed removes its lock file while it still holds the lock
/// ([`remove_lock_file`]); a process that opened the file just before may then lock a file no
/// longer in the directory, so the lock taken is checked to be the directory's file, and taken
/// again when it is not.
pub(super) fn lock_session(dir: &Path) -> Result<HeldLock, SessionError> {
    let path = dir.join(LOCK_FILE);
    let mut attempts = 0;
    loop {
        let f = open_and_lock(dir, &path)?;
        attempts += 1;
        if is_the_file_at(&f, &path) || attempts >= 8 {
            let file = write_pid(f, &path)?;
            return Ok(HeldLock {
                dir: dir.to_path_buf(),
                _file: file,
            });
        }
    }
}

/// A session's lock, held until dropped; its file is removed first (while still held), so a
/// session closed, refused or crashed in an orderly way leaves no `session.lock` behind.
#[derive(Debug)]
pub(super) struct HeldLock {
    dir: std::path::PathBuf,
    /// Dropped after [`Drop::drop`] has removed the file: the lock is held meanwhile.
    _file: File,
}

impl Drop for HeldLock {
    fn drop(&mut self) {
        remove_lock_file(&self.dir);
    }
}

fn open_and_lock(dir: &Path, path: &Path) -> Result<File, SessionError> {
    use std::os::unix::fs::OpenOptionsExt;
    // A link is not followed (the PID would be written into the file it names, outside the
    // session) and a pipe is not waited on; what was opened is checked to be a regular file.
    let not_a_lock = |kind| SessionError::NotALock {
        path: path.to_path_buf(),
        kind,
    };
    if std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink()) {
        return Err(not_a_lock("a symbolic link"));
    }
    SessionError::unless_regular(path, "").map_err(|e| match e {
        SessionError::NotAFile { kind, .. } => not_a_lock(kind),
        e => e,
    })?;
    let f = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .custom_flags((rustix::fs::OFlags::NOFOLLOW | rustix::fs::OFlags::NONBLOCK).bits() as i32)
        .open(path)
        .map_err(|e| match e.raw_os_error() {
            Some(e) if e == rustix::io::Errno::LOOP.raw_os_error() => not_a_lock("a symbolic link"),
            _ => SessionError::io(path, "open", &e),
        })?;
    match f.metadata() {
        Ok(m) if m.is_file() => {}
        Ok(_) => return Err(not_a_lock("not a regular file")),
        Err(e) => return Err(SessionError::io(path, "look at", &e)),
    }
    match f.try_lock() {
        Ok(()) => Ok(f),
        Err(TryLockError::WouldBlock) => {
            let mut text = String::new();
            let _ = (&f).take(32).read_to_string(&mut text);
            Err(SessionError::Locked {
                dir: dir.to_path_buf(),
                pid: text.trim().parse().ok(),
            })
        }
        Err(TryLockError::Error(e)) if e.kind() == ErrorKind::Unsupported => {
            tracing::warn!(path = %path.display(), "no file locks here: one writer is not enforced");
            Ok(f)
        }
        Err(TryLockError::Error(e)) => Err(SessionError::io(path, "lock", &e)),
    }
}

/// True when the open file `f` is the one at `path` now (not one removed from under it).
fn is_the_file_at(f: &File, path: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (f.metadata(), std::fs::metadata(path)) {
            (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        let _ = (f, path);
        true
    }
}

fn write_pid(mut f: File, path: &Path) -> Result<File, SessionError> {
    f.set_len(0)
        .and_then(|()| f.seek(SeekFrom::Start(0)).map(|_| ()))
        .and_then(|()| f.write_all(format!("{}\n", std::process::id()).as_bytes()))
        .map_err(|e| SessionError::io(path, "write", &e))?;
    Ok(f)
}

/// Removes the lock file of `dir` while its lock is still held by the caller (a session
/// closing): nothing is left behind, and a writer that opened the file meanwhile sees it gone
/// ([`lock_session`]). Best effort: a file left is harmless (the lock is the process's).
pub(super) fn remove_lock_file(dir: &Path) {
    let path = dir.join(LOCK_FILE);
    if let Err(e) = std::fs::remove_file(&path)
        && e.kind() != ErrorKind::NotFound
    {
        tracing::warn!(path = %path.display(), error = %e, "could not remove the session's lock file");
    }
}

/// True when `dir` holds a session of fluxmap's with nothing the sensor sent in it (its
/// `samples.csv` and `rejects.csv` hold their header at most; its `session.toml`, if written,
/// counts no sample and no resume): what a start that failed, or was killed straight away,
/// leaves. Such a session is taken over by the next start instead of blocking its directory;
/// anything else (a foreign file among them) is left alone.
pub(super) fn holds_nothing_sent(dir: &Path) -> bool {
    let header_only = |name: &str, header: &str, missing_ok: bool| {
        let path = dir.join(name);
        match std::fs::metadata(&path) {
            // Only a file no longer than its header is read.
            Ok(m) if m.len() <= header.len() as u64 + 1 => std::fs::read(&path)
                .is_ok_and(|b| b.is_empty() || b == format!("{header}\n").as_bytes()),
            Ok(_) => false,
            Err(e) => missing_ok && e.kind() == ErrorKind::NotFound,
        }
    };
    let meta_empty = match std::fs::read_to_string(dir.join(META_FILE)) {
        Ok(text) => toml::from_str::<SessionMeta>(&text)
            .is_ok_and(|m| m.counts.samples == 0 && m.resumed == 0),
        Err(e) => e.kind() == ErrorKind::NotFound,
    };
    meta_empty
        && header_only(SAMPLES_FILE, SAMPLES_HEADER, false)
        && header_only(REJECTS_FILE, REJECTS_HEADER, true)
}

/// Removes the files of a session (not its lock, which the caller holds). Missing ones are fine.
pub(super) fn remove_session_files(dir: &Path) -> Result<(), SessionError> {
    let positions = crate::io::gnss::positions::POSITIONS_FILE;
    for name in [
        SAMPLES_FILE,
        EVENTS_FILE,
        REJECTS_FILE,
        META_FILE,
        positions,
        crate::io::gnss::raw::RAW_NMEA_FILE,
    ] {
        let path = dir.join(name);
        match std::fs::remove_file(&path) {
            Ok(()) => {}
            Err(e) if e.kind() == ErrorKind::NotFound => {}
            Err(e) => return Err(SessionError::io(&path, "remove", &e)),
        }
    }
    Ok(())
}

pub(super) fn write_meta(dir: &Path, meta: &SessionMeta) -> Result<(), SessionError> {
    let path = dir.join(META_FILE);
    let text = toml::to_string_pretty(meta).map_err(|e| SessionError::Invalid {
        path: path.clone(),
        reason: e.to_string(),
    })?;
    crate::io::output::write_bytes(&path, text.as_bytes())
        .map_err(std::io::Error::from)
        .map_err(|e| SessionError::io(&path, "write", &e))
}

pub(super) fn create_with_header(path: &Path, header: &str) -> Result<File, SessionError> {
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
pub(super) struct Tail {
    /// Data rows (complete lines after the header).
    pub(super) rows: u64,
    /// A torn last line was cut off.
    pub(super) torn: bool,
    /// `t` of the last row (samples only).
    pub(super) last_t: Option<f64>,
    /// Rows whose `t` is before the row above (two writers spliced, or a clock set back), and
    /// the line number of the first.
    pub(super) backwards: (u64, Option<u64>),
    /// The last line had no newline but was a whole row (every field of the header, each a
    /// number): the newline was added and the row kept.
    pub(super) completed: bool,
    /// The bytes of a torn last line that was cut off (kept by the caller in `rejects.csv`).
    pub(super) torn_bytes: Vec<u8>,
}

/// The most bytes of a torn last line read back to be kept (a row is under 100).
const TORN_KEPT_BYTES: u64 = 4096;

/// True when `line` is a whole row of a file with `header`: as many fields, each a number.
fn is_whole_numeric_row(line: &[u8], header: &str) -> bool {
    let Ok(text) = std::str::from_utf8(line) else {
        return false;
    };
    let fields: Vec<&str> = text.split(',').collect();
    fields.len() == header.split(',').count()
        && fields
            .iter()
            .all(|f| f.trim().parse::<f64>().is_ok_and(f64::is_finite))
}

/// True when the last field of `tail` (a line without its newline) looks cut short: its
/// magnitude under a fifth of the row above's. A crash cuts a line at any byte, so a last field
/// of `-38970.856` may stand as `-389`, every field still a number; lost integer digits divide
/// it by ten or more, where the next sample of a sensor is near the last. Such a row goes to
/// rejects.csv (kept, not lost); a near-zero axis that truly fell that far is the price.
fn lost_digits(tail: &[u8], above: &[u8]) -> bool {
    let last = |line: &[u8]| {
        std::str::from_utf8(line)
            .ok()
            .and_then(|l| l.rsplit(',').next())
            .and_then(|f| f.trim().parse::<f64>().ok())
    };
    match (last(tail), last(super::read::without_cr(above))) {
        (Some(v), Some(p)) => v.abs() * 5.0 < p.abs(),
        _ => false,
    }
}

/// The bytes after the last newline, up to [`TORN_KEPT_BYTES`].
fn tail_bytes(f: &mut File, from: u64, len: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    f.seek(SeekFrom::Start(from))?;
    let mut out = Vec::new();
    f.take((len - from).min(TORN_KEPT_BYTES))
        .read_to_end(&mut out)?;
    Ok(out)
}

/// Opens a session file for appending after cutting a torn last line (bytes after the last
/// newline). Nothing before that newline is touched. The file is streamed, never held whole.
/// It is opened in append mode: every write lands at its end, whatever else has the file open.
pub(super) fn open_repaired(path: &Path, header: &str) -> Result<(File, Tail), SessionError> {
    SessionError::unless_regular(
        path,
        "a session's files must be regular files to be resumed",
    )?;
    let mut f = OpenOptions::new()
        .read(true)
        .append(true)
        .create(true)
        .truncate(false)
        .open(path)
        .map_err(|e| SessionError::io(path, "open", &e))?;
    let scan = scan_lines(&mut f).map_err(|e| SessionError::io(path, "read", &e))?;
    let mut keep = scan.last_newline_end;
    let mut tail = Tail {
        torn: keep < scan.len,
        ..Tail::default()
    };
    let mut last_line = scan.last_line.clone();
    let mut rows = scan.newlines.saturating_sub(1);
    if tail.torn {
        let bytes =
            tail_bytes(&mut f, keep, scan.len).map_err(|e| SessionError::io(path, "read", &e))?;
        if keep > 0 && is_whole_numeric_row(&bytes, header) && !lost_digits(&bytes, &last_line) {
            // A row whose newline the crash took: every field is there, so it is kept.
            f.write_all(b"\n")
                .and_then(|()| f.sync_all())
                .map_err(|e| SessionError::io(path, "end the last line of", &e))?;
            (tail.torn, tail.completed) = (false, true);
            keep = scan.len + 1;
            last_line = bytes;
            rows += 1;
        } else {
            f.set_len(keep)
                .and_then(|()| f.sync_all())
                .map_err(|e| SessionError::io(path, "repair the torn last line of", &e))?;
            tail.torn_bytes = bytes;
        }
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
    if super::read::without_cr(&scan.first_line) != header.as_bytes() {
        return Err(SessionError::Invalid {
            path: path.to_path_buf(),
            reason: format!("does not start with the header '{header}'"),
        });
    }
    tail.rows = rows;
    tail.backwards = (scan.backwards, scan.first_backwards_line);
    if tail.rows > 0 {
        tail.last_t = std::str::from_utf8(&last_line)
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
    /// Lines whose first field, a number, is below the one of the line above.
    backwards: u64,
    first_backwards_line: Option<u64>,
    /// First field of the line above, when it was a number.
    previous_t: Option<f64>,
}

impl LineScan {
    /// Notes whether the line just ended (line number `newlines`) steps back in its first field.
    fn check_order(&mut self, line: &[u8]) {
        let t = std::str::from_utf8(line)
            .ok()
            .and_then(|l| l.split(',').next())
            .and_then(|t| t.parse::<f64>().ok());
        if let (Some(t), Some(before)) = (t, self.previous_t)
            && t < before
        {
            self.backwards += 1;
            self.first_backwards_line.get_or_insert(self.newlines);
        }
        if t.is_some() {
            self.previous_t = t;
        }
    }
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
            scan.check_order(&current);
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
