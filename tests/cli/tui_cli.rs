//! `fluxmap tui` refuses bad arguments with a reason before it touches the terminal.

use crate::support::cmd::{argv, run, stderr, stdout};
use std::ffi::OsStr;

/// Whether fluxmap with `args` succeeded, and what it wrote to stderr.
fn fluxmap<S: AsRef<OsStr>>(args: &[S]) -> (bool, String) {
    let out = run(args);
    (out.status.success(), stderr(&out))
}

/// What `fluxmap tui --source file:RECORDING --data-dir DATA` starts with (the session opened,
/// the source reading), and the default sensor's profile.
fn started_on(
    recording: &std::path::Path,
    data: &std::path::Path,
) -> (fluxmap::cli::tui::Started, fluxmap::profile::SensorProfile) {
    use fluxmap::cli::tui::{Args, start};
    let args = Args {
        source: format!("file:{}", recording.display()),
        data_dir: Some(data.to_path_buf()),
        ..Args::default()
    };
    let profile = fluxmap::io::profiles::resolve_sensor(&args.sensor).unwrap();
    let started = start(&args, &profile, data).unwrap();
    (started, profile)
}

#[test]
fn bad_arguments_are_refused_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let (ok, err) = fluxmap(&argv!["tui --source bogus:x --data-dir", d]);
    assert!(!ok && err.contains("bogus"), "{err}");
    let (ok, err) = fluxmap(&argv!["tui --sensor mag999 --data-dir", d]);
    assert!(
        !ok && err.contains("mag999") && err.contains("mag649"),
        "{err}"
    );
    let (ok, err) = fluxmap(&argv!["--speed-up 0 --data-dir", d]);
    assert!(!ok && err.contains("--speed-up"), "{err}");
    // Beside a real receiver the fixes would come on the wall clock, the samples sped up.
    let fresh = tempfile::tempdir().unwrap();
    let (ok, err) = fluxmap(&argv![
        "tui --speed-up 10 --gnss tcp:127.0.0.1:9 --data-dir",
        fresh.path()
    ]);
    assert!(
        !ok && err.contains("--speed-up 10") && err.contains("--gnss tcp:127.0.0.1:9"),
        "{err}"
    );
    assert!(
        !fresh.path().join("sessions").exists(),
        "a refused run made a session"
    );
    let missing = dir.path().join("nope.toml");
    let (ok, err) = fluxmap(&argv!["tui --calibration", missing, "--data-dir", d]);
    assert!(!ok && err.contains("nope.toml"), "{err}");
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "matrix = 3\n").unwrap();
    let (ok, err) = fluxmap(&argv!["tui --calibration", bad, "--data-dir", d]);
    assert!(!ok && err.contains("bad.toml"), "{err}");
}

#[test]
fn no_subcommand_takes_the_tui_options() {
    let help = stdout(&run(&["--help"]));
    for opt in [
        "--source",
        "--sensor",
        "--calibration",
        "--data-dir",
        "--speed-up",
    ] {
        assert!(help.contains(opt), "fluxmap --help lacks {opt}");
    }
    // A subcommand after tui options is refused rather than silently mixed.
    let (ok, _) = fluxmap(&argv!["--speed-up 30 calibrate"]);
    assert!(!ok);
}

/// The sessions under a data directory.
fn sessions(data: &std::path::Path) -> Vec<std::path::PathBuf> {
    match std::fs::read_dir(data.join("sessions")) {
        Ok(dir) => dir.map(|e| e.unwrap().path()).collect(),
        Err(_) => Vec::new(),
    }
}

/// The TUI's session keeps what its source sent that is no sample, as `record` does: the session
/// is opened before the source, and the source hands its rejects to the session's `rejects.csv`.
#[test]
fn the_tui_session_keeps_a_torn_first_line_and_garbage_in_rejects_csv() {
    use fluxmap::tui::run::Feed;
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let recording = dir.path().join("walk.txt");
    let mut text = String::from("5.2,-20000.5,40000\n");
    for i in 0..200 {
        if i == 100 {
            text.push_str("hello sensor\n");
        }
        text.push_str(&format!("{},12000.5,-3000.25,45000\n", i as f64 * 0.01));
    }
    std::fs::write(&recording, text).unwrap();
    let (started, _) = started_on(&recording, &data);
    let mut recorder = started.recorder;
    let Feed::Source { mut rx, handle } = started.feed else {
        panic!("a file source is no simulator");
    };
    let mut samples = 0;
    while let Some(event) = rx.blocking_recv() {
        match event {
            fluxmap::io::source::SourceEvent::Samples(batch) => {
                samples += batch.len();
                recorder.append(&batch).unwrap();
            }
            fluxmap::io::source::SourceEvent::Ended => break,
            _ => {}
        }
    }
    handle.join();
    recorder.close().unwrap();
    assert_eq!(samples, 200);

    let session = recorder.path().unwrap().to_path_buf();
    assert_eq!(sessions(&data), std::slice::from_ref(&session));
    let rejects = std::fs::read_to_string(session.join("rejects.csv")).unwrap();
    let rows: Vec<&str> = rejects.lines().collect();
    assert_eq!(rows.len(), 3, "{rejects}");
    assert_eq!(rows[0], "arrival_s,reason,line");
    // arrival_s,reason,line: each line as it came, with why it is no sample.
    let kept: Vec<(f64, &str)> = rows[1..]
        .iter()
        .map(|row| {
            let (arrival_s, rest) = row.split_once(',').unwrap();
            (arrival_s.parse().unwrap(), rest)
        })
        .collect();
    assert!(kept.iter().all(|(t, _)| *t >= 0.0), "{rejects}");
    assert_eq!(
        kept[0].1,
        "torn line: 3 fields where the next line has 4,\"5.2,-20000.5,40000\""
    );
    assert_eq!(
        kept[1].1,
        "malformed line: field 1: not a number,hello sensor"
    );
    let meta = fluxmap::io::session::SessionMeta::read(&session).unwrap();
    assert_eq!((meta.counts.samples, meta.counts.rejects), (200, 2));
}

