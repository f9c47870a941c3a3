//! `calibrate` and `evaluate` of a large file: read in steps (in bounded memory: `evaluate`
//! reads it three times, `calibrate` spools its samples and fits over passes of the spool),
//! they give what the whole read gives, bit for bit: the same profile, the same figures, every
//! refused row told with its line, the same refusals. A pipe is read whole.

use crate::support::cmd::run_within;
use crate::support::site::{Site, make_fifo, s, stderr, write_fifo_at_once};
use std::path::Path;
use std::process::Output;

/// 100 s at 3 kHz (300,000 rows, ~18 MB: several read steps, ten quality blocks, so the
/// pass over all cores has a seam) with 30 rows that are not numbers.
const SECONDS: u32 = 100;
const BAD_ROWS: usize = 30;

fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// `evaluate SPIN --calibration CAL --sensor mag649 MORE…` streamed, then with `--in-memory`.
fn evaluate_streamed_and_whole(
    site: &Site,
    spin: &Path,
    cal: &Path,
    more: &[&str],
) -> (Output, Output) {
    let run = |how: &[&str]| {
        let mut args = vec![
            "evaluate",
            s(spin),
            "--calibration",
            s(cal),
            "--sensor",
            "mag649",
        ];
        args.extend_from_slice(more);
        args.extend_from_slice(how);
        site.ok(&args)
    };
    (run(&[]), run(&["--in-memory"]))
}

/// `calibrate SPIN --sensor mag649 -o NAME HOW…`: the profile (less its time of making), the
/// report (the output's name as `cal.toml`) and what was said on stderr.
fn calibrated(site: &Site, spin: &Path, name: &str, how: &[&str]) -> (Vec<String>, String, String) {
    let out = site.path(name);
    let mut args = vec!["calibrate", s(spin), "--sensor", "mag649", "-o", s(&out)];
    args.extend_from_slice(how);
    let o = site.ok(&args);
    (
        profile_lines(&out),
        stdout(&o).replace(name, "cal.toml"),
        stderr(&o),
    )
}

/// Rewrites the data rows of `spin` (line numbers 1-based, the header is line 1): `row` gets
/// each row's line, time and the fields after it, and gives the row's new text (None: the
/// row as it was).
fn rewrite_rows(spin: &Path, row: impl Fn(usize, f64, &str) -> Option<String>) {
    let text = std::fs::read_to_string(spin).unwrap();
    let mut out = String::new();
    for (k, l) in text.lines().enumerate() {
        let new = match l.split_once(',') {
            Some((t, rest)) if k > 0 => row(k + 1, t.parse().unwrap(), rest),
            _ => None,
        };
        out.push_str(new.as_deref().unwrap_or(l));
        out.push('\n');
    }
    std::fs::write(spin, out).unwrap();
}

#[test]
fn evaluate_streams_a_large_file_to_the_figures_of_the_whole_read() {
    let site = Site::new();
    let (_, cal) = site.spin_and_calibration();
    let large = site.large_spin("large.csv", SECONDS, BAD_ROWS);
    for window in ["0", "0.1", "2.5"] {
        let more = ["--json", "--window", window];
        let (streamed, whole) = evaluate_streamed_and_whole(&site, &large, &cal, &more);
        assert_eq!(stdout(&streamed), stdout(&whole), "window {window}");
        assert_eq!(stderr(&streamed), stderr(&whole), "window {window}");
        let v: serde_json::Value = serde_json::from_str(&stdout(&streamed)).unwrap();
        assert_eq!(v[0]["samples"], 3000 * SECONDS as usize - BAD_ROWS);
    }
    // The refused rows are told by line, the first ten and then how many more.
    let o = site.ok(&[
        "evaluate",
        s(&large),
        "--calibration",
        s(&cal),
        "--sensor",
        "mag649",
    ]);
    let err = stderr(&o);
    assert!(err.contains("large.csv:1002:"), "{err}");
    assert!(
        err.contains(&format!("{} more rows left out", BAD_ROWS - 10)),
        "{err}"
    );
}

/// Seen: a streamed `evaluate` rated a 1.96e10 nT reading under mag649 (range 1e5 nT) into a
/// p-p of 1.97e10 nT. It is left out by line, streamed as read whole.
#[test]
fn evaluate_streamed_leaves_out_a_saturated_reading_as_the_whole_read() {
    let site = Site::new();
    let (_, cal) = site.spin_and_calibration();
    let large = site.large_spin("large0.csv", SECONDS, BAD_ROWS);
    let bad = site.with_reading_at(&large, "large.csv", 5000, "19600000000,0,0");
    let (streamed, whole) = evaluate_streamed_and_whole(&site, &bad, &cal, &["--json"]);
    assert_eq!(stdout(&streamed), stdout(&whole));
    assert_eq!(stderr(&streamed), stderr(&whole));
    let v: serde_json::Value = serde_json::from_str(&stdout(&streamed)).unwrap();
    assert!(
        v[0]["corrected"]["ptp_nt"].as_f64().unwrap() < 1_000.0,
        "{v}"
    );
    assert!(
        stderr(&streamed).contains("large.csv:5000:"),
        "{}",
        stderr(&streamed)
    );
}

