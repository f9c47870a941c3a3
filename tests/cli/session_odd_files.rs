//! A session's files that are there but cannot be read as they are (a pipe, a link that loops,
//! a line hiding a lone carriage return): found by the attack on main's session reading. Each
//! is refused in one line naming the file and why, never taken as missing (a map by pace that
//! says "there is no positions.csv" when there is one) nor said as another error ("Is a
//! directory"), and never echoing a control character that moves the terminal's cursor.

use crate::support::cmd::{run_within, text};
use crate::support::gnss_session::write_small_still_session;
use crate::support::site::make_fifo;
use fluxmap::io::session::GnssMeta;
use std::path::Path;
use std::time::Duration;

/// `map` held and bounded and `grid` of `dir`: each one's exit and what it said.
fn runs_of(dir: &Path) -> Vec<(String, bool, String)> {
    let d = dir.display().to_string();
    let runs: [Vec<&str>; 3] = [
        vec!["map", &d, "--uncalibrated", "--in-memory"],
        vec!["map", &d, "--uncalibrated", "--bounded"],
        vec!["grid", &d],
    ];
    runs.iter()
        .map(|argv| {
            let o = run_within(argv, Duration::from_secs(30))
                .unwrap_or_else(|| panic!("{argv:?} waited on a pipe"));
            (format!("{argv:?}"), o.status.success(), text(&o))
        })
        .collect()
}

/// Seen on main: a session's `positions.csv` that was a named pipe, or a link that loops,
/// mapped every strip by pace with "session.toml names a receiver ([gnss]) but there is no
/// positions.csv" and exit 0: the receiver's positions silently left out.
#[test]
fn a_sessions_positions_that_is_a_pipe_or_a_looping_link_is_refused_not_taken_as_missing() {
    let root = tempfile::tempdir().unwrap();
    let pipe = root.path().join("pipe");
    write_small_still_session(&pipe, Some(GnssMeta::default()));
    make_fifo(&pipe.join("positions.csv"));
    for (argv, ok, said) in runs_of(&pipe) {
        assert!(!ok, "{argv}: {said}");
        for why in ["positions.csv is a pipe", "regular file"] {
            assert!(said.contains(why), "{argv}: {said}");
        }
        assert!(
            !said.contains("there is no positions.csv"),
            "{argv}: {said}"
        );
    }
    let looped = root.path().join("loop");
    write_small_still_session(&looped, Some(GnssMeta::default()));
    std::os::unix::fs::symlink("positions.csv", looped.join("positions.csv")).unwrap();
    for (argv, ok, said) in runs_of(&looped) {
        assert!(!ok, "{argv}: {said}");
        assert!(
            said.contains("positions.csv") && !said.contains("there is no positions.csv"),
            "{argv}: {said}"
        );
    }
}

/// Seen on main: a session whose `session.toml` was a named pipe was refused "s: Is a
/// directory (os error 21)" (taken for no session, its directory read as a survey).
#[test]
fn a_sessions_toml_that_is_a_pipe_is_refused_naming_it() {
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("s");
    write_small_still_session(&dir, Some(GnssMeta::default()));
    std::fs::remove_file(dir.join("session.toml")).unwrap();
    make_fifo(&dir.join("session.toml"));
    for (argv, ok, said) in runs_of(&dir) {
        assert!(!ok, "{argv}: {said}");
        assert!(
            said.contains("session.toml is a pipe") && said.contains("regular file"),
            "{argv}: {said}"
        );
        assert!(!said.contains("Is a directory"), "{argv}: {said}");
    }
}

/// Seen on main: a samples.csv row with a lone carriage return inside was refused with the
/// row echoed raw: the `\r` sent the terminal's cursor back, so the message showed a row that
/// looked whole. The row is echoed with its control characters escaped.
#[test]
fn a_lone_carriage_return_in_a_sessions_samples_is_shown_escaped() {
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("s");
    write_small_still_session(&dir, Some(GnssMeta::default()));
    let path = dir.join("samples.csv");
    let text_now = std::fs::read_to_string(&path).unwrap();
    let mut lines: Vec<String> = text_now.lines().map(String::from).collect();
    lines[100].insert(3, '\r');
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    for (argv, ok, said) in runs_of(&dir) {
        assert!(!ok, "{argv}: {said}");
        assert!(
            said.contains("line 101") && said.contains("\\r") && !said.contains('\r'),
            "{argv}: {said:?}"
        );
    }
}

