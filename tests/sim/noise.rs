//! The simulated sensor's noise and filter against its profile: the pink slope over a
//! 10-minute static run, the white floor, and the low-pass's −3 dB point.

use crate::support::sim::hold_for;
use fluxmap::io::profiles::shipped;
use fluxmap::sim::filter::LowPass;
use fluxmap::sim::noise::SensorNoise;
use fluxmap::sim::spectrum::{Psd, welch_psd};
use fluxmap::sim::{ChainConfig, Scenario, SensorModel, simulate};
use std::f64::consts::PI;

/// A static run of the Mag-649 at `rate_hz`, fully warmed up (so no drift colours the
/// spectrum), with the analog world stepped at 10 × the bandwidth.
fn static_run(
    rate_hz: f64,
    duration_s: f64,
    pink: bool,
    seed: u64,
) -> (Vec<[f64; 3]>, ChainConfig) {
    let profile = shipped("mag649").unwrap();
    let sensor = SensorModel::from_profile(&profile, seed);
    let mut s = Scenario::new(sensor, hold_for(duration_s, 1), seed);
    s.chain.rate_hz = rate_hz;
    s.chain.analog_rate_hz = 10_000.0;
    s.chain.powered_on_s = 100.0 * s.chain.warmup_s;
    if !pink {
        s.chain.pink_pt_per_rthz_at_1hz = 0.0;
    }
    let out = simulate(&s).unwrap();
    (out.samples.iter().map(|x| x.raw).collect(), s.chain)
}

/// Mean of consecutive blocks of `k` values (a decimation whose droop at 1 Hz from 20 Hz is
/// under 1 %).
fn block_means(v: &[f64], k: usize) -> Vec<f64> {
    v.chunks_exact(k)
        .map(|c| c.iter().sum::<f64>() / k as f64)
        .collect()
}

#[test]
fn ten_minute_static_run_has_the_pink_slope_within_0_15() {
    let rate = 1000.0;
    let (raw, chain) = static_run(rate, 600.0, true, 4);
    let alpha = chain.pink_alpha;
    let decim = 50; // → 20 Hz
    // The three axes' noises are independent draws of one spectrum: average their spectra.
    let mut mean_psd = Vec::new();
    let mut freq_hz = Vec::new();
    let mut axis_slopes = Vec::new();
    for axis in 0..3 {
        let series: Vec<f64> = raw.iter().map(|r| r[axis]).collect();
        let psd = welch_psd(&block_means(&series, decim), rate / decim as f64, 4096);
        axis_slopes.push(psd.log_slope(0.01, 1.0, 5));
        if mean_psd.is_empty() {
            mean_psd = vec![0.0; psd.psd.len()];
            freq_hz = psd.freq_hz.clone();
        }
        for (m, p) in mean_psd.iter_mut().zip(&psd.psd) {
            *m += p / 3.0;
        }
    }
    let psd = Psd {
        freq_hz,
        psd: mean_psd,
    };
    let slope = psd.log_slope(0.01, 1.0, 5);
    eprintln!("PSD slope 0.01–1 Hz: {slope:.3} (axes {axis_slopes:.3?}), target −{alpha}");
    assert!(
        (slope + alpha).abs() <= 0.15,
        "slope {slope:.3} vs −{alpha}"
    );
    for s in &axis_slopes {
        assert!((s + alpha).abs() <= 0.25, "an axis strays: {axis_slopes:?}");
    }
    // The level at 1 Hz: the profile's 20 pT/√Hz plus the white floor 2σ²/fs.
    let expect = (0.020f64).powi(2) + 2.0 * 0.1f64.powi(2) / rate;
    let got = psd.band_mean(0.8, 1.25);
    eprintln!("PSD at 1 Hz: {got:.3e} nT²/Hz, expected {expect:.3e}");
    assert!(
        (got / expect - 1.0).abs() < 0.25,
        "{got:.3e} vs {expect:.3e} nT²/Hz"
    );
}

