//! Every file fluxmap writes goes through here, so no command can destroy what the user has.
//!
//! - a regular file (or a new path) is replaced atomically: a private temporary created securely
//!   in the same directory (`tempfile`: `O_EXCL`, a random name, never following a planted link),
//!   written, given the old file's mode and owner (or the umask's mode for a new file), fsynced,
//!   renamed over the path, and the directory fsynced;
//! - a symlink is written through: its target is replaced the same way, the link stays a link;
//! - a character or block device, a FIFO or a socket is written directly (streamed), never renamed
//!   over, and `-` is standard output;
//! - before anything is read, [`checks`] refuses an output that is one of the command's inputs,
//!   two outputs that are one file, and an output that cannot be made.
//!
//! A temporary is removed on every error path (it is dropped) and on SIGINT/SIGTERM (the
//! one-shot commands call [`remove_temporaries_on_signals`]); one left by a kill is swept by the
//! next write of the same name, once its lock shows its writer is gone.

pub mod checks;
mod direct;
pub(crate) use direct::{EINVAL, set_direct};
mod temp;

pub use checks::{
    refuse_input_as_output, refuse_input_inside_output_dir, refuse_repeated_outputs,
    refuse_session_recording, refuse_unmakeable,
};
pub use direct::ChunkWriter;
pub use temp::remove_temporaries_on_signals;

use std::fs::{File, OpenOptions};
use std::io::{self, Write};
use std::os::unix::fs::{MetadataExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};

/// Why an output was not written. Paths are as the user gave them, control characters escaped.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("{output}: is the same file as the input {input}; refusing to overwrite it")]
    SameAsInput { output: String, input: String },
    #[error(
        "{output}: is a file of {dir}, an input of this run; refusing to overwrite it (write it elsewhere, or under a new name)"
    )]
    InInputDirectory { output: String, dir: String },
    #[error(
        "{input}: is a file of {dir}, where this run records; it would read its own rows back (copy it elsewhere first)"
    )]
    InputInsideOutputDirectory { input: String, dir: String },
    #[error(
        "{output}: is the recording of the session {dir}; fluxmap never writes over a session's own files (write elsewhere, or under a new name)"
    )]
    SessionRecording { output: String, dir: String },
    #[error("{second}: is the same file as the output {first}; give each output its own name")]
    Repeated { first: String, second: String },
    #[error("{path}: no such directory to write into")]
    NoDirectory { path: String },
    #[error("{path}: another user's symlink in a shared directory; not followed")]
    ForeignLink { path: String },
    #[error("{path}: is a directory, not a file")]
    IsDirectory { path: String },
    #[error("{path}: is not writable by this user (read-only); not replaced")]
    NotWritable { path: String },
    #[error(
        "{path}: belongs to another user (uid {uid}); replacing it would make it this user's: not replaced (write elsewhere)"
    )]
    OthersFile { path: String, uid: u32 },
    #[error("standard output is closed: nothing could be written to -")]
    StdoutClosed,
    #[error("-: the reader closed the pipe before all was written: the output is cut short")]
    ReaderGone,
    /// The OS's reason is part of the message (not a separate cause), so it is said once.
    #[error("{path}: {action}: {cause}")]
    Io {
        path: String,
        action: &'static str,
        cause: io::Error,
    },
}

impl OutputError {
    fn io(path: &Path, action: &'static str, cause: io::Error) -> Self {
        OutputError::Io {
            path: shown(path),
            action,
            cause,
        }
    }
}

impl From<OutputError> for io::Error {
    fn from(e: OutputError) -> Self {
        let kind = match &e {
            OutputError::Io { cause, .. } => cause.kind(),
            _ => io::ErrorKind::Other,
        };
        io::Error::new(kind, e.to_string())
    }
}

/// A path as a message shows it: control characters (a newline, an escape sequence) escaped,
/// so a name cannot break the line or drive the terminal.
pub fn shown(p: &Path) -> String {
    p.display()
        .to_string()
        .chars()
        .flat_map(|c| {
            let escaped: Vec<char> = if c.is_control() {
                c.escape_default().collect()
            } else {
                vec![c]
            };
            escaped
        })
        .collect()
}

/// How a path is written.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Target {
    /// `-`: standard output.
    Stdout,
    /// A device, FIFO or socket: opened and written in place.
    Stream,
    /// A regular file or a new path (a symlink resolved to its target): replaced atomically.
    Replace { real: PathBuf, old: Option<Kept> },
}

/// What a replaced file keeps: its permission bits and its owner.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Kept {
    mode: u32,
    uid: u32,
    gid: u32,
}

