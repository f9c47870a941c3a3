//! The one error of sessions: it always names the file.

use std::io::ErrorKind;
use std::path::{Path, PathBuf};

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
    /// A session's file that is no regular file (a named pipe, a device): it could be read
    /// only once, or would wait for a writer; it is refused before it is opened.
    #[error("{path} is {kind}: {why}; copy it first")]
    NotAFile {
        path: PathBuf,
        kind: &'static str,
        why: &'static str,
    },
    /// A session's `session.lock` that is no regular file (a link, a pipe): the writer's PID
    /// would go through it; refused before anything is written.
    #[error(
        "{path} is {kind}: a session's lock must be a regular file fluxmap makes; remove it if no fluxmap writes this session"
    )]
    NotALock { path: PathBuf, kind: &'static str },
    #[error("session {0}: the writer has stopped")]
    WriterGone(PathBuf),
    /// Another process writes this session: only one writer at a time.
    #[error(
        "{dir}: this session is being written by another fluxmap ({holder}); only one writer at a time (lock: {lock})",
        holder = match pid { Some(p) => format!("PID {p}"), None => "PID unknown".to_string() },
        lock = dir.join(super::meta::LOCK_FILE).display()
    )]
    Locked { dir: PathBuf, pid: Option<u32> },
}

impl SessionError {
    pub(super) fn io(path: &Path, action: &'static str, e: &std::io::Error) -> SessionError {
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

    /// Refuses `path` when it is there and is no regular file (`why` says what needs one);
    /// looked at without opening it, so a pipe nobody writes to is not waited for. What is
    /// missing is left for the opener to say.
    pub(crate) fn unless_regular(path: &Path, why: &'static str) -> Result<(), SessionError> {
        use std::os::unix::fs::FileTypeExt;
        let Ok(m) = std::fs::metadata(path) else {
            return Ok(());
        };
        let t = m.file_type();
        let kind = if t.is_file() {
            return Ok(());
        } else if t.is_fifo() {
            "a pipe"
        } else if t.is_char_device() {
            "a character device"
        } else if t.is_block_device() {
            "a block device"
        } else if t.is_socket() {
            "a socket"
        } else if t.is_dir() {
            "a directory"
        } else {
            "not a regular file"
        };
        Err(SessionError::NotAFile {
            path: path.to_path_buf(),
            kind,
            why,
        })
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
