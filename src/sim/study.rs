//! The hardware study (the study's Appendix 2, "method for finding the best hardware
//! configuration"): simulate a spin for each hardware configuration, calibrate it with the
//! real engine, and compare the spread of |B| before and after.
//!
//! Every case uses the same seed, so the sensor's errors, the spin path and the noise are the
//! same draw in every row and the rows differ only by the parameter swept.

use super::error::SimError;
use super::run::{DEFAULT_SPIN_RATE_DEG_S, MotionPlan, Scenario, simulate};
use super::sensor::{ChainConfig, SensorErrors, SensorModel};
use crate::calib::quality::Spread;
use crate::calib::{CalibOptions, Correction, calibrate};
use crate::profile::SensorProfile;
use crate::sample::Sample;
use serde::Serialize;

/// The study's calibration time, s.
pub const STUDY_DURATION_S: f64 = 60.0;
/// The study's sampling rate for Table 13, Hz.
pub const STUDY_RATE_HZ: f64 = 250.0;
/// The study's converter averaging ("every 5 samples").
pub const STUDY_INTERNAL_AVG: u32 = 5;
/// The study's bandwidths for Table 13, Hz.
pub const STUDY_BANDWIDTHS_HZ: [f64; 3] = [5.0, 30.0, 250.0];
/// The analog rate of a quick study, Hz: well above every bandwidth and rate it sweeps.
const QUICK_ANALOG_RATE_HZ: f64 = 10_000.0;

/// One hardware configuration to simulate.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyCase {
    /// Which sweep the case belongs to ("bandwidth", "profile", "spin rate", "duration").
    pub group: &'static str,
    /// The sensor profile's short name the case starts from.
    pub sensor: String,
    pub bandwidth_hz: Option<f64>,
    pub internal_avg: u32,
    pub rate_hz: f64,
    pub spin_rate_deg_s: f64,
    pub duration_s: f64,
}

/// The outcome of one case. Variances are nT² (the study wrote "nT").
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StudyRow {
    pub group: &'static str,
    pub sensor: String,
    /// −3 dB bandwidth, Hz (None: wide band).
    pub bandwidth_hz: Option<f64>,
    pub internal_avg: u32,
    pub rate_hz: f64,
    pub spin_rate_deg_s: f64,
    pub duration_s: f64,
    pub samples: usize,
    pub raw_ptp_nt: f64,
    pub raw_var_nt2: f64,
    /// After the study's method: the plain algebraic ellipsoid fit.
    pub calibrated_ptp_nt: f64,
    pub calibrated_var_nt2: f64,
    /// After fluxmap's full fit (refinement and dynamics).
    pub full_ptp_nt: f64,
    pub full_var_nt2: f64,
    /// Why a fit was refused, if it was.
    pub error: Option<String>,
}

/// The sweeps: Table 13 (bandwidth × averaging at 250 Hz), the shipped profiles at the study's
/// rates, spin rate, and spin duration. `quick` keeps only what shows the study's trends.
pub fn study_cases(quick: bool) -> Vec<StudyCase> {
    let base = |group, bw: f64, avg| StudyCase {
        group,
        sensor: "mag649".to_string(),
        bandwidth_hz: Some(bw),
        internal_avg: avg,
        rate_hz: STUDY_RATE_HZ,
        spin_rate_deg_s: DEFAULT_SPIN_RATE_DEG_S,
        duration_s: STUDY_DURATION_S,
    };
    let mut cases = Vec::new();
    for bw in STUDY_BANDWIDTHS_HZ {
        for avg in [STUDY_INTERNAL_AVG, 1] {
            cases.push(base("bandwidth", bw, avg));
        }
    }
    let spin_rates: &[f64] = if quick {
        &[36.0, 180.0]
    } else {
        &[36.0, 90.0, 180.0, 360.0]
    };
    for &rate in spin_rates {
        cases.push(StudyCase {
            spin_rate_deg_s: rate,
            ..base("spin rate", 30.0, 1)
        });
    }
    if quick {
        return cases;
    }
    // The study's final configurations (its Table 1), with and without averaging.
    for (sensor, bw, rate) in [
        ("mag649", 1000.0, 250.0),
        ("mag649", 1000.0, 3000.0),
        ("mag648", 30.0, 250.0),
        ("mag648", 30.0, 1000.0),
    ] {
        for avg in [STUDY_INTERNAL_AVG, 1] {
            cases.push(StudyCase {
                group: "profile",
                sensor: sensor.to_string(),
                bandwidth_hz: Some(bw),
                internal_avg: avg,
                rate_hz: rate,
                spin_rate_deg_s: DEFAULT_SPIN_RATE_DEG_S,
                duration_s: STUDY_DURATION_S,
            });
        }
    }
    // Below ~40 s at 36 °/s a spin covers too little of the sphere for any fit.
    for duration in [40.0, 60.0, 120.0] {
        cases.push(StudyCase {
            duration_s: duration,
            ..base("duration", 30.0, 1)
        });
    }
    cases
}

