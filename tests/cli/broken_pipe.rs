//! A data output on `-` whose reader goes away early (`| head`) is a run that did not finish:
//! seen, `apply -o - | head -5000` exited 0 saying 'corrected 0 samples', `simulate -o - |
//! head` claimed its 15000 samples. The cut is said and the exit is not 0 (`map --points-out
//! -`, also seen saying 'wrote -', is not yet covered here). Each output here is far larger
//! than a pipe holds, so the cut is certain.

use crate::support::cmd::run_reader_closing_after;
use crate::support::site::{Site, stderr};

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
