//! Small faults of time order said, not passed over (an attacker's cases): two rows swapped,
//! every row written twice, pairs of rows sharing one stamp. The time check tolerates a step
//! back of one typical step and takes a repeated stamp as none, so these went through
//! `calibrate`, `apply` and `evaluate` with no word, while a calibration that undoes a narrow
//! band's smear takes its turn rates along the rows' times (pairs of stamps halved the turn
//! rate and made the smear four times what it is: now taken, as coarse stamps of a steady
//! sampler, at the spacing the rate gives). Each command says what it found, by line, the same
//! read whole or streamed; a calibration the stamps cannot support is refused.

use crate::support::disorder::{
    duplicate_every_row, narrow_band_profile, pair_stamps, swap_rows_at_line,
};
use crate::support::site::{Site, apply_expected, s, stderr};
use std::path::{Path, PathBuf};
use std::process::Output;

/// A 120 s spin of the narrow-band sensor at 250 Hz (30,000 rows) and its profile.
fn narrow_band_spin(site: &Site, name: &str) -> (PathBuf, PathBuf) {
    let profile = narrow_band_profile(site.dir.path());
    let spin = site.path(name);
    site.ok(&[
        "simulate",
        "spin",
        "--sensor",
        s(&profile),
        "--duration",
        "120",
        "--seed",
        "2",
        "-o",
        s(&spin),
    ]);
    (spin, profile)
}

/// `calibrate SPIN --sensor SENSOR --json -o OUT` read whole, read as it comes (the default
/// for a file this small is whole; `--spool-min-bytes 1` spools it and fits over passes).
fn calibrate_every_way(site: &Site, spin: &Path, sensor: &str) -> Vec<(Output, PathBuf)> {
    [&["--in-memory"][..], &[], &["--spool-min-bytes", "1"]]
        .iter()
        .enumerate()
        .map(|(k, how)| {
            let out = site.path(&format!("cal{k}.toml"));
            let mut args = vec!["calibrate", s(spin), "--sensor", sensor, "--json", "-o"];
            args.push(s(&out));
            args.extend_from_slice(how);
            (site.run(&args), out)
        })
        .collect()
}

fn warnings(o: &Output) -> Vec<String> {
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).expect("a JSON report");
    r["warnings"]
        .as_array()
        .expect("warnings")
        .iter()
        .map(|w| w.as_str().unwrap().to_string())
        .collect()
}

#[test]
fn two_swapped_rows_calibrate_with_the_swap_named_in_the_report() {
    let site = Site::new();
    let (spin, profile) = narrow_band_spin(&site, "spin.csv");
    // Rows on lines 5002 and 5003 swapped: line 5003 steps back.
    swap_rows_at_line(&spin, 5002);
    let runs = calibrate_every_way(&site, &spin, s(&profile));
    let mut said = Vec::new();
    for (o, _) in &runs {
        assert!(o.status.success(), "{}", stderr(o));
        let w = warnings(o);
        let told: Vec<&String> = w
            .iter()
            .filter(|w| w.contains("goes backward at 1 place"))
            .collect();
        assert_eq!(told.len(), 1, "{w:?}");
        assert!(
            told[0].contains("spin.csv: the time goes backward at 1 place (first at line 5003:"),
            "{told:?}"
        );
        said.push(told[0].clone());
    }
    assert!(said.iter().all(|w| *w == said[0]), "{said:?}");
}

#[test]
fn every_row_twice_is_refused_by_a_calibration_that_takes_turn_rates_along_time() {
    let site = Site::new();
    let (spin, profile) = narrow_band_spin(&site, "spin.csv");
    duplicate_every_row(&spin);
    for (o, out) in calibrate_every_way(&site, &spin, s(&profile)) {
        let e = stderr(&o);
        assert!(!o.status.success(), "{e}");
        assert!(e.contains("calibration refused"), "{e}");
        assert!(
            e.contains("spin.csv: 30000 rows share the time stamp of the row before (first at line 3, 0 s); 30000 rows repeat the row before them exactly (first at line 3)"),
            "{e}"
        );
        assert!(e.contains("nothing was written"), "{e}");
        assert!(!out.exists());
    }
}

/// Pairs of rows sharing a stamp halved the turn rate when the rows were taken at the stamps'
/// median spacing, and were refused. They are coarse stamps of a steady sampler (two rows to
/// each stamp, all along): the samples are taken at the spacing the rate gives, half the
/// stamps' step, and said so.
#[test]
fn pairs_of_rows_sharing_a_stamp_calibrate_at_the_spacing_the_rate_gives() {
    let site = Site::new();
    let (spin, profile) = narrow_band_spin(&site, "spin.csv");
    pair_stamps(&spin);
    for (o, out) in calibrate_every_way(&site, &spin, s(&profile)) {
        assert!(o.status.success(), "{}", stderr(&o));
        let w = warnings(&o);
        assert!(
            w.iter().any(|w| w.contains(
                "spin.csv: 15000 rows share the time stamp of the row before (first at line 3,"
            ) && w
                .contains("the turn rates were taken at the spacing the rate gives")),
            "{w:?}"
        );
        assert!(
            w.iter().any(
                |w| w.contains("each sample's spacing was taken from the rate")
                    && w.contains("(250.0 Hz, 4.000 ms apart)")
            ),
            "{w:?}"
        );
        assert!(out.exists());
    }
}

