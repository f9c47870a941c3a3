//! `fluxmap map` of a calibration spin is refused, saying so with the figure that shows it (the
//! spread of the field's direction in the sensor frame); walks of every kind still map.

use crate::support::cmd::{assert_fails_saying, run_line, stderr, text};
use crate::support::data::real_spin;
use crate::support::gnss_walk::{WalkSpec, headless_walk, map_walk};

/// The spread `map` said, degrees (`… spreads by 33.1° …`).
fn spread_said(said: &str) -> f64 {
    said.split("spreads by ")
        .nth(1)
        .and_then(|r| r.split('°').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no spread in: {said}"))
}

const PLAN: &str = "--uncalibrated --strips 10 --spacing 1 --speed 1";

#[test]
fn a_simulated_spin_is_refused_as_one_unless_forced() {
    let dir = tempfile::tempdir().unwrap();
    let spin = dir.path().join("spin.csv");
    let spin = spin.display();
    let o = run_line(&format!(
        "simulate spin --sensor mag649 --rate 100 --duration 60 -o {spin}"
    ));
    assert!(o.status.success(), "{}", stderr(&o));
    for extra in ["", "--bounded"] {
        let png = dir.path().join("map.png");
        let o = run_line(&format!(
            "map {spin} {PLAN} {extra} --png {}",
            png.display()
        ));
        assert_fails_saying(&o, "looks like a calibration spin");
        let said = stderr(&o);
        assert_eq!(said.trim_end().lines().count(), 1, "one line: {said}");
        assert!(said.contains("--allow-spin"), "{said}");
        let s = spread_said(&said);
        assert!(s > 25.0, "{extra}: a spin's spread {s}°");
        eprintln!("simulate spin 60 s {extra}: spread {s}°");
        assert!(!png.exists(), "a refused map wrote its image");
        let o = run_line(&format!("map {spin} {PLAN} {extra} --allow-spin"));
        assert!(o.status.success(), "forced: {}", text(&o));
    }
}

/// The real recording in `shared/data/real/` is a hand spin (a MEMS sensor turned over the
/// sphere), not a walk: refused too, raw as it is (its offset is half the field).
#[test]
fn the_real_mems_spin_is_refused_as_a_spin() {
    let real = real_spin();
    let o = run_line(&format!(
        "map {} --columns mx,my,mz --units G {PLAN}",
        real.display()
    ));
    assert_fails_saying(&o, "looks like a calibration spin");
    let s = spread_said(&stderr(&o));
    eprintln!("real MEMS spin, raw: spread {s}°");
    assert!(s > 12.0, "{s}");
}

/// The simulator's walks (zig-zag and parallel, the scan and idle orientations swapping heading
/// at every strip's ends; a sloppy hand near the equator, where the turns sweep the field's
/// direction over a great circle) map as before.
#[test]
fn simulated_walks_still_map() {
    let dir = tempfile::tempdir().unwrap();
    // (the simulator's flags, the map's plan)
    let cases = [
        ("", "--strips 10 --spacing 1 --speed 1"),
        (
            "--pattern parallel",
            "--strips 10 --spacing 1 --speed 1 --pattern parallel",
        ),
        (
            "--inclination 5 --wobble 5",
            "--strips 10 --spacing 1 --speed 1",
        ),
        (
            "--strips 20 --spacing 0.5 --length 5 --inclination -70",
            "--strips 20 --spacing 0.5 --speed 1",
        ),
    ];
    for (k, (sim, plan)) in cases.iter().enumerate() {
        let survey = dir.path().join(format!("survey{k}.csv"));
        let survey = survey.display();
        let o = run_line(&format!(
            "simulate survey --sensor mag649 --rate 50 {sim} -o {survey}"
        ));
        assert!(o.status.success(), "{}", stderr(&o));
        let o = run_line(&format!("map {survey} --uncalibrated {plan}"));
        assert!(o.status.success(), "{sim}: {}", text(&o));
    }
}

/// A headless GNSS walk (turns at the strip ends, no plan) maps as before.
#[test]
fn a_gnss_walk_still_maps() {
    let dir = tempfile::tempdir().unwrap();
    let session = headless_walk(dir.path(), &WalkSpec::rtk(6, 5.0));
    map_walk(&session, &[]);
}

/// The figure itself on the test walks of `support::survey` (a sensor's error left in, wobble,
/// a rest before the walk turned part way to idle), raw as `map --uncalibrated` sees them.
#[test]
fn the_test_walks_spread_the_direction_by_a_few_degrees() {
    use crate::support::survey::Walk;
    use fluxmap::calib::spin_look::{SPIN_SPREAD_DEG, direction_spread_deg};
    let walks = [
        Walk::default(),
        Walk {
            wobble_deg: 4.0,
            rest_s: 20.0,
            rest_turn: 0.5,
            ..Walk::default()
        },
        Walk {
            zigzag: false,
            ..Walk::default()
        },
    ];
    for (k, w) in walks.iter().enumerate() {
        let out = w.run();
        let s = direction_spread_deg(out.samples.iter().map(|s| s.raw)).unwrap();
        eprintln!("support walk {k}: spread {s:.2}°");
        assert!(s < SPIN_SPREAD_DEG / 2.0, "walk {k}: {s}°");
    }
}
