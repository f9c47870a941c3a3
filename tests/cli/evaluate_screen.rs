//! `evaluate` rates only the readings `calibrate` would keep: a sentinel or a saturated
//! reading is left out and named by its line, a file too short to judge is refused (seen: one
//! row of x = 1e300 rated a table of NaN, one of 1.96e10 nT under mag649 a p-p of 1.97e10 nT,
//! a one-row spin averaged into 'best spin for all' at a p-p of 0, all with exit 0).

use crate::support::cmd::assert_fails_saying;
use crate::support::site::{Site, s, stderr};

fn corrected_ptp_nt(o: &std::process::Output) -> f64 {
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    v[0]["corrected"]["ptp_nt"].as_f64().unwrap_or(f64::NAN)
}

#[test]
fn a_sentinel_or_saturated_reading_is_left_out_by_line() {
    let site = Site::new();
    let (spin, cal) = site.spin_and_calibration();
    for (name, fields, sensor, why) in [
        ("sentinel.csv", "1e300,0,0", "generic", "glitch"),
        ("saturated.csv", "19600000000,0,0", "mag649", "saturated"),
    ] {
        let bad = site.with_reading_at(&spin, name, 1000, fields);
        let args = [
            "evaluate",
            s(&bad),
            "--calibration",
            s(&cal),
            "--sensor",
            sensor,
            "--json",
        ];
        let o = site.ok(&args);
        let ptp = corrected_ptp_nt(&o);
        assert!(ptp.is_finite() && ptp < 1_000.0, "{name}: p-p {ptp}");
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let said = v[0]["warnings"].to_string();
        assert!(
            said.contains(&format!("{name}:1000:")) && said.contains(why),
            "{said}"
        );
        assert!(
            stderr(&o).contains(&format!("{name}:1000:")),
            "{}",
            stderr(&o)
        );
    }
}

#[test]
fn strategies_rate_without_the_saturated_reading() {
    let site = Site::new();
    let spin = site.spin("spin.csv");
    let other = site.spin_of_seed("other.csv", 4);
    let bad = site.with_reading_at(&spin, "bad.csv", 1000, "19600000000,0,0");
    let o = site.ok(&[
        "evaluate",
        "--strategies",
        "--sensor",
        "mag649",
        "--json",
        s(&bad),
        s(&other),
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for row in v.as_array().unwrap() {
        if let Some(ptp) = row["mean_ptp_nt"].as_f64() {
            assert!(ptp < 1_000.0, "{row}");
        }
    }
    assert!(stderr(&o).contains("bad.csv:1000:"), "{}", stderr(&o));
}

#[test]
fn a_file_too_short_to_judge_is_refused() {
    let site = Site::new();
    let (spin, cal) = site.spin_and_calibration();
    let one = site.head_of(&spin, "one.csv", 1);
    let o = site.run(&[
        "evaluate",
        s(&one),
        "--calibration",
        s(&cal),
        "--sensor",
        "mag649",
    ]);
    assert_fails_saying(&o, "too few");
    let o = site.run(&[
        "evaluate",
        "--strategies",
        "--sensor",
        "mag649",
        s(&spin),
        s(&one),
    ]);
    assert_fails_saying(&o, "one.csv: 1 readings left to judge");
}
