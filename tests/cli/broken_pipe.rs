//! A data output on `-` whose reader goes away early (`| head`) is a run that did not finish:
//! seen, `apply -o - | head -5000` exited 0 saying 'corrected 0 samples', `simulate -o - |
//! head` claimed its 15000 samples; `map --points-out - | head -1` was seen exiting 0. The cut
//! is said and the exit is not 0, for `map`'s and `grid`'s outputs too (all go through
//! `io::output`'s one writer of `-`). Each output here is far larger than a pipe holds, so the
//! cut is certain: an output the pipe holds whole is written before the reader goes, and
//! nothing can tell it was not all read.

use crate::support::cmd::run_reader_closing_after;
use crate::support::site::{Site, s, stderr};

fn assert_cut_short_said(o: &std::process::Output, what: &str) {
    assert!(!o.status.success(), "{what}: exit 0: {}", stderr(o));
    assert!(stderr(o).contains("cut short"), "{what}: {}", stderr(o));
}

#[test]
fn a_reader_closing_early_is_said_and_fails_the_run() {
    let site = Site::new();
    let (spin, cal) = site.spin_and_calibration();
    let dash = std::path::Path::new("-");
    let o = run_reader_closing_after(&site.apply_args(&cal, &spin, dash), 1000);
    assert_cut_short_said(&o, "apply");
    let o = run_reader_closing_after(
        &[
            "simulate",
            "spin",
            "--sensor",
            "mag649",
            "--duration",
            "10",
            "--rate",
            "1000",
            "-o",
            "-",
        ],
        1000,
    );
    assert_cut_short_said(&o, "simulate");
}

#[test]
fn map_and_grid_outputs_on_dash_say_a_cut_too() {
    let site = Site::new();
    let (_, cal) = site.spin_and_calibration();
    // 4 strips of 100 m: ~130 KB of points, twice what a pipe holds.
    let survey = site.survey_of_length("survey.csv", "100");
    let o = run_reader_closing_after(&site.map_args(&survey, &cal, &["--points-out", "-"]), 1000);
    assert_cut_short_said(&o, "map --points-out -");
    assert!(!stderr(&o).contains("wrote -"), "{}", stderr(&o));
    let points = site.path("points.csv");
    site.ok(&site.map_args(&survey, &cal, &["--points-out", s(&points)]));
    // A 0.05 m grid of 3 × 100 m: ~1 MB of text.
    let args = ["grid", s(&points), "--cell", "0.05", "--grid-out", "-"];
    let o = run_reader_closing_after(&args, 1000);
    assert_cut_short_said(&o, "grid --grid-out -");
}
