//! A number the user gave is echoed short in errors and warnings. Seen on main: a reading of
//! 1e300 left out by `evaluate`, a time of 1e308, `--cell 1e-300` and `--k-sigma 1e300` were
//! each said as a number of some 300 digits; `grid --origin 1e300,0` failed "triangulation
//! failed: TooLarge", naming no flag.

use crate::support::cmd::assert_fails_saying;
use crate::support::site::{Site, s};

/// The longest run of digits a message may hold (f64's shortest text is 17 digits at most).
const MAX_DIGIT_RUN: usize = 24;

fn longest_digit_run(text: &str) -> usize {
    text.split(|c: char| !c.is_ascii_digit())
        .map(str::len)
        .max()
        .unwrap_or(0)
}

/// Everything `o` said holds no number longer than [`MAX_DIGIT_RUN`] digits.
fn assert_short(what: &str, o: &std::process::Output) {
    let said = crate::support::cmd::text(o);
    assert!(
        longest_digit_run(&said) <= MAX_DIGIT_RUN,
        "{what}: a long number said: {said}"
    );
}

#[test]
fn evaluate_warns_of_a_huge_reading_or_time_in_short() {
    let site = Site::new();
    let (spin, cal) = site.spin_and_calibration();
    let reading = site.with_reading_at(&spin, "reading.csv", 1000, "1e300,0,0");
    let time = site.with_line_at(&spin, "time.csv", 1000, "1e308,20000,20000,30000");
    for (file, said) in [(&reading, "1e300"), (&time, "1e308")] {
        let o = site.ok(&["evaluate", s(file), "--calibration", s(&cal)]);
        assert_short(s(file), &o);
        let err = crate::support::site::stderr(&o);
        assert!(err.contains(":1000:") && err.contains(said), "{err}");
    }
}

#[test]
fn map_flags_out_of_range_are_echoed_short() {
    let site = Site::new();
    let (spin, cal) = site.spin_and_calibration();
    drop(spin);
    let survey = site.survey("survey.csv");
    let o = site.run(&site.map_args(&survey, &cal, &["--cell", "1e-300"]));
    assert_short("--cell 1e-300", &o);
    let o = site.run(&site.map_args(&survey, &cal, &["--k-sigma", "1e300"]));
    assert_short("--k-sigma 1e300", &o);
    let o = site.run(&site.map_args(&survey, &cal, &["--cell", "1e300"]));
    assert_short("--cell 1e300", &o);
}

#[test]
fn grid_names_an_origin_beyond_any_frame() {
    let site = Site::new();
    let (_, cal) = site.spin_and_calibration();
    let survey = site.survey("survey.csv");
    let points = site.path("points.csv");
    site.ok(&site.map_args(&survey, &cal, &["--points-out", s(&points)]));
    for origin in ["1e300,0", "0,-1e300"] {
        let o = site.run(&["grid", s(&points), "--origin", origin]);
        assert_fails_saying(&o, "--origin");
        assert_short(origin, &o);
    }
}
