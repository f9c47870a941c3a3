//! The calibrate, apply and evaluate commands, run as a surveyor would, with good and bad input.

use crate::support::cmd::{argv, assert_fails_saying, fluxmap, json, run, text, words};
use crate::support::data::{real_spin, write_real_spin_stamped_1hz};
use crate::support::spin::write_spin;
use crate::support::tmp::{p, tmp};
use std::ffi::{OsStr, OsString};
use std::path::Path;
use std::process::Output;

/// `fluxmap calibrate <input> <flags> -o <cal>`: a spin calibrated into a profile.
fn calibrate(input: &impl AsRef<OsStr>, flags: &str, cal: &impl AsRef<OsStr>) -> Output {
    let mut args = argv!["calibrate", input.as_ref()];
    args.extend(words(flags).into_iter().map(OsString::from));
    args.extend(argv!["-o", cal.as_ref()]);
    run(&args)
}

#[test]
fn calibrate_apply_evaluate_round_trip() {
    let d = tmp();
    let spin = p(&d, "spin.csv");
    write_spin(&spin, 4000, None);
    let cal = p(&d, "cal.toml");
    let o = calibrate(&spin, "--sensor mag649 --field 45000", &cal);
    assert!(o.status.success(), "{}", text(&o));
    let out = text(&o);
    assert!(
        out.contains("p-p [nT]") && out.contains("variance [nT²]") && out.contains("coverage"),
        "{out}"
    );
    let profile = std::fs::read_to_string(&cal).unwrap();
    for key in [
        "sensor_model",
        "created_utc",
        "method",
        "matrix",
        "offset_nt",
        "field_nt",
        "samples_used",
        "samples_left_out",
        "coverage_pct",
        "quality_before",
        "quality_after",
        "fluxmap_version",
    ] {
        assert!(profile.contains(key), "{key} missing from\n{profile}");
    }
    let corrected = p(&d, "out.csv");
    let o = run(&argv![
        "apply --calibration",
        cal,
        spin,
        "-o",
        corrected,
        "--window 0.1"
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let body = std::fs::read_to_string(&corrected).unwrap();
    let mut lines = body.lines();
    assert_eq!(lines.next(), Some("t,x,y,z,total,total_avg"));
    let totals: Vec<f64> = lines
        .map(|l| l.split(',').nth(4).unwrap().parse().unwrap())
        .collect();
    assert_eq!(totals.len(), 4000);
    assert!(
        totals.iter().all(|t| (t - 45_000.0).abs() < 0.01),
        "{:?}",
        &totals[..5]
    );
    let o = run(&argv!["evaluate --calibration", cal, spin, "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = json(&o);
    assert!(v[0]["corrected"]["ptp_nt"].as_f64().unwrap() < 0.02);
    assert!(v[0]["raw"]["ptp_nt"].as_f64().unwrap() > 100.0);
}

#[test]
fn json_report_and_strategies() {
    let d = tmp();
    let (a, b) = (p(&d, "a.csv"), p(&d, "b.csv"));
    write_spin(&a, 3000, None);
    write_spin(&b, 2000, None);
    let cal = p(&d, "cal.toml");
    let o = run(&argv![
        "calibrate",
        a,
        b,
        "--sensor generic -o",
        cal,
        "--json"
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = json(&o);
    assert_eq!(v["samples_total"].as_u64(), Some(5000));
    assert!(v["quality_after"]["ptp_nt"].as_f64().unwrap() < 0.05);
    let o = run(&argv!["evaluate --strategies", a, b]);
    assert!(o.status.success(), "{}", text(&o));
    let out = text(&o);
    for s in ["each spin alone", "best spin for all", "united spins"] {
        assert!(out.contains(s), "{out}");
    }
    let o = run(&argv!["evaluate --strategies", a]);
    assert_fails_saying(&o, "at least two");
}

#[test]
fn a_nan_row_in_a_good_spin_is_named_by_its_line() {
    let d = tmp();
    let spin = p(&d, "spin.csv");
    write_spin(&spin, 3000, Some(41));
    let cal = p(&d, "cal.toml");
    let o = calibrate(&spin, "--sensor mag649", &cal);
    assert!(o.status.success(), "{}", text(&o));
    // Row 41 (0-based) is line 43: the header is line 1.
    assert!(text(&o).contains("spin.csv:43"), "{}", text(&o));
    assert!(cal.exists());
}

fn assert_refused(args: &[&str], cal: &Path, why: &str) {
    let o = run(args);
    assert!(!o.status.success(), "should be refused: {}", text(&o));
    assert!(text(&o).contains(why), "expected '{why}' in: {}", text(&o));
    assert!(
        !cal.exists(),
        "a refused calibration wrote {}",
        cal.display()
    );
}

#[test]
fn bad_spins_are_refused_and_write_nothing() {
    let d = tmp();
    let cal = p(&d, "cal.toml");
    let c = cal.to_str().unwrap();
    let stat = p(&d, "static.csv");
    let still: String = (0..500)
        .map(|i| {
            format!(
                "{i},45000,{},{}\n",
                0.01 * (i % 3) as f64,
                0.02 * (i % 5) as f64
            )
        })
        .collect();
    std::fs::write(&stat, still).unwrap();
    let planar = p(&d, "planar.csv");
    let circle: String = (0..500)
        .map(|i| {
            let a = i as f64 * 0.05;
            format!("{i},{},{},100\n", 45000.0 * a.cos(), 45000.0 * a.sin())
        })
        .collect();
    std::fs::write(&planar, circle).unwrap();
    let short = p(&d, "short.csv");
    write_spin(&short, 40, None);
    let garbage = p(&d, "garbage.csv");
    std::fs::write(&garbage, "t,x,y,z\nfoo,bar,baz,qux\n\u{1}\u{2}\u{3}\n1,2\n").unwrap();
    let nan = p(&d, "nan.csv");
    std::fs::write(&nan, "t,x,y,z\n0,NaN,NaN,NaN\n1,nan,inf,-inf\n").unwrap();
    let (stat, planar, short, garbage, nan) = (
        stat.to_str().unwrap(),
        planar.to_str().unwrap(),
        short.to_str().unwrap(),
        garbage.to_str().unwrap(),
        nan.to_str().unwrap(),
    );
    // (file, sensor, extra flags, what the refusal must say)
    let cases: [(&str, &str, &[&str], &str); 8] = [
        (stat, "mag649", &[], "hardly moved"),
        (planar, "mag649", &[], "one plane"),
        (short, "mag649", &[], "at least 50"),
        (garbage, "mag649", &[], "no valid rows"),
        (nan, "mag649", &[], "no valid rows"),
        ("/no/such/file.csv", "mag649", &[], "/no/such/file.csv"),
        (short, "mag999", &[], "mag999"),
        (short, "mag649", &["--normalize", "field"], "--field"),
    ];
    for (file, sensor, extra, why) in cases {
        let mut args = vec!["calibrate", file, "--sensor", sensor];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["-o", c]);
        assert_refused(&args, &cal, why);
    }
}

#[test]
fn a_refusal_leaves_an_earlier_profile_untouched() {
    let d = tmp();
    let spin = p(&d, "spin.csv");
    write_spin(&spin, 3000, None);
    let cal = p(&d, "cal.toml");
    let c = cal.to_str().unwrap();
    assert!(calibrate(&spin, "--sensor mag649", &c).status.success());
    let before = std::fs::read(&cal).unwrap();
    let short = p(&d, "short.csv");
    write_spin(&short, 10, None);
    let o = calibrate(&short, "--sensor mag649", &c);
    assert!(!o.status.success());
    assert_eq!(std::fs::read(&cal).unwrap(), before);
}

#[test]
fn apply_refuses_a_broken_calibration() {
    let d = tmp();
    let spin = p(&d, "spin.csv");
    write_spin(&spin, 100, None);
    let cal = p(&d, "cal.toml");
    std::fs::write(&cal, "matrix = 3\n").unwrap();
    let o = run(&argv![
        "apply --calibration",
        cal,
        spin,
        "-o",
        p(&d, "o.csv")
    ]);
    assert_fails_saying(&o, "cal.toml");
    let o = run(&argv![
        "apply --calibration /no/cal.toml",
        spin,
        "-o",
        p(&d, "o.csv")
    ]);
    assert!(!o.status.success() && text(&o).contains("/no/cal.toml"));
}

#[test]
fn the_real_spin_calibrates_at_least_ten_times_tighter() {
    let d = tmp();
    let cal = p(&d, "real.toml");
    let real = real_spin();
    // The real spin in gauss, its three columns named; `extra` after the common flags.
    let calibrate_real = |extra: &str| {
        let mut args = argv![
            "calibrate",
            real,
            "--sensor generic --columns mx,my,mz --units G -o",
            cal
        ];
        args.extend(words(extra).into_iter().map(OsString::from));
        run(&args)
    };
    let o = calibrate_real("--json");
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = json(&o);
    let raw_std = v["quality_before"]["std_nt"].as_f64().unwrap();
    let cor_std = v["quality_after"]["std_nt"].as_f64().unwrap();
    let raw_ptp = v["quality_before"]["ptp_nt"].as_f64().unwrap();
    let cor_ptp = v["quality_after"]["ptp_nt"].as_f64().unwrap();
    eprintln!("real spin: std {raw_std:.0} → {cor_std:.0} nT, p-p {raw_ptp:.0} → {cor_ptp:.0} nT");
    assert!(raw_std / cor_std >= 10.0, "std {raw_std} → {cor_std}");
    assert!(raw_ptp / cor_ptp >= 10.0, "p-p {raw_ptp} → {cor_ptp}");
    // The study's plain algebraic fit takes the same data too.
    let o = calibrate_real("--json --plain");
    assert!(o.status.success(), "{}", text(&o));
}

/// Seen: the real spin stamped at 1 Hz (a logger's whole seconds, or no time column and the
/// rows stamped at the 1 Hz guessed) reported "median turn rate 0 °/s" (2 °/s whole-second
/// stamps): no hand spin turns so slowly; stamps a second apart cannot tell its turn rate. The
/// report says it is not judged, and why, rather than a number.
#[test]
fn a_spin_stamped_at_1_hz_says_its_turn_rate_is_not_judged() {
    let d = tmp();
    let stamped = p(&d, "whole-seconds.csv");
    write_real_spin_stamped_1hz(&stamped, 50);
    let cal = p(&d, "cal.toml");
    let runs = [
        calibrate(&stamped, "--sensor generic --units G", &cal),
        calibrate(
            &real_spin(),
            "--sensor generic --columns mx,my,mz --units G",
            &cal,
        ),
    ];
    for o in &runs {
        assert!(o.status.success(), "{}", text(o));
        let out = text(o);
        assert!(
            out.contains("median turn rate not judged: the samples are 1.000 s apart"),
            "{out}"
        );
        assert!(!out.contains(" °/s, "), "{out}");
    }
    let o = calibrate(&stamped, "--sensor generic --units G --json", &cal);
    let v = json(&o);
    assert!(
        v["median_rate_deg_s"].is_null(),
        "{}",
        v["median_rate_deg_s"]
    );
    assert_eq!(v["median_spacing_s"], 1.0);
}

#[test]
fn field_from_the_world_magnetic_model_and_other_normalisations() {
    let d = tmp();
    let spin = p(&d, "spin.csv");
    write_spin(&spin, 3000, None);
    let cal = p(&d, "cal.toml");
    let c = cal.to_str().unwrap();
    let s = spin.to_str().unwrap();
    let o = calibrate(
        &s,
        "--sensor mag649 --lat 31.77 --lon 35.21 --date 2026-12-13 --json",
        &c,
    );
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = json(&o);
    let f = v["field_nt"].as_f64().unwrap();
    assert!(
        (44_000.0..46_500.0).contains(&f) && v["normalize"] == "field",
        "{v}"
    );
    let o = calibrate(&s, "--sensor mag649 --normalize volume --json", &c);
    let v: serde_json::Value = json(&o);
    assert_eq!(v["normalize"], "volume");
    // Each bad flag is refused with its name (or its value's fault) in the message.
    for (extra, why) in [
        (
            &["--lat", "31.77", "--lon", "35.21", "--date", "2026-14-01"][..],
            "month 14",
        ),
        (&["--field", "-5"][..], "--field"),
        (&["--window", "-1"][..], "--window"),
        (
            &["--field", "45000", "--normalize", "rms"][..],
            "cannot go with",
        ),
    ] {
        let mut args = vec!["calibrate", s, "--sensor", "mag649", "-o", c];
        args.extend_from_slice(extra);
        let o = run(&args);
        assert!(
            !o.status.success() && text(&o).contains(why),
            "{extra:?}: {}",
            text(&o)
        );
    }
}

#[test]
fn labview_files_and_other_units_calibrate() {
    let d = tmp();
    let csv = p(&d, "spin.csv");
    write_spin(&csv, 3000, None);
    // The same spin as a LabVIEW text file in microtesla.
    let body = std::fs::read_to_string(&csv).unwrap();
    let mut lvm = String::from(
        "LabVIEW Measurement\t\nSeparator\tTab\nDecimal_Separator\t.\n***End_of_Header***\t\n\nChannels\t3\n***End_of_Header***\t\nX_Value\tBx\tBy\tBz\tComment\n",
    );
    for line in body.lines().skip(1) {
        let f: Vec<f64> = line.split(',').map(|v| v.parse().unwrap()).collect();
        lvm.push_str(&format!(
            "{}\t{}\t{}\t{}\n",
            f[0],
            f[1] / 1000.0,
            f[2] / 1000.0,
            f[3] / 1000.0
        ));
    }
    let lvm_path = p(&d, "spin.lvm");
    std::fs::write(&lvm_path, lvm).unwrap();
    let cal = p(&d, "cal.toml");
    let o = calibrate(&lvm_path, "--sensor generic --units uT --json", &cal);
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = json(&o);
    assert!(
        (v["field_nt"].as_f64().unwrap() / 45_000.0 - 1.0).abs() < 0.01,
        "{v}"
    );
    assert!(v["quality_after"]["ptp_nt"].as_f64().unwrap() < 0.05);
    let o = calibrate(&lvm_path, "--sensor generic --units furlong", &cal);
    assert!(
        !o.status.success() && text(&o).contains("furlong"),
        "{}",
        text(&o)
    );
}

#[test]
fn store_keeps_every_calibration_of_a_serial() {
    let d = tmp();
    let spin = p(&d, "spin.csv");
    write_spin(&spin, 3000, None);
    let data = p(&d, "data");
    for _ in 0..2 {
        let o = run(&argv![
            "calibrate",
            spin,
            "--sensor mag649 -o",
            p(&d, "cal.toml"),
            "--serial SN-42 --store --data-dir",
            data
        ]);
        assert!(o.status.success(), "{}", text(&o));
        assert!(text(&o).contains("kept in the history"), "{}", text(&o));
    }
    let kept = std::fs::read_dir(data.join("calibrations").join("SN-42"))
        .unwrap()
        .count();
    assert_eq!(kept, 2);
}

/// `fluxmap calibrate ... | head -1`: the reader goes away before the report is printed. The
/// profile must still be written, the exit be clean, and nothing panic.
#[test]
fn a_closed_stdout_does_not_stop_or_crash_a_calibration() {
    let dir = tmp();
    let spin = p(&dir, "spin.csv");
    let cal = p(&dir, "cal.toml");
    write_spin(&spin, 20_000, None);
    let mut child = fluxmap(["calibrate", "--sensor", "mag649", "-o"])
        .arg(&cal)
        .arg(&spin)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader is gone before a byte is read
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(std::fs::read_to_string(&cal).unwrap().contains("matrix"));
}

/// Seen: `evaluate` of a file under a long path (a temporary directory's) printed that file's
/// figures past the header's columns. A path that does not fit the file column stands on a
/// line of its own, its figures on the next under the columns: the table aligns whatever the
/// path's length (and stays as wide as the header).
#[test]
fn evaluates_table_aligns_whatever_the_paths_length() {
    use crate::support::site::{Site, s};
    let site = Site::new();
    let (spin, cal) = site.spin_and_calibration();
    let deep = site.path(&"a_long_directory_name_".repeat(4));
    std::fs::create_dir(&deep).unwrap();
    let long = deep.join("spin_recorded_at_the_north_corner.csv");
    std::fs::copy(&spin, &long).unwrap();
    let o = site.ok(&[
        "evaluate",
        "--calibration",
        s(&cal),
        s(&spin),
        s(&long),
        "--sensor",
        "mag649",
    ]);
    let table = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<&str> = table.lines().collect();
    let width = |l: &str| l.chars().count();
    // The header, the short path's row, the long path alone, then its figures.
    assert_eq!(lines.len(), 4, "{table}");
    assert!(lines[1].starts_with(s(&spin)), "{table}");
    assert_eq!(lines[2], s(&long), "{table}");
    for row in [lines[1], lines[3]] {
        assert_eq!(width(row), width(lines[0]), "{table}");
    }
    // The same spin's figures, in the same columns (past the 32 of the file column).
    assert_eq!(lines[1].get(32..), lines[3].get(32..), "{table}");
}
