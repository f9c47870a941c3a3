//! The real calibration engine recovers the simulated sensor's M and b, and for a wide-band
//! sensor leaves a residual at the noise level.

use crate::support::sim::{hold_for, spin_for};
use fluxmap::calib::{CalibOptions, Correction, calibrate};
use fluxmap::io::profiles::shipped;
use fluxmap::sim::{Scenario, SensorModel, simulate};

/// MᵀM: the ellipsoid's shape, which a fit determines (M itself only up to a rotation).
fn gram(m: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| m[k][i] * m[k][j]).sum()))
}

fn magnitude_std(samples: &[fluxmap::Sample], c: &Correction) -> f64 {
    let m: Vec<f64> = samples.iter().map(|s| c.magnitude_nt(s.raw)).collect();
    let mean = m.iter().sum::<f64>() / m.len() as f64;
    (m.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / m.len() as f64).sqrt()
}

fn spin(name: &str, seed: u64, rate_hz: f64) -> (SensorModel, Vec<fluxmap::Sample>, CalibOptions) {
    let profile = shipped(name).unwrap();
    let sensor = SensorModel::from_profile(&profile, seed);
    let mut s = Scenario::new(sensor.clone(), spin_for(60.0, 36.0), seed);
    s.chain.rate_hz = rate_hz;
    let out = simulate(&s).unwrap();
    (sensor, out.samples, CalibOptions::for_profile(&profile))
}

#[test]
fn calibration_recovers_m_and_b_of_a_simulated_mag649() {
    for seed in [1, 2] {
        let (sensor, samples, options) = spin("mag649", seed, 1000.0);
        let truth = sensor.true_correction();
        for (label, opts) in [
            ("full", options.clone()),
            ("plain", options.plain_algebraic()),
        ] {
            let rep = calibrate(&samples, &opts).unwrap();
            let c = rep.correction;
            for i in 0..3 {
                let db = (c.offset_nt[i] - truth.offset_nt[i]).abs();
                assert!(
                    db < 0.5,
                    "{label} seed {seed}: offset axis {i} off by {db} nT"
                );
            }
            // Scale the fitted M to the true field strength before comparing shapes.
            let k = 45_000.0 / rep.field_nt;
            let (gf, gt) = (gram(&c.scaled(k).matrix), gram(&truth.matrix));
            let worst = (0..9)
                .map(|n| (gf[n / 3][n % 3] - gt[n / 3][n % 3]).abs())
                .fold(0.0, f64::max);
            eprintln!(
                "{label} seed {seed}: offset error {:.3?} nT, max |MᵀM − M₀ᵀM₀| {worst:.2e}",
                (0..3)
                    .map(|i| c.offset_nt[i] - truth.offset_nt[i])
                    .collect::<Vec<_>>()
            );
            // The errors themselves are ~1e-2 (1° non-orthogonality, 0.5 % scale).
            assert!(worst < 2e-5, "{label} seed {seed}: MᵀM off by {worst:e}");
        }
    }
}

/// Spread of |B| of the same sensor held still for as long: its noise level.
fn static_noise_std(seed: u64, rate_hz: f64) -> f64 {
    let profile = shipped("mag649").unwrap();
    let sensor = SensorModel::from_profile(&profile, seed);
    let mut s = Scenario::new(sensor, hold_for(60.0, 1), seed + 100);
    s.chain.rate_hz = rate_hz;
    let out = simulate(&s).unwrap();
    let m: Vec<f64> = out.samples.iter().map(|x| x.magnitude_nt()).collect();
    let mean = m.iter().sum::<f64>() / m.len() as f64;
    (m.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / m.len() as f64).sqrt()
}

#[test]
fn wide_band_residual_is_at_the_noise_level() {
    let (sensor, samples, options) = spin("mag649", 3, 3000.0);
    let rep = calibrate(&samples, &options).unwrap();
    let fitted = magnitude_std(&samples, &rep.correction);
    let truth = magnitude_std(&samples, &sensor.true_correction());
    let still = static_noise_std(3, 3000.0);
    eprintln!(
        "corrected |B| std: fit {fitted:.4} nT, true correction {truth:.4} nT, sensor held still {still:.4} nT"
    );
    assert!(
        fitted < 1.2 * still,
        "fit residual {fitted} nT vs noise {still} nT"
    );
    assert!(
        fitted <= truth + 0.005,
        "the fit should not do worse than the truth: {fitted} vs {truth}"
    );
}
