//! Issue 10's cases 4–11, each as a surveyor met it: a torn first line, a BOM, a torn last line,
//! a profile that cannot be a correction, a time outlier, endless or odd inputs, serial names
//! that collide. Each failed (lost data, aborted or gave a wrong number) before it was mended.

use crate::support::site::profile_body;
use crate::support::site::{Site, assert_no_crash, s, stderr};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

#[test]
fn case6_a_bom_gives_the_same_calibration_as_the_file_without_it() {
    let site = Site::new();
    let plain = site.spin("plain.csv");
    let bom = site.path("bom.csv");
    let mut bytes = b"\xEF\xBB\xBF".to_vec();
    bytes.extend(std::fs::read(&plain).unwrap());
    std::fs::write(&bom, bytes).unwrap();
    let (a, b) = (site.path("a.toml"), site.path("b.toml"));
    site.ok(&["calibrate", s(&plain), "--sensor", "mag649", "-o", s(&a)]);
    let o = site.ok(&["calibrate", s(&bom), "--sensor", "mag649", "-o", s(&b)]);
    assert_eq!(profile_body(&a), profile_body(&b), "{}", stderr(&o));
}

#[test]
fn case7_a_torn_last_line_is_reported_and_left_out() {
    let site = Site::new();
    let (spin, cal) = site.spin_and_calibration();
    let mut text = std::fs::read_to_string(&spin).unwrap();
    text.push_str("60.01,-12.5,2"); // cut mid-number, no newline: a file still being written
    let torn = site.path("torn.csv");
    std::fs::write(&torn, &text).unwrap();
    let whole = site.ok(&[
        "evaluate",
        "--calibration",
        s(&cal),
        s(&spin),
        "--sensor",
        "mag649",
        "--json",
    ]);
    let cut = site.ok(&[
        "evaluate",
        "--calibration",
        s(&cal),
        s(&torn),
        "--sensor",
        "mag649",
        "--json",
    ]);
    // The figures, without the file's name (which differs: spin.csv, torn.csv).
    let figures = |o: &Output| {
        let mut v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        for r in v.as_array_mut().into_iter().flatten() {
            r.as_object_mut().map(|m| m.remove("file"));
        }
        v
    };
    assert_eq!(
        figures(&whole),
        figures(&cut),
        "the torn line changed the figures"
    );
    assert!(
        stderr(&cut).contains("incomplete last line"),
        "{}",
        stderr(&cut)
    );
    let out = site.path("applied.csv");
    let o = site.ok(&site.apply_args(&cal, &torn, &out));
    assert!(
        stderr(&o).contains("incomplete last line"),
        "{}",
        stderr(&o)
    );
    let rows = std::fs::read_to_string(&out).unwrap().lines().count();
    assert_eq!(rows, 6001, "header and the 6,000 whole rows");
}

/// `cal` with its matrix replaced by `matrix` (TOML text).
fn with_matrix(site: &Site, cal: &Path, name: &str, matrix: &str) -> PathBuf {
    let text = std::fs::read_to_string(cal).unwrap();
    let start = text.find("matrix = [").unwrap();
    let end = start + text[start..].find("\n]\n").unwrap() + 3;
    let p = site.path(name);
    std::fs::write(
        &p,
        format!("{}matrix = {matrix}\n{}", &text[..start], &text[end..]),
    )
    .unwrap();
    p
}

#[test]
fn case8_a_profile_that_cannot_be_a_correction_is_refused_on_load() {
    let site = Site::new();
    let (spin, cal) = site.spin_and_calibration();
    let cases = [
        (
            "zero",
            "[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]",
        ),
        (
            "rank1",
            "[[1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0]]",
        ),
        (
            "four",
            "[[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]",
        ),
        (
            "huge",
            "[[1e308, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]",
        ),
    ];
    for (name, matrix) in cases {
        let bad = with_matrix(&site, &cal, &format!("{name}.toml"), matrix);
        let o = site.run(&[
            "evaluate",
            "--calibration",
            s(&bad),
            s(&spin),
            "--sensor",
            "mag649",
        ]);
        assert_no_crash(&o, name);
        assert!(
            !o.status.success(),
            "{name}: a bad matrix was accepted: {}",
            String::from_utf8_lossy(&o.stdout)
        );
        assert!(stderr(&o).contains("matrix"), "{name}: {}", stderr(&o));
        let out = site.path(&format!("{name}.csv"));
        let o = site.run(&[
            "apply",
            "--calibration",
            s(&bad),
            s(&spin),
            "--sensor",
            "mag649",
            "-o",
            s(&out),
        ]);
        assert!(!o.status.success(), "{name}: apply accepted it");
        assert!(!out.exists(), "{name}: a refused run wrote its output");
    }
}

