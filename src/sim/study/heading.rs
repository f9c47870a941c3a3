//! The heading error of a correction: the p-p, over held-out static orientations of the same
//! sensor, of the mean corrected |B| of each hold. It measures the calibration alone — no turn,
//! so no smear — on orientations the training spin never saw.

use super::super::error::SimError;
use super::super::motion::OrientationState;
use super::super::run::{MotionPlan, Scenario, simulate};
use super::super::sensor::{ChainConfig, SensorModel, economical_analog_rate_hz};
use crate::calib::Correction;

/// Held-out static orientations per case (the acceptance asks for at least 300).
pub const HELD_OUT_HOLDS: u32 = 320;
/// Time constants of the slowest part of the chain a hold waits before it is averaged: the
/// turn into it decays to e^−20 (a 90,000 nT swing to well below a picotesla).
const SETTLE_TIME_CONSTANTS: f64 = 20.0;
/// Seconds of each hold averaged after it settled.
const AVERAGED_S: f64 = 0.25;
/// Seed offset of the held-out orientations (never the training spin's draw).
const HELD_OUT_SEED: u64 = 0x04E1_D0E7;

/// How long the chain takes to settle after a turn, s: the filter's slowest time constant and
/// the converter's averaging window.
pub fn settle_s(chain: &ChainConfig) -> f64 {
    let filter_tau_s = chain.bandwidth_hz.map_or(0.0, |bw| {
        chain.filter_order as f64 / (2.0 * std::f64::consts::PI * bw)
    });
    SETTLE_TIME_CONSTANTS * filter_tau_s + chain.internal_avg as f64 / chain.rate_hz
}

/// Mean raw reading of each of `holds` static orientations of `sensor` through `chain`, each
/// averaged after it settled. A static sensor needs no 50 kHz: the chain runs at the
/// economical analog rate.
pub fn held_out_means(
    sensor: &SensorModel,
    chain: &ChainConfig,
    holds: u32,
    seed: u64,
) -> Result<Vec<[f64; 3]>, SimError> {
    let settle = settle_s(chain);
    // static_holds spends the first quarter of each hold (at most 2 s) turning into it.
    let hold_s = (settle + AVERAGED_S) / 0.75;
    let mut chain = chain.clone();
    chain.analog_rate_hz = economical_analog_rate_hz(chain.rate_hz, chain.bandwidth_hz);
    let scenario = Scenario {
        chain,
        record_truth: true,
        ..Scenario::new(
            sensor.clone(),
            MotionPlan::Static {
                duration_s: hold_s * holds as f64,
                holds,
            },
            seed ^ HELD_OUT_SEED,
        )
    };
    let out = simulate(&scenario)?;
    let mut means = Vec::with_capacity(holds as usize);
    let mut acc = ([0.0; 3], 0usize);
    let mut start: Option<f64> = None;
    for (s, tr) in out.samples.iter().zip(&out.truth) {
        if tr.state == OrientationState::Static {
            let t0 = *start.get_or_insert(s.t);
            if s.t - t0 >= settle && s.is_finite() {
                (0..3).for_each(|k| acc.0[k] += s.raw[k]);
                acc.1 += 1;
            }
        } else if start.take().is_some() {
            push_mean(&mut means, &mut acc);
        }
    }
    push_mean(&mut means, &mut acc);
    Ok(means)
}

fn push_mean(means: &mut Vec<[f64; 3]>, acc: &mut ([f64; 3], usize)) {
    if acc.1 > 0 {
        means.push(acc.0.map(|v| v / acc.1 as f64));
    }
    *acc = ([0.0; 3], 0);
}

/// p-p of the corrected |B| of the hold means, nT (NaN without holds).
pub fn heading_error_nt(correction: &Correction, hold_means: &[[f64; 3]]) -> f64 {
    let (lo, hi) = hold_means
        .iter()
        .map(|h| correction.magnitude_nt(*h))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), m| {
            (lo.min(m), hi.max(m))
        });
    if hold_means.is_empty() {
        f64::NAN
    } else {
        hi - lo
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::profiles::shipped;
    use crate::sim::sensor::SensorErrors;

    #[test]
    fn the_true_correction_has_a_heading_error_near_the_noise_and_none_has_hundreds() {
        let mut p = shipped("mag648").unwrap();
        p.default_rate_hz = Some(250.0);
        let sensor = SensorModel::with_errors(&p, SensorErrors::at_spec(&p, 3));
        let chain = ChainConfig::for_profile(&p);
        let means = held_out_means(&sensor, &chain, 40, 3).unwrap();
        assert_eq!(means.len(), 40);
        let truth = heading_error_nt(&sensor.true_correction(), &means);
        let none = heading_error_nt(&Correction::IDENTITY, &means);
        assert!(truth < 0.2, "true correction {truth} nT");
        assert!(none > 300.0, "uncorrected {none} nT");
        assert!(heading_error_nt(&Correction::IDENTITY, &[]).is_nan());
    }
}
