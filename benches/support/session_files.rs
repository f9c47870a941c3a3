//! The TUI bench's look at a session on disk: its bytes, its files by size, its last rows.

/// Bytes of the files under `dir` (the session as written so far).
pub(crate) fn dir_bytes(dir: &std::path::Path) -> u64 {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return 0;
    };
    rd.flatten()
        .map(|e| match e.metadata() {
            Ok(m) if m.is_dir() => dir_bytes(&e.path()),
            Ok(m) => m.len(),
            Err(_) => 0,
        })
        .sum()
}

/// The session's files and their sizes, largest first: where its growth goes.
pub(crate) fn print_session_files(dir: &std::path::Path) {
    let mut files: Vec<(u64, String)> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.flatten()
                .map(|e| {
                    let name = e.file_name().to_string_lossy().into_owned();
                    (dir_bytes_of(&e.path()), name)
                })
                .collect()
        })
        .unwrap_or_default();
    files.sort_by(|a, b| b.cmp(a));
    let listed: Vec<String> = files
        .iter()
        .map(|(bytes, name)| format!("{name} {:.3} MB", *bytes as f64 / 1e6))
        .collect();
    println!("  session files: {}", listed.join(", "));
    if let Some(tail) = last_lines(&dir.join("samples.csv"), 3) {
        println!("  samples.csv ends: {}", tail.join(" | "));
    }
}

/// The last `n` whole lines of a file (read from its last 4 KiB).
pub(crate) fn last_lines(path: &std::path::Path, n: usize) -> Option<Vec<String>> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = std::fs::File::open(path).ok()?;
    let len = f.metadata().ok()?.len();
    f.seek(SeekFrom::Start(len.saturating_sub(4096))).ok()?;
    let mut text = String::new();
    f.read_to_string(&mut text).ok()?;
    let lines: Vec<String> = text.lines().skip(1).map(str::to_string).collect();
    Some(lines[lines.len().saturating_sub(n)..].to_vec())
}

/// Bytes of a file, or of the files under a directory.
pub(crate) fn dir_bytes_of(path: &std::path::Path) -> u64 {
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => dir_bytes(path),
        Ok(m) => m.len(),
        Err(_) => 0,
    }
}
