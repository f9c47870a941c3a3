//! `fluxmap record --gnss SPEC`: a receiver on a pseudo-terminal beside a sensor on another,
//! a receiver over TCP beside the simulator (killed with SIGKILL mid-record, then resumed), and
//! the public dashcam log replayed at its own pace.

use crate::support::cmd::{record, signal};
use crate::support::gnss::{
    dashcam_log, nmea_epochs, nmea_text, nmea_with_rejects, session_positions, sim_frame,
};
use crate::support::pty::{self, plug_in};
use fluxmap::io::gnss::{logged_speeds_m_s, nmea};
use fluxmap::io::session::{SessionMeta, read_session_samples};
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

fn meta(dir: &Path) -> SessionMeta {
    SessionMeta::read(dir).unwrap()
}

/// The GNSS rows of a session's `rejects.csv`.
fn gnss_rejects(dir: &Path) -> Vec<String> {
    std::fs::read_to_string(dir.join("rejects.csv"))
        .unwrap()
        .lines()
        .filter(|l| l.contains("gnss line "))
        .map(String::from)
        .collect()
}

/// Waits until the child printed a line starting with `what` (the output is drained after).
fn wait_for_line(child: &mut std::process::Child, what: &str) {
    let out = child.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(out).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let until = Instant::now() + Duration::from_secs(30);
    while Instant::now() < until {
        if let Ok(l) = rx.recv_timeout(Duration::from_millis(100))
            && l.starts_with(what)
        {
            // Keep draining so the child never blocks on a full pipe.
            std::thread::spawn(move || while rx.recv().is_ok() {});
            return;
        }
    }
    panic!("no line starting '{what}'");
}

#[test]
fn a_receiver_on_a_pty_beside_a_sensor_on_a_pty() {
    let _ptys = pty::exclusive();
    let tmp = tempfile::tempdir().unwrap();
    let (mag_link, gnss_link) = (tmp.path().join("ttyMAG"), tmp.path().join("ttyGNSS"));
    let (mut mag, _mag_slave) = plug_in(&mag_link);
    let (mut gnss, _gnss_slave) = plug_in(&gnss_link);
    let dir = tmp.path().join("s");
    let mut child = record(
        format!("serial:{}?baud=115200", mag_link.display()),
        "generic",
        &dir,
        &tmp.path().join("data"),
    )
    .args([
        "--gnss",
        &format!("serial:{}?baud=38400", gnss_link.display()),
    ])
    .args(["--antenna-offset-m", "0.8,-0.1", "--gnss-latency-s", "0.05"])
    .stdout(Stdio::piped())
    .spawn()
    .unwrap();
    wait_for_line(&mut child, "recording GNSS");
    std::thread::sleep(Duration::from_millis(300));
    // 4 s: the sensor at 100 Hz, the receiver at 5 Hz, sent together; one corrupted sentence
    // and one line of junk among them.
    let epochs = nmea_epochs(20, 5.0, 36_000.0);
    let start = Instant::now();
    let mut sent_fixes = 0;
    // Every byte sent to the receiver's pty, as gnss.nmea must keep it.
    let mut sent: Vec<u8> = Vec::new();
    let mut send = |gnss: &mut _, bytes: &[u8]| {
        pty::write_all(gnss, bytes);
        sent.extend_from_slice(bytes);
    };
    for k in 0..400usize {
        let due = start + Duration::from_millis(10 * k as u64);
        if let Some(w) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(w);
        }
        pty::write_all(
            &mut mag,
            format!(
                "{:.3},-20000.5,{:.2}\n",
                40_000.0 + k as f64,
                0.5 * k as f64
            )
            .as_bytes(),
        );
        if k % 20 == 0 {
            let mut e = epochs[k / 20].clone();
            if k == 100 {
                e = e.replacen("GNGGA,", "GNGGA,9", 1);
                send(&mut gnss, b"\x00\x07 noise on the line\r\n");
            } else {
                sent_fixes += 1;
            }
            if k == 200 {
                // Sentences fluxmap does not use, and a binary message between them.
                let gsv = nmea::with_checksum("GPGSV,1,1,01,05,40,083,46") + "\r\n";
                let txt = nmea::with_checksum("GNTXT,01,01,02,ANTSTATUS=OK") + "\r\n";
                send(&mut gnss, gsv.as_bytes());
                send(&mut gnss, txt.as_bytes());
                send(&mut gnss, b"\xb5\x62\x01\x07 binary\r\n");
            }
            send(&mut gnss, e.as_bytes());
        }
    }
    std::thread::sleep(Duration::from_millis(500));
    assert!(signal("-INT", child.id()));
    assert!(child.wait().unwrap().success());

    let fixes = session_positions(&dir);
    // The corrupted GGA's epoch still has its RMC: every epoch is a fix, the bad GGA a reject.
    assert_eq!(fixes.len(), 20, "{fixes:?}");
    assert_eq!(sent_fixes, 19);
    let rejects = gnss_rejects(&dir);
    assert_eq!(rejects.len(), 3, "{rejects:?}");
    // A binary byte is kept as \xNN (it was U+FFFD, the byte lost).
    assert!(
        rejects
            .iter()
            .any(|r| r.contains("\\xB5b\\x01\\x07 binary")),
        "{rejects:?}"
    );
    // Everything the receiver sent is in the session, byte for byte (GSV and TXT too, which
    // make no fix and no reject).
    let raw = std::fs::read(dir.join("gnss.nmea")).expect("gnss.nmea");
    assert!(
        raw == sent,
        "gnss.nmea: {} bytes, {} sent",
        raw.len(),
        sent.len()
    );
    assert!(
        rejects.iter().any(|r| r.contains("checksum mismatch")),
        "{rejects:?}"
    );
    assert!(
        rejects.iter().any(|r| r.contains("noise on the line")),
        "{rejects:?}"
    );
    // On the sensor's clock: the first fix came with the first reading.
    let samples = read_session_samples(&dir).unwrap().samples;
    assert!(samples.len() >= 390, "{}", samples.len());
    let gap = (fixes[0].t - samples[0].t).abs();
    eprintln!(
        "pty: first fix {:.3} s, first sample {:.3} s",
        fixes[0].t, samples[0].t
    );
    assert!(
        gap < 0.3,
        "first fix at {}, first sample at {}",
        fixes[0].t,
        samples[0].t
    );
    let steps: Vec<f64> = fixes.windows(2).map(|w| w[1].t - w[0].t).collect();
    assert!(steps.iter().all(|s| (s - 0.2).abs() < 0.1), "{steps:?}");
    let g = meta(&dir).gnss.expect("[gnss]");
    assert!(g.source.contains("ttyGNSS"));
    assert_eq!(
        (g.antenna_offset_along_m, g.antenna_offset_across_m),
        (0.8, -0.1)
    );
    assert_eq!(g.latency_s, 0.05);
    assert_eq!((g.zone.as_deref(), g.epsg), (Some("33N"), Some(32633)));
    assert_eq!((g.fixes, g.rejects), (20, 3));
}

