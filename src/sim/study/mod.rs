//! The hardware study (the study's Appendix 2, "method for finding the best hardware
//! configuration"): simulate a spin for each hardware configuration and calibrate it both
//! ways — by the study's own method (the plain algebraic "RMS" fit on every sample,
//! [`methods::plain_rms_fit`]) and by fluxmap's engine — then compare the spread of |B| on the
//! spin and the heading error on held-out static orientations ([`heading`]).
//!
//! Every case uses the same seed, so the sensor's errors, the spin path and the noise are the
//! same draw in every row and the rows differ only by the parameter swept. [`table13`] is the
//! study's own set-up with its published figures.

pub mod heading;
pub mod methods;
pub mod table13;

use super::error::SimError;
use super::run::{DEFAULT_SPIN_RATE_DEG_S, MotionPlan, Scenario, simulate};
use super::sensor::{AnalogNoise, ChainConfig, SensorErrors, SensorModel};
use crate::calib::CalibOptions;
use crate::profile::SensorProfile;
use heading::{HELD_OUT_HOLDS, heading_error_nt, held_out_means};
use methods::{fluxmap_fit, magnitude_spread, plain_rms_fit};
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

/// How the sensor is turned in a case.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StudySpin {
    /// fluxmap's hand spin (smooth turns to way-points spread over the sphere) at a mean rate.
    Hand { spin_rate_deg_s: f64 },
    /// The study's path: `points` random orientations joined by equal-time linear turns.
    RandomPoints { points: u32 },
}

/// Which errors the simulated unit has.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StudyErrors {
    /// Every spec at its limit (scale, non-orthogonality, offset), random signs.
    AtSpec,
    /// Only the axes' non-orthogonality, this many degrees per pair (the study's simulation
    /// lists "orthogonality error between axes: 1 degree" and nothing else).
    NonOrthogonality { deg: f64 },
}

/// One hardware configuration to simulate.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyCase {
    /// Which sweep the case belongs to ("bandwidth", "profile", "spin rate", "duration",
    /// "table 13").
    pub group: &'static str,
    /// The sensor profile's short name the case starts from.
    pub sensor: String,
    pub bandwidth_hz: Option<f64>,
    pub internal_avg: u32,
    pub rate_hz: f64,
    pub spin: StudySpin,
    pub duration_s: f64,
    pub errors: StudyErrors,
    /// The chain's analog rate, Hz (None: the profile's chain, 50 kHz).
    pub analog_rate_hz: Option<f64>,
    /// The study's analog self-noise in place of the profile's converter noise (None: the
    /// profile's noise).
    pub analog_noise: Option<AnalogNoise>,
}

/// The outcome of one case: both methods on the same spin. Variances are nT² (the study wrote
/// "nT"); a figure a refused fit could not give is NaN (null in JSON).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StudyRow {
    pub group: &'static str,
    pub sensor: String,
    /// −3 dB bandwidth, Hz (None: wide band).
    pub bandwidth_hz: Option<f64>,
    pub internal_avg: u32,
    pub rate_hz: f64,
    /// The hand spin's asked mean rate, °/s (None: the study's random-point path).
    pub spin_rate_deg_s: Option<f64>,
    /// The random-point path's r (None: a hand spin).
    pub points: Option<u32>,
    /// The spin's median turn rate as fluxmap measured it, °/s.
    pub median_rate_deg_s: f64,
    pub duration_s: f64,
    pub samples: usize,
    pub raw_ptp_nt: f64,
    pub raw_var_nt2: f64,
    /// The study's method (plain algebraic fit on every sample): |B| over the whole spin.
    pub plain_calibrated_ptp_nt: f64,
    pub plain_calibrated_var_nt2: f64,
    /// fluxmap's method: |B| as it corrects the readings, the chain's dynamics undone at every
    /// sample, less the samples whose derivative window misfits (`calib::compensated`).
    pub calibrated_ptp_nt: f64,
    pub calibrated_var_nt2: f64,
    /// The same with nothing left out (every sample with a whole derivative window).
    pub unscreened_calibrated_ptp_nt: f64,
    /// Share of the spin's samples left out of `calibrated_ptp_nt`, %.
    pub excluded_pct: f64,
    /// How many of the spin's samples fluxmap used (the rest it left out, saying why).
    pub samples_used: usize,
    /// p-p of the mean corrected |B| over `holds` held-out static orientations, each method.
    pub plain_heading_error_nt: f64,
    pub heading_error_nt: f64,
    pub holds: usize,
    /// Why a fit was refused, if one was.
    pub error: Option<String>,
}

