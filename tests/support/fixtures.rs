//! Stored things a test starts from: a calibration profile as `calibrate` would write it.

use fluxmap::calib::{Calibration, Correction};

/// A Mag-649 calibration (ellipsoid, rms-normalised) of `serial` made at `created_utc` with the
/// correction and field given; its bookkeeping (samples, coverage, quality) is neutral, and a
/// test that shows it sets it with `..calibration(…)`.
pub fn calibration(serial: &str, created_utc: &str, c: &Correction, field_nt: f64) -> Calibration {
    Calibration {
        sensor_model: "Bartington Mag-649".into(),
        sensor_serial: serial.into(),
        created_utc: created_utc.into(),
        method: "ellipsoid-rms".into(),
        normalize: "rms".into(),
        units: None,
        matrix: c.matrix,
        offset_nt: c.offset_nt,
        field_nt,
        smear_s2: 0.0,
        samples_used: 1,
        samples_left_out: 0,
        left_out: Vec::new(),
        coverage_pct: 100.0,
        condition_number: 1.0,
        quality_before: Default::default(),
        quality_after: Default::default(),
        fit_quality: String::new(),
        observability_pct: 0.0,
        fluxmap_version: fluxmap::VERSION.into(),
    }
}
