//! Units are checked (issue 11, part 4): a recording whose typical |B| is no Earth field in the
//! units assumed is refused with the unit it is likely in; a calibration records the units it
//! was fitted on, and they are the default where it is applied; counts are scaled to nT by a
//! known field.

use crate::support::cmd::{argv, assert_fails_saying, json, run, stderr, text};
use crate::support::data::{calibrate_real_spin_in_gauss, real_spin, write_counts_log};
use crate::support::spin::write_spin;
use crate::support::tmp::{p, tmp};
use std::path::Path;

/// The real spin's corrected figures with `--units G`, recorded before units were checked
/// (`calibrate ck-explorer-acc_mag_log.csv --sensor generic --columns mx,my,mz --units G`:
/// p-p 2933.863 nT, std 387.3397 nT).
const REAL_SPIN_PTP_NT: f64 = 2933.863;
const REAL_SPIN_STD_NT: f64 = 387.3397;

/// The typical value of column `col` of a CSV's rows (its median).
fn median_column(path: &Path, col: usize) -> f64 {
    let text = std::fs::read_to_string(path).unwrap();
    let v: Vec<f64> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(col).unwrap().parse().unwrap())
        .collect();
    fluxmap::numeric::robust::median(&v)
}

/// A file of `rows` t,x,y,z rows with the field columns divided by `nt_per_unit`.
fn rescaled(from: &Path, to: &Path, nt_per_unit: f64) {
    let text = std::fs::read_to_string(from).unwrap();
    let mut out = String::new();
    for (i, l) in text.lines().enumerate() {
        if i == 0 {
            out.push_str(l);
        } else {
            let f: Vec<f64> = l.split(',').map(|v| v.parse().unwrap()).collect();
            out.push_str(&format!(
                "{},{},{},{}",
                f[0],
                f[1] / nt_per_unit,
                f[2] / nt_per_unit,
                f[3] / nt_per_unit
            ));
        }
        out.push('\n');
    }
    std::fs::write(to, out).unwrap();
}

#[test]
fn the_real_spin_in_gauss_is_refused_without_units_with_the_gauss_hint() {
    let d = tmp();
    let cal = p(&d, "cal.toml");
    let o = run(&argv![
        "calibrate",
        real_spin(),
        "--sensor generic --columns mx,my,mz -o",
        cal
    ]);
    assert_fails_saying(&o, "gauss? pass --units G");
    assert_fails_saying(&o, "ck-explorer-acc_mag_log.csv");
    assert!(!cal.exists(), "nothing may be written");
}

#[test]
fn the_real_spin_with_units_g_calibrates_as_before_and_its_profile_says_g() {
    let d = tmp();
    let cal = p(&d, "cal.toml");
    let v = calibrate_real_spin_in_gauss(&cal);
    let ptp = v["quality_after"]["ptp_nt"].as_f64().unwrap();
    let std = v["quality_after"]["std_nt"].as_f64().unwrap();
    eprintln!("real spin --units G: corrected p-p {ptp:.3} nT, std {std:.4} nT");
    assert!((ptp / REAL_SPIN_PTP_NT - 1.0).abs() < 0.01, "p-p {ptp}");
    assert!((std / REAL_SPIN_STD_NT - 1.0).abs() < 0.01, "std {std}");
    let profile = std::fs::read_to_string(&cal).unwrap();
    assert!(profile.contains("units = \"G\""), "{profile}");
}

