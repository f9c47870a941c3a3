//! `fluxmap record` on a serial device emulated by a pseudo-terminal: unplugged and plugged back
//! in mid-session, the loss and the return are reported and logged, recording resumes, every
//! digit is kept. Ctrl-C (SIGINT) ends it cleanly.

use crate::support::cmd::{record, signal};
use crate::support::pty::{self, plug_in};
use fluxmap::io::session::{SessionMeta, read_session_samples};
use serialport::TTYPort;
use std::io::{BufRead, BufReader, Lines};
use std::process::{ChildStdout, Stdio};

/// `fluxmap record` from `source` into the session `dir`, its stdout read line by line.
fn spawn_record(
    source: String,
    sensor: &str,
    dir: &std::path::Path,
    data: &std::path::Path,
) -> (std::process::Child, Lines<BufReader<ChildStdout>>) {
    let mut child = record(source, sensor, dir, data)
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let out = BufReader::new(child.stdout.take().unwrap()).lines();
    (child, out)
}

fn send(master: &mut TTYPort, lines: &[String]) {
    pty::write_all(master, lines.concat().as_bytes());
}

/// Lines as a 24-bit logger prints them; `k` makes every one distinct.
fn readings(range: std::ops::Range<usize>) -> Vec<String> {
    range
        .map(|k| {
            format!(
                "{:.6},-20000.125000,{:.6}\n",
                40_000.0 + k as f64 * 0.001_001,
                0.5 * k as f64
            )
        })
        .collect()
}

/// `lines` after an empty one.
fn after_an_empty_line(lines: Vec<String>) -> Vec<String> {
    std::iter::once("\n".to_string()).chain(lines).collect()
}

/// Unplugs the sensor (both ends of its pty closed), waits for `record` to say the loss, then
/// `away` more, plugs a new one in at `link` and waits for `record` to say it is back.
fn unplug_and_replug(
    ends: (TTYPort, TTYPort),
    link: &std::path::Path,
    out: &mut Lines<BufReader<ChildStdout>>,
    away: std::time::Duration,
) -> (TTYPort, TTYPort) {
    drop(ends);
    until(out, "the loss", |l| l.starts_with("source lost"));
    std::thread::sleep(away);
    let ends = plug_in(link);
    until(out, "the return", |l| l.starts_with("source back"));
    ends
}

/// Reads stdout until a line satisfies `done`.
fn until(
    lines: &mut Lines<BufReader<ChildStdout>>,
    what: &str,
    mut done: impl FnMut(&str) -> bool,
) -> String {
    for line in lines.by_ref() {
        let line = line.unwrap();
        if done(&line) {
            return line;
        }
    }
    panic!("record ended before {what}");
}

fn samples_in(line: &str) -> Option<u64> {
    line.split_whitespace()
        .skip_while(|w| *w != "samples")
        .nth(1)
        .and_then(|n| n.parse().ok())
}

fn kill(sig: &str, pid: u32) {
    assert!(signal(sig, pid));
}