/// A TCP server that sends `epochs` one every `every`, then holds the connection open.
fn serve_nmea(epochs: Vec<String>, every: Duration) -> (String, std::thread::JoinHandle<()>) {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap().to_string();
    listener.set_nonblocking(true).unwrap();
    let h = std::thread::spawn(move || {
        // Gives up after a while: a test that fails never hangs on its server.
        let until = Instant::now() + Duration::from_secs(20);
        let mut c = loop {
            match listener.accept() {
                Ok((c, _)) => break c,
                Err(_) if Instant::now() < until => std::thread::sleep(Duration::from_millis(20)),
                Err(_) => return,
            }
        };
        let _ = c.set_nonblocking(false);
        for e in epochs {
            if c.write_all(e.as_bytes()).is_err() {
                return;
            }
            std::thread::sleep(every);
        }
        std::thread::sleep(Duration::from_secs(1));
    });
    (addr, h)
}

#[test]
fn a_receiver_over_tcp_survives_sigkill_and_a_resume_appends() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("s");
    let data = tmp.path().join("data");
    let (addr, server) = serve_nmea(nmea_epochs(100, 10.0, 50_000.0), Duration::from_millis(50));
    let mut child = record("sim", "generic", &dir, &data)
        .args(["--gnss", &format!("tcp:{addr}"), "--speed-up", "1"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_line(&mut child, "recording GNSS");
    // Killed mid-stream: 2.5 s of the 5 s the server sends.
    std::thread::sleep(Duration::from_millis(2500));
    assert!(signal("-KILL", child.id()));
    let _ = child.wait();
    let _ = server.join();
    let fixes = session_positions(&dir);
    eprintln!(
        "tcp: {} fixes in positions.csv after SIGKILL at 2.5 s",
        fixes.len()
    );
    // About 2.5 s / 50 ms of epochs were sent (less the start); at most a second is lost.
    assert!(fixes.len() >= 20, "{}", fixes.len());
    assert!(
        fixes
            .windows(2)
            .all(|w| w[1].t >= w[0].t && w[1].utc_s > w[0].utc_s)
    );

    // Resumed: the receiver named in session.toml, positions appended after the crash's.
    let (addr2, server2) = serve_nmea(nmea_epochs(10, 10.0, 60_000.0), Duration::from_millis(50));
    let toml_path = dir.join("session.toml");
    let text = std::fs::read_to_string(&toml_path).unwrap();
    std::fs::write(&toml_path, text.replace(&addr, &addr2)).unwrap();
    let o = crate::support::cmd::fluxmap(["record", "--resume"])
        .arg(&dir)
        .arg("--data-dir")
        .arg(&data)
        // The server's 10 epochs take 0.5 s; the rest is room for a loaded machine's start
        // (a 1.5 s run lost the last epochs once under load).
        .args(["--duration", "4", "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let _ = server2.join();
    let after = session_positions(&dir);
    assert_eq!(
        after.len(),
        fixes.len() + 10,
        "{} then {}",
        fixes.len(),
        after.len()
    );
    let text = std::fs::read_to_string(dir.join("positions.csv")).unwrap();
    assert_eq!(text.matches("t,utc_s").count(), 1);
    // The resumed run's clock goes on after the crash's.
    assert!(after[fixes.len()].t > fixes[fixes.len() - 1].t);
    assert_eq!(meta(&dir).gnss.unwrap().fixes as usize, after.len());
}

/// Seen: `record --gnss file:LOG` (no `?realtime`) read the log at once and stamped every fix
/// at t ≈ 0.0016 s; the session's positions were useless and nothing said so.
#[test]
fn a_log_without_realtime_is_refused_and_nothing_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("s");
    let spec = format!("file:{}", dashcam_log().display());
    let o = record("sim", "generic", &dir, &tmp.path().join("data"))
        .args(["--gnss", &spec, "--duration", "2", "--quiet"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("?realtime") && err.contains("--gnss file:"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(!dir.exists(), "a refused run wrote {}", dir.display());
}

/// Seen: `--speed-up 10` beside a real receiver: the simulated samples ran ten times the wall
/// clock, the receiver's fixes came on it, and the session's positions lay on another clock
/// than its samples. Refused unless every source is simulated, naming the flag and why; with
/// the simulated receiver (or at 1×) it runs.
#[test]
fn speed_up_beside_a_real_receiver_is_refused_naming_the_flag() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    for (sensor, gnss, why) in [
        ("sim", Some("tcp:127.0.0.1:9"), "--gnss tcp:127.0.0.1:9"),
        (
            "serial:/dev/fluxmap-no-such-tty",
            None,
            "the sensor serial:",
        ),
    ] {
        let dir = tmp.path().join("s");
        let mut cmd = record(sensor, "generic", &dir, &data);
        cmd.args(["--speed-up", "10", "--duration", "1", "--quiet"]);
        if let Some(g) = gnss {
            cmd.args(["--gnss", g]);
        }
        let o = cmd.output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{sensor} {gnss:?}: {err}");
        assert!(
            err.contains("--speed-up 10") && err.contains(why) && err.contains("clock"),
            "{err}"
        );
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(!dir.exists(), "a refused run wrote {}", dir.display());
    }
    let dir = tmp.path().join("ok");
    let o = record("sim", "generic", &dir, &data)
        .args([
            "--gnss",
            "sim",
            "--speed-up",
            "10",
            "--duration",
            "1",
            "--quiet",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn the_dashcam_log_replays_at_its_own_pace() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("s");
    let spec = format!("file:{}?realtime", dashcam_log().display());
    let o = record("sim", "generic", &dir, &tmp.path().join("data"))
        .args(["--gnss", &spec, "--duration", "4.5", "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let fixes = session_positions(&dir);
    // Cut short: 4.5 s of the log's 61, one fix a second.
    assert!((4..=6).contains(&fixes.len()), "{}", fixes.len());
    // Each row carries the receiver's date (its RMC's, 11 April 2016), not the computer's.
    let rows = std::fs::read_to_string(dir.join("positions.csv")).unwrap();
    assert!(
        rows.lines().skip(1).all(|r| r.ends_with(",2016-04-11")),
        "{rows}"
    );
    // Every line a fix's sentence or a kept reject: the camera's own $GSENSORD lines (no
    // checksum), never a bad checksum.
    let rejects = gnss_rejects(&dir);
    assert!(!rejects.is_empty());
    assert!(
        rejects
            .iter()
            .all(|r| r.contains("GSENSORD") && r.contains("no checksum")),
        "{rejects:?}"
    );
    // Paced by the log's UTC: arrivals a second apart as its fixes are.
    for w in fixes.windows(2) {
        let (dt, dutc) = (w[1].t - w[0].t, w[1].utc_s.unwrap() - w[0].utc_s.unwrap());
        assert!((dt - dutc).abs() < 0.15, "{dt} vs {dutc}");
    }
    // The speed from the positions recorded matches the log's own speed over ground.
    let log = std::fs::read_to_string(dashcam_log()).unwrap();
    let sog: Vec<(f64, f64)> = logged_speeds_m_s(&log)
        .into_iter()
        .filter_map(|(t, v)| Some((t?, v)))
        .collect();
    for w in fixes.windows(2) {
        let dt = w[1].utc_s.unwrap() - w[0].utc_s.unwrap();
        let v = (w[1].x_m - w[0].x_m).hypot(w[1].y_m - w[0].y_m) / dt;
        let at = |u: f64| sog.iter().find(|(t, _)| (t - u).abs() < 1e-6).map(|x| x.1);
        let logged = 0.5 * (at(w[0].utc_s.unwrap()).unwrap() + at(w[1].utc_s.unwrap()).unwrap());
        eprintln!("dashcam replay: {v:.3} m/s by positions, {logged:.3} m/s logged");
        assert!((v - logged).abs() / logged <= 0.05, "{v} vs {logged}");
    }
    let _ = nmea::TALKERS;
}

/// Seen: the rejects of a receiver's bad lines went into `rejects.csv` before the reject of
/// the epoch they came in (known only when the next epoch begins): out of the order of their
/// lines. Every reject is written in line order, with its reason.
#[test]
fn gnss_rejects_are_written_in_the_order_of_their_lines() {
    let tmp = tempfile::tempdir().unwrap();
    let (text, want) = nmea_with_rejects();
    let log = tmp.path().join("bad.nmea");
    std::fs::write(&log, &text).unwrap();
    let dir = tmp.path().join("s");
    let spec = format!("file:{}?realtime", log.display());
    let o = record("sim", "generic", &dir, &tmp.path().join("data"))
        .args(["--gnss", &spec, "--duration", "2.5", "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rejects = gnss_rejects(&dir);
    let line_of = |r: &String| -> u64 {
        let rest = &r[r.find("gnss line ").expect("a gnss reject") + 10..];
        rest[..rest.find(':').expect("its line")].parse().unwrap()
    };
    assert_eq!(
        rejects.iter().map(line_of).collect::<Vec<_>>(),
        want.iter().map(|w| w.0).collect::<Vec<_>>(),
        "{rejects:#?}"
    );
    for (r, (_, why)) in rejects.iter().zip(&want) {
        assert!(r.contains(why), "{why}: {r}");
    }
    // Epochs 0, 2, 4 and 5 are fixes; the others are their rejects.
    assert_eq!(session_positions(&dir).len(), 4);
    assert_eq!(meta(&dir).gnss.unwrap().rejects, want.len() as u64);
}

/// Seen: a receiver whose first fix was a glitch 10 km off laid the session's frame on it (the
/// map later screened that fix and kept the frame), and its nine good fixes after it were
/// refused as jumps. The first fix waits for the next to confirm it: the glitch is a reject,
/// the frame is laid on the first good fix, and `[gnss]` says what it was laid on.
#[test]
fn a_first_fix_that_is_a_glitch_lays_no_frame_and_costs_no_good_fix() {
    use fluxmap::survey::gnss_track::{Fix, FixQuality};
    let tmp = tempfile::tempdir().unwrap();
    let f = sim_frame();
    let fixes: Vec<Fix> = (0..12)
        .map(|k| {
            let dt = f64::from(k) / 5.0;
            let (x, y) = if k == 0 {
                (1.0, 10_001.0)
            } else {
                (1.0, 1.0 + dt)
            };
            let (lat_deg, lon_deg) = f.to_latlon(x, y);
            Fix {
                t: dt,
                utc_s: Some(36_000.0 + dt),
                lat_deg,
                lon_deg,
                x_m: x,
                y_m: y,
                quality: FixQuality::RtkFixed,
                hdop: Some(0.7),
                sigma_m: Some(0.02),
            }
        })
        .collect();
    let log = tmp.path().join("glitch-first.nmea");
    std::fs::write(&log, nmea_text(&fixes)).unwrap();
    let dir = tmp.path().join("s");
    let spec = format!("file:{}?realtime", log.display());
    let o = record("sim", "generic", &dir, &tmp.path().join("data"))
        .args(["--gnss", &spec, "--duration", "3.5", "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(session_positions(&dir).len(), 11);
    let rejects = gnss_rejects(&dir);
    assert_eq!(rejects.len(), 1, "{rejects:?}");
    assert!(
        rejects[0].contains("gnss line 1: not confirmed by the fix after it"),
        "{rejects:?}"
    );
    let g = meta(&dir).gnss.unwrap();
    let good = f.to_latlon(1.0, 1.2);
    let want = fluxmap::survey::geo::LocalFrame::about(good.0, good.1).unwrap();
    assert_eq!(g.origin_n_m, Some(want.origin_n_m), "{g:?}");
    assert_eq!(g.origin_e_m, Some(want.origin_e_m), "{g:?}");
    assert!(
        g.frame_laid_on
            .as_deref()
            .is_some_and(|s| s.contains("first fix confirmed by the fix after it")),
        "{g:?}"
    );
}

/// Seen (an attacker's inputs): a negative latency, an antenna 1000 km from the sensor and
/// non-finite values were taken as given. Each is refused with one line naming its flag, and
/// nothing is written (no session directory).
#[test]
fn impossible_offsets_and_latencies_are_refused_naming_the_flag() {
    let tmp = tempfile::tempdir().unwrap();
    let bad: &[(&str, &str)] = &[
        ("--gnss-latency-s", "-0.5"),
        ("--gnss-latency-s", "nan"),
        ("--gnss-latency-s", "inf"),
        ("--gnss-latency-s", "11"),
        ("--antenna-offset-m", "1e6,0"),
        ("--antenna-offset-m", "0,-10.5"),
        ("--antenna-offset-m", "nan,1"),
        ("--antenna-offset-m", "0.5,inf"),
    ];
    for (i, (flag, value)) in bad.iter().enumerate() {
        let dir = tmp.path().join(format!("s{i}"));
        let o = record("sim", "mag649", &dir, &tmp.path().join("data"))
            .args(["--gnss", "sim", "--duration", "1", "--quiet", flag, value])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{flag} {value} taken: {err}");
        let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
        assert!(
            lines.len() == 1 && lines[0].contains(flag),
            "{flag} {value}: {err}"
        );
        assert!(!dir.exists(), "{flag} {value}: a session was written");
    }
    // The limits themselves are taken.
    let dir = tmp.path().join("ok");
    let o = record("sim", "mag649", &dir, &tmp.path().join("data"))
        .args(["--gnss", "sim", "--duration", "0.5", "--quiet"])
        .args(["--gnss-latency-s", "0", "--antenna-offset-m", "-10,10"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Seen: a receiver's log of GGA alone (no RMC, so no date in it) replayed by `record
/// --gnss file:LOG?realtime` got this computer's date in every row of `positions.csv`: a
/// date the log never said, which the day checks then trusted. A replayed log's fix without a
/// date of its own is written undated (the column empty), and the file reads back.
#[test]
fn an_undated_log_replayed_leaves_the_date_unknown() {
    let tmp = tempfile::tempdir().unwrap();
    let gga_only: String = nmea_epochs(40, 5.0, 36_000.0)
        .iter()
        .flat_map(|epoch| epoch.split_inclusive('\n'))
        .filter(|s| s.get(3..6) == Some("GGA"))
        .collect();
    assert!(!gga_only.contains("RMC") && gga_only.contains("GGA"));
    let log = tmp.path().join("gga.nmea");
    std::fs::write(&log, &gga_only).unwrap();
    let dir = tmp.path().join("s");
    let spec = format!("file:{}?realtime", log.display());
    let o = record("sim", "generic", &dir, &tmp.path().join("data"))
        .args(["--gnss", &spec, "--duration", "2.5", "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = std::fs::read_to_string(dir.join("positions.csv")).unwrap();
    let data: Vec<&str> = rows.lines().skip(1).collect();
    assert!(data.len() >= 5, "{rows}");
    // The eleventh column, the date, is there and empty: unknown, not the computer's.
    assert!(
        data.iter()
            .all(|r| r.split(',').count() == 11 && r.ends_with(',')),
        "{rows}"
    );
    // Read back, every row.
    assert_eq!(session_positions(&dir).len(), data.len());
}
