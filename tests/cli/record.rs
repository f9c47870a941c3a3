//! `fluxmap record` killed with SIGKILL loses at most a second, its samples.csv parses, and
//! `--resume` continues the same session. SIGHUP, SIGTERM and Ctrl-C end a recording cleanly.

use crate::support::cmd::{fluxmap, record as record_cmd, signal, spawn_piped};
use fluxmap::io::session::{SessionMeta, read_session_samples};
use std::io::{BufRead, BufReader, Write};
use std::net::TcpListener;
use std::path::Path;
use std::process::{Child, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

const RATE_HZ: f64 = 1000.0;

/// A logger on TCP: `x,y,z` lines at 1,000 lines/s, x counting up from `first` so every sample
/// can be checked. `sent` counts the lines written so far.
fn serve(listener: &TcpListener, first: u64, sent: Arc<AtomicU64>, stop: Arc<AtomicBool>) {
    let (mut conn, _) = listener.accept().expect("record never connected");
    let start = Instant::now();
    let mut i = 0u64;
    while !stop.load(Ordering::Relaxed) {
        let due = (start.elapsed().as_secs_f64() * RATE_HZ) as u64;
        let mut text = String::new();
        while i < due {
            text.push_str(&format!("{}.000,-20000.125,43000.0625\n", first + i));
            i += 1;
        }
        if conn.write_all(text.as_bytes()).is_err() {
            break;
        }
        sent.store(i, Ordering::Relaxed);
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn record(args: &[&str]) -> Child {
    spawn_piped(&[&["record"], args].concat())
}

/// Reads status lines until `samples N` reaches `at_least`; returns N.
fn wait_for_samples(child: &mut Child, at_least: u64) -> u64 {
    let out = child.stdout.take().unwrap();
    for line in BufReader::new(out).lines() {
        let line = line.unwrap();
        let n = line
            .split_whitespace()
            .skip_while(|w| *w != "samples")
            .nth(1)
            .and_then(|n| n.parse::<u64>().ok());
        if let Some(n) = n
            && n >= at_least
        {
            return n;
        }
    }
    panic!("record ended before {at_least} samples");
}

fn meta(dir: &Path) -> SessionMeta {
    toml::from_str(&std::fs::read_to_string(dir.join("session.toml")).unwrap()).unwrap()
}

#[test]
fn sigkill_loses_at_most_a_second_and_resume_continues() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("session");
    let data = tmp.path().join("data");
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let source = format!("tcp:{addr}");
    let mut child = record(&[
        "--source",
        &source,
        "--sensor",
        "generic",
        "--rate",
        "1000",
        "--session-dir",
        dir.to_str().unwrap(),
        "--data-dir",
        data.to_str().unwrap(),
    ]);
    let sent = Arc::new(AtomicU64::new(0));
    let stop = Arc::new(AtomicBool::new(false));
    let server = std::thread::scope(|scope| {
        let h = scope.spawn(|| serve(&listener, 0, Arc::clone(&sent), Arc::clone(&stop)));
        wait_for_samples(&mut child, 2000);
        child.kill().unwrap(); // SIGKILL
        let sent_at_kill = sent.load(Ordering::Relaxed);
        child.wait().unwrap();
        stop.store(true, Ordering::Relaxed);
        h.join().unwrap();
        sent_at_kill
    });
    let sent_at_kill = server;

    let before = read_session_samples(&dir).expect("samples.csv must parse after SIGKILL");
    let n = before.samples.len() as u64;
    for (k, s) in before.samples.iter().enumerate() {
        assert_eq!(s.raw, [k as f64, -20000.125, 43000.0625], "row {}", k + 2);
        assert_eq!(s.t, k as f64 / RATE_HZ);
    }
    let lost_s = sent_at_kill.saturating_sub(n) as f64 / RATE_HZ;
    println!(
        "SIGKILL: {sent_at_kill} lines sent, {n} samples on disk, {lost_s:.3} s lost, torn tail: {}",
        before.torn_tail
    );
    assert!(lost_s <= 1.0, "lost {lost_s} s");
    let bytes_before = std::fs::read(dir.join("samples.csv")).unwrap();

    // --resume: same directory, same session, appended after the repaired end.
    let sent = Arc::new(AtomicU64::new(0));
    let stop = Arc::new(AtomicBool::new(false));
    std::thread::scope(|scope| {
        let h = scope.spawn(|| serve(&listener, 1_000_000, Arc::clone(&sent), Arc::clone(&stop)));
        let mut child = record(&[
            "--resume",
            dir.to_str().unwrap(),
            "--data-dir",
            data.to_str().unwrap(),
        ]);
        wait_for_samples(&mut child, n + 500);
        // SIGHUP: a clean end.
        assert!(signal("-HUP", child.id()));
        let status = child.wait().unwrap();
        let mut err = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
        assert!(status.success(), "resumed record failed: {err}");
        stop.store(true, Ordering::Relaxed);
        h.join().unwrap();
    });

    let after = std::fs::read(dir.join("samples.csv")).unwrap();
    let kept = bytes_before
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1);
    assert_eq!(
        &after[..kept],
        &bytes_before[..kept],
        "the old samples changed"
    );
    let all = read_session_samples(&dir).unwrap();
    assert!(!all.torn_tail, "a clean end leaves no torn line");
    let resumed = &all.samples[n as usize..];
    assert!(resumed.len() >= 500);
    for (k, s) in resumed.iter().enumerate() {
        assert_eq!(s.raw[0], 1_000_000.0 + k as f64);
    }
    assert!(
        all.samples.windows(2).all(|w| w[1].t > w[0].t),
        "time went back"
    );
    let m = meta(&dir);
    assert_eq!(m.resumed, 1);
    assert_eq!(m.counts.samples, all.samples.len() as u64);
    assert_eq!(m.source, source);
    let events = std::fs::read_to_string(dir.join("events.csv")).unwrap();
    assert!(events.contains(",resumed,"), "{events}");
}

#[test]
fn a_file_source_records_to_its_end() {
    let tmp = tempfile::tempdir().unwrap();
    let input = tmp.path().join("rec.csv");
    let mut text = String::from("t,x,y,z\n");
    for i in 0..500 {
        text.push_str(&format!("{},{}.5,-2.25,3\n", i as f64 / 100.0, i));
    }
    text.push_str("oops\n0.1,nan,1,1\n");
    std::fs::write(&input, text).unwrap();
    let dir = tmp.path().join("s");
    let source = format!("file:{}", input.display());
    let out = record_cmd(source, "mag649", &dir, &tmp.path().join("data"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("500 samples")
            && stdout.contains("malformed 1")
            && stdout.contains("non-finite 1"),
        "{stdout}"
    );
    let s = read_session_samples(&dir).unwrap();
    assert_eq!(s.samples.len(), 500);
    assert_eq!(s.samples[499].raw, [499.5, -2.25, 3.0]);
    let m = meta(&dir);
    assert_eq!(
        (m.counts.samples, m.counts.malformed, m.counts.non_finite),
        (500, 1, 1)
    );
    assert_eq!(m.sensor, "mag649");
    // The profile's warm-up is noted.
    let events = std::fs::read_to_string(dir.join("events.csv")).unwrap();
    assert!(events.contains(",warm-up,"), "{events}");
}

#[test]
fn bad_command_lines_say_what_is_wrong() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().to_str().unwrap();
    for (args, expect) in [
        (vec!["--source", "usb:1", "--sensor", "generic"], "usb:1"),
        (vec!["--sensor", "generic"], "--source"),
        (vec!["--source", "sim"], "--sensor"),
        (vec!["--source", "tcp:h:1", "--sensor", "mag999"], "mag999"),
        (
            vec!["--source", "file:/no/such.csv", "--sensor", "generic"],
            "/no/such.csv",
        ),
        (vec!["--resume", "/no/such/session"], "session.toml"),
        (
            vec!["--source", "sim", "--sensor", "generic", "--duration", "0"],
            "--duration",
        ),
        (
            vec!["--source", "sim", "--sensor", "generic", "--rate", "1e-300"],
            "--rate must be between",
        ),
    ] {
        let out = fluxmap(["record"])
            .args(&args)
            .args(["--data-dir", data])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} should fail");
        assert!(err.contains(expect), "{args:?}: {err}");
    }
    // A session.toml that is not TOML any more is named in one line, not echoed as a snippet.
    let broken = tmp.path().join("broken");
    std::fs::create_dir_all(&broken).unwrap();
    std::fs::write(broken.join("session.toml"), "a = [\n").unwrap();
    let out = fluxmap(["record", "--resume"])
        .arg(&broken)
        .args(["--data-dir", data])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("session.toml") && err.contains("line 1"),
        "{err}"
    );
    assert!(!err.contains("  |"), "a multi-line parser snippet: {err}");
    // A session directory is never overwritten.
    let dir = tmp.path().join("s");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("session.toml"), "x").unwrap();
    let input = tmp.path().join("a.csv");
    std::fs::write(&input, "1,2,3\n").unwrap();
    let source = format!("file:{}", input.display());
    let out = record_cmd(source, "generic", &dir, Path::new(data))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--resume"));
    assert_eq!(
        std::fs::read_to_string(dir.join("session.toml")).unwrap(),
        "x"
    );
}

