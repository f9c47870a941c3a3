//! Where a command's working copy of a long recording goes (the bounded map's samples, a
//! streamed read's times): an unnamed temporary file the system removes however the run ends.
//!
//! The temporary directory, unless that is held in memory (a tmpfs `/tmp`, as on many
//! laptops: a day's copy would take its size in RAM, against the commands' bounded memory),
//! then beside the recording; where that cannot be written either (a read-only stick), the
//! temporary directory after all.

use std::fs::File;
use std::path::{Path, PathBuf};

/// The directory a copy of `recording`'s rows goes into first.
pub(crate) fn spool_dir(recording: &Path) -> PathBuf {
    spool_dir_with(recording, std::env::temp_dir())
}

/// [`spool_dir`] with `tmp` as the temporary directory.
fn spool_dir_with(recording: &Path, tmp: PathBuf) -> PathBuf {
    if !held_in_memory(&tmp) {
        return tmp;
    }
    match recording.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// An unnamed temporary file for a copy of `recording`'s rows, in [`spool_dir`] or else the
/// temporary directory, and the directory it is in; the error is the temporary directory's.
pub(crate) fn spool_file(recording: &Path) -> std::io::Result<(File, PathBuf)> {
    let dir = spool_dir(recording);
    let tmp = std::env::temp_dir();
    match tempfile::tempfile_in(&dir) {
        Ok(f) => Ok((f, dir)),
        Err(e) if dir == tmp => Err(e),
        Err(_) => tempfile::tempfile_in(&tmp).map(|f| (f, tmp)),
    }
}

/// How a message names `dir`, where a copy of a recording's rows is kept.
pub(crate) fn spool_dir_named(dir: &Path) -> String {
    if dir == std::env::temp_dir() {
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
            let dir = spool_dir_with(recording, PathBuf::from("/dev/shm"));
            assert_eq!(dir, Path::new("/some/stick"));
            let here = spool_dir_with(Path::new("walk.csv"), PathBuf::from("/dev/shm"));
            assert_eq!(here, Path::new("."));
        }
        // A directory on a disk (the crate's own) is taken as it is.
        let disk = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
        assert!(!held_in_memory(&disk));
        assert_eq!(spool_dir_with(recording, disk.clone()), disk);
        assert!(!held_in_memory(Path::new("/no/such/dir")));
    }

    #[test]
    fn a_spool_is_made_even_where_the_recording_s_directory_cannot_hold_it() {
        // Whatever the temporary directory is, a recording in a directory that does not exist
        // still gets its spool (in the temporary directory).
        let f = spool_file(Path::new("/no/such/dir/walk.csv"));
        assert!(f.is_ok(), "{f:?}");
    }
}
