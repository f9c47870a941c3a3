//! One recording given twice (`calibrate s.csv s.csv`, or through a hard link or a symlink):
//! its samples would count twice, as two spins that agree perfectly, and every figure of the
//! union or the comparison would be of data that is not there. Refused, naming the file.

use anyhow::bail;
use std::os::unix::fs::MetadataExt;
use std::path::PathBuf;

/// Refuses `files` of which two are one file (the same device and inode). Files that cannot
/// be opened are left to their reader's error; `-` (standard input) is no file here.
pub(super) fn refuse_repeated_inputs(files: &[PathBuf]) -> anyhow::Result<()> {
    let mut seen: Vec<((u64, u64), &PathBuf)> = Vec::new();
    for f in files {
        if f.as_os_str() == "-" {
            continue;
        }
        let Ok(m) = std::fs::metadata(f) else {
            continue;
        };
        let id = (m.dev(), m.ino());
        if let Some((_, first)) = seen.iter().find(|(s, _)| *s == id) {
            let also = if first == &f {
                String::new()
            } else {
                format!(" (as {})", first.display())
            };
            bail!(
                "{} is given twice{also}: its samples would count twice; give each recording once",
                f.display()
            );
        }
        seen.push((id, f));
    }
    Ok(())
}
