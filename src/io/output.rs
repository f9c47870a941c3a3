//! Every file fluxmap writes goes through here, so no command can destroy what the user has.
//!
//! - a regular file (or a new path) is replaced atomically: a temporary created securely in the
//!   same directory (`tempfile`: `O_EXCL`, a random name, never following a planted link), written,
//!   fsynced, given the old file's mode, then renamed over the path, and the directory fsynced;
//! - a symlink is written through: its target is replaced the same way, the link stays a link;
//! - a character or block device, a FIFO or a socket is written directly (streamed), never renamed
//!   over, and `-` is standard output;
//! - an output that is the same file as one of the command's inputs is refused before anything is
//!   read ([`refuse_input_as_output`]).
//!
//! A temporary is removed on every error path (it is dropped); one left by a kill is named with
//! its writer's PID and swept by the next write into the same directory once that PID is gone.

use std::fs::{File, Metadata, OpenOptions};
use std::io::{self, Write};
use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};

/// Why an output was not written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("{output}: is the same file as the input {input}; refusing to overwrite it")]
    SameAsInput { output: PathBuf, input: PathBuf },
    #[error("{path}: is a directory, not a file")]
    IsDirectory { path: PathBuf },
    #[error("{path}: {action}: {source}")]
    Io {
        path: PathBuf,
        action: &'static str,
        #[source]
        source: io::Error,
    },
}

impl OutputError {
    fn io(path: &Path, action: &'static str, source: io::Error) -> Self {
        OutputError::Io {
            path: path.to_path_buf(),
            action,
            source,
        }
    }
}

impl From<OutputError> for io::Error {
    fn from(e: OutputError) -> Self {
        match e {
            // Keep the OS error's kind (disk full, permission) for callers that look at it.
            OutputError::Io { source, .. } => source,
            other => io::Error::other(other.to_string()),
        }
    }
}

/// How a path is written.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Target {
    /// `-`: standard output.
    Stdout,
    /// A device, FIFO or socket: opened and written in place.
    Stream(PathBuf),
    /// A regular file or a new path (a symlink resolved to its target): replaced atomically,
    /// with the old file's permission bits when there was one.
    Replace { path: PathBuf, mode: Option<u32> },
}

/// Links followed at most when resolving a dangling symlink's target.
const MAX_LINKS: usize = 40;

fn classify(path: &Path) -> Result<Target, OutputError> {
    if path.as_os_str() == "-" {
        return Ok(Target::Stdout);
    }
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => Err(OutputError::IsDirectory {
            path: path.to_path_buf(),
        }),
        Ok(m) if m.is_file() => {
            let real = std::fs::canonicalize(path)
                .map_err(|e| OutputError::io(path, "resolving the path", e))?;
            Ok(Target::Replace {
                path: real,
                mode: Some(m.permissions().mode()),
            })
        }
        Ok(_) => Ok(Target::Stream(path.to_path_buf())),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(Target::Replace {
            path: dangling_target(path)?,
            mode: None,
        }),
        Err(e) => Err(OutputError::io(path, "reading what the path is", e)),
    }
}

/// Where a path that does not exist yet should be created: itself, or, when it is a dangling
/// symlink (a link to a file not yet written), the file the link names.
fn dangling_target(path: &Path) -> Result<PathBuf, OutputError> {
    let mut at = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        match std::fs::symlink_metadata(&at) {
            Ok(m) if m.file_type().is_symlink() => {
                let to = std::fs::read_link(&at)
                    .map_err(|e| OutputError::io(&at, "reading the link", e))?;
                at = match at.parent() {
                    Some(dir) if to.is_relative() => dir.join(to),
                    _ => to,
                };
            }
            _ => return Ok(at),
        }
    }
    Err(OutputError::io(
        path,
        "resolving the link",
        io::Error::other("too many levels of symbolic links"),
    ))
}

