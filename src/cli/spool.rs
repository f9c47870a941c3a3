//! Where a command's working copy of a long recording goes (the bounded map's samples, a
//! streamed read's times): an unnamed temporary file the system removes however the run ends.
//!
//! The temporary directory, unless that is held in memory (a tmpfs `/tmp`, as on many
//! laptops: a day's copy would take its size in RAM, against the commands' bounded memory),
//! then beside the recording; where that cannot be written either (a read-only stick), the
//! temporary directory after all.

use std::fs::File;
use std::path::{Path, PathBuf};

/// The directory a copy of `recording`'s rows goes into first, `tmp` the temporary directory,
/// held in memory or not.
fn spool_dir_with(recording: &Path, tmp: PathBuf, tmp_in_memory: bool) -> PathBuf {
    if !tmp_in_memory {
        return tmp;
    }
    match recording.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// An unnamed temporary file for a copy of `recording`'s rows, in [`spool_dir_with`] or else the
/// temporary directory, and the directory it is in; the error is the temporary directory's.
pub(crate) fn spool_file(recording: &Path) -> std::io::Result<(File, PathBuf)> {
    let tmp = std::env::temp_dir();
    let in_memory = held_in_memory(&tmp);
    spool_file_with(recording, &tmp, in_memory)
}

/// [`spool_file`] with `tmp` as the temporary directory, held in memory or not.
fn spool_file_with(
    recording: &Path,
    tmp: &Path,
    tmp_in_memory: bool,
) -> std::io::Result<(File, PathBuf)> {
    let dir = spool_dir_with(recording, tmp.to_path_buf(), tmp_in_memory);
    match tempfile::tempfile_in(&dir) {
        Ok(f) => Ok((f, dir)),
        Err(e) if dir == tmp => Err(e),
        // Beside the recording cannot hold it (a read-only stick, a directory gone).
        Err(_) => tempfile::tempfile_in(tmp).map(|f| (f, tmp.to_path_buf())),
    }
}

/// How a message names `dir`, where a copy of a recording's rows is kept.
pub(crate) fn spool_dir_named(dir: &Path) -> String {
    spool_dir_named_with(dir, &std::env::temp_dir())
}

/// [`spool_dir_named`] with `tmp` as the temporary directory.
fn spool_dir_named_with(dir: &Path, tmp: &Path) -> String {
    if dir == tmp {
        format!("the temporary directory {}", dir.display())
    } else {
        format!(
            "{} (beside the recording: the temporary directory is held in memory)",
            dir.display()
        )
    }
}

/// True for a tmpfs or ramfs directory.
fn held_in_memory(dir: &Path) -> bool {
    const TMPFS_MAGIC: i128 = 0x0102_1994;
    const RAMFS_MAGIC: i128 = 0x8584_58f6;
    rustix::fs::statfs(dir).is_ok_and(|s| {
        let kind: i128 = s.f_type.into();
        kind == TMPFS_MAGIC || kind == RAMFS_MAGIC
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_copy_goes_beside_the_recording_only_when_tmp_is_held_in_memory() {
        let recording = Path::new("/some/stick/walk.csv");
        // /dev/shm is a tmpfs on Linux: held in memory.
        if held_in_memory(Path::new("/dev/shm")) {
            let dir = spool_dir_with(recording, PathBuf::from("/dev/shm"), true);
            assert_eq!(dir, Path::new("/some/stick"));
            let here = spool_dir_with(Path::new("walk.csv"), PathBuf::from("/dev/shm"), true);
            assert_eq!(here, Path::new("."));
        }
        // A directory on a disk (the crate's own) is taken as it is.
        let disk = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
        assert!(!held_in_memory(&disk));
        assert_eq!(spool_dir_with(recording, disk.clone(), false), disk);
        assert!(!held_in_memory(Path::new("/no/such/dir")));
    }

    /// The directory an open file is in, from what the system says of it (an unnamed file
    /// reads "DIR/#123 (deleted)" or "DIR/.tmpXXXX (deleted)"): where the spool truly went.
    fn dir_of(f: &File) -> PathBuf {
        use std::os::fd::AsRawFd;
        let link = std::fs::read_link(format!("/proc/self/fd/{}", f.as_raw_fd())).unwrap();
        link.parent().unwrap().to_path_buf()
    }

    /// Was: "a spool is made" for a recording in a missing directory, which held wherever the
    /// temporary directory could be written, whatever the spool code did. Now where it went is
    /// looked at, in each of its cases, with temporary directories of the test's own, said to
    /// be held in memory or not.
    #[test]
    fn a_spool_goes_where_it_should_and_falls_back_to_tmp_when_beside_cannot_hold_it() {
        let tmp = tempfile::tempdir().unwrap();
        let tmp = tmp.path().canonicalize().unwrap();
        let stick = tempfile::tempdir().unwrap();
        let stick = stick.path().canonicalize().unwrap();
        let here = stick.join("walk.csv");
        let missing = stick.join("no-such-dir").join("walk.csv");
        // The temporary directory on a disk: the spool goes there, wherever the recording is.
        for rec in [&here, &missing] {
            let (f, dir) = spool_file_with(rec, &tmp, false).unwrap();
            assert_eq!((dir.as_path(), dir_of(&f)), (tmp.as_path(), tmp.clone()));
        }
        // Held in memory: beside the recording...
        let (f, dir) = spool_file_with(&here, &tmp, true).unwrap();
        assert_eq!(
            (dir.as_path(), dir_of(&f)),
            (stick.as_path(), stick.clone())
        );
        // ... unless its directory cannot hold it (it does not exist): the temporary directory
        // after all, and the message then names it as that.
        let (f, dir) = spool_file_with(&missing, &tmp, true).unwrap();
        assert_eq!((dir.as_path(), dir_of(&f)), (tmp.as_path(), tmp.clone()));
        assert!(
            spool_dir_named_with(&dir, &tmp).starts_with("the temporary directory"),
            "{}",
            spool_dir_named_with(&dir, &tmp)
        );
        assert!(
            spool_dir_named_with(&stick, &tmp).contains("beside the recording"),
            "{}",
            spool_dir_named_with(&stick, &tmp)
        );
        // Neither can: the error is the temporary directory's.
        let gone = stick.join("no-tmp");
        let e = spool_file_with(&missing, &gone, true).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::NotFound, "{e}");
    }
}
