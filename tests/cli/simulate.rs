//! `fluxmap simulate` and `fluxmap study` from the command line, with good and bad input.

use crate::support::cmd::{argv, json, run as fluxmap, stderr, words};
use std::path::Path;

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap()
}

#[test]
fn spin_writes_t_x_y_z_in_nt() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("spin.csv");
    let o = fluxmap(&argv![
        "simulate spin --sensor mag649 --rate 250 --duration 4 --analog-rate 10000 --seed 3 -o",
        out
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = read(&out);
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,x,y,z"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 1000);
    assert_eq!(rows[1][0], 0.004);
    for r in &rows {
        let b = (r[1] * r[1] + r[2] * r[2] + r[3] * r[3]).sqrt();
        assert!((b - 45_000.0).abs() < 1_000.0, "|B| {b}");
    }
    // The same seed writes the same file.
    let again = dir.path().join("again.csv");
    let o = fluxmap(&argv![
        "simulate spin --sensor mag649 --rate 250 --duration 4 --analog-rate 10000 --seed 3 -o",
        again
    ]);
    assert!(o.status.success());
    assert_eq!(text, read(&again));
}

#[test]
fn survey_writes_truth_and_markers() {
    let dir = tempfile::tempdir().unwrap();
    let (out, truth) = (dir.path().join("s.csv"), dir.path().join("t.csv"));
    let o = fluxmap(&argv![
        "simulate survey --sensor mag648 --rate 200 --strips 2 --spacing 0.5 --length 3 --speed 1 --target 0.5,1.5,0.6,1 --target -2,1,0.5,0.3 --drift -20 --markers -o",
        out,
        "--truth",
        truth
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let samples = read(&out);
    assert!(samples.starts_with("t,x,y,z,marker\n"));
    assert_eq!(samples.matches("strip_start").count(), 2);
    assert_eq!(samples.matches("strip_end").count(), 2);
    let truth = read(&truth);
    assert!(truth.starts_with("t,x_m,y_m,state,strip,anomaly_nt,total_nt\n"));
    assert_eq!(truth.lines().count(), samples.lines().count());
    assert!(truth.contains(",scan,1,") && truth.contains(",scan,2,") && truth.contains(",idle,0,"));
    let peak = truth
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').nth(5)?.parse::<f64>().ok())
        .fold(0.0f64, f64::max);
    assert!(peak > 50.0, "the target on strip 2 should show: {peak}");
}

#[test]
fn static_with_wmm_field() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("st.csv");
    let o = fluxmap(&argv![
        "simulate static --sensor generic --rate 100 --duration 2 --holds 2 --lat 31.77 --lon 35.21 --date 2026-06-01 -o",
        out
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // A perfect, noiseless sensor in Jerusalem reads the World Magnetic Model's total field.
    let wmm = fluxmap::calib::field::wmm_field(31.77, 35.21, (2026, 6, 1)).unwrap();
    let text = read(&out);
    assert_eq!(text.lines().count(), 201);
    for line in text.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let b = (v[1] * v[1] + v[2] * v[2] + v[3] * v[3]).sqrt();
        assert!(
            (b - wmm.total_nt()).abs() < 1e-6,
            "{b} vs {}",
            wmm.total_nt()
        );
    }
}

#[test]
fn bad_arguments_name_the_flag_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bad.csv");
    let o_arg = out.to_str().unwrap();
    // (command line, what the refusal must name); each is given `-o <out>` but the last.
    let cases: &[(&str, &str)] = &[
        ("simulate spin --sensor mag649 --rate -3", "--rate"),
        ("simulate spin --sensor mag649 --rate fast", "--rate"),
        ("simulate spin --sensor mag649 --rate 40000", "--rate"),
        ("simulate spin --sensor mag649 --duration 0", "--duration"),
        ("simulate spin --sensor mag999", "mag999"),
        (
            "simulate spin --sensor mag649 --internal-avg 0",
            "--internal-avg",
        ),
        ("simulate survey --sensor mag649 --target 1,2", "--target"),
        ("simulate survey --sensor mag649 --target 1,2,-1,3", "depth"),
        (
            "simulate survey --sensor mag649 --duration 10",
            "--duration",
        ),
        (
            "simulate survey --sensor mag649 --pace-jitter 0.9",
            "--pace-jitter",
        ),
        ("simulate spin --sensor mag649 --strips 3", "--strips"),
        ("simulate spin --sensor mag649 --lat 45", "--lon"),
        (
            "simulate spin --sensor mag649 --lat 45 --lon 7 --date 2026-02-30",
            "--lat/--lon/--date",
        ),
        (
            "simulate spin --sensor mag649 --inclination 120",
            "--inclination",
        ),
        ("simulate wobble --sensor mag649", "wobble"),
        ("simulate spin --sensor mag649", "--output"),
    ];
    let last = cases.len() - 1;
    for (row, (line, needle)) in cases.iter().enumerate() {
        let mut args = words(line);
        if row < last {
            args.extend(["-o", o_arg]);
        }
        let o = fluxmap(&args);
        assert!(!o.status.success(), "{args:?} should fail");
        let e = stderr(&o);
        assert!(
            e.contains(needle),
            "{args:?}: error should name {needle}: {e}"
        );
        assert!(!e.contains("panicked"), "{args:?}: {e}");
        assert!(!out.exists(), "{args:?} wrote a file");
    }
}

#[test]
fn study_quick_json_has_the_rows_and_the_trends() {
    let o = fluxmap(&argv!["study --quick --json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows: serde_json::Value = json(&o);
    let rows = rows.as_array().unwrap();
    assert!(rows.len() >= 8);
    for key in [
        "bandwidth_hz",
        "internal_avg",
        "rate_hz",
        "spin_rate_deg_s",
        "raw_ptp_nt",
        "calibrated_ptp_nt",
        "calibrated_var_nt2",
        "plain_calibrated_ptp_nt",
        "plain_heading_error_nt",
        "heading_error_nt",
    ] {
        assert!(rows.iter().all(|r| r.get(key).is_some()), "missing {key}");
    }
    let cal = |bw: f64, avg: u64| {
        rows.iter()
            .find(|r| {
                r["group"] == "bandwidth" && r["bandwidth_hz"] == bw && r["internal_avg"] == avg
            })
            .and_then(|r| r["plain_calibrated_ptp_nt"].as_f64())
            .unwrap()
    };
    assert!(cal(5.0, 1) > cal(30.0, 1) && cal(30.0, 1) > cal(250.0, 1));
    let table = fluxmap(&argv!["study --quick"]);
    assert!(table.status.success());
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(
        text.contains("bandwidth sweep") && text.contains("plain") && text.contains("fluxmap"),
        "{text}"
    );
}

/// The default spin covers the ≥ 90 % of orientations the TUI asks for (it covered 70 %).
#[test]
fn the_default_spin_covers_what_the_tui_asks_for() {
    let dir = tempfile::tempdir().unwrap();
    let spin = dir.path().join("spin.csv");
    let o = fluxmap(&argv!["simulate spin --sensor mag649 --rate 250 -o", spin]);
    assert!(o.status.success(), "{}", stderr(&o));
    let cal = dir.path().join("cal.toml");
    let o = fluxmap(&argv!["calibrate", spin, "--sensor mag649 -o", cal]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
    let pct: f64 = text
        .split("coverage ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no coverage in: {text}"));
    eprintln!("default spin coverage {pct} %");
    assert!(pct >= 90.0, "the default spin covers {pct} %");
}

/// `simulate spin --help` listed the survey's flags, which do nothing for a spin: each mode's
/// help lists only the flags it uses.
#[test]
fn each_modes_help_lists_only_the_flags_it_uses() {
    let survey_only = [
        "--markers",
        "--strips",
        "--spacing",
        "--length",
        "--speed",
        "--pattern",
        "--pace-jitter",
        "--wobble",
        "--sensor-height",
        "--positioned",
        "--stagger",
        "--gnss-out",
        "--gnss-grade",
        "--gnss-rate",
        "--origin-latlon",
    ];
    let common = [
        "--sensor",
        "--output",
        "--truth",
        "--rate",
        "--seed",
        "--bandwidth",
        "--drift",
        "--target",
        "--field",
        "--lat",
    ];
    // (mode, its own flags, flags of other modes it must not list)
    let cases: [(&str, Vec<&str>, Vec<&str>); 3] = [
        (
            "spin",
            vec!["--duration", "--spin-rate"],
            [survey_only.as_slice(), &["--holds"]].concat(),
        ),
        (
            "static",
            vec!["--duration", "--holds"],
            [survey_only.as_slice(), &["--spin-rate"]].concat(),
        ),
        (
            "survey",
            survey_only.to_vec(),
            vec!["--duration", "--spin-rate", "--holds"],
        ),
    ];
    for (mode, own, foreign) in &cases {
        let o = fluxmap(&["simulate", mode, "--help"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let help = String::from_utf8_lossy(&o.stdout).to_string();
        let listed = |flag: &str| {
            help.lines()
                .any(|l| l.trim_start().split([' ', ',', '=']).any(|w| w == flag))
        };
        for f in own.iter().chain(common.iter()) {
            assert!(listed(f), "simulate {mode} --help lacks {f}:\n{help}");
        }
        for f in foreign {
            assert!(
                !listed(f),
                "simulate {mode} --help lists {f}, which it does not use:\n{help}"
            );
        }
    }
}

/// Seen: `--duration 1e18` panicked (capacity overflow, exit 101) and a survey at
/// `--speed 1e-9` aborted allocating 532 TB. Both are refused, naming the flag.
#[test]
fn a_run_too_long_to_hold_is_refused_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.csv");
    for (line, flag) in [
        (
            "simulate spin --sensor mag649 --duration 1e18 -o",
            "--duration",
        ),
        (
            "simulate static --sensor mag649 --duration 1e9 -o",
            "--duration",
        ),
        ("simulate survey --sensor mag649 --speed 1e-9 -o", "--speed"),
    ] {
        let mut args: Vec<std::ffi::OsString> = words(line).into_iter().map(Into::into).collect();
        args.push(out.clone().into());
        let o = fluxmap(&args);
        assert_eq!(o.status.code(), Some(1), "{line}: {}", stderr(&o));
        assert!(stderr(&o).contains(flag), "{line}: {}", stderr(&o));
        assert!(!out.exists(), "{line}");
    }
}
