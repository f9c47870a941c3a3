//! The calibration engine: options, the offline `calibrate`, and the live calibrator.

use super::calibration::{Calibration, Correction, LeftOutCount};
use super::coverage::SphereCoverage;
use super::error::CalibError;
use super::quality::{Histogram, Quality};
use crate::profile::SensorProfile;
use crate::sample::Sample;

/// How the corrected sphere's radius is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Normalize {
    /// The RMS radius of the corrected readings (default).
    #[default]
    Rms,
    /// The sphere of equal volume to the fitted ellipsoid (the study's alternative).
    Volume,
    /// A known field strength, nT (from `--field` or the World Magnetic Model).
    Field(f64),
}

impl Normalize {
    pub fn name(&self) -> &'static str {
        match self {
            Normalize::Rms => "rms",
            Normalize::Volume => "volume",
            Normalize::Field(_) => "field",
        }
    }
}

/// Everything a fit needs to know beyond the samples.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibOptions {
    pub normalize: Normalize,
    /// Moving-average window for the `_avg` quality figures, s.
    pub window_s: f64,
    /// The sensor's −3 dB bandwidth, Hz (None: assume wide band).
    pub bandwidth_hz: Option<f64>,
    /// Order of the sensor's low-pass.
    pub filter_order: u32,
    /// Samples averaged inside the converter (1 = none).
    pub internal_avg: u32,
    /// Geometric refinement after the algebraic fit.
    pub refine: bool,
    /// Compensate and screen the filter's smear of fast turns.
    pub dynamics: bool,
    /// Refuse below this share of the sphere covered, 0..1.
    pub min_coverage: f64,
    /// Refuse with fewer usable samples than this.
    pub min_samples: usize,
}

impl Default for CalibOptions {
    fn default() -> Self {
        CalibOptions {
            normalize: Normalize::Rms,
            window_s: 0.1,
            bandwidth_hz: None,
            filter_order: 1,
            internal_avg: 1,
            refine: true,
            dynamics: true,
            min_coverage: 0.30,
            min_samples: 50,
        }
    }
}

impl CalibOptions {
    /// Options that take the sensor's dynamics from its profile.
    pub fn for_profile(profile: &SensorProfile) -> Self {
        CalibOptions {
            bandwidth_hz: profile.bandwidth_hz,
            filter_order: profile.filter_order,
            internal_avg: profile.internal_avg,
            ..CalibOptions::default()
        }
    }

    /// The study's plain method: algebraic ellipsoid fit, no refinement, no dynamics.
    pub fn plain_algebraic(&self) -> Self {
        CalibOptions {
            refine: false,
            dynamics: false,
            ..self.clone()
        }
    }
}

/// Why samples were left out of a fit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum LeftOutReason {
    /// NaN or infinite time or field.
    NonFinite,
    /// Turned faster than the sensor's bandwidth and converter averaging allow.
    TooFast,
    /// Far off the fitted ellipsoid (a spike, a nearby iron object passing).
    Outlier,
}

impl LeftOutReason {
    pub fn describe(&self) -> &'static str {
        match self {
            LeftOutReason::NonFinite => "not a finite number",
            LeftOutReason::TooFast => "turned too fast for the sensor's bandwidth",
            LeftOutReason::Outlier => "far off the fitted ellipsoid (spike or nearby iron)",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LeftOut {
    pub reason: LeftOutReason,
    pub count: usize,
}

/// The outcome of an accepted fit, with everything the report and the profile show.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibReport {
    pub correction: Correction,
    /// Radius of the corrected sphere, nT.
    pub field_nt: f64,
    pub normalize: Normalize,
    /// e.g. "ellipsoid-rms + lm-refine + dynamics".
    pub method: String,
    /// Smear coefficient used for the dynamic compensation, s² (0 = none).
    pub smear_s2: f64,
    pub samples_total: usize,
    pub samples_used: usize,
    pub left_out: Vec<LeftOut>,
    pub quality_before: Quality,
    pub quality_after: Quality,
    pub coverage: SphereCoverage,
    pub condition_number: f64,
    /// |B| − field over the used samples.
    pub residual_histogram: Histogram,
    /// Median angular rate of the spin, °/s.
    pub median_rate_deg_s: f64,
    pub warnings: Vec<String>,
}

impl CalibReport {
    pub fn samples_left_out(&self) -> usize {
        self.left_out.iter().map(|l| l.count).sum()
    }

