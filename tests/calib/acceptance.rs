//! Calibration against the simulator's ground truth (issue 2's acceptance): the heading error of
//! a simulated Mag-649 and of a fast-turned narrow-band sensor with converter averaging.
//!
//! The heading error is the p-p, over ≥ 300 held-out static orientations, of the mean corrected
//! |B| of each hold (the orientations are not in the training spin).

use crate::support::sim::{hold_for, spin_for};
use fluxmap::Sample;
use fluxmap::calib::{CalibOptions, Correction, calibrate};
use fluxmap::io::profiles::shipped;
use fluxmap::sim::motion::OrientationState;
use fluxmap::sim::run::{MotionPlan, Scenario, simulate};
use fluxmap::sim::sensor::{SensorErrors, SensorModel};

/// The Mag-649: 1° non-orthogonality, 0.5 % scale error, 100 nT offset.
fn spec_errors() -> SensorErrors {
    SensorErrors {
        scale: [0.005, -0.005, 0.003],
        nonorthogonality_deg: [1.0, -0.8, 0.6],
        offset_nt: [100.0, -100.0, 70.0],
        warmup_drift_nt: [0.0; 3],
    }
}

fn scenario(sensor: &SensorModel, motion: MotionPlan, seed: u64) -> Scenario {
    Scenario::new(sensor.clone(), motion, seed)
}

/// Mean raw reading of every static hold, skipping the first `settle_s` of each.
fn hold_means(mut sc: Scenario, settle_s: f64) -> Vec<[f64; 3]> {
    sc.record_truth = true;
    let out = simulate(&sc).expect("static holds simulate");
    let mut means = Vec::new();
    let mut acc = ([0.0; 3], 0usize);
    let mut hold_start: Option<f64> = None;
    for (s, tr) in out.samples.iter().zip(&out.truth) {
        if tr.state == OrientationState::Static {
            let start = *hold_start.get_or_insert(s.t);
            if s.t - start >= settle_s {
                for k in 0..3 {
                    acc.0[k] += s.raw[k];
                }
                acc.1 += 1;
            }
        } else if hold_start.take().is_some() && acc.1 > 0 {
            means.push(acc.0.map(|v| v / acc.1 as f64));
            acc = ([0.0; 3], 0);
        }
    }
    if acc.1 > 0 {
        means.push(acc.0.map(|v| v / acc.1 as f64));
    }
    means
}

fn heading_error_nt(c: &Correction, holds: &[[f64; 3]]) -> f64 {
    let m: Vec<f64> = holds.iter().map(|h| c.magnitude_nt(*h)).collect();
    let lo = m.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = m.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    hi - lo
}

fn spin(
    sensor: &SensorModel,
    rate_hz: f64,
    internal_avg: u32,
    spin_rate_deg_s: f64,
    seed: u64,
) -> Vec<Sample> {
    let mut sc = scenario(sensor, spin_for(60.0, spin_rate_deg_s), seed);
    sc.chain.rate_hz = rate_hz;
    sc.chain.internal_avg = internal_avg;
    simulate(&sc).expect("spin simulates").samples
}

#[test]
fn mag649_heading_error_is_within_a_cesium_magnetometer_spec() {
    let profile = shipped("mag649").unwrap();
    let sensor = SensorModel::with_errors(&profile, spec_errors());
    let training = spin(&sensor, 3000.0, 1, 36.0, 11);
    let mut held = scenario(&sensor, hold_for(320.0 * 0.6, 320), 12);
    held.chain.rate_hz = 3000.0;
    let holds = hold_means(held, 0.05);
    assert!(holds.len() >= 300, "{} holds", holds.len());
    let opts = CalibOptions::for_profile(&profile);
    let full = calibrate(&training, &opts).unwrap();
    let plain = calibrate(&training, &opts.plain_algebraic()).unwrap();
    let truth = sensor.true_correction();
    let (e_full, e_plain, e_true) = (
        heading_error_nt(&full.correction, &holds),
        heading_error_nt(&plain.correction, &holds),
        heading_error_nt(&truth, &holds),
    );
    eprintln!(
        "Mag-649 heading error over {} holds: fluxmap {e_full:.3} nT, plain algebraic {e_plain:.3} nT, true correction {e_true:.3} nT (noise floor)",
        holds.len()
    );
    eprintln!(
        "Mag-649 gate: fit {:.2}× what the sensor explains ({}), observability {:.2}",
        full.fit_quality.ratio,
        full.fit_quality.label(),
        full.observability.ratio
    );
    assert!(!full.fit_quality.poor && !plain.fit_quality.poor);
    assert!(e_full <= 0.3, "heading error {e_full} nT");
    assert!(
        e_full <= e_plain * 1.05 + 0.01,
        "fluxmap {e_full} vs plain {e_plain}"
    );
    // M and b themselves: the offset to a fraction of a nT.
    for k in 0..3 {
        assert!(
            (full.correction.offset_nt[k] - truth.offset_nt[k]).abs() < 0.5,
            "{:?} vs {:?}",
            full.correction.offset_nt,
            truth.offset_nt
        );
    }
}

#[test]
fn fast_spins_of_a_narrow_band_averaging_sensor_are_compensated() {
    let mut profile = shipped("mag648").unwrap(); // 30 Hz, single pole
    profile.internal_avg = 5;
    let sensor = SensorModel::with_errors(&profile, spec_errors());
    let rate_hz = 250.0;
    let training = spin(&sensor, rate_hz, 5, 90.0, 21);
    let mut held = scenario(&sensor, hold_for(320.0 * 0.8, 320), 22);
    held.chain.rate_hz = rate_hz;
    held.chain.internal_avg = 5;
    let holds = hold_means(held, 0.2);
    assert!(holds.len() >= 300, "{} holds", holds.len());
    let opts = CalibOptions::for_profile(&profile);
    let full = calibrate(&training, &opts).unwrap();
    let plain = calibrate(&training, &opts.plain_algebraic()).unwrap();
    let (e_full, e_plain) = (
        heading_error_nt(&full.correction, &holds),
        heading_error_nt(&plain.correction, &holds),
    );
    let e_true = heading_error_nt(&sensor.true_correction(), &holds);
    eprintln!(
        "30 Hz + 5-sample averaging at {rate_hz} Hz, spin at {:.0} °/s median: fluxmap {e_full:.3} nT (smear {:.3e} s², {} left out), plain algebraic {e_plain:.3} nT, true {e_true:.3} nT",
        full.median_rate_deg_s,
        full.smear_s2,
        full.samples_left_out()
    );
    eprintln!(
        "30 Hz gate: fit {:.2}× what the sensor explains ({}), observability {:.2}",
        full.fit_quality.ratio,
        full.fit_quality.label(),
        full.observability.ratio
    );
    assert!(!full.fit_quality.poor && !plain.fit_quality.poor);
    assert!(
        full.median_rate_deg_s >= 60.0,
        "spin was {} °/s",
        full.median_rate_deg_s
    );
    assert!(e_full <= 0.3, "heading error {e_full} nT");
    assert!(e_plain >= 2.0, "the plain fit should suffer: {e_plain} nT");
}