/// Links followed at most when resolving a dangling symlink's target.
const MAX_LINKS: usize = 40;

fn classify(path: &Path) -> Result<Target, OutputError> {
    if path.as_os_str() == "-" {
        return Ok(Target::Stdout);
    }
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => Err(OutputError::IsDirectory { path: shown(path) }),
        Ok(m) if m.is_file() => {
            refuse_a_file_not_ours_to_replace(path, &m)?;
            let real = std::fs::canonicalize(path)
                .map_err(|e| OutputError::io(path, "resolving the path", e))?;
            let old = Kept {
                mode: m.permissions().mode(),
                uid: m.uid(),
                gid: m.gid(),
            };
            Ok(Target::Replace {
                real,
                old: Some(old),
            })
        }
        Ok(_) => Ok(Target::Stream),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(Target::Replace {
            real: dangling_target(path)?,
            old: None,
        }),
        Err(e) => Err(OutputError::io(path, "reading what the path is", e)),
    }
}

/// Refuses to replace a file this user may not write (a rename needs only the directory's
/// permission, so replacing a read-only file would get round the file's own, where the
/// shell's `>>` is refused), or one of another user's that it may write but could not keep the
/// owner of (the new file would be this user's). Root may write any file and keeps owners.
fn refuse_a_file_not_ours_to_replace(
    path: &Path,
    m: &std::fs::Metadata,
) -> Result<(), OutputError> {
    use rustix::fs::{Access, access};
    if access(path, Access::WRITE_OK).is_err() {
        return Err(OutputError::NotWritable { path: shown(path) });
    }
    let me = rustix::process::geteuid();
    if !me.is_root() && m.uid() != me.as_raw() {
        return Err(OutputError::OthersFile {
            path: shown(path),
            uid: m.uid(),
        });
    }
    Ok(())
}

