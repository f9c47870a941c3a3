//! `calibrate` and `evaluate` of a large file: read in steps (in bounded memory: `evaluate`
//! reads it three times, `calibrate` spools its samples and fits over passes of the spool),
//! they give what the whole read gives, bit for bit: the same profile, the same figures, every
//! refused row told with its line, the same refusals. A pipe is read whole.

use crate::support::cmd::run_within;
use crate::support::site::{Site, make_fifo, s, stderr, write_fifo_at_once};

/// 100 s at 3 kHz (300,000 rows, ~18 MB: several read steps, ten quality blocks, so the
/// pass over all cores has a seam) with 30 rows that are not numbers.
const SECONDS: u32 = 100;
const BAD_ROWS: usize = 30;

fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn evaluate_streams_a_large_file_to_the_figures_of_the_whole_read() {
    let site = Site::new();
    let (_, cal) = site.spin_and_calibration();
    let large = site.large_spin("large.csv", SECONDS, BAD_ROWS);
    for window in ["0", "0.1", "2.5"] {
        let run = |more: &[&str]| {
            let mut args = vec![
                "evaluate",
                s(&large),
                "--calibration",
                s(&cal),
                "--sensor",
                "mag649",
                "--json",
                "--window",
                window,
            ];
            args.extend_from_slice(more);
            site.ok(&args)
        };
        let (streamed, whole) = (run(&[]), run(&["--in-memory"]));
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

#[test]
fn calibrate_reads_a_large_spin_in_steps_to_the_same_profile() {
    let site = Site::new();
    let large = site.large_spin("large.csv", SECONDS, BAD_ROWS);
    let fit = |name: &str, more: &[&str]| {
        let out = site.path(name);
        let mut args = vec!["calibrate", s(&large), "--sensor", "mag649", "-o", s(&out)];
        args.extend_from_slice(more);
        let o = site.ok(&args);
        let profile = std::fs::read_to_string(&out).unwrap();
        // The profile's time of making is the only line that may differ.
        let profile: Vec<String> = profile
            .lines()
            .filter(|l| !l.starts_with("created"))
            .map(str::to_string)
            .collect();
        (profile, stdout(&o).replace(name, "cal.toml"), stderr(&o))
    };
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
