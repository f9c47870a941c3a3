//! Known answers of the converter and the sensor's slow terms: averaging of k conversions,
//! 24-bit codes and saturation, and the warm-up drift.

use crate::support::sim::{hold_for, spin_for};
use fluxmap::io::profiles::shipped;
use fluxmap::sim::field::{EarthField, FieldModel};
use fluxmap::sim::{Scenario, SensorErrors, SensorModel, simulate};

fn spin_with_avg(k: u32, quantise: bool) -> Vec<[f64; 3]> {
    let profile = shipped("mag648").unwrap();
    let sensor = SensorModel::from_profile(&profile, 9);
    let mut s = Scenario::new(sensor, spin_for(3.0, 90.0), 9);
    s.chain.rate_hz = 250.0;
    s.chain.analog_rate_hz = 5_000.0;
    s.chain.internal_avg = k;
    if !quantise {
        s.chain.adc_bits = None;
    }
    simulate(&s)
        .unwrap()
        .samples
        .iter()
        .map(|x| x.raw)
        .collect()
}

#[test]
fn converter_averaging_is_the_mean_of_the_last_k_conversions() {
    let one = spin_with_avg(1, false);
    let five = spin_with_avg(5, false);
    assert_eq!(one.len(), five.len());
    for (i, (window, averaged)) in one.windows(5).zip(&five[4..]).enumerate() {
        for axis in 0..3 {
            let mean = window.iter().map(|w| w[axis]).sum::<f64>() / 5.0;
            assert!(
                (averaged[axis] - mean).abs() < 1e-8,
                "sample {} axis {axis}",
                i + 4
            );
        }
    }
}

#[test]
fn outputs_are_24_bit_codes_over_the_range() {
    let lsb = 200_000.0 / 16_777_216.0;
    for v in spin_with_avg(1, true).iter().flatten() {
        let codes = v / lsb;
        assert!((codes - codes.round()).abs() < 1e-6, "{v} is not a code");
    }
}

#[test]
fn a_field_beyond_the_range_saturates() {
    let profile = shipped("mag649").unwrap();
    let sensor = SensorModel::with_errors(&profile, SensorErrors::NONE);
    let mut s = Scenario::new(sensor, hold_for(1.0, 1), 1);
    s.chain.rate_hz = 100.0;
    s.field = FieldModel::new(EarthField::from_elements(150_000.0, 90.0, 0.0), 0.0, vec![]);
    let out = simulate(&s).unwrap();
    let max = out
        .samples
        .iter()
        .flat_map(|x| x.raw)
        .fold(0.0f64, |m, v| m.max(v.abs()));
    assert_eq!(max, 100_000.0);
}

#[test]
fn a_cold_sensor_drifts_and_settles_over_its_warm_up() {
    let mut profile = shipped("generic").unwrap();
    profile.warmup_s = Some(900.0);
    let errors = SensorErrors {
        offset_nt: [10.0, -20.0, 30.0],
        warmup_drift_nt: [5.0, -3.0, 2.0],
        ..SensorErrors::NONE
    };
    let sensor = SensorModel::with_errors(&profile, errors);
    let mut s = Scenario::new(sensor, hold_for(1801.0, 1), 2);
    s.chain.rate_hz = 1.0;
    s.chain.analog_rate_hz = 10.0;
    s.chain.powered_on_s = 0.0;
    let cold = simulate(&s).unwrap().samples;
    s.chain.powered_on_s = 1.0e6;
    let warm = simulate(&s).unwrap().samples;
    let tau = 900.0 / 3.0;
    for t in [0usize, 300, 900, 1800] {
        for axis in 0..3 {
            let drift = cold[t].raw[axis] - warm[t].raw[axis];
            let expect = errors.warmup_drift_nt[axis] * (-(t as f64) / tau).exp();
            assert!(
                (drift - expect).abs() < 1e-6,
                "t {t} axis {axis}: {drift} vs {expect}"
            );
        }
    }
}

#[test]
fn diurnal_drift_changes_the_total_field_at_its_rate() {
    let profile = shipped("generic").unwrap();
    let sensor = SensorModel::with_errors(&profile, SensorErrors::NONE);
    let mut s = Scenario::new(sensor, hold_for(601.0, 3), 4);
    s.chain.rate_hz = 10.0;
    s.chain.analog_rate_hz = 100.0;
    s.field = FieldModel::new(EarthField::default(), 36.0, vec![]);
    s.record_truth = true;
    let out = simulate(&s).unwrap();
    for (sample, row) in out.samples.iter().zip(&out.truth) {
        let expect = 45_000.0 + 36.0 * sample.t / 3600.0;
        assert!(
            (sample.magnitude_nt() - expect).abs() < 1e-6,
            "t {}",
            sample.t
        );
        assert!((row.total_nt - expect).abs() < 1e-6);
        assert!(row.anomaly_nt.abs() < 1e-9);
    }
}
