//! The temporaries an atomic replace writes into: named beside their file, private (0600) until
//! they take the file's place, locked while their writer lives, removed on every error path and
//! on SIGINT/SIGTERM, and swept by a later write of the same name when a kill left one behind.

use std::fs::{File, OpenOptions};
use std::io;
use std::os::unix::fs::{OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Bytes of the file's own name kept in its temporary's name: with the prefix and tempfile's
/// random suffix the temporary stays within the 255-byte limit of a name, however long the
/// file's (a name of 255 bytes can then still be replaced).
const NAME_BYTES_KEPT: usize = 200;

/// The prefix of every temporary for a file called `name`.
pub(super) fn prefix(name: &str) -> String {
    let mut end = name.len().min(NAME_BYTES_KEPT);
    while !name.is_char_boundary(end) {
        end -= 1;
    }
    format!(".{}.fluxmap-", &name[..end])
}

pub(super) const SUFFIX: &str = ".tmp";

/// Temporaries being written by this process, removed by [`remove_all_registered`] when a
/// signal ends it before they are renamed into place.
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// A temporary beside its file, locked (so a sweep by another process, in whatever PID
/// namespace, can tell it is alive) and registered for removal on a signal.
pub(super) struct Temporary {
    pub file: tempfile::NamedTempFile,
    _registered: Registered,
}

/// Takes a temporary off the signal list when it is renamed into place or dropped.
struct Registered(PathBuf);

impl Drop for Registered {
    fn drop(&mut self) {
        unregister(&self.0);
    }
}

impl Temporary {
    /// Creates a private (0600) temporary in `dir` for the file `name`: `O_EXCL` with a random
    /// name, so a link planted at a guessable name is never followed.
    pub fn create(dir: &Path, name: &str) -> io::Result<Temporary> {
        let file = tempfile::Builder::new()
            .prefix(&prefix(name))
            .suffix(SUFFIX)
            .permissions(std::fs::Permissions::from_mode(0o600))
            .tempfile_in(dir)
            .map_err(without_temporary_path)?;
        // An advisory lock for the writer's life: the kernel drops it when the process dies.
        file.as_file().try_lock().map_err(|e| match e {
            std::fs::TryLockError::Error(e) => e,
            std::fs::TryLockError::WouldBlock => io::Error::other("temporary already locked"),
        })?;
        register(file.path());
        let registered = Registered(file.path().to_path_buf());
        Ok(Temporary {
            file,
            _registered: registered,
        })
    }

    /// Renames the temporary over `path` (the lock goes with the file and is dropped when the
    /// handle closes).
    pub fn persist(self, path: &Path) -> io::Result<File> {
        // NamedTempFile removes the file itself when it is dropped unpersisted.
        self.file
            .persist(path)
            .map_err(|e| without_temporary_path(e.error))
    }
}

fn register(p: &Path) {
    if let Ok(mut live) = LIVE.lock() {
        live.push(p.to_path_buf());
    }
}

fn unregister(p: &Path) {
    if let Ok(mut live) = LIVE.lock() {
        live.retain(|q| q != p);
    }
}

/// Removes every temporary this process is still writing (called by the signal thread before
/// the process exits).
pub fn remove_all_registered() {
    if let Ok(live) = LIVE.lock() {
        for p in live.iter() {
            let _ = std::fs::remove_file(p);
        }
    }
}

/// tempfile adds "at path <the temporary>" to its errors: the user never named that file, so
/// the message keeps the OS's words alone.
fn without_temporary_path(e: io::Error) -> io::Error {
    let text = e.to_string();
    match text.split_once(" at path ") {
        Some((words, _)) => io::Error::new(e.kind(), words.to_string()),
        None => e,
    }
}

/// Removes temporaries for `name` in `dir` whose writer is gone (left by a kill): a temporary
/// whose lock can be taken has no living writer. Best effort: what cannot be removed stays.
pub(super) fn sweep_stale(dir: &Path, name: &str) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let stem = prefix(name);
    for entry in entries.flatten() {
        let file_name = entry.file_name();
        let Some(s) = file_name.to_str() else {
            continue;
        };
        if !(s.starts_with(&stem) && s.ends_with(SUFFIX)) {
            continue;
        }
        if !entry.file_type().is_ok_and(|t| t.is_file()) {
            continue;
        }
        let path = entry.path();
        let Ok(f) = OpenOptions::new()
            .read(true)
            .custom_flags(O_NOFOLLOW)
            .open(&path)
        else {
            continue;
        };
        if f.try_lock().is_ok() {
            let _ = std::fs::remove_file(&path);
        }
    }
}

/// Linux's O_NOFOLLOW: a sweep never opens through a link.
const O_NOFOLLOW: i32 = 0o400000;

/// On SIGINT or SIGTERM: remove the temporaries being written, then end as the signal would
/// (exit status 128 + signal). For the one-shot commands; `record` and the TUI handle their
/// signals themselves (they flush a session).
pub fn remove_temporaries_on_signals() -> io::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])?;
    std::thread::Builder::new()
        .name("output-signals".into())
        .spawn(move || {
            if let Some(sig) = signals.forever().next() {
                remove_all_registered();
                std::process::exit(128 + sig);
            }
        })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_name_keeps_its_temporary_within_a_name_limit() {
        let name = "é".repeat(127); // 254 bytes
        let p = prefix(&name);
        assert!(p.len() + 6 + SUFFIX.len() <= 255, "{}", p.len());
        assert!(p.starts_with('.') && p.ends_with(".fluxmap-"));
    }

    #[test]
    fn a_temporary_is_private_locked_and_gone_when_dropped() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let t = Temporary::create(dir.path(), "out.csv").unwrap();
        let p = t.file.path().to_path_buf();
        let mode = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o600);
        let other = File::open(&p).unwrap();
        assert!(other.try_lock().is_err(), "a live temporary is locked");
        sweep_stale(dir.path(), "out.csv");
        assert!(p.exists(), "a live temporary is not swept");
        drop(t);
        assert!(!p.exists());
    }

    #[test]
    fn an_unlocked_leftover_is_swept_and_only_for_its_own_name() {
        let dir = tempfile::tempdir().unwrap();
        let left = dir
            .path()
            .join(format!("{}abc123{SUFFIX}", prefix("out.csv")));
        let other = dir
            .path()
            .join(format!("{}abc123{SUFFIX}", prefix("else.csv")));
        std::fs::write(&left, b"half").unwrap();
        std::fs::write(&other, b"half").unwrap();
        sweep_stale(dir.path(), "out.csv");
        assert!(!left.exists());
        assert!(other.exists());
    }
}
