//! What is checked before a command reads anything: no output is one of its inputs (standard
//! output included), no two outputs are the same file, and every output can be made (its
//! directory exists, no other user's link in a shared directory is followed).

use super::{OutputError, shown};
use std::fs::Metadata;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

/// Whether two metadata describe the same file (device and inode).
fn same_file(a: &Metadata, b: &Metadata) -> bool {
    a.dev() == b.dev() && a.ino() == b.ino()
}

/// What standard output is, when it is a file of the file system (`-o - >> input`).
fn stdout_metadata() -> Option<Metadata> {
    std::fs::metadata("/proc/self/fd/1").ok()
}

/// The file an output names, followed through links, when it exists.
fn existing(output: &Path) -> Option<Metadata> {
    if output.as_os_str() == "-" {
        return stdout_metadata();
    }
    std::fs::metadata(output).ok()
}

/// Refuses an output that is one of the inputs (the same file by device and inode, whatever
/// the spelling, link or bind mount that reaches it; `-` when standard output is redirected
/// into an input). A device or FIFO is never refused: writing one does not replace it.
pub fn refuse_input_as_output(output: &Path, inputs: &[&Path]) -> Result<(), OutputError> {
    let Some(out) = existing(output) else {
        return Ok(()); // a new file cannot be an input
    };
    if !out.is_file() {
        return Ok(());
    }
    for input in inputs {
        let Ok(m) = std::fs::metadata(input) else {
            continue;
        };
        if same_file(&out, &m) {
            return Err(OutputError::SameAsInput {
                output: shown(output),
                input: shown(input),
            });
        }
        if m.is_dir() && holds_file(input, &out, INPUT_DIR_DEPTH) {
            return Err(OutputError::InInputDirectory {
                output: shown(output),
                dir: shown(input),
            });
        }
    }
    Ok(())
}

/// How deep below an input directory (a session) its files are protected: the session's own
/// files and one level of folders under it.
const INPUT_DIR_DEPTH: usize = 2;

/// Whether the file `file` (its metadata, links followed) is one of the files below `dir`, to
/// `depth` levels, by device and inode: the session's `samples.csv` is found whether the output
/// names it, a symlink to it or a hard link elsewhere. A directory's files are all the run's
/// inputs when a directory is (a session is read whole: its samples, events, plan, log).
pub fn holds_file(dir: &Path, file: &Metadata, depth: usize) -> bool {
    if depth == 0 {
        return false;
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return false;
    };
    entries.flatten().any(|e| {
        let path = e.path();
        match std::fs::metadata(&path) {
            Ok(m) if m.is_file() => same_file(&m, file),
            Ok(m) if m.is_dir() => holds_file(&path, file, depth - 1),
            _ => false,
        }
    })
}

/// Refuses a file to be read into the directory `dir` it lies in (a recording replayed into
/// the session that holds it would read its own rows back as they are written).
pub fn refuse_input_inside_output_dir(input: &Path, dir: &Path) -> Result<(), OutputError> {
    match std::fs::metadata(input) {
        Ok(m) if m.is_file() && holds_file(dir, &m, INPUT_DIR_DEPTH) => {
            Err(OutputError::InputInsideOutputDirectory {
                input: shown(input),
                dir: shown(dir),
            })
        }
        _ => Ok(()),
    }
}

/// The files a session records into: its samples, events, rejects, plan and lock, and the
/// receiver's positions and raw log. Another command writing one (`apply -o SESSION/samples.csv`)
/// would replace a recording, while `record` or the TUI may still be appending to the file it
/// has open; a name not yet made is reserved too, as the session makes it when it needs it.
const SESSION_RECORDING_FILES: [&str; 7] = [
    crate::io::session::SAMPLES_FILE,
    crate::io::session::EVENTS_FILE,
    crate::io::session::REJECTS_FILE,
    crate::io::session::META_FILE,
    crate::io::session::LOCK_FILE,
    crate::io::gnss::positions::POSITIONS_FILE,
    crate::io::gnss::raw::RAW_NMEA_FILE,
];

/// Refuses an output that is (or would be) one of a session's recording files: named so in a
/// directory that holds a `session.toml`, the name looked at after links are followed. Other
/// names in a session's directory (an office map, `corrected.csv`) are the user's to write.
/// The session's own writer does not come through here: this is the check of a command's
/// outputs ([`crate::cli`]'s `check_outputs`).
pub fn refuse_session_recording(output: &Path) -> Result<(), OutputError> {
    if output.as_os_str() == "-" {
        return Ok(());
    }
    let Some(real) = landing_through_links(output) else {
        return Ok(());
    };
    let (Some(dir), Some(name)) = (real.parent(), real.file_name()) else {
        return Ok(());
    };
    let recorded = SESSION_RECORDING_FILES.iter().any(|f| name == *f);
    if recorded && dir.join(crate::io::session::META_FILE).is_file() {
        return Err(OutputError::SessionRecording {
            output: shown(output),
            dir: shown(dir),
        });
    }
    Ok(())
}

