//! Calibration against the simulator's ground truth (issue 2's acceptance): the heading error of
//! a simulated Mag-649 and of a fast-turned narrow-band sensor with converter averaging.
//!
//! The heading error is the p-p, over ≥ 300 held-out static orientations, of the mean corrected
//! |B| of each hold (the orientations are not in the training spin).

use crate::support::sim::{
    heading_error_nt, hold_for, hold_means, sim_spin, spec_errors, spin_for,
};
use fluxmap::Sample;
use fluxmap::calib::{CalibOptions, calibrate};
use fluxmap::io::profiles::shipped;
use fluxmap::sim::run::{MotionPlan, Scenario};
use fluxmap::sim::sensor::SensorModel;

fn scenario(sensor: &SensorModel, motion: MotionPlan, seed: u64) -> Scenario {
    Scenario::new(sensor.clone(), motion, seed)
}

fn spin(
    sensor: &SensorModel,
    rate_hz: f64,
    internal_avg: u32,
    spin_rate_deg_s: f64,
    seed: u64,
) -> Vec<Sample> {
    sim_spin(
        sensor,
        rate_hz,
        internal_avg,
        spin_for(60.0, spin_rate_deg_s),
        seed,
    )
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
