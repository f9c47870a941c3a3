//! `calibrate` and `evaluate` of a large file: read in steps (bounded memory for `evaluate`,
//! only the samples held for `calibrate`), they give what the whole read gives, bit for bit:
//! the same profile, the same figures, every refused row told with its line.

use crate::support::site::{Site, s, stderr};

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
    assert_eq!(streamed.0, whole.0);
    assert_eq!(streamed.1, whole.1);
    assert_eq!(streamed.2, whole.2);
    assert!(streamed.2.contains("large.csv:1002:"), "{}", streamed.2);
    assert!(
        streamed
            .1
            .contains(&format!("{} samples", 3000 * SECONDS as usize - BAD_ROWS))
    );
}