/// Seen on main: `record --resume` of a session whose `positions.csv` was a named pipe, with a
/// receiver, waited in the pipe's open for ever (ten minutes, and `timeout`'s SIGTERM did not
/// end it). It is refused before the pipe is opened, naming it.
#[test]
fn a_resume_onto_a_positions_pipe_is_refused_not_waited_on() {
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("s");
    write_small_still_session(&dir, Some(GnssMeta::default()));
    make_fifo(&dir.join("positions.csv"));
    let d = dir.display().to_string();
    let argv = [
        "record",
        "--source",
        "sim",
        "--sensor",
        "generic",
        "--gnss",
        "sim",
        "--duration",
        "1",
        "--speed-up",
        "5",
        "--resume",
        &d,
        "--quiet",
    ];
    let o = run_within(&argv, Duration::from_secs(30)).expect("record --resume waited on the pipe");
    let said = text(&o);
    assert!(!o.status.success(), "{said}");
    assert!(
        said.contains("positions.csv is a pipe") && said.contains("regular file"),
        "{said}"
    );
}

/// Seen on main: `record --resume` of a session with no receiver whose `positions.csv` was a
/// named pipe went on without a word (exit 0), its clock set from the samples alone: the pipe
/// was passed over as if no fix were there. It is refused as every reader of a session refuses
/// one, in one line naming it, before it is opened; a missing `positions.csv` still holds no
/// fix (the other tests of `record --resume`).
#[test]
fn a_resume_of_a_session_without_a_receiver_refuses_a_positions_pipe() {
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("s");
    write_small_still_session(&dir, None);
    make_fifo(&dir.join("positions.csv"));
    let o = resume_for_a_second(&dir, root.path()).expect("record --resume waited on the pipe");
    let said = text(&o);
    assert!(!o.status.success(), "{said}");
    for why in ["positions.csv is a pipe", "regular file", "copy it first"] {
        assert!(said.contains(why), "{said}");
    }
    assert_eq!(said.trim().lines().count(), 1, "{said}");
}

/// Seen on main: a session whose `session.lock` was a symbolic link (planted, or left by a
/// copy) had the writer's PID written through it: `record --resume` replaced the content of
/// the file the link named (another user's file, outside the session) with "15534\n", then
/// removed the link. A lock that is a link, a pipe or a directory is refused in one line
/// naming it, before anything is written; the link and what it names are left as they were.
#[test]
fn a_resume_onto_a_lock_that_is_a_link_or_a_pipe_writes_nothing_through_it() {
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("s");
    write_small_still_session(&dir, None);
    let victim = root.path().join("victim.txt");
    std::fs::write(&victim, "precious\n").unwrap();
    let lock = dir.join("session.lock");
    let samples_before = std::fs::read(dir.join("samples.csv")).unwrap();
    for kind in ["a symbolic link", "a pipe"] {
        let _ = std::fs::remove_file(&lock);
        if kind == "a pipe" {
            make_fifo(&lock);
        } else {
            std::os::unix::fs::symlink(&victim, &lock).unwrap();
        }
        let o = resume_for_a_second(&dir, root.path()).expect("record --resume waited");
        let said = text(&o);
        assert!(!o.status.success(), "{kind}: {said}");
        assert!(
            said.contains(&format!("session.lock is {kind}")) && said.contains("regular file"),
            "{kind}: {said}"
        );
        assert_eq!(said.trim().lines().count(), 1, "{kind}: {said}");
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious\n");
        assert!(
            std::fs::symlink_metadata(&lock).is_ok(),
            "{kind}: the lock was removed"
        );
        assert_eq!(
            std::fs::read(dir.join("samples.csv")).unwrap(),
            samples_before
        );
    }
}

/// `record --resume DIR` for a second of the simulator (data in `root/data`), or None when it
/// did not end within 30 s (it waited on something).
fn resume_for_a_second(
    dir: &std::path::Path,
    root: &std::path::Path,
) -> Option<std::process::Output> {
    let (d, data) = (
        dir.display().to_string(),
        root.join("data").display().to_string(),
    );
    let argv = [
        "record",
        "--resume",
        &d,
        "--data-dir",
        &data,
        "--duration",
        "1",
        "--speed-up",
        "5",
        "--quiet",
    ];
    run_within(&argv, Duration::from_secs(30))
}