/// A source that cannot start (a file that is not there) leaves no session behind.
#[test]
fn a_tui_source_that_cannot_start_leaves_no_session() {
    use fluxmap::cli::tui::{Args, start};
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let missing = dir.path().join("missing.txt");
    let args = Args {
        source: format!("file:{}", missing.display()),
        data_dir: Some(data.clone()),
        ..Args::default()
    };
    let profile = fluxmap::io::profiles::resolve_sensor(&args.sensor).unwrap();
    let err = start(&args, &profile, &data).err().unwrap();
    assert!(format!("{err:#}").contains("missing.txt"), "{err:#}");
    assert_eq!(sessions(&data), Vec::<std::path::PathBuf>::new());
}

/// Seen: `--resume` on a finished session rewrote it as unfinished and walked "strip 11 of 10".
#[test]
fn resume_refuses_a_finished_session_and_changes_nothing() {
    use fluxmap::io::session::{Session, SessionMeta, SessionStage};
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("sessions").join("done");
    std::fs::create_dir_all(dir.parent().unwrap()).unwrap();
    let meta = SessionMeta {
        stage: Some(SessionStage {
            screen: "map".into(),
            segmentation: None,
            finished: true,
        }),
        ..SessionMeta::default()
    };
    Session::create(&dir, meta).unwrap().close().unwrap();
    let before = std::fs::read(dir.join("session.toml")).unwrap();
    let data = tmp.path().join("data");
    let o = crate::support::cmd::run(&[
        "tui",
        "--data-dir",
        data.to_str().unwrap(),
        "--resume",
        dir.to_str().unwrap(),
    ]);
    crate::support::cmd::assert_fails_saying(&o, "this session is finished");
    assert_eq!(std::fs::read(dir.join("session.toml")).unwrap(), before);
}

/// Seen on a serial sensor: the TUI's `session.toml` said `malformed = 0`, `partial = 0` while
/// its `rejects.csv` held the garbage and torn lines the status bar counted (`record` writes
/// them). The counts of every kind reach `session.toml`, as `record`'s do.
#[test]
fn the_tui_session_counts_each_kind_of_bad_line_in_session_toml() {
    use fluxmap::tui::app::{App, Config, update};
    use fluxmap::tui::plug::{adapters, source_event};
    use fluxmap::tui::run::Feed;
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let recording = dir.path().join("walk.txt");
    let mut text = String::from("t,x,y,z\n");
    for i in 0..300 {
        match i {
            100 => text.push_str("hello sensor\n"),
            150 => text.push_str("1.5,12000\n"),
            200 => text.push_str("2.0,nan,1,2\n"),
            _ => {}
        }
        text.push_str(&format!("{},12000.5,-3000.25,45000\n", i as f64 * 0.01));
    }
    std::fs::write(&recording, text).unwrap();
    let (started, profile) = started_on(&recording, &data);
    let Feed::Source { mut rx, handle } = started.feed else {
        panic!("a file source is no simulator");
    };
    let mut cfg = Config::new(profile, data.clone(), adapters());
    cfg.is_sim = false;
    let mut app = App::new(cfg, started.recorder);
    let mut now = 0.0;
    // Until the source has gone: its last status comes after `Ended`.
    while let Some(event) = rx.blocking_recv() {
        now += 0.05;
        let mut next = Some(source_event(event).into());
        while let Some(m) = next {
            next = update(&mut app, m, now);
        }
    }
    handle.join();
    app.recorder.close().unwrap();
    let session = sessions(&data).pop().unwrap();
    let meta = fluxmap::io::session::SessionMeta::read(&session).unwrap();
    let c = &meta.counts;
    assert_eq!(
        (
            c.samples,
            c.rejects,
            c.malformed,
            c.partial,
            c.non_finite,
            c.headers
        ),
        (300, 3, 1, 1, 1, 1),
        "{c:?}"
    );
}

/// Seen (a new user, `echo | fluxmap --data-dir d8 > out`): a panic in the terminal's set-up
/// (exit 101, a backtrace), and an empty session directory left by each try. Without a
/// terminal the field screens are refused in a line, and no session is made.
#[test]
fn without_a_terminal_the_screens_are_refused_and_no_session_is_left() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let out = crate::support::cmd::fluxmap(argv!["--data-dir", d])
        .stdin(std::process::Stdio::piped())
        .output()
        .expect("fluxmap runs");
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("need a terminal"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let sessions = dir.path().join("sessions");
    let left = std::fs::read_dir(&sessions).map_or(0, |d| d.count());
    assert_eq!(left, 0, "a session was left in {}", sessions.display());
}
