//! Known answers of the shared test helpers in `tests/support` (run once, here).

use crate::support::{cmd, data, spin, tmp};

#[test]
fn words_split_a_command_line_on_spaces() {
    assert_eq!(
        cmd::words(" calibrate  --sensor mag649 "),
        ["calibrate", "--sensor", "mag649"]
    );
    assert!(cmd::words("").is_empty());
}

#[test]
fn the_real_spin_is_found() {
    assert!(
        data::real_spin().exists(),
        "{}",
        data::real_spin().display()
    );
}

#[test]
fn temporary_paths_are_inside_the_directory() {
    let d = tmp::tmp();
    assert_eq!(tmp::p(&d, "a.csv"), d.path().join("a.csv"));
    assert_eq!(
        tmp::arg(&d, "a.csv"),
        d.path().join("a.csv").display().to_string()
    );
}

#[test]
fn the_golden_spiral_covers_the_sphere_with_unit_vectors() {
    let n = 1000;
    let v: Vec<[f64; 3]> = (0..n).map(|i| spin::golden_spiral_unit(i, n)).collect();
    for u in &v {
        assert!((u[0] * u[0] + u[1] * u[1] + u[2] * u[2] - 1.0).abs() < 1e-12);
    }
    // z runs from pole to pole; each octant holds about an eighth.
    assert!(v[0][2] > 0.99 && v[n - 1][2] < -0.99);
    let first_octant = v.iter().filter(|u| u.iter().all(|c| *c > 0.0)).count();
    assert!((100..150).contains(&first_octant), "{first_octant}");
}

#[test]
fn property_settings_keep_the_case_count_and_a_failure_file() {
    let c = crate::support::props::cases(7);
    assert_eq!(c.cases, 7);
    assert!(c.failure_persistence.is_some());
}
