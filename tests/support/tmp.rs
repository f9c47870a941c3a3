//! Temporary directories for what a test writes (never a real device or the user's files).

use std::path::PathBuf;
use tempfile::TempDir;

/// A fresh temporary directory, removed when dropped.
pub fn tmp() -> TempDir {
    tempfile::tempdir().expect("a temporary directory")
}

/// `name` inside `dir`.
pub fn p(dir: &TempDir, name: &str) -> PathBuf {
    dir.path().join(name)
}

/// `name` inside `dir`, as a command-line argument.
pub fn arg(dir: &TempDir, name: &str) -> String {
    p(dir, name).display().to_string()
}

/// A full disk to write to: a character device like `/dev/full` (every write fails "no space
/// left on device"), made inside `dir` so no real device file is touched. None where this
/// process may not make device nodes (not root, or a container without the capability).
pub fn full_disk_device(dir: &TempDir, name: &str) -> Option<PathBuf> {
    let path = p(dir, name);
    let made = std::process::Command::new("mknod")
        .arg(&path)
        .args(["c", "1", "7"])
        .status()
        .is_ok_and(|s| s.success());
    made.then_some(path)
}