/// Simulates one case with `profile` (the case's bandwidth, averaging and rate override the
/// profile's) and calibrates it both ways.
pub fn run_case(
    case: &StudyCase,
    profile: &SensorProfile,
    seed: u64,
    quick: bool,
) -> Result<StudyRow, SimError> {
    let mut profile = profile.clone();
    profile.bandwidth_hz = case.bandwidth_hz;
    profile.internal_avg = case.internal_avg;
    profile.default_rate_hz = Some(case.rate_hz);
    let sensor = SensorModel::with_errors(&profile, SensorErrors::at_spec(&profile, seed));
    let mut chain = ChainConfig::for_profile(&profile);
    if quick {
        chain.analog_rate_hz = QUICK_ANALOG_RATE_HZ;
    }
    let scenario = Scenario {
        chain,
        ..Scenario::new(
            sensor,
            MotionPlan::Spin {
                duration_s: case.duration_s,
                spin_rate_deg_s: case.spin_rate_deg_s,
            },
            seed,
        )
    };
    let out = simulate(&scenario)?;
    let raw = magnitude_spread(&out.samples, None);
    let options = CalibOptions::for_profile(&profile);
    let plain = calibrate(&out.samples, &options.plain_algebraic());
    let full = calibrate(&out.samples, &options);
    let spread_of = |r: &Result<crate::calib::CalibReport, crate::calib::CalibError>| match r {
        Ok(rep) => magnitude_spread(&out.samples, Some(&rep.correction)),
        Err(_) => Spread {
            n: 0,
            mean: f64::NAN,
            ptp: f64::NAN,
            variance: f64::NAN,
        },
    };
    let (p, f) = (spread_of(&plain), spread_of(&full));
    let error = [("plain fit", &plain), ("full fit", &full)]
        .iter()
        .find_map(|(name, r)| r.as_ref().err().map(|e| format!("{name}: {e}")));
    Ok(StudyRow {
        group: case.group,
        sensor: case.sensor.clone(),
        bandwidth_hz: case.bandwidth_hz,
        internal_avg: case.internal_avg,
        rate_hz: case.rate_hz,
        spin_rate_deg_s: case.spin_rate_deg_s,
        duration_s: case.duration_s,
        samples: out.samples.len(),
        raw_ptp_nt: raw.ptp,
        raw_var_nt2: raw.variance,
        calibrated_ptp_nt: p.ptp,
        calibrated_var_nt2: p.variance,
        full_ptp_nt: f.ptp,
        full_var_nt2: f.variance,
        error,
    })
}

/// Spread of |B| over all samples, raw or corrected.
fn magnitude_spread(samples: &[Sample], correction: Option<&Correction>) -> Spread {
    let m: Vec<f64> = samples
        .iter()
        .map(|s| match correction {
            Some(c) => c.magnitude_nt(s.raw),
            None => s.magnitude_nt(),
        })
        .collect();
    Spread::of(&m)
}

/// Runs every case; `profile_of` resolves a case's sensor name to its profile.
pub fn run_study(
    cases: &[StudyCase],
    profile_of: impl Fn(&str) -> Option<SensorProfile>,
    seed: u64,
    quick: bool,
) -> Result<Vec<StudyRow>, SimError> {
    cases
        .iter()
        .map(|case| {
            let profile = profile_of(&case.sensor).ok_or_else(|| {
                SimError::invalid("sensor", format!("no sensor profile '{}'", case.sensor))
            })?;
            run_case(case, &profile, seed, quick)
        })
        .collect()
}
