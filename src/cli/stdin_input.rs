//! `-` as an input file: standard input, as is the custom, decided here once for every command
//! before it runs (a command opens its inputs by path, in `io::readers` and the profile
//! readers; this is the one place that turns `-` into a path they can open, or refuses it).
//!
//! - Standard input redirected from a regular file (`fluxmap map - < survey.csv`) is that file:
//!   `-` becomes its path, which every command reads as often as it needs.
//! - A pipe can be read once, start to end: an input a command reads once (a recording to
//!   calibrate, evaluate or apply: read whole when it is no regular file) becomes `/dev/stdin`;
//!   one that is read more than once (a survey, whose layout is looked at before its rows are
//!   read; a calibration, whose units are read before its fit) is refused, saying so, as is `-`
//!   given twice. Where `-` names no file (a session directory), it is refused too.

use super::Command;
use std::path::{Path, PathBuf};

/// How a command reads one of its inputs.
#[derive(Clone, Copy)]
enum Reads {
    /// Once, start to end.
    Once,
    /// More than once: what is read and why, for the refusal.
    MoreThanOnce(&'static str),
    /// Not a file at all (a directory): what it is.
    NotAFile(&'static str),
}

/// What standard input is.
#[derive(Clone, Debug, PartialEq)]
enum Stdin {
    /// Redirected from this regular file.
    File(PathBuf),
    /// A pipe, a terminal, a device: readable once.
    Stream,
}

/// The file standard input was redirected from, when it is a regular file that can be opened
/// again by its name (the same file: a name since moved or removed is not trusted).
fn stdin_now() -> Stdin {
    use std::os::unix::fs::MetadataExt;
    let fd = Path::new("/proc/self/fd/0");
    let (Ok(meta), Ok(target)) = (std::fs::metadata(fd), std::fs::read_link(fd)) else {
        return Stdin::Stream;
    };
    let same = std::fs::metadata(&target)
        .is_ok_and(|m| m.is_file() && m.dev() == meta.dev() && m.ino() == meta.ino());
    if meta.is_file() && target.is_absolute() && same {
        Stdin::File(target)
    } else {
        Stdin::Stream
    }
}

/// Standard input as a path the readers open: read once, as a pipe is.
const STDIN_PATH: &str = "/dev/stdin";

/// Resolves the `-` inputs of a command, one at a time, knowing what stdin is.
struct Resolver {
    command: &'static str,
    stdin: Option<Stdin>,
    taken: bool,
}

impl Resolver {
    fn new(command: &'static str) -> Resolver {
        Resolver {
            command,
            stdin: None,
            taken: false,
        }
    }

    fn path(&mut self, path: &mut PathBuf, reads: Reads) -> anyhow::Result<()> {
        if path.as_os_str() != "-" {
            return Ok(());
        }
        let command = self.command;
        let read_twice = match reads {
            Reads::NotAFile(what) => {
                anyhow::bail!("`-` (standard input) cannot be {what}: give its path")
            }
            Reads::Once => None,
            Reads::MoreThanOnce(what) => Some(what),
        };
        if self.taken {
            anyhow::bail!(
                "`-` (standard input) given twice to {command}: it can be read only once; give the files' paths"
            );
        }
        self.taken = true;
        let stdin = self.stdin.get_or_insert_with(stdin_now);
        *path = match (stdin, read_twice) {
            (Stdin::File(file), _) => file.clone(),
            (Stdin::Stream, None) => PathBuf::from(STDIN_PATH),
            (Stdin::Stream, Some(what)) => anyhow::bail!(
                "`-` (standard input) cannot be read twice: {command} reads {what} more than once; give the file's path (or redirect it: `< FILE`)"
            ),
        };
        Ok(())
    }

    fn option(&mut self, path: &mut Option<PathBuf>, reads: Reads) -> anyhow::Result<()> {
        match path {
            Some(p) => self.path(p, reads),
            None => Ok(()),
        }
    }
}

const CALIBRATION: Reads = Reads::MoreThanOnce("a calibration (its units, then its fit)");

/// Turns every `-` among the command's input files into a path it can open, or refuses it in
/// words that name `-` (instead of "-: No such file or directory").
pub(super) fn resolve_stdin_inputs(command: &mut Command) -> anyhow::Result<()> {
    match command {
        Command::Calibrate(a) => {
            let mut r = Resolver::new("calibrate");
            a.files.iter_mut().try_for_each(|f| r.path(f, Reads::Once))
        }
        Command::Apply(a) => {
            let mut r = Resolver::new("apply");
            r.path(&mut a.calibration, CALIBRATION)?;
            r.path(&mut a.file, Reads::Once)
        }
        Command::Evaluate(a) => {
            let mut r = Resolver::new("evaluate");
            r.option(&mut a.calibration, CALIBRATION)?;
            a.files.iter_mut().try_for_each(|f| r.path(f, Reads::Once))
        }
        Command::Map(a) => {
            let mut r = Resolver::new("map");
            r.path(
                &mut a.file,
                Reads::MoreThanOnce("a survey (its layout, then its rows)"),
            )?;
            r.option(&mut a.calibration, CALIBRATION)?;
            r.option(&mut a.base, Reads::MoreThanOnce("a base station's file"))?;
            r.option(&mut a.gnss.gnss, Reads::MoreThanOnce("a GNSS log"))
        }
        Command::Grid(a) => {
            let mut r = Resolver::new("grid");
            r.path(
                &mut a.file,
                Reads::MoreThanOnce("its points (their columns, then their rows)"),
            )
        }
        Command::Record(a) => Resolver::new("record").option(
            &mut a.resume,
            Reads::NotAFile("a session directory to resume (`--source -` reads samples from it)"),
        ),
        Command::Tui(a) => tui_inputs(a),
        Command::Simulate(_) | Command::Study(_) | Command::Profiles(_) => Ok(()),
    }
}

fn tui_inputs(a: &mut super::tui::Args) -> anyhow::Result<()> {
    let mut r = Resolver::new("tui");
    // The terminal program's keys come from the terminal: nothing of it reads stdin as a file.
    r.option(
        &mut a.calibration,
        Reads::NotAFile("the TUI's calibration (it reads its keys from the terminal)"),
    )?;
    if let Some(resume) = a.resume.as_mut() {
        r.option(
            resume,
            Reads::NotAFile("a session directory to resume (`--source -` reads samples from it)"),
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pipe_is_read_once_and_refused_where_read_twice() {
        let mut r = Resolver {
            command: "map",
            stdin: Some(Stdin::Stream),
            taken: false,
        };
        let mut p = PathBuf::from("-");
        let e = r
            .path(
                &mut p,
                Reads::MoreThanOnce("a survey (its layout, then its rows)"),
            )
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("`-` (standard input) cannot be read twice: map reads a survey"),
            "{e}"
        );
        let mut r = Resolver {
            command: "calibrate",
            stdin: Some(Stdin::Stream),
            taken: false,
        };
        let mut p = PathBuf::from("-");
        r.path(&mut p, Reads::Once).unwrap();
        assert_eq!(p, Path::new(STDIN_PATH));
        let mut again = PathBuf::from("-");
        let e = r.path(&mut again, Reads::Once).unwrap_err().to_string();
        assert!(e.contains("given twice to calibrate"), "{e}");
        let mut named = PathBuf::from("spin.csv");
        r.path(&mut named, Reads::Once).unwrap();
        assert_eq!(named, Path::new("spin.csv"));
    }

    #[test]
    fn a_redirected_file_is_read_by_its_name() {
        let mut r = Resolver {
            command: "map",
            stdin: Some(Stdin::File("/data/survey.csv".into())),
            taken: false,
        };
        let mut p = PathBuf::from("-");
        r.path(&mut p, Reads::MoreThanOnce("a survey")).unwrap();
        assert_eq!(p, Path::new("/data/survey.csv"));
    }
}