#[test]
fn a_calibration_without_dynamics_of_pairs_of_stamps_says_so_in_its_report() {
    let site = Site::new();
    let spin = site.spin("spin.csv");
    pair_stamps(&spin);
    let runs = calibrate_every_way(&site, &spin, "mag649");
    for (o, _) in &runs {
        assert!(o.status.success(), "{}", stderr(o));
        let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert!(!r["method"].as_str().unwrap().contains("dynamics"), "{r}");
        let w = warnings(o);
        assert!(
            w.iter().any(|w| w.contains(
                "spin.csv: 3000 rows share the time stamp of the row before (first at line 3,"
            )),
            "{w:?}"
        );
        assert_eq!(r["time_order"][0]["repeated_stamps"], 3000, "{r}");
        assert_eq!(r["time_order"][0]["backward_steps"], 0, "{r}");
    }
}

/// `apply` of a small file (read whole) and a large one (streamed) with two rows swapped:
/// written as they are, row for row, and said.
#[test]
fn apply_says_its_output_keeps_the_inputs_disorder() {
    let site = Site::new();
    let (_, cal) = site.spin_and_calibration();
    for (name, spin) in [
        ("small.csv", site.spin("small.csv")),
        ("large.csv", site.large_spin("large.csv", 30, 0)),
    ] {
        swap_rows_at_line(&spin, 1002);
        let out = site.path("out.csv");
        let o = site.ok(&site.apply_args(&cal, &spin, &out));
        let e = stderr(&o);
        assert!(
            e.contains(&format!(
                "{name}: the time goes backward at 1 place (first at line 1003:"
            )),
            "{name}: {e}"
        );
        assert!(
            e.contains("the output keeps the input's order"),
            "{name}: {e}"
        );
        assert_eq!(
            std::fs::read(&out).unwrap(),
            apply_expected(&cal, &spin, None),
            "{name}"
        );
    }
}

/// `--window` asks for an average over seconds, taken as rows by the typical spacing: stamps
/// shared by pairs of rows make that twice the seconds asked, so it is refused.
#[test]
fn apply_with_a_window_refuses_pairs_of_rows_sharing_a_stamp() {
    let site = Site::new();
    let (_, cal) = site.spin_and_calibration();
    for (name, spin, pairs) in [
        ("small.csv", site.spin("small.csv"), 3000),
        ("large.csv", site.large_spin("large.csv", 30, 0), 45_000),
    ] {
        pair_stamps(&spin);
        let out = site.path(&format!("out-{name}"));
        let mut args = site.apply_args(&cal, &spin, &out);
        args.extend_from_slice(&["--window", "0.1"]);
        let o = site.run(&args);
        let e = stderr(&o);
        assert!(!o.status.success(), "{name}: {e}");
        assert!(
            e.contains(&format!(
                "{name}: {pairs} rows share the time stamp of the row before (first at line 3,"
            )),
            "{name}: {e}"
        );
        assert!(e.contains("--window"), "{name}: {e}");
        assert!(!out.exists(), "{name}");
        // Without the window the rows are corrected as they are, and the stamps said.
        let o = site.ok(&site.apply_args(&cal, &spin, &out));
        assert!(
            stderr(&o).contains("share the time stamp of the row before"),
            "{name}"
        );
    }
}

#[test]
fn evaluate_tells_the_disorder_in_its_report_streamed_or_whole() {
    let site = Site::new();
    let (_, cal) = site.spin_and_calibration();
    let spin = site.large_spin("large.csv", 30, 0);
    swap_rows_at_line(&spin, 1002);
    let run = |how: &[&str]| {
        let mut args = vec![
            "evaluate",
            s(&spin),
            "--calibration",
            s(&cal),
            "--sensor",
            "mag649",
            "--json",
        ];
        args.extend_from_slice(how);
        site.ok(&args)
    };
    let (streamed, whole) = (run(&[]), run(&["--in-memory"]));
    for o in [&streamed, &whole] {
        let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let w = r[0]["warnings"].as_array().expect("warnings").clone();
        assert!(
            w.iter().any(|w| w
                .as_str()
                .unwrap()
                .contains("large.csv: the time goes backward at 1 place (first at line 1003:")),
            "{r}"
        );
        assert_eq!(r[0]["time_order"]["backward_steps"], 1, "{r}");
    }
    assert_eq!(streamed.stdout, whole.stdout);
    assert_eq!(stderr(&streamed), stderr(&whole));
}