/// The sweeps: the bandwidth × averaging grid at 250 Hz, the shipped profiles at the study's
/// rates, spin rate, and spin duration. `quick` keeps only what shows the study's trends, at
/// a lower analog rate.
pub fn study_cases(quick: bool) -> Vec<StudyCase> {
    let analog_rate_hz = quick.then_some(QUICK_ANALOG_RATE_HZ);
    let base = |group, bw: f64, avg| StudyCase {
        group,
        sensor: "mag649".to_string(),
        bandwidth_hz: Some(bw),
        internal_avg: avg,
        rate_hz: STUDY_RATE_HZ,
        spin: StudySpin::Hand {
            spin_rate_deg_s: DEFAULT_SPIN_RATE_DEG_S,
        },
        duration_s: STUDY_DURATION_S,
        errors: StudyErrors::AtSpec,
        analog_rate_hz,
        analog_noise: None,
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
            spin: StudySpin::Hand {
                spin_rate_deg_s: rate,
            },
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
                rate_hz: rate,
                ..base("profile", bw, avg)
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

/// The unit a case simulates: `profile` with the case's bandwidth, averaging and rate, and
/// the case's errors drawn from `seed`.
pub fn case_sensor(case: &StudyCase, profile: &SensorProfile, seed: u64) -> SensorModel {
    let mut profile = profile.clone();
    profile.bandwidth_hz = case.bandwidth_hz;
    profile.internal_avg = case.internal_avg;
    profile.default_rate_hz = Some(case.rate_hz);
    let at_spec = SensorErrors::at_spec(&profile, seed);
    let errors = match case.errors {
        StudyErrors::AtSpec => at_spec,
        StudyErrors::NonOrthogonality { deg } => SensorErrors {
            nonorthogonality_deg: at_spec.nonorthogonality_deg.map(|d| deg.copysign(d)),
            ..SensorErrors::NONE
        },
    };
    SensorModel::with_errors(&profile, errors)
}

fn motion_of(case: &StudyCase) -> MotionPlan {
    match case.spin {
        StudySpin::Hand { spin_rate_deg_s } => MotionPlan::Spin {
            duration_s: case.duration_s,
            spin_rate_deg_s,
        },
        StudySpin::RandomPoints { points } => MotionPlan::RandomPoints {
            duration_s: case.duration_s,
            points,
        },
    }
}

/// Simulates one case with `profile` (the case's bandwidth, averaging and rate override the
/// profile's), calibrates the spin both ways and measures both on held-out orientations.
pub fn run_case(
    case: &StudyCase,
    profile: &SensorProfile,
    seed: u64,
) -> Result<StudyRow, SimError> {
    let sensor = case_sensor(case, profile, seed);
    let mut chain = ChainConfig::for_profile(&sensor.profile);
    if let Some(rate) = case.analog_rate_hz {
        chain.analog_rate_hz = rate;
    }
    // The held-out holds keep the profile's noise: they measure the correction, and the study's
    // pink noise (0.1 nT/√Hz at 1 Hz) would put ≈ 0.24 nT rms into each 0.25 s hold mean, a
    // p-p of ≈ 1.3 nT over the holds whatever the correction.
    let holds = held_out_means(&sensor, &chain, HELD_OUT_HOLDS, seed)?;
    if let Some(noise) = case.analog_noise {
        // The study's pink noise replaces the profile's; the white per-sample noise stays.
        chain.pink_pt_per_rthz_at_1hz = 0.0;
        chain.analog_noise = Some(noise);
    }
    let scenario = Scenario {
        chain,
        ..Scenario::new(sensor.clone(), motion_of(case), seed)
    };
    let samples = simulate(&scenario)?.samples;
    let raw = magnitude_spread(&samples, None);
    let plain = plain_rms_fit(&samples);
    let full = fluxmap_fit(&samples, &CalibOptions::for_profile(&sensor.profile));
    let plain_spread = plain
        .as_ref()
        .map(|c| magnitude_spread(&samples, Some(c)))
        .ok();
    let error = match (&plain, &full) {
        (Err(e), _) => Some(format!("plain fit: {e}")),
        (_, Err(e)) => Some(format!("fluxmap: {e}")),
        _ => None,
    };
    let (spin_rate_deg_s, points) = match case.spin {
        StudySpin::Hand { spin_rate_deg_s } => (Some(spin_rate_deg_s), None),
        StudySpin::RandomPoints { points } => (None, Some(points)),
    };
    let full = full.ok();
    Ok(StudyRow {
        group: case.group,
        sensor: case.sensor.clone(),
        bandwidth_hz: case.bandwidth_hz,
        internal_avg: case.internal_avg,
        rate_hz: case.rate_hz,
        spin_rate_deg_s,
        points,
        median_rate_deg_s: full.as_ref().map_or(f64::NAN, |f| f.median_rate_deg_s),
        duration_s: case.duration_s,
        samples: samples.len(),
        raw_ptp_nt: raw.ptp,
        raw_var_nt2: raw.variance,
        plain_calibrated_ptp_nt: plain_spread.map_or(f64::NAN, |s| s.ptp),
        plain_calibrated_var_nt2: plain_spread.map_or(f64::NAN, |s| s.variance),
        calibrated_ptp_nt: full.as_ref().map_or(f64::NAN, |f| f.ptp_nt),
        calibrated_var_nt2: full.as_ref().map_or(f64::NAN, |f| f.var_nt2),
        unscreened_calibrated_ptp_nt: full.as_ref().map_or(f64::NAN, |f| f.unscreened_ptp_nt),
        excluded_pct: full.as_ref().map_or(f64::NAN, |f| f.excluded_pct),
        samples_used: full.as_ref().map_or(0, |f| f.samples_used),
        plain_heading_error_nt: plain
            .as_ref()
            .map_or(f64::NAN, |c| heading_error_nt(c, &holds)),
        heading_error_nt: full
            .as_ref()
            .map_or(f64::NAN, |f| heading_error_nt(&f.correction, &holds)),
        holds: holds.len(),
        error,
    })
}

/// Runs every case; `profile_of` resolves a case's sensor name to its profile.
pub fn run_study(
    cases: &[StudyCase],
    profile_of: impl Fn(&str) -> Option<SensorProfile>,
    seed: u64,
) -> Result<Vec<StudyRow>, SimError> {
    cases
        .iter()
        .map(|case| {
            let profile = profile_of(&case.sensor).ok_or_else(|| {
                SimError::invalid("sensor", format!("no sensor profile '{}'", case.sensor))
            })?;
            run_case(case, &profile, seed)
        })
        .collect()
}

/// The rows of the bandwidth × averaging grid (Table 13's cells), in the order given.
pub fn bandwidth_cells(rows: &[StudyRow]) -> Vec<&StudyRow> {
    rows.iter()
        .filter(|r| r.group == "bandwidth" || r.group == table13::TABLE13_GROUP)
        .collect()
}