#[test]
fn a_lost_connection_is_logged_and_recording_goes_on() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("s");
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let mut child = record(&[
        "--source",
        &format!("tcp:{addr}"),
        "--sensor",
        "generic",
        "--rate",
        "100",
        "--session-dir",
        dir.to_str().unwrap(),
        "--data-dir",
        tmp.path().to_str().unwrap(),
    ]);
    // First connection: 50 lines, then hang up.
    let (mut c, _) = listener.accept().unwrap();
    let lines: String = (0..50).map(|i| format!("{i},0,0\n")).collect();
    c.write_all(lines.as_bytes()).unwrap();
    drop(c);
    // It comes back: 50 more, then the record is stopped.
    let (mut c, _) = listener.accept().unwrap();
    let lines: String = (50..100).map(|i| format!("{i},0,0\n")).collect();
    c.write_all(lines.as_bytes()).unwrap();
    wait_for_samples(&mut child, 100);
    let _ = signal("-TERM", child.id());
    assert!(child.wait().unwrap().success());
    drop(c);
    let s = read_session_samples(&dir).unwrap();
    let xs: Vec<f64> = s.samples.iter().map(|s| s.raw[0]).collect();
    assert_eq!(xs, (0..100).map(f64::from).collect::<Vec<_>>());
    let events = std::fs::read_to_string(dir.join("events.csv")).unwrap();
    assert!(
        events.contains(",source-lost,") && events.contains(",source-back,"),
        "{events}"
    );
}

