//! `calibrate` of a smear-compensated sensor whose stamps are coarser than its sampler
//! (millisecond stamps on 3 kHz: two steps in three zero). The turn rates cannot be taken from
//! such stamps, but the sampler's rate can: the samples are re-stamped at the spacing it gives
//! and the smear undone, said in the report; a rate that is not steady is still refused.

use crate::support::cmd::{json, run_line, text};
use crate::support::disorder::{millisecond_stamps, narrow_band_profile_at};
use std::path::Path;

/// The heading error of `cal` on the held orientations of `held` against the simulator's
/// truth: rms and peak-to-peak of |B| corrected less the true |B|, nT.
fn heading_error_nt(dir: &Path, cal: &Path, held: &Path, truth: &Path) -> (f64, f64) {
    let out = dir.join("applied.csv");
    let o = run_line(&format!(
        "apply --calibration {} {} -o {}",
        cal.display(),
        held.display(),
        out.display()
    ));
    assert!(o.status.success(), "{}", text(&o));
    let applied = std::fs::read_to_string(&out).unwrap();
    let truth = std::fs::read_to_string(truth).unwrap();
    let d: Vec<f64> = applied
        .lines()
        .skip(1)
        .zip(truth.lines().skip(1))
        .map(|(a, t)| {
            let total: f64 = a.rsplit(',').next().unwrap().parse().unwrap();
            let true_nt: f64 = t.rsplit(',').next().unwrap().parse().unwrap();
            total - true_nt
        })
        .collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    let rms = (d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / d.len() as f64).sqrt();
    let (lo, hi) = d
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
    (rms, hi - lo)
}

#[test]
fn millisecond_stamps_of_a_steady_sampler_calibrate_at_the_rates_spacing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sensor = narrow_band_profile_at(d, 3000);
    let (exact, stamped) = (d.join("exact.csv"), d.join("ms.csv"));
    let o = run_line(&format!(
        "simulate spin --sensor {} --duration 60 --seed 4 -o {}",
        sensor.display(),
        exact.display()
    ));
    assert!(o.status.success(), "{}", text(&o));
    std::fs::copy(&exact, &stamped).unwrap();
    millisecond_stamps(&stamped, |_| true);
    // The same sensor (its errors drawn from the same seed) held in 40 orientations, no smear:
    // the heading error of each calibration against the simulator's truth.
    let (held, truth) = (d.join("held.csv"), d.join("held_truth.csv"));
    let o = run_line(&format!(
        "simulate static --sensor {} --duration 40 --holds 40 --seed 4 -o {} --truth {}",
        sensor.display(),
        held.display(),
        truth.display()
    ));
    assert!(o.status.success(), "{}", text(&o));
    let mut errors = Vec::new();
    for spin in [&exact, &stamped] {
        let cal = d.join("cal.toml");
        let o = run_line(&format!(
            "calibrate {} --sensor {} --json -o {}",
            spin.display(),
            sensor.display(),
            cal.display()
        ));
        assert!(o.status.success(), "{}: {}", spin.display(), text(&o));
        let r = json(&o);
        assert!(
            r["method"].as_str().unwrap().contains("dynamics"),
            "the smear is undone: {r}"
        );
        let said: Vec<&str> = r["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|w| w.as_str())
            .filter(|w| w.contains("taken from the rate"))
            .collect();
        if spin == &stamped {
            assert!(
                said.iter().any(
                    |w| w.contains("each sample's spacing was taken from the rate")
                        && w.contains("3000.0 Hz")
                        && w.contains("1 ms")
                ),
                "{r}"
            );
        } else {
            assert!(said.is_empty(), "{said:?}");
        }
        errors.push(heading_error_nt(d, &cal, &held, &truth));
    }
    let ((exact_rms, exact_pp), (ms_rms, ms_pp)) = (errors[0], errors[1]);
    eprintln!(
        "heading error against the truth: exact stamps {exact_rms:.3} nT rms, {exact_pp:.3} nT p-p; ms stamps {ms_rms:.3} nT rms, {ms_pp:.3} nT p-p"
    );
    assert!(
        ms_rms <= 1.5 * exact_rms + 0.1,
        "ms stamps {ms_rms} nT rms against exact {exact_rms} nT rms"
    );
}

/// Millisecond stamps of a sampler that lost every other sample over the second half: the
/// count per tick changes, no one spacing is sound; refused as before.
#[test]
fn coarse_stamps_of_an_irregular_rate_are_still_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sensor = narrow_band_profile_at(d, 3000);
    let (exact, stamped) = (d.join("exact.csv"), d.join("ms.csv"));
    let o = run_line(&format!(
        "simulate spin --sensor {} --duration 30 --seed 5 -o {}",
        sensor.display(),
        exact.display()
    ));
    assert!(o.status.success(), "{}", text(&o));
    std::fs::copy(&exact, &stamped).unwrap();
    millisecond_stamps(&stamped, |i| i < 45_000 || i % 2 == 0);
    let cal = d.join("cal.toml");
    let o = run_line(&format!(
        "calibrate {} --sensor {} -o {}",
        stamped.display(),
        sensor.display(),
        cal.display()
    ));
    assert!(!o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("calibration refused"), "{}", text(&o));
    assert!(!cal.exists());
}
