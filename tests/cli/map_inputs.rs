//! `map` judges its inputs as `calibrate` does before it maps them. Seen on main: a base row of
//! 99999 made a −49,525 nT phantom target; a base in µT, one of another day, one that stopped
//! half-way and one whose times ran backwards were all taken without a word; a survey whose
//! time column was in milliseconds, or whose x was in µT beside y and z in nT, mapped as if
//! nothing were wrong (calibrate warns of the one and refuses the other); `--smooth 1e9`
//! averaged every strip flat.

use crate::support::base::{quiet_base, time_span_s, write_base};
use crate::support::cmd::{assert_fails_saying, json, text};
use crate::support::disorder::{edit_rows, rescale_axis, times_in_ms};
use crate::support::site::Site;
use std::path::PathBuf;

/// The site's survey, a quiet base covering it (`base.csv`, one row a second) and its span.
fn survey_and_base(site: &Site) -> (PathBuf, PathBuf, (f64, f64)) {
    let survey = site.survey("survey.csv");
    let span = time_span_s(&survey);
    let base = site.path("base.csv");
    write_base(&base, &quiet_base(span.0, span.1.ceil(), 1.0));
    (survey, base, span)
}

/// The report's warnings, joined (one per line).
fn warnings(o: &std::process::Output) -> String {
    json(o)["warnings"]
        .as_array()
        .expect("warnings")
        .iter()
        .map(|w| w.as_str().unwrap_or_default().to_string())
        .collect::<Vec<_>>()
        .join("\n")
}

/// The largest |amplitude| of the report's targets, nT.
fn largest_target_nt(o: &std::process::Output) -> f64 {
    json(o)["targets"]
        .as_array()
        .expect("targets")
        .iter()
        .map(|t| t["amplitude_nt"].as_f64().unwrap().abs())
        .fold(0.0, f64::max)
}

/// Asserts the command was refused with one line saying each of `says`.
fn assert_refused_in_one_line(o: &std::process::Output, says: &[&str]) {
    for s in says {
        assert_fails_saying(o, s);
    }
    let err = crate::support::site::stderr(o);
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
}

#[test]
fn a_base_reading_of_99999_is_left_out_by_line_not_mapped_as_a_target() {
    let site = Site::new();
    let (survey, base, span) = survey_and_base(&site);
    let base_s = base.display().to_string();
    for mode in ["--in-memory", "--bounded"] {
        let clean = site.run(&site.map_raw_args(&survey, &["--base", &base_s, "--json", mode]));
        assert!(clean.status.success(), "{}", text(&clean));
        // Line 22 (the 21st row, t = 20 s) a logger's no-data sentinel; line 31 a 400 nT glitch.
        edit_rows(&base, |mut rows| {
            rows[20] = format!("{},99999", rows[20].split(',').next().unwrap());
            let (t, v) = rows[29].split_once(',').unwrap();
            rows[29] = format!("{t},{}", v.parse::<f64>().unwrap() + 400.0);
            rows
        });
        let o = site.run(&site.map_raw_args(&survey, &["--base", &base_s, "--json", mode]));
        assert!(o.status.success(), "{mode}: {}", text(&o));
        let said = warnings(&o);
        assert!(
            said.contains("base.csv:22: base reading 99999 nT left out"),
            "{mode}: {said}"
        );
        assert!(said.contains("base.csv:31:"), "{mode}: a glitch: {said}");
        assert!(
            (largest_target_nt(&o) - largest_target_nt(&clean)).abs() < 5.0,
            "{mode}: a phantom target: {}",
            text(&o)
        );
        write_base(&base, &quiet_base(span.0, span.1.ceil(), 1.0));
    }
}

#[test]
fn a_base_in_microtesla_is_refused_naming_base_and_the_units() {
    let site = Site::new();
    let (survey, base, span) = survey_and_base(&site);
    let ut: Vec<(f64, f64)> = quiet_base(span.0, span.1.ceil(), 1.0)
        .into_iter()
        .map(|(t, v)| (t, v / 1000.0))
        .collect();
    write_base(&base, &ut);
    let base_s = base.display().to_string();
    for mode in ["--in-memory", "--bounded"] {
        let o = site.run(&site.map_raw_args(&survey, &["--base", &base_s, mode]));
        assert_refused_in_one_line(&o, &["base.csv", "--base", "in uT?", "nT"]);
    }
}

