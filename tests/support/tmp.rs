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
