//! The calibrate and evaluate commands' honesty checks (issue 11): a union of two sensor
//! states refused naming the file, the flags that force it, per-file residuals, and
//! `evaluate --strategies` with a spin that is refused alone.

use crate::support::cmd::{argv, json, run, text};
use crate::support::data::calibrate_real_spin_in_gauss;
use crate::support::spin::{Partial, partial_spin, spin, write_samples};
use crate::support::tmp::{p, tmp};

/// Two spins of the tests' sensor, the second's offset moved by `extra_nt` on x.
fn two_spins(d: &tempfile::TempDir, extra_nt: f64) -> (std::path::PathBuf, std::path::PathBuf) {
    let a = spin(0.0, 120.0, 100.0, 30.0);
    let mut b = spin(0.0, 120.0, 100.0, 33.0);
    b.iter_mut().for_each(|s| s.raw[0] += extra_nt);
    let (pa, pb) = (p(d, "spin1.csv"), p(d, "spin2.csv"));
    write_samples(&pa, &a);
    write_samples(&pb, &b);
    (pa, pb)
}

#[test]
fn a_union_of_two_sensor_states_is_refused_naming_the_file() {
    let d = tmp();
    let cal = p(&d, "cal.toml");
    for extra in [500.0, 20_000.0] {
        let (a, b) = two_spins(&d, extra);
        let o = run(&argv!["calibrate", a, b, "--sensor generic -o", cal]);
        assert!(!o.status.success(), "{}", text(&o));
        assert!(
            text(&o).contains("spin2.csv's offset differs from spin1.csv's by"),
            "{}",
            text(&o)
        );
        assert!(text(&o).contains("--force-union"), "{}", text(&o));
        assert!(!cal.exists());
        // Each alone calibrates.
        for f in [&a, &b] {
            let o = run(&argv!["calibrate", f, "--sensor generic -o", cal]);
            assert!(o.status.success(), "{}", text(&o));
            std::fs::remove_file(&cal).unwrap();
        }
    }
    // Forced, it is saved and marked, and the report shows each file under the united fit.
    let (a, b) = two_spins(&d, 500.0);
    let o = run(&argv![
        "calibrate",
        a,
        b,
        "--sensor generic --force-union --accept-poor-fit -o",
        cal
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("per file") && text(&o).contains("spin2.csv"),
        "{}",
        text(&o)
    );
    let saved = std::fs::read_to_string(&cal).unwrap();
    assert!(
        saved.contains("poor (accepted by --accept-poor-fit)"),
        "{saved}"
    );
    assert!(saved.contains("forced by --force-union"), "{saved}");
}

#[test]
fn two_spins_of_one_state_are_united_with_per_file_residuals() {
    let d = tmp();
    let cal = p(&d, "cal.toml");
    let (a, b) = two_spins(&d, 2.0);
    let o = run(&argv!["calibrate", a, b, "--sensor generic -o", cal]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("per file"), "{}", text(&o));
    let saved = std::fs::read_to_string(&cal).unwrap();
    assert!(saved.contains("fit_quality = \"good"), "{saved}");
}

#[test]
fn a_poor_single_spin_is_refused_unless_accepted() {
    let d = tmp();
    let cal = p(&d, "cal.toml");
    // One file holding two sensor states: the offset jumps by 800 nT halfway.
    let mut s = spin(0.0, 120.0, 100.0, 30.0);
    let half = s.len() / 2;
    s[half..].iter_mut().for_each(|x| x.raw[1] += 800.0);
    let f = p(&d, "jump.csv");
    write_samples(&f, &s);
    let o = run(&argv!["calibrate", f, "--sensor generic -o", cal]);
    assert!(!o.status.success());
    assert!(text(&o).contains("--accept-poor-fit"), "{}", text(&o));
    assert!(
        text(&o).contains("what the sensor explains"),
        "{}",
        text(&o)
    );
    let o = run(&argv![
        "calibrate",
        f,
        "--sensor generic --accept-poor-fit -o",
        cal
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let saved = std::fs::read_to_string(&cal).unwrap();
    assert!(
        saved.contains("fit_quality = \"poor (accepted by --accept-poor-fit)\""),
        "{saved}"
    );
}

#[test]
fn the_real_spin_passes_the_gate_with_the_same_figures() {
    let d = tmp();
    let cal = p(&d, "real.toml");
    let v = calibrate_real_spin_in_gauss(&cal);
    let std = v["quality_after"]["std_nt"].as_f64().unwrap();
    let ptp = v["quality_after"]["ptp_nt"].as_f64().unwrap();
    eprintln!(
        "real spin: std {std:.2}, p-p {ptp:.2}, gate {}",
        v["fit_quality"]
    );
    // Before the gate: std 387.34 nT, p-p 2,933.86 nT.
    assert!((std / 387.34 - 1.0).abs() < 0.01, "{std}");
    assert!((ptp / 2933.86 - 1.0).abs() < 0.01, "{ptp}");
    assert!(v["fit_ratio"].as_f64().unwrap() < 4.0, "{}", v["fit_ratio"]);
}

#[test]
fn evaluate_strategies_reports_a_refused_spin_and_still_evaluates() {
    let d = tmp();
    let (a, b) = two_spins(&d, 0.0);
    let plane = p(&d, "plane.csv");
    write_samples(&plane, &partial_spin(Partial::Plane, 6000));
    let o = run(&argv!["evaluate --strategies", a, b, plane]);
    assert!(o.status.success(), "{}", text(&o));
    let out = text(&o);
    assert!(
        out.contains("plane.csv: refused alone: the spin stayed in one plane"),
        "{out}"
    );
    assert!(out.contains("best spin for all"), "{out}");
    assert!(out.contains("united spins"), "{out}");
    let o = run(&argv!["evaluate --strategies --json", a, b, plane]);
    assert!(o.status.success(), "{}", text(&o));
    let v = json(&o);
    assert_eq!(v.as_array().unwrap().len(), 3, "{v}");
}
