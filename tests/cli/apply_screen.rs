//! `apply` screens its rows as `calibrate` and `evaluate` do (`calib::plausible`): a reading no
//! sensor could give is left out of the corrected file and named on stderr by its line, with
//! the count. Seen on main: `apply --sensor mag649` of a spin with one row of 1.96e10 nT wrote
//! a corrected row of 1.96e10 nT, saying nothing.

use crate::support::site::{Site, stderr};
use std::path::Path;

/// The corrected totals `apply` wrote to `out`.
fn totals(out: &Path) -> Vec<f64> {
    std::fs::read_to_string(out)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.rsplit(',').next().unwrap().parse().unwrap())
        .collect()
}

#[test]
fn a_saturated_reading_is_left_out_and_named_small_or_streamed() {
    let site = Site::new();
    let (spin, cal) = site.spin_and_calibration();
    let large = site.large_spin("large.csv", 30, 0);
    for (from, name) in [(&spin, "small.csv"), (&large, "large_bad.csv")] {
        let rows = std::fs::read_to_string(from).unwrap().lines().count() - 1;
        let bad = site.with_reading_at(from, name, 1000, "19600000000,0,0");
        for window in [None, Some("0.1")] {
            let out = site.path("out.csv");
            let mut args = site.apply_args(&cal, &bad, &out);
            args.extend(window.map(|w| ["--window", w]).into_iter().flatten());
            let o = site.ok(&args);
            let t = totals(&out);
            assert_eq!(t.len(), rows - 1, "{name} {window:?}: one row left out");
            assert!(
                t.iter().all(|&v| v < 1e6),
                "{name}: a saturated row written"
            );
            let e = stderr(&o);
            assert!(
                e.contains(&format!("{name}:1000:")) && e.contains("saturated"),
                "{name} {window:?}: {e}"
            );
            assert!(e.contains("1 left out"), "{name} {window:?}: {e}");
        }
    }
}