/// Where a path that does not exist yet should be created: itself, or, when it is a dangling
/// symlink (a link to a file not yet written), the file the link names.
fn dangling_target(path: &Path) -> Result<PathBuf, OutputError> {
    let mut at = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        match std::fs::symlink_metadata(&at) {
            Ok(m) if m.file_type().is_symlink() => {
                let to = std::fs::read_link(&at)
                    .map_err(|e| OutputError::io(path, "reading the link", e))?;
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
    write_output_via(path, body, Via::Buffered)
}

/// [`write_output`] for an output of gigabytes: a regular file's temporary is written in large
/// chunks by a thread of its own, bypassing the page cache where the file system allows
/// ([`direct`]), so producing the bytes and writing them overlap. The same rules, the same bytes.
pub fn write_large_output(
    path: &Path,
    body: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> Result<(), OutputError> {
    write_output_via(path, body, Via::Chunks)
}

/// The rules above; `via` says only how a replaced file's temporary is written.
fn write_output_via(
    path: &Path,
    body: impl FnOnce(&mut dyn Write) -> io::Result<()>,
    via: Via,
) -> Result<(), OutputError> {
    refuse_unmakeable(path)?;
    match classify(path)? {
        Target::Stdout => write_stdout(body),
        Target::Stream => write_stream(path, body),
        Target::Replace { real, old } => replace_atomically_with(path, &real, old, body, via),
    }
}

/// How a replaced file's temporary is written.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Via {
    Buffered,
    Chunks,
}

/// True when `path` is written in place as it is produced (`-`, a device, a FIFO, a socket):
/// what reaches it cannot be taken back, so a command that may refuse part-way checks its
/// whole run before writing there. A regular file (or a new path) is replaced only at the end.
pub fn streams_in_place(path: &Path) -> Result<bool, OutputError> {
    Ok(matches!(classify(path)?, Target::Stdout | Target::Stream))
}

/// Writes `bytes` to `path` by the rules above.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    write_output(path, |w| w.write_all(bytes))
}

fn write_stdout(body: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> Result<(), OutputError> {
    // Rust's stdout takes writes to a closed descriptor as written: ask the kernel first.
    if !Path::new("/proc/self/fd/1").exists() {
        return Err(OutputError::StdoutClosed);
    }
    let mut out = io::stdout().lock();
    match body(&mut out).and_then(|_| out.flush()) {
        // The reader stopped (`| head`): the data did not all arrive, so the run did not finish
        // (a filter killed by SIGPIPE exits non-zero too); said, never a success.
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => Err(OutputError::ReaderGone),
        r => r.map_err(|e| OutputError::io(Path::new("-"), "writing", e)),
    }
}

/// Linux's O_NONBLOCK: opening a FIFO for writing fails at once (ENXIO) when nobody reads it.
const O_NONBLOCK: i32 = 0o4000;
const ENXIO: i32 = 6;

fn write_stream(
    path: &Path,
    body: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> Result<(), OutputError> {
    // No truncate and no create: a device or FIFO is written as it is. Opened without blocking
    // first, so a FIFO nobody reads yet is said, not waited on in silence.
    let file = match OpenOptions::new()
        .write(true)
        .custom_flags(O_NONBLOCK)
        .open(path)
    {
        Ok(f) => f,
        Err(e) if e.raw_os_error() == Some(ENXIO) => {
            eprintln!("{}: waiting for a reader of this FIFO", shown(path));
            OpenOptions::new()
                .write(true)
                .open(path)
                .map_err(|e| OutputError::io(path, "opening", e))?
        }
        Err(e) => return Err(OutputError::io(path, "opening", e)),
    };
    let mut w = io::BufWriter::with_capacity(1 << 16, Patient(file));
    body(&mut w)
        .and_then(|_| w.flush())
        .map_err(|e| OutputError::io(path, "writing", e))
}

/// A writer on a descriptor that may be non-blocking: a full pipe or terminal is waited on.
struct Patient(File);

impl Write for Patient {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        loop {
            match self.0.write(buf) {
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                    std::thread::sleep(std::time::Duration::from_millis(1));
                }
                r => return r,
            }
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        self.0.flush()
    }
}

fn replace_atomically_with(
    shown_as: &Path,
    real: &Path,
    old: Option<Kept>,
    body: impl FnOnce(&mut dyn Write) -> io::Result<()>,
    via: Via,
) -> Result<(), OutputError> {
    stage(shown_as, real, old, body, via)?.commit()
}

/// A file written whole to its temporary beside the place it goes, not yet in place.
struct Staged {
    tmp: temp::Temporary,
    shown_as: PathBuf,
    real: PathBuf,
}

impl Staged {
    /// Renames the temporary into place and makes the rename durable.
    fn commit(self) -> Result<(), OutputError> {
        let Staged {
            tmp,
            shown_as,
            real,
        } = self;
        tmp.persist(&real)
            .map_err(|e| OutputError::io(&shown_as, "renaming into place", e))?;
        if let Ok(d) = File::open(dir_of(&real)) {
            let _ = d.sync_all();
        }
        Ok(())
    }
}

/// The directory a path lies in (`.` for a bare name).
fn dir_of(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Writes several outputs of one run all or none: every regular file is written whole to its
/// temporary first, then what streams (a FIFO, a device, standard output: these cannot wait)
/// is written, and only then are the temporaries renamed into place. A failure on any of them
/// (a full disk on the last) leaves every file as it was: a refused run writes nothing. The
/// error comes with the index of the part it is of.
pub fn write_all_or_none(parts: &[(&Path, &[u8])]) -> Result<(), (usize, OutputError)> {
    let mut staged = Vec::with_capacity(parts.len());
    let mut streamed = Vec::new();
    for (i, (path, bytes)) in parts.iter().enumerate() {
        let at = |e| (i, e);
        refuse_unmakeable(path).map_err(at)?;
        match classify(path).map_err(at)? {
            Target::Replace { real, old } => staged.push((
                i,
                stage(path, &real, old, |w| w.write_all(bytes), Via::Buffered).map_err(at)?,
            )),
            Target::Stdout | Target::Stream => streamed.push((i, *path, *bytes)),
        }
    }
    for (i, path, bytes) in streamed {
        let written = if path.as_os_str() == "-" {
            write_stdout(|w| w.write_all(bytes))
        } else {
            write_stream(path, |w| w.write_all(bytes))
        };
        written.map_err(|e| (i, e))?;
    }
    staged
        .into_iter()
        .try_for_each(|(i, s)| s.commit().map_err(|e| (i, e)))
}

/// Writes `body` to a temporary beside `real` with the old file's mode, synced: ready to be
/// renamed into place.
fn stage(
    shown_as: &Path,
    real: &Path,
    old: Option<Kept>,
    body: impl FnOnce(&mut dyn Write) -> io::Result<()>,
    via: Via,
) -> Result<Staged, OutputError> {
    let dir = match real.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = real
        .file_name()
        .ok_or_else(|| {
            OutputError::io(
                shown_as,
                "naming the file",
                io::Error::new(io::ErrorKind::InvalidInput, "no file name"),
            )
        })?
        .to_string_lossy()
        .into_owned();
    temp::sweep_stale(dir, &name);
    let mut tmp = temp::Temporary::create(dir, &name)
        .map_err(|e| OutputError::io(shown_as, "creating a temporary file beside it", e))?;
    write_temporary(tmp.file.as_file_mut(), body, via)
        .map_err(|e| OutputError::io(shown_as, "writing", e))?;
    keep_mode_and_owner(tmp.file.as_file(), old)
        .map_err(|e| OutputError::io(shown_as, "keeping the old file's mode", e))?;
    tmp.file
        .as_file()
        .sync_all()
        .map_err(|e| OutputError::io(shown_as, "syncing", e))?;
    Ok(Staged {
        tmp,
        shown_as: shown_as.to_path_buf(),
        real: real.to_path_buf(),
    })
}

fn write_temporary(
    file: &mut File,
    body: impl FnOnce(&mut dyn Write) -> io::Result<()>,
    via: Via,
) -> io::Result<()> {
    match via {
        Via::Buffered => {
            let mut w = io::BufWriter::with_capacity(1 << 20, file);
            body(&mut w).and_then(|_| w.flush())
        }
        Via::Chunks => {
            let mut w = direct::ChunkWriter::start(file.try_clone()?, true)?;
            body(&mut w)?;
            w.finish()
        }
    }
}

/// Gives the (private) temporary the mode it will have as the file: the old file's mode and
/// owner, or 0666 less the umask for a new file. Where the owner cannot be kept, the setuid and
/// setgid bits are dropped: a file of one user's must not become another's setuid program.
fn keep_mode_and_owner(f: &File, old: Option<Kept>) -> io::Result<()> {
    let mode = match old {
        None => 0o666 & !umask(),
        Some(k) => {
            let mine = f.metadata()?;
            let same_owner = mine.uid() == k.uid && mine.gid() == k.gid;
            if same_owner || std::os::unix::fs::fchown(f, Some(k.uid), Some(k.gid)).is_ok() {
                k.mode & 0o7777
            } else {
                k.mode & 0o1777
            }
        }
    };
    f.set_permissions(std::fs::Permissions::from_mode(mode))
}

/// This process's umask, from /proc (reading it through umask(2) would change it); 022 if the
/// kernel does not say.
fn umask() -> u32 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            let line = s.lines().find(|l| l.starts_with("Umask:"))?.to_string();
            u32::from_str_radix(line.split_whitespace().nth(1)?, 8).ok()
        })
        .unwrap_or(0o022)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::{FileTypeExt, symlink};

    fn is_link(p: &Path) -> bool {
        std::fs::symlink_metadata(p)
            .unwrap()
            .file_type()
            .is_symlink()
    }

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
        assert!(is_link(&link));
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
    }

    #[test]
    fn a_dangling_symlink_creates_its_target() {
        let dir = tempfile::tempdir().unwrap();
        let link = dir.path().join("link.csv");
        symlink("made.csv", &link).unwrap();
        write_bytes(&link, b"x").unwrap();
        assert!(is_link(&link));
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
    fn a_killed_writers_temporary_is_swept_by_the_next_write() {
        let dir = tempfile::tempdir().unwrap();
        // An unlocked leftover: its writer is gone.
        let stale = dir
            .path()
            .join(format!("{}Xy12ab{}", temp::prefix("out.csv"), temp::SUFFIX));
        std::fs::write(&stale, b"half").unwrap();
        write_bytes(&dir.path().join("out.csv"), b"whole").unwrap();
        assert!(!stale.exists(), "the dead writer's temporary is gone");
    }

    #[test]
    fn a_new_file_takes_the_umask_and_a_replaced_one_its_owner() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("new.csv");
        write_bytes(&p, b"x").unwrap();
        assert_eq!(mode_of(&p), 0o666 & !umask());
        // Replacing another user's file keeps it theirs (the tests run as root here; as
        // another user the chown is refused and the old file's owner check is skipped).
        if std::os::unix::fs::chown(&p, Some(65534), Some(65534)).is_ok() {
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o4755)).unwrap();
            write_bytes(&p, b"y").unwrap();
            let m = std::fs::metadata(&p).unwrap();
            assert_eq!((m.uid(), m.gid()), (65534, 65534));
            assert_eq!(mode_of(&p), 0o4755);
        }
    }

    #[test]
    fn a_name_of_255_bytes_can_be_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a".repeat(255));
        write_bytes(&p, b"old").unwrap();
        write_bytes(&p, b"new").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new");
    }

    #[test]
    fn messages_escape_control_characters_and_say_the_os_error_once() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("no\nsuch/\u{1b}[31mred");
        let e = write_bytes(&p, b"x").unwrap_err().to_string();
        assert!(!e.contains('\n') && !e.contains('\u{1b}'), "{e}");
        assert!(e.contains("no such directory"), "{e}");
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