#[test]
fn a_base_that_misses_the_survey_is_refused_and_one_that_stops_half_way_is_said() {
    let site = Site::new();
    let (survey, base, (t0, t1)) = survey_and_base(&site);
    let base_s = base.display().to_string();
    // Another day's record: an hour later.
    write_base(&base, &quiet_base(t1 + 3600.0, t1 + 7200.0, 1.0));
    for mode in ["--in-memory", "--bounded"] {
        let o = site.run(&site.map_raw_args(&survey, &["--base", &base_s, mode]));
        assert_refused_in_one_line(&o, &["base.csv", "no survey sample lies in it"]);
    }
    // Stopped half-way: the rest is said, by count and span, with what was done.
    let mid = (0.5 * (t0 + t1)).floor();
    write_base(&base, &quiet_base(t0, mid, 1.0));
    for mode in ["--in-memory", "--bounded"] {
        let o = site.run(&site.map_raw_args(&survey, &["--base", &base_s, "--json", mode]));
        assert!(o.status.success(), "{mode}: {}", text(&o));
        let said = warnings(&o);
        assert!(
            said.contains(&format!("covers t {t0}–{mid} s only")),
            "{said}"
        );
        assert!(said.contains("after it, t "), "{said}");
        assert!(said.contains("held, not measured"), "{said}");
    }
}

#[test]
fn a_base_whose_times_run_back_is_refused_naming_the_line() {
    let site = Site::new();
    let (survey, base, _) = survey_and_base(&site);
    // Rows 40 and 41 (lines 41 and 42) swapped.
    edit_rows(&base, |mut rows| {
        rows.swap(39, 40);
        rows
    });
    let base_s = base.display().to_string();
    let o = site.run(&site.map_raw_args(&survey, &["--base", &base_s]));
    assert_refused_in_one_line(&o, &["base.csv:42:", "must increase"]);
}

#[test]
fn a_survey_timed_in_milliseconds_is_said_as_calibrate_says_it() {
    let site = Site::new();
    let survey = site.survey("survey.csv");
    times_in_ms(&survey);
    for mode in ["--in-memory", "--bounded"] {
        let o = site.run(&site.map_raw_args(&survey, &["--json", mode]));
        assert!(o.status.success(), "{mode}: {}", text(&o));
        let said = warnings(&o);
        assert!(
            said.contains("survey.csv: the samples are 10.000 s apart, slow for a walked survey"),
            "{mode}: {said}"
        );
        assert!(said.contains("milliseconds?"), "{said}");
    }
}

#[test]
fn a_survey_with_x_in_microtesla_is_refused_as_calibrate_refuses_it() {
    let site = Site::new();
    for axis in [0, 1] {
        let survey = site.survey("survey.csv");
        rescale_axis(&survey, axis, 1000.0);
        let name = ["x", "y"][axis];
        for mode in ["--in-memory", "--bounded"] {
            let o = site.run(&site.map_raw_args(&survey, &[mode]));
            assert_refused_in_one_line(
                &o,
                &[
                    "survey.csv",
                    &format!("{name} in µT beside"),
                    "convert that column",
                ],
            );
        }
    }
}

#[test]
fn a_smoothing_longer_than_half_a_strip_is_refused_and_a_wide_one_said() {
    let site = Site::new();
    let survey = site.survey("survey.csv");
    for mode in ["--in-memory", "--bounded"] {
        let o = site.run(&site.map_raw_args(&survey, &["--smooth", "1e9", mode]));
        assert_refused_in_one_line(&o, &["--smooth 1000000000", "more than half a strip"]);
        // 3 s at 1 m/s: 3 m along the strips, 1 m apart.
        let o = site.run(&site.map_raw_args(&survey, &["--smooth", "3", "--json", mode]));
        assert!(o.status.success(), "{mode}: {}", text(&o));
        assert!(
            warnings(&o).contains("more than the 1 m between strips"),
            "{}",
            text(&o)
        );
        let o = site.run(&site.map_raw_args(&survey, &["--smooth", "0.1", "--json", mode]));
        assert!(o.status.success(), "{mode}: {}", text(&o));
        assert!(!warnings(&o).contains("--smooth"), "{}", text(&o));
    }
}