#[test]
fn apply_takes_the_units_the_profile_was_fitted_on() {
    let d = tmp();
    let cal = p(&d, "cal.toml");
    let field_nt = calibrate_real_spin_in_gauss(&cal)["field_nt"]
        .as_f64()
        .unwrap();
    // No --units: the profile's gauss, so |B| is the fitted field in nT, not 0.3 "nT".
    let out = p(&d, "out.csv");
    let o = run(&argv![
        "apply --calibration",
        cal,
        real_spin(),
        "--columns mx,my,mz -o",
        out
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let total = median_column(&out, 4);
    assert!(
        (total / field_nt - 1.0).abs() < 0.02,
        "median |B| {total} nT, field {field_nt} nT"
    );
    // evaluate takes them too: its corrected p-p is the calibration's, not 0.03 nT.
    let o = run(&argv![
        "evaluate --calibration",
        cal,
        real_spin(),
        "--columns mx,my,mz --json"
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let ptp = json(&o)[0]["corrected"]["ptp_nt"].as_f64().unwrap();
    assert!((ptp / REAL_SPIN_PTP_NT - 1.0).abs() < 0.01, "p-p {ptp}");
    // A profile from before units were kept says none: nT is assumed, and refused.
    let old = p(&d, "old.toml");
    let text_old = std::fs::read_to_string(&cal)
        .unwrap()
        .replace("units = \"G\"\n", "");
    std::fs::write(&old, text_old).unwrap();
    let o = run(&argv![
        "apply --calibration",
        old,
        real_spin(),
        "--columns mx,my,mz -o",
        p(&d, "old.csv")
    ]);
    assert_fails_saying(&o, "gauss? pass --units G");
    // ... and --units still wins over the profile's.
    let o = run(&argv![
        "apply --calibration",
        old,
        real_spin(),
        "--columns mx,my,mz --units G -o",
        p(&d, "old.csv")
    ]);
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn a_spin_in_microtesla_is_refused_without_units_and_calibrates_in_nt_with_them() {
    let d = tmp();
    let nt = p(&d, "nt.csv");
    write_spin(&nt, 3000, None);
    let ut = p(&d, "ut.csv");
    rescaled(&nt, &ut, 1000.0);
    let cal = p(&d, "cal.toml");
    let o = run(&argv!["calibrate", ut, "--sensor generic -o", cal]);
    assert_fails_saying(&o, "µT? pass --units uT");
    assert!(!cal.exists());
    // Issue 13: "a µT file calibrates as field 45.1 nT". With the unit it is 45,000 nT.
    let o = run(&argv![
        "calibrate",
        ut,
        "--sensor generic --units uT --json -o",
        cal
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let f = json(&o)["field_nt"].as_f64().unwrap();
    assert!((44_000.0..46_000.0).contains(&f), "field {f} nT");
}

#[test]
fn the_same_check_runs_in_map_and_evaluate() {
    let d = tmp();
    let o = run(&argv![
        "map --uncalibrated",
        real_spin(),
        "--columns mx,my,mz --strips 2 --spacing 1 --speed 1 --grid-out",
        p(&d, "m.asc")
    ]);
    assert_fails_saying(&o, "gauss? pass --units G");
    let nt = p(&d, "nt.csv");
    write_spin(&nt, 3000, None);
    let ut = p(&d, "ut.csv");
    rescaled(&nt, &ut, 1000.0);
    let o = run(&argv!["evaluate --strategies", ut, nt]);
    assert_fails_saying(&o, "µT? pass --units uT");
}

#[test]
fn a_counts_log_with_a_preamble_calibrates_with_a_known_field() {
    let d = tmp();
    let log = p(&d, "LOG00.CSV");
    let counts = write_counts_log(&log, 7);
    assert!((1_000.0..2_000.0).contains(&counts), "{counts} counts");
    let cal = p(&d, "qmc.toml");
    // Without units: no unit makes ~1,400 an Earth field: counts.
    let o = run(&argv![
        "calibrate",
        log,
        "--sensor generic --columns mx,my,mz --rate 50 -o",
        cal
    ]);
    assert_fails_saying(&o, "a sensor's counts? pass --units counts --field NT");
    // Counts without a known field cannot be scaled to nT.
    let o = run(&argv![
        "calibrate",
        log,
        "--sensor generic --columns mx,my,mz --rate 50 --units counts -o",
        cal
    ]);
    assert_fails_saying(&o, "pass --field NT");
    assert!(!cal.exists());
    let o = run(&argv![
        "calibrate",
        log,
        "--sensor generic --columns mx,my,mz --rate 50 --units counts --field 45000 --json -o",
        cal
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let err = stderr(&o);
    assert!(err.contains("skipped 2 preamble lines"), "{err}");
    assert!(!err.contains("set --rate"), "--rate was given: {err}");
    let v = json(&o);
    assert_eq!(v["field_nt"].as_f64(), Some(45_000.0));
    let std = v["quality_after"]["std_nt"].as_f64().unwrap();
    eprintln!("QMC-like counts log: corrected std {std:.1} nT");
    // 33 nT counts and 20 nT noise: tens of nT, not counts nor a scale error of the field.
    assert!(std < 100.0, "corrected std {std} nT");
    let profile = std::fs::read_to_string(&cal).unwrap();
    assert!(profile.contains("units = \"counts\""), "{profile}");
    // Applied without --units: the profile's counts, corrected into nT.
    let out = p(&d, "out.csv");
    let o = run(&argv![
        "apply --calibration",
        cal,
        log,
        "--rate 50 --columns mx,my,mz -o",
        out
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let total = median_column(&out, 4);
    assert!(
        (total / 45_000.0 - 1.0).abs() < 0.01,
        "median |B| {total} nT"
    );
    // Counts read as nT with a counts profile: refused, the scale would be wrong.
    let o = run(&argv![
        "apply --calibration",
        cal,
        log,
        "--rate 50 --columns mx,my,mz --units nT -o",
        out
    ]);
    assert_fails_saying(&o, "fitted on readings in counts");
    // Seen: readings in nT taken as counts by the profile's default, corrected to 1.8 M nT and
    // written without a word. The corrected |B| against the calibration's field refuses it.
    let nt = p(&d, "spin_nt.csv");
    write_spin(&nt, 3000, None);
    let out2 = p(&d, "out2.csv");
    let o = run(&argv!["apply --calibration", cal, nt, "-o", out2]);
    assert_fails_saying(&o, "the calibration does not fit this recording");
    assert!(!out2.exists(), "a refused apply writes nothing");
    let o = run(&argv!["evaluate --calibration", cal, nt]);
    assert_fails_saying(&o, "the calibration does not fit this recording");
}

#[test]
fn the_rate_hint_is_given_only_when_no_rate_was() {
    let d = tmp();
    let base = argv![
        "calibrate",
        real_spin(),
        "--sensor generic --columns mx,my,mz --units G -o",
        p(&d, "cal.toml")
    ];
    let o = run(&base);
    assert!(o.status.success(), "{}", text(&o));
    assert!(stderr(&o).contains("(set --rate)"), "{}", stderr(&o));
    let mut with_rate = base.clone();
    with_rate.extend(argv!["--rate 100"]);
    let o = run(&with_rate);
    assert!(o.status.success(), "{}", text(&o));
    let err = stderr(&o);
    assert!(
        !err.contains("set --rate") && err.contains("100 Hz"),
        "{err}"
    );
}

#[test]
fn map_stamps_a_file_without_time_at_its_rate_and_does_not_ask_for_one() {
    let d = tmp();
    let f = p(&d, "walk.csv");
    let mut rows = String::from("x,y,z\n");
    for i in 0..200 {
        rows.push_str(&format!("45000,{i},0\n"));
    }
    std::fs::write(&f, rows).unwrap();
    let o = run(&argv![
        "map --uncalibrated",
        f,
        "--strips 2 --spacing 1 --speed 1 --rate 10"
    ]);
    let err = stderr(&o);
    assert!(
        !err.contains("set --rate") && err.contains("stamped at 10 Hz"),
        "{err}"
    );
}

#[test]
fn a_sensor_profile_may_say_it_gives_counts_and_the_wmm_gives_the_field() {
    let d = tmp();
    let log = p(&d, "LOG01.CSV");
    write_counts_log(&log, 11);
    let sensor = p(&d, "qmc.toml");
    std::fs::write(
        &sensor,
        "name = \"qmc\"\nmodel = \"QMC5883L\"\nunits = \"counts\"\ndefault_rate_hz = 50.0\n",
    )
    .unwrap();
    let cal = p(&d, "cal.toml");
    let o = run(&argv![
        "calibrate",
        log,
        "--sensor",
        sensor,
        "--columns mx,my,mz --lat 31.77 --lon 35.21 --date 2026-12-13 --json -o",
        cal
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let f = json(&o)["field_nt"].as_f64().unwrap();
    assert!((44_000.0..46_500.0).contains(&f), "field {f} nT");
    // The logger's own `Fs,50.00` stamps the rows, ahead of the profile's rate.
    assert!(
        stderr(&o).contains("50 Hz as the file's header says"),
        "{}",
        stderr(&o)
    );
    let o = run(&argv![
        "calibrate",
        log,
        "--sensor",
        sensor,
        "--columns mx,my,mz -o",
        cal
    ]);
    assert_fails_saying(&o, "pass --field NT");
}

/// The real spin has no time column: its rows are stamped at the generic profile's 1 Hz, and the
/// warning about a slow time base says so, never asking to "drop" a t column it does not have.
#[test]
fn a_file_without_a_time_column_is_not_told_to_drop_its_t_column() {
    let d = tmp();
    let cal = p(&d, "cal.toml");
    let o = run(&argv![
        "calibrate",
        real_spin(),
        "--sensor generic --units G -o",
        cal
    ]);
    let all = text(&o);
    assert!(o.status.success(), "{all}");
    assert!(all.contains("1.000 s apart"), "{all}");
    assert!(!all.contains("drop the column"), "{all}");
    assert!(all.contains("--rate"), "{all}");
}

/// One axis in µT beside two in nT (x, y ~ 20,000, z ~ −40): the |B| of the readings as read
/// is still in the Earth band (it is x and y's alone), and it passed. On a spin the |B| as
/// read swings from nothing to the field as the sensor turns, and with z ×1000 it is steady:
/// refused, naming the axis, by every command that reads raw readings.
#[test]
fn one_axis_in_microtesla_beside_two_in_nanotesla_is_refused() {
    use crate::support::disorder::rescale_axis;
    use crate::support::site::{Site, s};
    let site = Site::new();
    let (spin, cal) = site.spin_and_calibration();
    let bad = site.path("z_in_ut.csv");
    std::fs::copy(&spin, &bad).unwrap();
    rescale_axis(&bad, 2, 1000.0);
    let out = site.path("out.toml");
    let why = "z reads about 1000 times less than x and y";
    let o = site.run(&["calibrate", s(&bad), "--sensor", "mag649", "-o", s(&out)]);
    assert_fails_saying(&o, why);
    assert_fails_saying(&o, "z in µT");
    assert!(!out.exists());
    let applied = site.path("applied.csv");
    let o = site.run(&site.apply_args(&cal, &bad, &applied));
    assert_fails_saying(&o, why);
    assert!(!applied.exists());
    let o = site.run(&[
        "evaluate",
        s(&bad),
        "--calibration",
        s(&cal),
        "--sensor",
        "mag649",
    ]);
    assert_fails_saying(&o, why);
}

/// A walk with the sensor held level, its y axis across the field: y reads near 0 nT (a sway
/// of ±30 nT) beside x and z in the tens of thousands. Small values are no evidence of a unit:
/// |B| as read is steady, as a field's magnitude is. It passes.
#[test]
fn a_walk_held_level_with_an_axis_near_zero_passes() {
    use crate::support::site::{Site, s};
    let site = Site::new();
    let (_, cal) = site.spin_and_calibration();
    let walk = site.path("walk.csv");
    let mut text = String::from("t,x,y,z\n");
    for i in 0..6000 {
        let t = i as f64 / 100.0;
        let anomaly = 40.0 * (-(((t % 10.0) - 5.0) / 0.8).powi(2)).exp();
        let x = 20_000.0 + 0.3 * anomaly;
        let y = 30.0 * (t * 1.7).sin();
        let z = 40_000.0 + anomaly;
        text.push_str(&format!("{t},{x},{y},{z}\n"));
    }
    std::fs::write(&walk, text).unwrap();
    let out = site.path("out.csv");
    let o = site.run(&site.apply_args(&cal, &walk, &out));
    assert!(o.status.success(), "{}", stderr(&o));
    let o = site.run(&[
        "evaluate",
        s(&walk),
        "--calibration",
        s(&cal),
        "--sensor",
        "mag649",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}
