//! `evaluate` never calls sensor noise a glitch. Seen on main: a simulated still recording's
//! reading 3.9 σ from the mean |B| (0.46 nT, σ 0.12 nT) was "left out: nowhere near the other
//! readings (a glitch or sentinel value)" while a 4.1 σ one was kept; a walked session lost
//! 8,000+ readings so. Clean simulated data, still or spun, now keeps every reading.

use crate::support::site::{Site, s, stderr};

#[test]
fn no_reading_of_clean_simulated_still_or_spin_recordings_is_left_out() {
    let site = Site::new();
    let (spin, cal) = site.spin_and_calibration();
    let other = site.spin_of_seed("spin2.csv", 4);
    let still = site.path("still.csv");
    site.ok(&[
        "simulate",
        "static",
        "--sensor",
        "mag649",
        "--duration",
        "600",
        "--holds",
        "1",
        "--rate",
        "100",
        "-o",
        s(&still),
    ]);
    let runs = [
        vec![
            "evaluate",
            "--calibration",
            s(&cal),
            s(&still),
            "--sensor",
            "mag649",
        ],
        vec![
            "evaluate",
            "--calibration",
            s(&cal),
            s(&other),
            "--sensor",
            "mag649",
        ],
        vec![
            "evaluate",
            "--strategies",
            s(&spin),
            s(&other),
            "--sensor",
            "mag649",
        ],
    ];
    for argv in runs {
        let o = site.ok(&argv);
        let e = stderr(&o);
        assert!(
            !e.contains("left out") && !e.contains("glitch"),
            "{argv:?}: {e}"
        );
    }
}