#[test]
fn calibrate_reads_a_large_spin_in_steps_to_the_same_profile() {
    let site = Site::new();
    let large = site.large_spin("large.csv", SECONDS, BAD_ROWS);
    let fit = |name: &str, how: &[&str]| calibrated(&site, &large, name, how);
    let streamed = fit("streamed.toml", &[]);
    let whole = fit("whole.toml", &["--in-memory"]);
    // The spooled fit over passes, as a file of 128 MiB or more takes it.
    let spooled = fit("spooled.toml", &["--spool-min-bytes", "1"]);
    for other in [&whole, &spooled] {
        assert_eq!(streamed.0, other.0);
        assert_eq!(streamed.1, other.1);
        assert_eq!(streamed.2, other.2);
    }
    assert!(streamed.2.contains("large.csv:1002:"), "{}", streamed.2);
    assert!(
        streamed
            .1
            .contains(&format!("{} samples", 3000 * SECONDS as usize - BAD_ROWS))
    );
}

/// The profile written to `out`, less its time of making (the only line that may differ).
fn profile_lines(out: &std::path::Path) -> Vec<String> {
    std::fs::read_to_string(out)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with("created"))
        .map(str::to_string)
        .collect()
}

#[test]
fn a_large_spin_through_a_fifo_calibrates_to_the_profile_of_the_file() {
    let site = Site::new();
    let large = site.large_spin("large.csv", SECONDS, BAD_ROWS);
    let (from_file, from_fifo) = (site.path("file.toml"), site.path("fifo.toml"));
    site.ok(&[
        "calibrate",
        s(&large),
        "--sensor",
        "mag649",
        "-o",
        s(&from_file),
        "--spool-min-bytes",
        "1",
    ]);
    let fifo = site.path("spin.fifo");
    make_fifo(&fifo);
    let writer = {
        let (large, fifo) = (large.clone(), fifo.clone());
        std::thread::spawn(move || {
            let mut w = std::fs::OpenOptions::new().write(true).open(&fifo).unwrap();
            std::io::copy(&mut std::fs::File::open(&large).unwrap(), &mut w).unwrap();
        })
    };
    let o = site.ok(&[
        "calibrate",
        s(&fifo),
        "--sensor",
        "mag649",
        "-o",
        s(&from_fifo),
    ]);
    writer.join().unwrap();
    assert_eq!(profile_lines(&from_fifo), profile_lines(&from_file));
    assert!(stderr(&o).contains("spin.fifo:1002:"), "{}", stderr(&o));
}

#[test]
fn a_large_spin_refused_over_passes_says_what_the_whole_read_says() {
    let site = Site::new();
    let large = site.large_spin("large.csv", SECONDS, 0);
    // Turned about z only (z held at its first reading): planar.
    let text = std::fs::read_to_string(&large).unwrap();
    let flat: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| match (i, l.rsplit_once(',')) {
            (0, _) | (_, None) => format!("{l}\n"),
            (_, Some((head, _))) => format!("{head},1200.5\n"),
        })
        .collect();
    let planar = site.path("planar.csv");
    std::fs::write(&planar, flat).unwrap();
    let refusal = |more: &[&str]| {
        let out = site.path("never.toml");
        let mut args = vec!["calibrate", s(&planar), "--sensor", "mag649", "-o", s(&out)];
        args.extend_from_slice(more);
        let o = site.run(&args);
        assert!(!o.status.success());
        assert!(!out.exists());
        stderr(&o)
    };
    let (streamed, whole) = (
        refusal(&["--spool-min-bytes", "1"]),
        refusal(&["--in-memory"]),
    );
    assert_eq!(streamed, whole);
    assert!(
        streamed.contains("planar") || streamed.contains("axis"),
        "{streamed}"
    );
}

