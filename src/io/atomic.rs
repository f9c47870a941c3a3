//! Atomic file writes, kept as the name the io layer has always called: every write goes
//! through [`crate::io::output`], which replaces a regular file atomically, writes through a
//! symlink and streams to a device or FIFO instead of renaming over it.

use std::path::Path;

/// Writes `bytes` to `path` by the output rules of [`crate::io::output`].
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    crate::io::output::write_bytes(path, bytes).map_err(std::io::Error::from)
}