/// Where an output lands: the file it names with every link followed when it exists, else its
/// directory's real path and its name.
fn landing_through_links(output: &Path) -> Option<PathBuf> {
    std::fs::canonicalize(output)
        .ok()
        .or_else(|| landing(output))
}

/// Where an output will land, to compare two outputs that do not exist yet: its directory's
/// real path and its name.
fn landing(output: &Path) -> Option<PathBuf> {
    let name = output.file_name()?;
    let dir = match output.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    Some(std::fs::canonicalize(dir).ok()?.join(name))
}

/// Refuses two outputs of one run that are the same file: the second would silently replace
/// the first. Standard output may be named once.
pub fn refuse_repeated_outputs(outputs: &[&Path]) -> Result<(), OutputError> {
    for (i, a) in outputs.iter().enumerate() {
        for b in &outputs[i + 1..] {
            let same = match (a.as_os_str() == "-", b.as_os_str() == "-") {
                (true, true) => true,
                (true, false) | (false, true) => false,
                (false, false) => match (existing(a), existing(b)) {
                    (Some(x), Some(y)) => same_file(&x, &y) && x.is_file(),
                    _ => landing(a).is_some() && landing(a) == landing(b),
                },
            };
            if same {
                return Err(OutputError::Repeated {
                    first: shown(a),
                    second: shown(b),
                });
            }
        }
    }
    Ok(())
}

/// Refuses, before any work, an output that cannot be made: its directory is missing or not a
/// directory, it is a directory itself, or it is another user's symlink in a shared (sticky, world-writable) directory —
/// the link a planted-symlink attack leaves, which fluxmap does not follow (like the kernel's
/// `fs.protected_symlinks`, whatever this machine's setting).
pub fn refuse_unmakeable(output: &Path) -> Result<(), OutputError> {
    if output.as_os_str() == "-" {
        return Ok(());
    }
    let dir = match output.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let dir_meta = match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => m,
        Ok(_) => {
            return Err(OutputError::NoDirectory {
                path: shown(output),
            });
        }
        Err(_) => {
            return Err(OutputError::NoDirectory {
                path: shown(output),
            });
        }
    };
    // A directory (or a link to one) cannot be written: said now, before any other output
    // of the run is made, not when its turn comes.
    if std::fs::metadata(output).is_ok_and(|m| m.is_dir()) {
        return Err(OutputError::IsDirectory {
            path: shown(output),
        });
    }
    if let Ok(link) = std::fs::symlink_metadata(output)
        && link.file_type().is_symlink()
    {
        let shared = dir_meta.mode() & 0o1002 == 0o1002;
        let foreign = link.uid() != dir_meta.uid() && Some(link.uid()) != effective_uid();
        if shared && foreign {
            return Err(OutputError::ForeignLink {
                path: shown(output),
            });
        }
    }
    Ok(())
}

/// This process's effective user id, from /proc (no libc needed for one number).
fn effective_uid() -> Option<u32> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("Uid:"))?;
    line.split_whitespace().nth(2)?.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::symlink;

    #[test]
    fn an_input_as_output_is_refused_through_any_spelling() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("spin.csv");
        std::fs::write(&input, b"t,x,y,z\n").unwrap();
        let link = dir.path().join("alias.csv");
        symlink(&input, &link).unwrap();
        let hard = dir.path().join("hard.csv");
        std::fs::hard_link(&input, &hard).unwrap();
        let other = dir.path().join("cal.toml");
        assert!(refuse_input_as_output(&link, &[&input]).is_err());
        assert!(refuse_input_as_output(&hard, &[&input]).is_err());
        assert!(refuse_input_as_output(&input, &[&other, &input]).is_err());
        assert!(refuse_input_as_output(&other, &[&input]).is_ok());
        let e = refuse_input_as_output(&input, &[&input]).unwrap_err();
        assert!(e.to_string().contains("same file as the input"), "{e}");
    }

    #[test]
    fn two_outputs_of_one_run_may_not_be_one_file() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("m.out");
        let dotted = dir.path().join(".").join("m.out");
        let b = dir.path().join("g.asc");
        assert!(
            refuse_repeated_outputs(&[&a, &dotted]).is_err(),
            "new files"
        );
        std::fs::write(&a, b"x").unwrap();
        let link = dir.path().join("l.out");
        symlink(&a, &link).unwrap();
        assert!(
            refuse_repeated_outputs(&[&b, &a, &link]).is_err(),
            "through a link"
        );
        assert!(refuse_repeated_outputs(&[&a, &b]).is_ok());
        let dash = Path::new("-");
        assert!(refuse_repeated_outputs(&[dash, dash]).is_err());
        assert!(refuse_repeated_outputs(&[dash, &a]).is_ok());
    }

    #[test]
    fn a_missing_directory_is_refused_before_any_work() {
        let dir = tempfile::tempdir().unwrap();
        let e = refuse_unmakeable(&dir.path().join("nowhere/out.csv")).unwrap_err();
        assert!(e.to_string().contains("no such directory"), "{e}");
        assert!(refuse_unmakeable(&dir.path().join("out.csv")).is_ok());
        assert!(refuse_unmakeable(Path::new("-")).is_ok());
    }
}