/// Seen: a spin written into a FIFO by a quick writer (a `cat` of the file) was killed by
/// SIGPIPE now and then, and `calibrate` saved a profile all the same: the FIFO was opened
/// and closed twice (to see whether it could be spooled, then streamed) before it was read,
/// and what the writer wrote in between was lost, or the writer had gone when it was opened
/// again. A FIFO is opened once: every try reads every row, and the writer's write succeeds.
#[test]
fn a_spin_written_into_a_fifo_at_once_is_read_whole_every_time() {
    let site = Site::new();
    let (spin, cal) = site.spin_and_calibration();
    let bytes = std::fs::read(&spin).unwrap();
    let rows = bytes.iter().filter(|&&b| b == b'\n').count() - 1;
    let fifo = site.path("spin.fifo");
    make_fifo(&fifo);
    let out = site.path("fifo.toml");
    let commands: [Vec<&str>; 2] = [
        vec![
            "calibrate",
            s(&fifo),
            "--sensor",
            "mag649",
            "--json",
            "-o",
            s(&out),
        ],
        vec![
            "evaluate",
            s(&fifo),
            "--calibration",
            s(&cal),
            "--sensor",
            "mag649",
        ],
    ];
    for args in &commands {
        for attempt in 0..10 {
            let writer = {
                let (fifo, bytes) = (fifo.clone(), bytes.clone());
                std::thread::spawn(move || write_fifo_at_once(&fifo, &bytes))
            };
            let o = run_within(args, std::time::Duration::from_secs(20));
            // (The writer gives up by itself when no reader comes within 30 s.)
            let Some(o) = o else {
                panic!(
                    "{} try {attempt}: still waiting for the FIFO after 20 s (the writer: {:?})",
                    args[0],
                    writer.join().unwrap()
                );
            };
            let wrote = writer.join().unwrap();
            assert!(
                wrote.is_ok(),
                "{} try {attempt}: the writer's write failed: {wrote:?}",
                args[0]
            );
            assert!(
                o.status.success(),
                "{} try {attempt}: {}",
                args[0],
                stderr(&o)
            );
            if args[0] == "calibrate" {
                let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
                assert_eq!(
                    report["samples_total"].as_u64(),
                    Some(rows as u64),
                    "try {attempt}"
                );
            }
        }
    }
}

/// `spin` rewritten with the times of every row from the last one of the first read step on
/// moved by `shift_s` (a clock stepped and kept): the line of that row, found again after
/// the rewrite (the row's own length changes), returned with the file.
fn clock_stepped_at_the_first_step_end(spin: &std::path::Path, shift_s: f64) -> usize {
    let text = std::fs::read_to_string(spin).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let step = fluxmap::io::readers::STREAM_STEP_BYTES;
    let stepped = |from: usize| {
        let mut out = String::new();
        for (k, l) in lines.iter().enumerate() {
            match l.split_once(',') {
                Some((t, rest)) if k + 1 >= from && k > 0 => {
                    let t: f64 = t.parse().unwrap();
                    out.push_str(&format!("{},{rest}\n", t + shift_s));
                }
                _ => out.push_str(&format!("{l}\n")),
            }
        }
        out
    };
    // The line (1-based) of the last whole line in the first step after the header.
    let last_of_step = |text: &str| {
        let header = text.find('\n').unwrap() + 1;
        let step_end = text[..header + step].rfind('\n').unwrap();
        text[..step_end].matches('\n').count() + 1
    };
    let mut line = last_of_step(&text);
    for _ in 0..10 {
        let out = stepped(line);
        let at = last_of_step(&out);
        if at == line {
            std::fs::write(spin, out).unwrap();
            return line;
        }
        line = at;
    }
    panic!("no fixed point for the stepped line");
}

/// A clock stepped back (or ahead) on the last row of a read step, kept by the rows after:
/// the stream's time check of that step sees no rows after it and called it a row off the
/// track ('is behind the rows before it'), and the check of the next step did not tell it
/// again, so the streamed run said something else than the whole read ('time steps from …
/// and the rows after keep it').
#[test]
fn a_clock_step_on_the_last_row_of_a_step_is_told_as_the_whole_read_tells_it() {
    let site = Site::new();
    let (_, cal) = site.spin_and_calibration();
    for shift_s in [-30.0, 5000.0] {
        let spin = site.large_spin("stepped.csv", 40, 0);
        let line = clock_stepped_at_the_first_step_end(&spin, shift_s);
        let (streamed, whole) = evaluate_streamed_and_whole(&site, &spin, &cal, &["--json"]);
        let told = format!("stepped.csv:{line}: time steps from");
        assert!(stderr(&whole).contains(&told), "{}", stderr(&whole));
        assert_eq!(stderr(&streamed), stderr(&whole), "shift {shift_s} s");
        assert_eq!(stdout(&streamed), stdout(&whole), "shift {shift_s} s");
        let calibrate = |name: &str, how: &[&str]| {
            let (profile, _, said) = calibrated(&site, &spin, name, how);
            (profile, said)
        };
        let whole = calibrate("whole.toml", &["--in-memory"]);
        assert!(whole.1.contains(&told), "{}", whole.1);
        assert_eq!(calibrate("held.toml", &[]), whole, "shift {shift_s} s");
        let spooled = calibrate("spooled.toml", &["--spool-min-bytes", "1"]);
        assert_eq!(spooled, whole, "shift {shift_s} s");
    }
}