    /// The calibration profile of this fit; `created_utc` comes in from the caller's clock.
    pub fn to_calibration(
        &self,
        profile: &SensorProfile,
        serial: &str,
        created_utc: &str,
    ) -> Calibration {
        Calibration {
            sensor_model: profile.model.clone(),
            sensor_serial: serial.to_string(),
            created_utc: created_utc.to_string(),
            method: self.method.clone(),
            normalize: self.normalize.name().to_string(),
            matrix: self.correction.matrix,
            offset_nt: self.correction.offset_nt,
            field_nt: self.field_nt,
            smear_s2: self.smear_s2,
            samples_used: self.samples_used,
            samples_left_out: self.samples_left_out(),
            left_out: self
                .left_out
                .iter()
                .map(|l| LeftOutCount {
                    reason: l.reason.describe().to_string(),
                    count: l.count,
                })
                .collect(),
            coverage_pct: 100.0 * self.coverage.fraction(),
            condition_number: self.condition_number,
            quality_before: self.quality_before,
            quality_after: self.quality_after,
            fluxmap_version: crate::VERSION.to_string(),
        }
    }
}

/// Fits a calibration to one recording (or several united into one slice).
pub fn calibrate(samples: &[Sample], options: &CalibOptions) -> Result<CalibReport, CalibError> {
    let _ = (samples, options);
    unimplemented!("calibration engine lands in the next commit")
}

/// A live fit of the spin so far, from the accumulated moments.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveFit {
    pub correction: Correction,
    pub field_nt: f64,
    /// RMS of |B| − field over the samples so far, nT.
    pub residual_rms_nt: f64,
    pub samples: usize,
}

/// Feeds a spin a batch at a time; re-fits from moments without re-reading old samples.
///
/// It also keeps the samples (a 60 s spin at 3 kHz is 180,000 of them) so that the final,
/// refined fit of the review screen can run [`calibrate`] on them.
#[derive(Clone, Debug)]
pub struct LiveCalibrator {
    options: CalibOptions,
    samples: Vec<Sample>,
}

impl LiveCalibrator {
    pub fn new(options: CalibOptions) -> Self {
        LiveCalibrator {
            options,
            samples: Vec::new(),
        }
    }
    pub fn options(&self) -> &CalibOptions {
        &self.options
    }
    /// Adds a batch of samples (non-finite ones are counted and skipped).
    pub fn push(&mut self, batch: &[Sample]) {
        self.samples.extend_from_slice(batch);
    }
    /// All samples fed so far.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }
    /// Coverage of the sphere so far (directions relative to the current centre estimate).
    pub fn coverage(&self) -> &SphereCoverage {
        unimplemented!()
    }
    /// Angular rate over the last batch, °/s.
    pub fn angular_rate_deg_s(&self) -> f64 {
        unimplemented!()
    }
    /// The fastest rate the sensor's bandwidth and averaging allow without bias, °/s.
    pub fn rate_limit_deg_s(&self) -> f64 {
        unimplemented!()
    }
    /// Algebraic fit of everything so far (cheap: from the moments).
    pub fn fit(&self) -> Result<LiveFit, CalibError> {
        unimplemented!()
    }
    /// The full offline fit (refinement and dynamics) of everything so far.
    pub fn finish(&self) -> Result<CalibReport, CalibError> {
        calibrate(&self.samples, &self.options)
    }
}