#[test]
fn white_floor_is_as_configured() {
    let rate = 2000.0;
    let (raw, chain) = static_run(rate, 30.0, false, 5);
    let sigma = chain.noise_white_nt;
    let expect = 2.0 * sigma * sigma / rate;
    for axis in 0..3 {
        let series: Vec<f64> = raw.iter().map(|r| r[axis]).collect();
        let psd = welch_psd(&series, rate, 2048);
        let floor = psd.band_mean(20.0, 900.0);
        eprintln!("white floor axis {axis}: {floor:.4e} nT²/Hz, configured {expect:.4e}");
        assert!(
            (floor / expect - 1.0).abs() < 0.06,
            "axis {axis}: {floor:.3e} vs {expect:.3e}"
        );
        let mean = series.iter().sum::<f64>() / series.len() as f64;
        let rms =
            (series.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / series.len() as f64).sqrt();
        assert!((rms / sigma - 1.0).abs() < 0.03, "axis {axis}: rms {rms}");
    }
}

#[test]
fn white_plus_pink_floor_matches_the_design_at_high_frequency() {
    let rate = 2000.0;
    let (raw, chain) = static_run(rate, 30.0, true, 6);
    let design = SensorNoise::new(
        rate,
        chain.noise_white_nt,
        chain.pink_pt_per_rthz_at_1hz,
        chain.pink_alpha,
    );
    let series: Vec<f64> = raw.iter().map(|r| r[1]).collect();
    let psd = welch_psd(&series, rate, 2048);
    for (lo, hi) in [(50.0f64, 100.0f64), (200.0, 400.0), (500.0, 900.0)] {
        let f = (lo * hi).sqrt();
        let expect = 2.0 * chain.noise_white_nt.powi(2) / rate + design.pink_psd(f, rate);
        let got = psd.band_mean(lo, hi);
        assert!(
            (got / expect - 1.0).abs() < 0.12,
            "{lo}-{hi} Hz: {got:.3e} vs {expect:.3e}"
        );
    }
}

/// Amplitude of the steady response of `filter` to a unit sinusoid at `freq_hz`, by a
/// least-squares fit of sin and cos over whole periods after the transient.
fn measured_gain(mut filter: LowPass, freq_hz: f64, rate_hz: f64) -> f64 {
    let w = 2.0 * PI * freq_hz / rate_hz;
    let settle = (20.0 * rate_hz / freq_hz) as usize;
    let n = (50.0 * rate_hz / freq_hz).round() as usize;
    let (mut ss, mut sc) = (0.0, 0.0);
    let dc = 45_000.0;
    filter.step([dc; 3]);
    for i in 0..settle + n {
        let x = (w * i as f64).sin();
        let y = filter.step([dc + x, dc, dc])[0] - dc;
        if i >= settle {
            ss += y * (w * i as f64).sin();
            sc += y * (w * i as f64).cos();
        }
    }
    2.0 * (ss * ss + sc * sc).sqrt() / n as f64
}

/// The frequency where the measured gain falls to 1/√2, by bisection.
fn minus_3db_hz(chain: &ChainConfig) -> f64 {
    let (mut lo, mut hi) = (
        0.2 * chain.bandwidth_hz.unwrap(),
        5.0 * chain.bandwidth_hz.unwrap(),
    );
    for _ in 0..30 {
        let mid = (lo * hi).sqrt();
        let g = measured_gain(chain.lowpass().unwrap(), mid, chain.analog_rate_hz);
        if g > 0.5f64.sqrt() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (lo * hi).sqrt()
}

#[test]
fn filter_minus_3db_point_is_within_5_percent_of_the_bandwidth() {
    for name in ["mag649", "mag648"] {
        let profile = shipped(name).unwrap();
        for order in [1, 2, 3, 4] {
            for analog in [50_000.0, 10_000.0] {
                let mut chain = ChainConfig::for_profile(&profile);
                chain.filter_order = order;
                chain.analog_rate_hz = analog;
                let bw = chain.bandwidth_hz.unwrap();
                let f3 = minus_3db_hz(&chain);
                eprintln!(
                    "{name} order {order} analog {analog} Hz: −3 dB at {f3:.3} Hz (bandwidth {bw} Hz)"
                );
                assert!(
                    (f3 / bw - 1.0).abs() < 0.05,
                    "{name} order {order} at {analog} Hz: −3 dB at {f3:.2} Hz, bandwidth {bw}"
                );
            }
        }
    }
}