#[test]
fn case8_a_reading_that_overflows_is_an_error_naming_the_row() {
    let site = Site::new();
    let (spin, cal) = site.spin_and_calibration();
    let mut lines: Vec<String> = std::fs::read_to_string(&spin)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    lines[101] = "1.0,1e308,1e308,1e308".into();
    let wild = site.path("wild.csv");
    std::fs::write(&wild, lines.join("\n") + "\n").unwrap();
    let out = site.path("out.csv");
    let o = site.run(&site.apply_args(&cal, &wild, &out));
    assert_no_crash(&o, "apply 1e308");
    let written = std::fs::read_to_string(&out).unwrap_or_default();
    assert!(
        !written.contains("inf") && !written.contains("NaN"),
        "a non-finite value was written"
    );
    // Refused, naming the row (line 102: the header is line 1), and nothing written.
    assert!(
        !o.status.success() && stderr(&o).contains(":102:"),
        "{}",
        stderr(&o)
    );
}

/// `survey` with the time of data row `row` (1-based after the header) set to `t`.
fn with_time(site: &Site, survey: &Path, row: usize, t: &str) -> PathBuf {
    let mut lines: Vec<String> = std::fs::read_to_string(survey)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    let rest: Vec<&str> = lines[row].splitn(2, ',').collect();
    lines[row] = format!("{t},{}", rest[1]);
    let p = site.path(&format!("t{row}_{t}.csv"));
    std::fs::write(&p, lines.join("\n") + "\n").unwrap();
    p
}

#[test]
fn case9_a_time_outlier_never_aborts_the_map_nor_stretches_its_grid() {
    let site = Site::new();
    let (_spin, cal) = site.spin_and_calibration();
    let survey = site.survey("survey.csv");
    for t in ["1e4", "1e6", "1e15", "-1e15", "NaN"] {
        let bad = with_time(&site, &survey, 500, t);
        for destagger in [false, true] {
            let mut args = site.map_args(&bad, &cal, &["--json"]);
            if destagger {
                args.push("--destagger");
            }
            let started = Instant::now();
            let o = site.run(&args);
            let what = format!("t = {t}, destagger {destagger}");
            assert_no_crash(&o, &what);
            assert!(
                started.elapsed() < Duration::from_secs(20),
                "{what}: {:?}",
                started.elapsed()
            );
            let err = stderr(&o);
            assert!(
                err.contains("501") || err.contains("line 501"),
                "{what}: the row is not named: {err}"
            );
            if o.status.success() {
                let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
                // `map --json` reports `grid.filled_pct` (percent).
                let f = report["grid"]["filled_pct"]
                    .as_f64()
                    .map(|p| p / 100.0)
                    .unwrap_or_else(|| panic!("{what}: no grid.filled_pct in the report"));
                assert!(f > 0.2, "{what}: a grid stretched to {f} filled");
            }
        }
    }
}

#[test]
fn case9_a_labview_delta_x_that_gives_no_rate_is_refused() {
    let site = Site::new();
    for dx in ["1e-320", "inf", "0"] {
        let lvm = site.path(&format!("dx_{dx}.lvm"));
        let mut text = format!(
            "LabVIEW Measurement\nWriter_Version\t2\nSeparator\tTab\n***End_of_Header***\n\nChannels\t3\nSamples\t1000\tMarkers\t0\nDelta_X\t{dx}\t{dx}\t{dx}\n***End_of_Header***\nX_Value\tx\ty\tz\n"
        );
        for i in 0..1000 {
            let a = i as f64 * 0.05;
            text.push_str(&format!(
                "\t{}\t{}\t{}\n",
                45000.0 * a.cos(),
                45000.0 * a.sin(),
                100.0
            ));
        }
        std::fs::write(&lvm, text).unwrap();
        let out = site.path(&format!("dx_{dx}.toml"));
        let o = site.run(&["calibrate", s(&lvm), "--sensor", "mag649", "-o", s(&out)]);
        assert_no_crash(&o, dx);
        assert!(!o.status.success(), "Delta_X {dx} was accepted");
        assert!(stderr(&o).contains("Delta_X"), "{dx}: {}", stderr(&o));
        assert!(!out.exists());
    }
}