/// Writes what `body` produces to `path` by the rules above.
pub fn write_output(
    path: &Path,
    body: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> Result<(), OutputError> {
    match classify(path)? {
        Target::Stdout => {
            let mut out = io::stdout().lock();
            body(&mut out)
                .and_then(|_| out.flush())
                .map_err(|e| OutputError::io(path, "writing", e))
        }
        Target::Stream(p) => write_stream(&p, body),
        Target::Replace { path: p, mode } => replace_atomically(&p, mode, body),
    }
}

/// Writes `bytes` to `path` by the rules above.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    write_output(path, |w| w.write_all(bytes))
}

fn write_stream(
    path: &Path,
    body: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> Result<(), OutputError> {
    // No truncate and no create: a device or FIFO is written as it is.
    let file = OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(|e| OutputError::io(path, "opening", e))?;
    let mut w = io::BufWriter::with_capacity(1 << 16, file);
    body(&mut w)
        .and_then(|_| w.flush())
        .map_err(|e| OutputError::io(path, "writing", e))
}

/// The prefix of this process's temporaries for `name`: the PID lets a later run tell a
/// temporary whose writer was killed from one still being written.
fn temp_prefix(name: &str, pid: u32) -> String {
    format!(".{name}.fluxmap-{pid}-")
}

fn replace_atomically(
    path: &Path,
    mode: Option<u32>,
    body: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> Result<(), OutputError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| {
            OutputError::io(
                path,
                "naming the file",
                io::Error::new(io::ErrorKind::InvalidInput, "no file name"),
            )
        })?
        .to_string_lossy()
        .into_owned();
    sweep_stale_temporaries(dir, &name);
    // 0o666 less the umask for a new file, like any other program's output.
    let mut tmp = tempfile::Builder::new()
        .prefix(&temp_prefix(&name, std::process::id()))
        .suffix(".tmp")
        .permissions(std::fs::Permissions::from_mode(0o666))
        .tempfile_in(dir)
        .map_err(|e| OutputError::io(path, "creating a temporary file beside it", e))?;
    {
        let mut w = io::BufWriter::with_capacity(1 << 20, tmp.as_file_mut());
        body(&mut w)
            .and_then(|_| w.flush())
            .map_err(|e| OutputError::io(path, "writing", e))?;
    }
    if let Some(mode) = mode {
        tmp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(mode & 0o7777))
            .map_err(|e| OutputError::io(path, "keeping the old file's mode", e))?;
    }
    tmp.as_file()
        .sync_all()
        .map_err(|e| OutputError::io(path, "syncing", e))?;
    tmp.persist(path)
        .map_err(|e| OutputError::io(path, "renaming into place", e.error))?;
    // Make the rename itself durable.
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Removes temporaries for `name` in `dir` whose writer is no longer running (left by a kill).
/// Best effort: a temporary that cannot be removed is left as it is.
fn sweep_stale_temporaries(dir: &Path, name: &str) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let stem = format!(".{name}.fluxmap-");
    for entry in entries.flatten() {
        let file_name = entry.file_name();
        let Some(rest) = file_name.to_str().and_then(|s| s.strip_prefix(&stem)) else {
            continue;
        };
        let Some(pid) = rest.split('-').next().and_then(|p| p.parse::<u32>().ok()) else {
            continue;
        };
        let is_plain_file = entry.file_type().is_ok_and(|t| t.is_file());
        if is_plain_file && !process_is_running(pid) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

fn process_is_running(pid: u32) -> bool {
    Path::new("/proc").join(pid.to_string()).exists()
}

/// Whether two metadata describe the same file (device and inode).
fn same_file(a: &Metadata, b: &Metadata) -> bool {
    a.dev() == b.dev() && a.ino() == b.ino()
}

/// Refuses an output that is one of the inputs (the same file by device and inode, whatever
/// the spelling or link that reaches it), before anything is read or written. A device or FIFO
/// is never refused: writing one does not replace it.
pub fn refuse_input_as_output(output: &Path, inputs: &[&Path]) -> Result<(), OutputError> {
    let Ok(out) = std::fs::metadata(output) else {
        return Ok(()); // a new file cannot be an input
    };
    if !out.is_file() {
        return Ok(());
    }
    for input in inputs {
        if let Ok(m) = std::fs::metadata(input)
            && same_file(&out, &m)
        {
            return Err(OutputError::SameAsInput {
                output: output.to_path_buf(),
                input: input.to_path_buf(),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::{FileTypeExt, symlink};

    fn mode_of(p: &Path) -> u32 {
        std::fs::metadata(p).unwrap().permissions().mode() & 0o7777
    }

    #[test]
    fn replaces_a_regular_file_whole_and_keeps_its_mode() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("cal.toml");
        write_bytes(&p, b"old").unwrap();
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600)).unwrap();
        write_bytes(&p, b"new").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new");
        assert_eq!(mode_of(&p), 0o600);
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(left.len(), 1, "no temporary left beside it");
    }

    #[test]
    fn writes_through_a_symlink_and_the_link_stays() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("real.csv");
        let link = dir.path().join("link.csv");
        std::fs::write(&target, b"old").unwrap();
        symlink(&target, &link).unwrap();
        write_bytes(&link, b"new").unwrap();
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
    }

    #[test]
    fn a_dangling_symlink_creates_its_target() {
        let dir = tempfile::tempdir().unwrap();
        let link = dir.path().join("link.csv");
        symlink("made.csv", &link).unwrap();
        write_bytes(&link, b"x").unwrap();
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read(dir.path().join("made.csv")).unwrap(), b"x");
    }

    #[test]
    fn a_fifo_is_written_not_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe");
        let made = std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap();
        assert!(made.success());
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || std::fs::read(&fifo).unwrap())
        };
        write_bytes(&fifo, b"through the pipe").unwrap();
        assert_eq!(reader.join().unwrap(), b"through the pipe");
        let t = std::fs::symlink_metadata(&fifo).unwrap().file_type();
        assert!(t.is_fifo(), "the FIFO is still a FIFO");
    }

    #[test]
    fn a_directory_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let e = write_bytes(dir.path(), b"x").unwrap_err();
        assert!(matches!(e, OutputError::IsDirectory { .. }), "{e}");
    }

    #[test]
    fn an_input_as_output_is_refused_through_any_spelling() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("spin.csv");
        std::fs::write(&input, b"t,x,y,z\n").unwrap();
        let link = dir.path().join("alias.csv");
        symlink(&input, &link).unwrap();
        let other = dir.path().join("cal.toml");
        assert!(refuse_input_as_output(&link, &[&input]).is_err());
        assert!(refuse_input_as_output(&input, &[&other, &input]).is_err());
        assert!(refuse_input_as_output(&other, &[&input]).is_ok());
        let e = refuse_input_as_output(&input, &[&input]).unwrap_err();
        assert!(e.to_string().contains("same file as the input"), "{e}");
    }

    #[test]
    fn a_killed_writers_temporary_is_swept() {
        let dir = tempfile::tempdir().unwrap();
        // PIDs above the kernel's pid_max (4,194,304) are never running.
        let stale = dir
            .path()
            .join(format!("{}abc.tmp", temp_prefix("out.csv", 4_999_999)));
        let live = dir.path().join(format!(
            "{}abc.tmp",
            temp_prefix("out.csv", std::process::id())
        ));
        std::fs::write(&stale, b"half").unwrap();
        std::fs::write(&live, b"being written").unwrap();
        write_bytes(&dir.path().join("out.csv"), b"whole").unwrap();
        assert!(!stale.exists(), "the dead writer's temporary is gone");
        assert!(live.exists(), "a running writer's temporary is left alone");
    }

    #[test]
    fn a_planted_link_at_a_predictable_name_is_not_followed() {
        // What a hand-made `.NAME.tmp-PID` allowed: a link planted where the temporary would go.
        let dir = tempfile::tempdir().unwrap();
        let victim = dir.path().join("victim");
        std::fs::write(&victim, b"precious").unwrap();
        let planted = dir
            .path()
            .join(format!(".out.csv.tmp-{}", std::process::id()));
        symlink(&victim, &planted).unwrap();
        write_bytes(&dir.path().join("out.csv"), b"new").unwrap();
        assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
    }
}