#[test]
fn record_the_simulator_until_ctrl_c() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("s");
    let mut child = record_cmd("sim", "mag648", &dir, &tmp.path().join("data"))
        .args(["--speed-up", "4"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_samples(&mut child, 2000);
    // Ctrl-C: a clean end.
    assert!(signal("-INT", child.id()));
    assert!(child.wait().unwrap().success());
    let got = read_session_samples(&dir).unwrap();
    assert!(got.samples.len() >= 2000 && !got.torn_tail);
    // Stamped at the sensor's 1 kHz, in order.
    assert!(
        got.samples
            .windows(2)
            .all(|w| (w[1].t - w[0].t - 0.001).abs() < 1e-9)
    );
}

/// A session of 500 `x,y,z` samples at 1,000 Hz recorded from a file, in `dir`.
fn recorded_session(tmp: &Path, dir: &Path) {
    let input = tmp.join("first.csv");
    let text: String = (0..500)
        .map(|i| format!("{i}.000,-20000.125,43000.0625\n"))
        .collect();
    std::fs::write(&input, text).unwrap();
    let source = format!("file:{}", input.display());
    let out = record_cmd(source, "generic", dir, &tmp.join("data"))
        .args(["--rate", "1000", "--quiet"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_second_resume_at_once_is_refused_naming_the_first() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("session");
    let data = tmp.path().join("data");
    recorded_session(tmp.path(), &dir);
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let source = format!("tcp:{}", listener.local_addr().unwrap());
    let sent = Arc::new(AtomicU64::new(0));
    let stop = Arc::new(AtomicBool::new(false));
    std::thread::scope(|scope| {
        let h = scope.spawn(|| serve(&listener, 1_000_000, Arc::clone(&sent), Arc::clone(&stop)));
        let resume = |extra: &[&str]| {
            let mut args = vec![
                "--resume",
                dir.to_str().unwrap(),
                "--data-dir",
                data.to_str().unwrap(),
            ];
            args.extend_from_slice(extra);
            args.iter().map(|a| a.to_string()).collect::<Vec<_>>()
        };
        let first_args = resume(&["--source", &source]);
        let mut first = record(&first_args.iter().map(String::as_str).collect::<Vec<_>>());
        wait_for_samples(&mut first, 1000);
        // The second, resuming the same directory from its own source (the file again).
        let second = fluxmap(["record"]).args(resume(&[])).output().unwrap();
        let said = String::from_utf8_lossy(&second.stderr).into_owned();
        assert!(!second.status.success(), "both writers were accepted");
        assert!(
            said.contains(&format!("PID {}", first.id())),
            "the holder is not named: {said}"
        );
        assert!(signal("-INT", first.id()));
        assert!(first.wait().unwrap().success());
        stop.store(true, Ordering::Relaxed);
        h.join().unwrap();
    });
    let all = read_session_samples(&dir).unwrap();
    assert!(!all.torn_tail);
    assert!(all.samples.len() > 1500, "{} samples", all.samples.len());
    for (k, s) in all.samples[..500].iter().enumerate() {
        assert_eq!(s.raw[0], k as f64, "the first run's rows changed");
    }
    for (k, s) in all.samples[500..].iter().enumerate() {
        assert_eq!(s.raw[0], 1_000_000.0 + k as f64, "a row of another writer");
    }
    assert!(
        all.samples.windows(2).all(|w| w[1].t >= w[0].t),
        "time went back"
    );
    let m = meta(&dir);
    assert_eq!((m.resumed, m.counts.samples), (1, all.samples.len() as u64));
}

#[test]
fn a_failed_start_leaves_nothing_that_blocks_the_next() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    let good = tmp.path().join("good.csv");
    std::fs::write(&good, "0,1,2,3\n0.1,1,2,3\n").unwrap();
    let existing = tmp.path().join("existing");
    std::fs::create_dir(&existing).unwrap();
    for dir in [tmp.path().join("new"), existing.clone()] {
        let missing = format!("file:{}", tmp.path().join("missing.csv").display());
        let failed = record_cmd(missing, "generic", &dir, &data)
            .output()
            .unwrap();
        assert!(!failed.status.success());
        let said = String::from_utf8_lossy(&failed.stderr);
        assert!(said.contains("no such file"), "{said}");
        assert!(
            !dir.join("session.toml").exists() && !dir.join("samples.csv").exists(),
            "a failed start left a session in {}",
            dir.display()
        );
        let source = format!("file:{}", good.display());
        let o = record_cmd(source, "generic", &dir, &data).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert_eq!(read_session_samples(&dir).unwrap().samples.len(), 2);
    }
    assert!(existing.is_dir(), "a directory that was there stays");
}

/// Seen on main: `record --resume` of a session with a source that sends its own times (a
/// replayed `t,x,y,z` file, a logger whose clock restarted) appended samples whose `t` began
/// again at 0 below the session's last sample, exit 0 and not a word: the session's clock went
/// back silently (its map and calibration then split at the step). The step is said in the
/// run's output; the rows go on on the session's clock and the offset is a `clock-restarted`
/// event (the sensor's own times stay recoverable), so samples.csv never runs backwards.
#[test]
fn a_resumed_source_whose_own_times_go_back_is_said_and_noted() {
    let tmp = tempfile::tempdir().unwrap();
    let mut text = String::from("t,x,y,z\n");
    for k in 0..500 {
        text.push_str(&format!("{},20000,1000,-40000\n", k as f64 * 0.01));
    }
    let (first, dir) =
        crate::support::cmd::record_text(tmp.path(), "timed.csv", &text, "generic", &[]);
    let data = tmp.path().join("data");
    assert!(
        first.status.success(),
        "{}",
        crate::support::cmd::text(&first)
    );
    let d = dir.display().to_string();
    let dd = data.display().to_string();
    let o = crate::support::cmd::run(&["record", "--resume", &d, "--data-dir", &dd, "--quiet"]);
    let said = crate::support::cmd::text(&o);
    assert!(o.status.success(), "{said}");
    assert!(
        said.contains("sensor clock restarted") && said.contains("4.99"),
        "{said}"
    );
    let notes: Vec<_> = crate::support::session::events(&dir)
        .into_iter()
        .filter(|(_, kind, detail)| kind == "clock-restarted" && detail.contains("offset_s="))
        .collect();
    assert_eq!(notes.len(), 1, "{notes:?}");
    let t: Vec<f64> = read_session_samples(&dir)
        .unwrap()
        .samples
        .iter()
        .map(|s| s.t)
        .collect();
    assert_eq!(t.len(), 2 * 500, "every row kept");
    assert!(
        t.windows(2).all(|w| w[1] > w[0]),
        "the session's clock runs backwards"
    );
}

/// Seen on main: `record --source file:F --sensor generic` of a file without a time column
/// (and no rate in the profile, none stated) stamped its 390 lines all at 0.000012659 s, the
/// arrival of the read they came in: a session whose time base says nothing, exit 0 without a
/// word. The run says how the lines were timed and what to pass, and notes it in events.csv.
#[test]
fn an_untimed_file_replayed_without_a_rate_is_said_to_be_timed_by_its_reading() {
    let tmp = tempfile::tempdir().unwrap();
    let text: String = (0..400)
        .map(|k| format!("{},1000,-40000\n", 20000 + k % 7))
        .collect();
    let (o, dir) =
        crate::support::cmd::record_text(tmp.path(), "untimed.csv", &text, "generic", &[]);
    let said = crate::support::cmd::text(&o);
    assert!(o.status.success(), "{said}");
    assert!(
        said.contains("no time column") && said.contains("--rate"),
        "{said}"
    );
    let notes = crate::support::session::events(&dir)
        .into_iter()
        .filter(|(_, kind, detail)| kind == "note" && detail.contains("--rate"))
        .count();
    assert_eq!(notes, 1);
    // With a rate stated, nothing is said.
    let again = tmp.path().join("again");
    std::fs::create_dir(&again).unwrap();
    let (o, _) = crate::support::cmd::record_text(
        &again,
        "untimed.csv",
        &text,
        "generic",
        &["--rate", "100"],
    );
    assert!(!crate::support::cmd::text(&o).contains("no time column"));
}

/// Seen by a new user: a MEMS logger's lines (`ax,ay,az,mx,my,mz`, the real recording in
/// shared/data/real) replayed into `record`: every line a reject ("more than 4 fields"), the
/// summary "0 samples", and status 0, so a script or a glance at the end took it for a
/// recording. It now fails, saying that no line was a sample, where the lines are, and what a
/// live source's lines must be; the lines stay kept in rejects.csv.
#[test]
fn a_recording_where_no_line_was_a_sample_fails_saying_so() {
    let tmp = tempfile::tempdir().unwrap();
    let mut text = String::from("ax,ay,az,mx,my,mz\n");
    for k in 0..300 {
        text.push_str(&format!("0.01,-0.02,0.98,0.21{},-0.05,0.4\n", k % 10));
    }
    let (o, dir) = crate::support::cmd::record_text(tmp.path(), "imu.csv", &text, "generic", &[]);
    let said = crate::support::cmd::text(&o);
    assert!(!o.status.success(), "{said}");
    assert!(
        said.contains("no line was a sample") && said.contains("rejects.csv"),
        "{said}"
    );
    assert!(said.contains("t,x,y,z"), "what a line must be: {said}");
    let rejects = std::fs::read_to_string(dir.join("rejects.csv")).unwrap();
    assert!(
        rejects.lines().count() >= 300,
        "the lines are kept: {rejects}"
    );
}

/// Seen by a new user: `record --source tcp:127.0.0.1:1` (refused) and `--source serial:FILE`
/// (a regular file, no tty) ended "done (duration reached): 0 samples", exit 0; `--source sim
/// --speed-up 1e9` ended "0 samples … dropped 4490697", exit 0. A run that recorded nothing
/// fails naming the source and why; a --speed-up the simulator cannot give is refused naming
/// the flag, and one it cannot keep up with is said with how much it simulated.
#[test]
fn a_recording_of_no_sample_fails_and_an_impossible_speed_up_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    let not_a_tty = tmp.path().join("plain.txt");
    std::fs::write(&not_a_tty, "1,2,3\n").unwrap();
    for (i, source) in [
        "tcp:127.0.0.1:1".to_string(),
        format!("serial:{}", not_a_tty.display()),
    ]
    .into_iter()
    .enumerate()
    {
        let dir = tmp.path().join(format!("s{i}"));
        let o = record_cmd(&source, "generic", &dir, &data)
            .args(["--duration", "1", "--quiet"])
            .output()
            .unwrap();
        let said = crate::support::cmd::text(&o);
        assert!(!o.status.success(), "{source}: {said}");
        assert!(
            said.contains("no sample was recorded") && said.contains(&source),
            "{source}: {said}"
        );
    }
    let dir = tmp.path().join("sim");
    let o = record_cmd("sim", "generic", &dir, &data)
        .args(["--duration", "1", "--quiet", "--speed-up", "1e9"])
        .output()
        .unwrap();
    let said = crate::support::cmd::text(&o);
    assert!(!o.status.success(), "{said}");
    let most: f64 = said
        .split("give --speed-up ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next()?.parse().ok())
        .unwrap_or_else(|| panic!("no bound named: {said}"));
    // At the bound, far more than two shared cores simulate and write: said, not hidden.
    let dir = tmp.path().join("sim2");
    let o = record_cmd("sim", "generic", &dir, &data)
        .args([
            "--duration",
            "2",
            "--quiet",
            "--speed-up",
            &most.to_string(),
        ])
        .output()
        .unwrap();
    let said = crate::support::cmd::text(&o);
    assert!(o.status.success(), "{said}");
    assert!(
        said.contains("could not keep up with --speed-up") && said.contains("s asked"),
        "{said}"
    );
}