/// A kept clock step early in the file and a wild stamp in a later read step: a whole read
/// told every row off the track before every step (line 119000 before line 1000), a streamed
/// read told them step by step (line 1000 first), so the two said them in another order, and
/// past the ten told by line, different ones. Both now tell them in the order of their lines.
#[test]
fn time_faults_are_told_in_line_order_streamed_or_whole() {
    let site = Site::new();
    let (_, cal) = site.spin_and_calibration();
    let spin = site.large_spin("faults.csv", 40, 0);
    rewrite_rows(&spin, |line, t, rest| match line {
        119_000 => Some(format!("1e9,{rest}")),
        1000.. => Some(format!("{},{rest}", t + 5000.0)),
        _ => None,
    });
    let (streamed, whole) = evaluate_streamed_and_whole(&site, &spin, &cal, &[]);
    let (streamed, whole) = (stderr(&streamed), stderr(&whole));
    assert_eq!(streamed, whole);
    let (at_1000, at_119000) = (
        whole.find("faults.csv:1000: time steps"),
        whole.find("faults.csv:119000: time 1000000000 s jumps ahead"),
    );
    assert!(at_1000.is_some() && at_119000.is_some(), "{whole}");
    assert!(at_1000 < at_119000, "{whole}");
}

/// A spin whose rate falls from 3 kHz to 10 Hz for its last third, with a kept 5 s step in
/// the 10 Hz rows. The whole read judges jumps by the whole file's typical step (1/3000 s: a
/// step past 1 s is a jump) and tells it; the stream judged each part by its window's typical
/// step (0.1 s: only past 10 s) and said nothing. It now judges by the file's step, taken from
/// a spool of the times once the file's length is known (`cli::streamed::times`).
#[test]
fn a_step_in_slower_rows_is_told_streamed_as_whole() {
    let site = Site::new();
    let (_, cal) = site.spin_and_calibration();
    let spin = site.large_spin("rate.csv", 100, 0);
    // 3 kHz for 200,000 rows, then 10 Hz, with a kept 5 s step at row 280,000.
    rewrite_rows(&spin, |line, _, rest| {
        let i = line - 2;
        let t = if i < 200_000 {
            i as f64 / 3000.0
        } else {
            let slow = 200_000.0 / 3000.0 + (i - 200_000) as f64 * 0.1;
            slow + if i >= 280_000 { 5.0 } else { 0.0 }
        };
        Some(format!("{t},{rest}"))
    });
    let (streamed, whole) = evaluate_streamed_and_whole(&site, &spin, &cal, &[]);
    let (streamed, whole) = (stderr(&streamed), stderr(&whole));
    assert!(whole.contains("rate.csv:280002: time steps"), "{whole}");
    assert_eq!(streamed, whole);
    // calibrate: joined as read and spooled, as the whole read.
    let calibrate = |name: &str, how: &[&str]| {
        let (profile, _, said) = calibrated(&site, &spin, name, how);
        (profile, said)
    };
    let whole = calibrate("whole.toml", &["--in-memory"]);
    assert!(
        whole.1.contains("rate.csv:280002: time steps"),
        "{}",
        whole.1
    );
    assert_eq!(calibrate("held.toml", &[]), whole);
    assert_eq!(
        calibrate("spooled.toml", &["--spool-min-bytes", "1"]),
        whole
    );
}

/// The streamed time check keeps the times in `TMPDIR`: a temporary directory that is not
/// there refuses the run in one line naming it, rather than judging the times another way.
#[test]
fn a_temporary_directory_that_cannot_hold_the_times_is_named() {
    let site = Site::new();
    let (_, cal) = site.spin_and_calibration();
    let spin = site.large_spin("big.csv", 40, 0);
    let missing = site.path("no-such-dir");
    let args = [
        "evaluate",
        s(&spin),
        "--calibration",
        s(&cal),
        "--sensor",
        "mag649",
    ];
    let o = crate::support::site::fluxmap_command_in(&site.path("data"), &args)
        .env("TMPDIR", &missing)
        .output()
        .unwrap();
    let said = stderr(&o);
    assert!(!o.status.success(), "{said}");
    assert!(
        said.contains("big.csv: cannot keep its times in the temporary directory")
            && said.contains("no-such-dir")
            && said.contains("set TMPDIR"),
        "{said}"
    );
    assert_eq!(said.trim_end().lines().count(), 1, "{said}");
}
