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
