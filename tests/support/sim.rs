//! Short names for the simulator's motions, so a scenario reads in one line, and the heading
//! error of a correction over held-out static orientations.

use fluxmap::Sample;
use fluxmap::calib::Correction;
use fluxmap::sim::MotionPlan;
use fluxmap::sim::motion::OrientationState;
use fluxmap::sim::run::{Scenario, simulate};
use fluxmap::sim::sensor::{SensorErrors, SensorModel};

/// A hand spin through random orientations for `duration_s` at `spin_rate_deg_s`.
pub fn spin_for(duration_s: f64, spin_rate_deg_s: f64) -> MotionPlan {
    MotionPlan::Spin {
        duration_s,
        spin_rate_deg_s,
    }
}

/// `holds` random orientations, each held for `duration_s / holds`.
pub fn hold_for(duration_s: f64, holds: u32) -> MotionPlan {
    MotionPlan::Static { duration_s, holds }
}

/// The Mag-649: 1° non-orthogonality, 0.5 % scale error, 100 nT offset.
pub fn spec_errors() -> SensorErrors {
    SensorErrors {
        scale: [0.005, -0.005, 0.003],
        nonorthogonality_deg: [1.0, -0.8, 0.6],
        offset_nt: [100.0, -100.0, 70.0],
        warmup_drift_nt: [0.0; 3],
    }
}

/// Mean raw reading of every static hold, skipping the first `settle_s` of each.
pub fn hold_means(mut sc: Scenario, settle_s: f64) -> Vec<[f64; 3]> {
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

/// The p-p of the corrected |B| of the hold means, nT.
pub fn heading_error_nt(c: &Correction, holds: &[[f64; 3]]) -> f64 {
    spread_nt(holds.iter().map(|h| c.magnitude_nt(*h)))
}

/// Max − min, nT.
pub fn spread_nt(m: impl Iterator<Item = f64>) -> f64 {
    let (lo, hi) = m.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    hi - lo
}

/// A spin of `sensor` by the simulator at `rate_hz` with `internal_avg`.
pub fn sim_spin(
    sensor: &SensorModel,
    rate_hz: f64,
    internal_avg: u32,
    spin: MotionPlan,
    seed: u64,
) -> Vec<Sample> {
    let mut sc = Scenario::new(sensor.clone(), spin, seed);
    sc.chain.rate_hz = rate_hz;
    sc.chain.internal_avg = internal_avg;
    simulate(&sc).expect("spin simulates").samples
}