#[test]
fn record_survives_an_unplugged_serial_device() {
    let _ptys = pty::exclusive();
    let tmp = tempfile::tempdir().unwrap();
    let link = tmp.path().join("ttyFLUX1");
    let dir = tmp.path().join("s");
    let source = format!("serial:{}?baud=115200", link.display());
    let (mut child, mut out) = spawn_record(source, "mag649", &dir, &tmp.path().join("data"));
    until(&mut out, "the start", |l| l.starts_with("recording"));
    // Not plugged in yet: reported, and the recording waits for it.
    let absent = until(&mut out, "the absence", |l| l.starts_with("source lost"));
    assert!(absent.contains("cannot open"), "{absent}");
    let (mut master, slave) = plug_in(&link);
    until(&mut out, "the device", |l| l.starts_with("source back"));

    let first = readings(0..3000);
    send(&mut master, &first);
    // A fragment may be skipped if the port opened after the first bytes: at most one line.
    until(&mut out, "the first part", |l| {
        samples_in(l).is_some_and(|n| n >= 2999)
    });
    drop(master);
    drop(slave);
    let lost = until(&mut out, "the loss", |l| l.starts_with("source lost"));
    assert!(lost.contains("ttyFLUX1"), "{lost}");

    let (mut master, slave) = plug_in(&link);
    until(&mut out, "the return", |l| l.starts_with("source back"));
    let second = readings(3000..6000);
    send(&mut master, &second);
    until(&mut out, "the second part", |l| {
        samples_in(l).is_some_and(|n| n >= 5998)
    });
    kill("-INT", child.id());
    let summary = until(&mut out, "the summary", |l| l.starts_with("done"));
    assert!(child.wait().unwrap().success());
    assert!(summary.contains("Ctrl-C"), "{summary}");
    drop(master);
    drop(slave);

    let got = read_session_samples(&dir).unwrap();
    let sent: Vec<[f64; 3]> = [first, second]
        .concat()
        .iter()
        .map(|l| {
            let v: Vec<f64> = l.trim().split(',').map(|f| f.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    // All of it, in order, every digit exact.
    let mut i = 0;
    for s in &got.samples {
        while i < sent.len() && sent[i] != s.raw {
            i += 1;
        }
        assert!(i < sent.len(), "recorded but never sent: {:?}", s.raw);
        i += 1;
    }
    assert!(
        got.samples.len() >= sent.len() - 2,
        "{} of {}",
        got.samples.len(),
        sent.len()
    );
    let events = std::fs::read_to_string(dir.join("events.csv")).unwrap();
    assert!(
        events.contains(",source-lost,") && events.contains(",source-back,"),
        "{events}"
    );
    let meta: SessionMeta =
        toml::from_str(&std::fs::read_to_string(dir.join("session.toml")).unwrap()).unwrap();
    assert_eq!(meta.counts.samples, got.samples.len() as u64);
    assert_eq!(meta.counts.dropped, 0);
}

/// A port opened in the middle of a line: its first line is the torn tail of a `t,x,y,z` line,
/// three fields that look like `x,y,z`. It costs only itself, kept in `rejects.csv`; every
/// `t,x,y,z` line after it is a sample.
#[test]
fn a_torn_first_line_over_a_serial_port_costs_only_itself() {
    let _ptys = pty::exclusive();
    let tmp = tempfile::tempdir().unwrap();
    let link = tmp.path().join("ttyFLUX2");
    let dir = tmp.path().join("s");
    let source = format!("serial:{}?baud=115200", link.display());
    let (mut child, mut out) = spawn_record(source, "generic", &dir, &tmp.path().join("data"));
    until(&mut out, "the absence", |l| l.starts_with("source lost"));
    let (mut master, slave) = plug_in(&link);
    until(&mut out, "the device", |l| l.starts_with("source back"));
    let torn = "3.2,-20000.500000,40000.250000\n".to_string();
    let good: Vec<String> = (0..5000)
        .map(|k| {
            format!(
                "{:.3},{:.6},-20000.125000,40000.0\n",
                k as f64 * 0.01,
                30_000.0 + k as f64 * 0.001_001
            )
        })
        .collect();
    send(&mut master, &[vec![torn], good].concat());
    until(&mut out, "every good line", |l| {
        samples_in(l).is_some_and(|n| n >= 5000)
    });
    kill("-INT", child.id());
    until(&mut out, "the summary", |l| l.starts_with("done"));
    assert!(child.wait().unwrap().success());
    drop(master);
    drop(slave);

    let got = read_session_samples(&dir).unwrap();
    assert_eq!(
        got.samples.len(),
        5000,
        "every t,x,y,z line after the torn one"
    );
    for (k, s) in got.samples.iter().enumerate() {
        assert_eq!(
            s.t,
            format!("{:.3}", k as f64 * 0.01).parse::<f64>().unwrap()
        );
    }
    let rejects = std::fs::read_to_string(dir.join("rejects.csv")).unwrap();
    assert!(
        rejects.starts_with("arrival_s,reason,line\n")
            && rejects.contains("\"3.2,-20000.500000,40000.250000\""),
        "{rejects}"
    );
    let meta: SessionMeta =
        toml::from_str(&std::fs::read_to_string(dir.join("session.toml")).unwrap()).unwrap();
    assert_eq!((meta.counts.samples, meta.counts.rejects), (5000, 1));
}

/// A Mag-649 set to 500 Hz sends `x,y,z` lines, no time, in USB bursts; its profile says
/// 3,000 Hz. The rate is measured (±2 %), said to differ from the profile's, written in
/// `session.toml`; the samples step by 2 ms; an unplug of 3 s is a gap of 3 s (the clock is
/// re-locked after a silence of any length beyond half a second; the 15 s case is the unit
/// test `a_silence_stays_a_gap_of_its_length`).
#[test]
fn a_500_hz_sensor_without_time_is_timed_by_its_own_clock() {
    use std::time::{Duration, Instant};
    let _ptys = pty::exclusive();
    let tmp = tempfile::tempdir().unwrap();
    let link = tmp.path().join("ttyFLUX3");
    let dir = tmp.path().join("s");
    let source = format!("serial:{}?baud=115200", link.display());
    let (mut master, slave) = plug_in(&link);
    let (mut child, mut out) = spawn_record(source, "mag649", &dir, &tmp.path().join("data"));
    until(&mut out, "the start", |l| l.starts_with("recording"));
    let first = readings(0..2500);
    let first_end = pty::send_paced(&mut master, &first, 500.0, 62.5);
    let warning = until(&mut out, "the rate warning", |l| l.starts_with("warning:"));
    assert!(
        warning.contains("500 Hz") && warning.contains("3000 Hz"),
        "{warning}"
    );
    drop(master);
    drop(slave);
    until(&mut out, "the loss", |l| l.starts_with("source lost"));
    std::thread::sleep(Duration::from_secs(3).saturating_sub(first_end.elapsed()));
    let (mut master, slave) = plug_in(&link);
    until(&mut out, "the return", |l| l.starts_with("source back"));
    let unplugged_s = first_end.elapsed().as_secs_f64();
    let second = readings(2500..4000);
    let second_end: Instant = pty::send_paced(&mut master, &second, 500.0, 62.5);
    until(&mut out, "the second part", |l| {
        samples_in(l).is_some_and(|n| n >= 3990)
    });
    kill("-INT", child.id());
    until(&mut out, "the summary", |l| l.starts_with("done"));
    assert!(child.wait().unwrap().success());
    drop(master);
    drop(slave);
    let _ = second_end;

    let got = read_session_samples(&dir).unwrap();
    let t: Vec<f64> = got.samples.iter().map(|s| s.t).collect();
    let steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let gaps: Vec<(usize, f64)> = steps
        .iter()
        .copied()
        .enumerate()
        .filter(|(_, d)| *d > 0.1)
        .collect();
    let off = steps
        .iter()
        .filter(|d| **d <= 0.1 && (**d / 0.002 - 1.0).abs() > 0.02)
        .count();
    println!(
        "500 Hz serial: {} samples, gaps {gaps:?} (unplugged for {unplugged_s:.3} s), {off} steps off 2 ms by more than 2 %",
        t.len()
    );
    assert_eq!(gaps.len(), 1, "{gaps:?}");
    // The last line before the unplug to the first after it: the unplug as the test timed it
    // (to the first line written after the return), less a burst.
    assert!(
        (gaps[0].1 - unplugged_s).abs() < 0.1,
        "{gaps:?} vs {unplugged_s}"
    );
    assert_eq!(off, 0, "every step is 2 ms");
    let meta: SessionMeta =
        toml::from_str(&std::fs::read_to_string(dir.join("session.toml")).unwrap()).unwrap();
    let rate = meta.rate_hz.unwrap();
    assert!((rate / 500.0 - 1.0).abs() < 0.02, "session rate {rate}");
    assert_eq!(
        meta.rate_from,
        Some(fluxmap::io::session::RateFrom::Measured)
    );
    let events = std::fs::read_to_string(dir.join("events.csv")).unwrap();
    assert!(
        events.contains("warning: the sensor sends 500 Hz"),
        "{events}"
    );
}

/// Seen with a sensor unplugged for 5 s: `events.csv` had `source-lost` and `source-back` at
/// the same time, the last sample's before the loss (an outage of 0 s on the session's clock).
/// The return is stamped with the first sample after it.
#[test]
fn source_back_is_stamped_when_the_samples_come_back() {
    let _ptys = pty::exclusive();
    let tmp = tempfile::tempdir().unwrap();
    let link = tmp.path().join("ttyFLUX1");
    let dir = tmp.path().join("s");
    let (mut master, slave) = plug_in(&link);
    let source = format!("serial:{}?baud=115200", link.display());
    let (mut child, mut out) = spawn_record(source, "generic", &dir, &tmp.path().join("data"));
    until(&mut out, "the start", |l| l.starts_with("recording"));
    let first = readings(0..600);
    pty::send_paced(&mut master, &first, 400.0, 50.0);
    until(&mut out, "the first part", |l| {
        samples_in(l).is_some_and(|n| n >= 599)
    });
    let away = std::time::Duration::from_secs(2);
    let (mut master, slave) = unplug_and_replug((master, slave), &link, &mut out, away);
    pty::send_paced(&mut master, &readings(600..1200), 400.0, 50.0);
    until(&mut out, "the second part", |l| {
        samples_in(l).is_some_and(|n| n >= 1199)
    });
    kill("-INT", child.id());
    until(&mut out, "the summary", |l| l.starts_with("done"));
    assert!(child.wait().unwrap().success());
    drop(master);
    drop(slave);

    let events = std::fs::read_to_string(dir.join("events.csv")).unwrap();
    let at = |kind: &str| -> f64 {
        events
            .lines()
            .find(|l| l.split(',').nth(1) == Some(kind))
            .and_then(|l| l.split(',').next()?.parse().ok())
            .unwrap_or_else(|| panic!("no {kind} in {events}"))
    };
    let got = read_session_samples(&dir).unwrap();
    let after = got
        .samples
        .iter()
        .map(|s| s.t)
        .find(|t| *t > at("source-lost") + 1.0)
        .expect("samples after the return");
    assert!(
        at("source-back") - at("source-lost") > 1.5,
        "the outage lasted over 2 s: {events}"
    );
    assert_eq!(at("source-back"), after, "{events}");
}

/// `t,x,y,z` lines at `rate_hz` whose own times run from `t0_s`.
fn timed_readings(range: std::ops::Range<usize>, t0_s: f64, rate_hz: f64) -> Vec<String> {
    range
        .enumerate()
        .map(|(i, k)| {
            format!(
                "{:.3},{:.6},-20000.125000,{:.6}\n",
                t0_s + i as f64 / rate_hz,
                40_000.0 + k as f64 * 0.001_001,
                0.5 * k as f64
            )
        })
        .collect()
}

/// Seen on main: a sensor that sends its own `t`, power-cycled mid-walk (unplugged, plugged
/// back in: its clock starts again at 0), made samples.csv run backwards (206.985 → 1.385) and
/// `map SESSION` merge the strips; nothing said the clock went back. The rows go on on the
/// session's clock after the outage, the offset is a `clock-restarted` event (the sensor's
/// times are recoverable) and the run says "sensor clock restarted".
#[test]
fn a_sensor_clock_that_restarts_after_a_replug_keeps_one_increasing_time_base() {
    let _ptys = pty::exclusive();
    let tmp = tempfile::tempdir().unwrap();
    let link = tmp.path().join("ttyFLUX1");
    let dir = tmp.path().join("s");
    let (mut master, slave) = plug_in(&link);
    let source = format!("serial:{}?baud=115200", link.display());
    let (mut child, mut out) = spawn_record(source, "generic", &dir, &tmp.path().join("data"));
    until(&mut out, "the start", |l| l.starts_with("recording"));
    // Each part begins with an empty line: the first line after the port opens may be taken as
    // the rest of one begun before (when its bytes were waiting), and costs only itself.
    pty::send_paced(
        &mut master,
        &after_an_empty_line(timed_readings(0..400, 40.0, 200.0)),
        400.0,
        50.0,
    );
    until(&mut out, "the first part", |l| {
        samples_in(l).is_some_and(|n| n >= 400)
    });
    let away = std::time::Duration::from_secs(1);
    let (mut master, slave) = unplug_and_replug((master, slave), &link, &mut out, away);
    pty::send_paced(
        &mut master,
        &after_an_empty_line(timed_readings(400..800, 1.0, 200.0)),
        400.0,
        50.0,
    );
    let mut said = Vec::new();
    until(&mut out, "the second part", |l| {
        said.push(l.to_string());
        samples_in(l).is_some_and(|n| n >= 800)
    });
    kill("-INT", child.id());
    until(&mut out, "the summary", |l| l.starts_with("done"));
    assert!(child.wait().unwrap().success());
    drop(master);
    drop(slave);
    let restart_said = said
        .iter()
        .find(|l| l.contains("sensor clock restarted"))
        .unwrap_or_else(|| panic!("nothing said the clock went back: {said:?}"));
    assert!(
        restart_said.contains("41.995") && restart_said.contains(" 1 s"),
        "{restart_said}"
    );

    let got = read_session_samples(&dir).unwrap();
    let t: Vec<f64> = got.samples.iter().map(|s| s.t).collect();
    assert_eq!(t.len(), 800);
    assert!(
        t.windows(2).all(|w| w[1] > w[0]),
        "samples.csv runs backwards: {:?}",
        t.windows(2).find(|w| w[1] <= w[0])
    );
    // Placed after the outage (over 1 s of wall time), not straight after the last row.
    assert!(t[400] - t[399] > 1.0, "{} then {}", t[399], t[400]);
    let events = crate::support::session::events(&dir);
    let restarted: Vec<_> = events
        .iter()
        .filter(|(_, kind, _)| kind == "clock-restarted")
        .collect();
    assert_eq!(restarted.len(), 1, "{events:?}");
    let (at, _, detail) = restarted[0];
    assert_eq!(*at, t[400], "{detail}");
    let offset: f64 = detail
        .split_whitespace()
        .find_map(|w| w.strip_prefix("offset_s="))
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no offset in {detail}"));
    assert!(detail.contains("sensor_t_s=1 "), "{detail}");
    // The sensor's own times are recoverable: t - offset.
    assert!(
        (t[401] - offset - 1.005).abs() < 1e-3,
        "{} {offset}",
        t[401]
    );
}
