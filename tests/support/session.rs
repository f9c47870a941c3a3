//! A session directory's files read as the tests need them while the program is still writing.

use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// The only session under `data_dir/sessions`, once there is one.
pub fn only_session(data_dir: &Path) -> Option<PathBuf> {
    let dirs: Vec<PathBuf> = std::fs::read_dir(data_dir.join("sessions"))
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    match dirs.as_slice() {
        [one] => Some(one.clone()),
        _ => None,
    }
}

/// The time of the last complete line of `samples.csv` (a torn last line is skipped), s.
pub fn last_sample_t(session: &Path) -> Option<f64> {
    let mut f = std::fs::File::open(session.join("samples.csv")).ok()?;
    let len = f.metadata().ok()?.len();
    f.seek(SeekFrom::Start(len.saturating_sub(4096))).ok()?;
    let mut tail = String::new();
    f.read_to_string(&mut tail).ok()?;
    let complete = &tail[..tail.rfind('\n')?];
    complete
        .lines()
        .rev()
        .find_map(|l| l.split(',').next()?.parse::<f64>().ok())
}

/// The rows of `events.csv` as (t, kind, detail), complete lines only.
pub fn events(session: &Path) -> Vec<(f64, String, String)> {
    let text = std::fs::read_to_string(session.join("events.csv")).unwrap_or_default();
    let complete = match text.rfind('\n') {
        Some(i) => &text[..i],
        None => "",
    };
    complete
        .lines()
        .skip(1)
        .filter_map(|l| {
            let mut parts = l.splitn(3, ',');
            let t = parts.next()?.parse().ok()?;
            let kind = parts.next()?.to_string();
            Some((t, kind, parts.next().unwrap_or("").to_string()))
        })
        .collect()
}

/// A copy of the session `dir` in `to` as Windows leaves it once its CSV files were opened and
/// saved there: every line of `samples.csv`, `events.csv` and `positions.csv` ending in
/// "\r\n" (the other files copied as they are).
pub fn copy_session_with_crlf(dir: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("the copy's directory");
    for entry in std::fs::read_dir(dir).expect("the session") {
        let path = entry.expect("an entry").path();
        let name = path.file_name().expect("a name").to_owned();
        let bytes = std::fs::read(&path).expect("a session file");
        let csv = ["samples.csv", "events.csv", "positions.csv"]
            .iter()
            .any(|n| name == *n);
        let out = if csv {
            let mut crlf = Vec::with_capacity(bytes.len() + bytes.len() / 16);
            for &b in &bytes {
                if b == b'\n' {
                    crlf.push(b'\r');
                }
                crlf.push(b);
            }
            crlf
        } else {
            bytes
        };
        std::fs::write(to.join(&name), out).expect("the copy");
    }
}