#[test]
fn case10_an_endless_input_is_refused_in_bounded_memory_and_time() {
    let site = Site::new();
    let out = site.path("cal.toml");
    let started = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_fluxmap"))
        .args([
            "calibrate",
            "/dev/zero",
            "--sensor",
            "mag649",
            "-o",
            s(&out),
        ])
        .env("FLUXMAP_DATA", site.path("data"))
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if started.elapsed() > Duration::from_secs(20) {
            let _ = child.kill();
            panic!("calibrate /dev/zero still running after 20 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let o = child.wait_with_output().unwrap();
    assert!(!status.success());
    assert!(!out.exists());
    assert!(stderr(&o).len() < 400, "{}", stderr(&o));
}

#[test]
fn case10_a_cr_only_file_does_not_echo_itself() {
    let site = Site::new();
    let spin = site.spin("spin.csv");
    let cr = site.path("cr.csv");
    let text = std::fs::read_to_string(&spin).unwrap().replace('\n', "\r");
    std::fs::write(&cr, &text).unwrap();
    let o = site.run(&[
        "calibrate",
        s(&cr),
        "--sensor",
        "mag649",
        "-o",
        s(&site.path("c.toml")),
    ]);
    assert_no_crash(&o, "CR-only");
    let err = stderr(&o);
    for line in err.lines() {
        assert!(
            line.chars().count() < 400,
            "an error line of {} chars",
            line.chars().count()
        );
    }
}

#[test]
fn case10_a_toml_error_never_prints_another_files_contents() {
    let site = Site::new();
    let spin = site.spin("spin.csv");
    let secret = site.path("shadow");
    std::fs::write(&secret, "root:$6$secrethash:19000:0:99999:7:::\n").unwrap();
    let link = site.path("cal.toml");
    std::os::unix::fs::symlink(&secret, &link).unwrap();
    let o = site.run(&[
        "evaluate",
        "--calibration",
        s(&link),
        s(&spin),
        "--sensor",
        "mag649",
    ]);
    assert!(!o.status.success());
    assert!(!stderr(&o).contains("secrethash"), "{}", stderr(&o));
}

#[test]
fn case10_an_os_error_is_said_once() {
    let site = Site::new();
    let o = site.run(&[
        "calibrate",
        s(&site.path("missing.csv")),
        "--sensor",
        "mag649",
        "-o",
        s(&site.path("c.toml")),
    ]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert_eq!(err.matches("os error 2").count(), 1, "{err}");
}

/// Opens `fifo` for reading without blocking (O_NONBLOCK) and drains it, so a writer blocked
/// in its open returns.
fn release_fifo_writer(fifo: &Path) {
    use std::io::Read;
    use std::os::unix::fs::OpenOptionsExt;
    const O_NONBLOCK: i32 = 0o4000;
    if let Ok(mut f) = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(O_NONBLOCK)
        .open(fifo)
    {
        let mut sink = Vec::new();
        for _ in 0..100 {
            match f.read_to_end(&mut sink) {
                Ok(_) => break,
                Err(_) => std::thread::sleep(Duration::from_millis(10)),
            }
        }
    }
}

#[test]
fn case10_a_fifo_source_is_read() {
    let site = Site::new();
    let fifo = site.path("feed");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let writer = {
        let fifo = fifo.clone();
        std::thread::spawn(move || {
            let mut text = String::new();
            for i in 0..500 {
                text.push_str(&format!(
                    "{},{},{},{}\n",
                    i as f64 * 0.01,
                    20000.0 + i as f64,
                    -3000.0,
                    40000.0
                ));
            }
            std::fs::write(fifo, text).unwrap();
        })
    };
    let session = site.path("session");
    let source = format!("file:{}", s(&fifo));
    let o = site.run(&[
        "record",
        "--source",
        &source,
        "--sensor",
        "generic",
        "--session-dir",
        s(&session),
        "--quiet",
    ]);
    // A run that never opened the FIFO would leave the writer blocked: open it once without
    // blocking so the writer always ends.
    release_fifo_writer(&fifo);
    writer.join().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let samples = std::fs::read_to_string(session.join("samples.csv")).unwrap();
    assert_eq!(samples.lines().count(), 501, "header and every line");
}

/// `first` then 3,000 good lines (`t,x,y,z` or, with `timed` false, `x,y,z`) recorded from a
/// `file:` source; returns the session directory.
fn record_after(site: &Site, first: &str, timed: bool, more: &[&str]) -> PathBuf {
    let feed = site.path("feed.csv");
    let mut text = format!("{first}\n");
    for i in 0..3000 {
        let xyz = format!("{},{},{}", 20000.0 + i as f64, -3000.0, 40000.0);
        match timed {
            true => text.push_str(&format!("{},{xyz}\n", i as f64 * 0.01)),
            false => text.push_str(&format!("{xyz}\n")),
        }
    }
    std::fs::write(&feed, &text).unwrap();
    let session = site.path("session");
    let source = format!("file:{}", s(&feed));
    let mut args = vec!["record", "--source", &source, "--sensor", "generic"];
    args.extend_from_slice(more);
    args.extend_from_slice(&["--session-dir", s(&session), "--quiet"]);
    site.ok(&args);
    session
}

fn rows_of(session: &Path) -> usize {
    let samples = std::fs::read_to_string(session.join("samples.csv")).unwrap();
    samples.lines().count()
}

#[test]
fn case4_a_torn_first_line_loses_nothing_after_it() {
    let site = Site::new();
    // A serial port opened mid-line.
    let session = record_after(&site, "3.2,-20000.5", true, &[]);
    assert_eq!(rows_of(&session), 3001, "header and all 3,000 good lines");
    let rejects = std::fs::read_to_string(session.join("rejects.csv")).unwrap();
    assert!(
        rejects.contains("3.2,-20000.5"),
        "the torn line is kept: {rejects}"
    );
}

#[test]
fn case4_one_stray_four_field_line_then_x_y_z_loses_nothing() {
    let site = Site::new();
    let session = record_after(&site, "1,2,3,4", false, &["--rate", "100"]);
    let rows = rows_of(&session);
    assert!(rows >= 3001, "all 3,000 x,y,z lines: {} rows", rows - 1);
}

#[test]
fn case11_serial_names_map_to_distinct_calibration_histories() {
    let site = Site::new();
    let spin = site.spin("spin.csv");
    let mut dirs = std::collections::BTreeSet::new();
    for serial in ["SN/1", "SN 1", "..", ".", "SN\n1"] {
        let out = site.path("c.toml");
        site.ok(&[
            "calibrate",
            s(&spin),
            "--sensor",
            "mag649",
            "--serial",
            serial,
            "--store",
            "-o",
            s(&out),
        ]);
    }
    let cal_root = site.path("data").join("calibrations");
    for e in std::fs::read_dir(&cal_root).unwrap() {
        dirs.insert(e.unwrap().file_name());
    }
    assert_eq!(dirs.len(), 5, "{dirs:?}");
    let long = "S".repeat(300);
    let out = site.path("long.toml");
    let o = site.run(&[
        "calibrate",
        s(&spin),
        "--sensor",
        "mag649",
        "--serial",
        &long,
        "--store",
        "-o",
        s(&out),
    ]);
    assert!(
        o.status.success() || !out.exists(),
        "a run that failed had written -o: {}",
        stderr(&o)
    );
}

#[test]
fn case9_a_time_outlier_in_a_spin_is_named_by_line() {
    let site = Site::new();
    let spin = site.spin("spin.csv");
    let bad = with_time(&site, &spin, 500, "1e15");
    let out = site.path("c.toml");
    let o = site.ok(&["calibrate", s(&bad), "--sensor", "mag649", "-o", s(&out)]);
    assert!(
        stderr(&o).contains(":501: time ") && stderr(&o).contains("jumps ahead"),
        "the wild stamp is not named: {}",
        stderr(&o)
    );
    let o = site.ok(&["calibrate", s(&spin), "--sensor", "mag649", "-o", s(&out)]);
    assert!(!stderr(&o).contains("time "), "{}", stderr(&o));
}

/// Seen: `fluxmap calibrate SESSION_DIR` (the directory `record` had just written) said only
/// "rec2: Is a directory (os error 21)". A directory given as a recording is refused naming
/// what to give instead (a session's samples are its `samples.csv`).
#[test]
fn a_directory_given_as_a_recording_names_the_file_to_give() {
    use crate::support::cmd::{run, stderr};
    let tmp = tempfile::tempdir().unwrap();
    let session = tmp.path().join("rec2");
    std::fs::create_dir(&session).unwrap();
    std::fs::write(session.join("samples.csv"), "t,x,y,z\n0,1,2,3\n").unwrap();
    let cal = tmp.path().join("cal.toml");
    let out = tmp.path().join("out.csv");
    let s = session.to_str().unwrap();
    for args in [
        vec![
            "calibrate",
            s,
            "--sensor",
            "generic",
            "-o",
            cal.to_str().unwrap(),
        ],
        vec!["evaluate", "--calibration", cal.to_str().unwrap(), s],
        vec![
            "apply",
            "--calibration",
            cal.to_str().unwrap(),
            s,
            "-o",
            out.to_str().unwrap(),
        ],
    ] {
        if args[0] != "calibrate" {
            let c = fluxmap::calib::Correction {
                matrix: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                offset_nt: [0.0; 3],
            };
            let cal_text =
                crate::support::fixtures::calibration("1", "2026-12-25T00:00:00Z", &c, 50_000.0)
                    .to_toml_string()
                    .unwrap();
            std::fs::write(&cal, cal_text).unwrap();
        }
        let o = run(&args);
        let err = stderr(&o);
        assert!(!o.status.success(), "{args:?}");
        assert!(
            err.contains("rec2: a directory, not a recording") && err.contains("rec2/samples.csv"),
            "{args:?}: {err}"
        );
        assert!(!err.contains("os error"), "{err}");
    }
}
