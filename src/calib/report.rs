//! What a calibration is asked for and what it answers: the options, the report of an accepted
//! fit, and the samples it left out and why.

use super::calibration::{Calibration, Correction, LeftOutCount};
use super::coverage::SphereCoverage;
use super::dynamics::smear_bias_nt;
use super::gate::FitQuality;
use super::observability::Observability;
use super::quality::{Histogram, Quality};
use crate::profile::SensorProfile;

/// How the corrected sphere's radius is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Normalize {
    /// The RMS distance of the raw readings from the fitted centre (default): |B| keeps the
    /// sensor's own scale.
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
    /// The sensor's full-scale range, ± nT: readings at or beyond it are saturated.
    pub range_nt: Option<f64>,
    /// The sensor's white noise and quantisation, nT rms (None: measured on the spin).
    pub noise_nt: Option<f64>,
    /// Return a fit whose residual the sensor does not explain (marked poor) instead of
    /// refusing it.
    pub accept_poor_fit: bool,
    /// How far a warm sensor's offset wanders between spins of one session, nT.
    pub offset_stability_nt: f64,
    /// And how fast it drifts with time, nT per hour.
    pub offset_drift_nt_per_h: f64,
}

/// A sensor whose profile says nothing about its offset's stability: spins of one session
/// may differ by this much (a few nT for a fluxgate, more for anything unknown; the spins'
/// own noise is added on top, so a noisy MEMS sensor is judged by its noise).
pub const GENERIC_OFFSET_STABILITY_NT: f64 = 20.0;
/// And its drift with time, nT per hour.
pub const GENERIC_OFFSET_DRIFT_NT_PER_H: f64 = 20.0;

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
            min_coverage: 0.40,
            min_samples: 50,
            range_nt: None,
            noise_nt: None,
            accept_poor_fit: false,
            offset_stability_nt: GENERIC_OFFSET_STABILITY_NT,
            offset_drift_nt_per_h: GENERIC_OFFSET_DRIFT_NT_PER_H,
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
            range_nt: profile.range_nt,
            noise_nt: super::gate::profile_noise_nt(
                profile.noise_white_nt,
                profile.range_nt,
                profile.adc_bits,
            ),
            offset_stability_nt: profile
                .offset_stability_nt
                .unwrap_or(GENERIC_OFFSET_STABILITY_NT),
            offset_drift_nt_per_h: profile
                .offset_drift_nt_per_h
                .unwrap_or(GENERIC_OFFSET_DRIFT_NT_PER_H),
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
    /// At or beyond the sensor's full-scale range.
    Saturated,
    /// Nowhere near every other reading: a sentinel value, a zero, a transmission glitch.
    Glitch,
    /// Turned faster than the sensor's bandwidth and converter averaging allow.
    TooFast,
    /// Next to a gap in the time stamps (or the ends), where the turn cannot be measured.
    TimeGap,
    /// Far off the fitted ellipsoid (a spike, a nearby iron object passing).
    Outlier,
}

impl LeftOutReason {
    pub fn describe(&self) -> &'static str {
        match self {
            LeftOutReason::NonFinite => "not a finite number",
            LeftOutReason::Saturated => "at or beyond the sensor's range (saturated)",
            LeftOutReason::Glitch => "nowhere near the other readings (a glitch or sentinel value)",
            LeftOutReason::TooFast => "turned too fast for the sensor's bandwidth",
            LeftOutReason::TimeGap => {
                "at the ends or next to a gap in the time stamps, where the turn rate is unknown"
            }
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
    /// Quality of the corrected readings with the chain's dynamics undone at every sample
    /// (when the fit undid any), less the samples `compensated_left_out` counts: the
    /// calibration's own error on its training spin (`calib::compensated`).
    pub quality_compensated: Option<Quality>,
    /// What `quality_compensated` leaves out: samples whose derivative window misfits (the
    /// spin's corners) or runs off an end.
    pub compensated_left_out: Option<super::compensated::LeftOutOfCompensated>,
    pub coverage: SphereCoverage,
    pub condition_number: f64,
    /// |B| − field over the used samples.
    pub residual_histogram: Histogram,
    /// Median angular rate of the spin, °/s (by the time stamps: see
    /// [`CalibReport::turn_rate_judged`]).
    pub median_rate_deg_s: f64,
    /// Median spacing of the samples' time stamps, s.
    pub median_spacing_s: f64,
    /// How well the fit explains the readings (the gate of `calib::gate`).
    pub fit_quality: FitQuality,
    /// What the spin's directions determine (`calib::observability`).
    pub observability: Observability,
    /// With several spins united (the TUI's `a`): each spin's residual alone and united.
    pub per_spin: Vec<PerSpin>,
    pub warnings: Vec<String>,
    /// Where the smear compensation took its turn rates from: the front ends judge the
    /// file's time order by it (rows out of order or sharing stamps cannot give turn rates
    /// taken along the rows).
    pub turn_rates: TurnRatesFrom,
}

/// Where the dynamics' turn rates (and the derivatives the smear is undone by) came from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TurnRatesFrom {
    /// No smear was worth undoing: the time stamps gave only the median turn rate shown.
    #[default]
    NotUsed,
    /// The time stamps, each derivative window checked for gaps (windows over a gap, a step
    /// back or a repeated stamp left out).
    Stamps,
    /// The rows' order at the median spacing: most spacings were off the median (coarse or
    /// jittery stamps of a converter taken to run steadily), so the stamps were not used.
    RowOrder,
    /// The rows' order at the spacing the rate gives: coarse stamps of a steady sampler (most
    /// steps zero, the rest one tick, as many samples to each tick along the recording), the
    /// samples re-stamped evenly at the elapsed time over their count
    /// ([`super::coarse_stamps`]), not at their stamps.
    Rate,
}

/// One spin of a united fit: its residual alone (None: refused alone) and under the union.
#[derive(Clone, Debug, PartialEq)]
pub struct PerSpin {
    pub name: String,
    pub alone_std_nt: Option<f64>,
    pub united_std_nt: f64,
}

/// Samples further apart than this cannot tell a hand spin's turn rate, s: it turns tens of
/// degrees between them (and a file of whole-second stamps, or one stamped at a guessed
/// 1 Hz, gives a figure of its stamps, not of the turn: "0 °/s" of the real spin).
pub const MAX_TURN_RATE_SPACING_S: f64 = 0.5;

/// The note on samples more than [`MAX_TURN_RATE_SPACING_S`] apart, said of `what` ("a
/// hand spin"; `map`: "a walked survey", and how far apart that puts them along a strip):
/// slow for a hand sensor, and the spacing a time column in milliseconds read as seconds
/// gives. None when they are closer (or the spacing is no number). Said of a file stamped at
/// a rate (no time column) too: it must not ask to drop a column the file does not have.
pub fn slow_samples_note(dt_s: f64, what: &str) -> Option<String> {
    (dt_s.is_finite() && dt_s > MAX_TURN_RATE_SPACING_S).then(|| {
        format!(
            "the samples are {dt_s:.3} s apart, slow for {what}: if the sensor ran faster, give its rate with --rate (a time column in other units than seconds, milliseconds?, is to be removed from the file first)"
        )
    })
}

impl CalibReport {
    /// Whether the stamps can tell the spin's turn rate: samples at most
    /// [`MAX_TURN_RATE_SPACING_S`] apart.
    pub fn turn_rate_judged(&self) -> bool {
        self.median_spacing_s.is_finite() && self.median_spacing_s <= MAX_TURN_RATE_SPACING_S
    }

    /// The turn rate in words: "median turn rate 52 °/s", or why it is not judged.
    pub fn turn_rate_text(&self) -> String {
        if self.turn_rate_judged() {
            format!("median turn rate {:.0} °/s", self.median_rate_deg_s)
        } else if self.median_spacing_s.is_finite() {
            format!(
                "median turn rate not judged: the samples are {:.3} s apart, too far to tell a hand spin's turn",
                self.median_spacing_s
            )
        } else {
            "median turn rate not judged: the time stamps do not increase".into()
        }
    }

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
            units: Some(profile.units),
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
            fit_quality: self.fit_quality.label(),
            observability_pct: 100.0 * self.observability.ratio,
            fluxmap_version: crate::VERSION.to_string(),
        }
    }
}

/// Counts `count` samples left out for `reason` (nothing when none were).
pub(super) fn push_left_out(list: &mut Vec<LeftOut>, reason: LeftOutReason, count: usize) {
    if count > 0 {
        list.push(LeftOut { reason, count });
    }
}

/// Adds `count` samples left out for `reason` to its entry (a new one when there is none).
pub(super) fn add_left_out(list: &mut Vec<LeftOut>, reason: LeftOutReason, count: usize) {
    match list.iter_mut().find(|l| l.reason == reason) {
        Some(l) => l.count += count,
        None => push_left_out(list, reason, count),
    }
}

/// What the surveyor should know about an accepted fit: thin or lopsided coverage, many
/// samples left out, a radius far off the expected field, a fast spin.
pub(super) fn warnings_for(r: &CalibReport, rough_field_nt: f64) -> Vec<String> {
    let mut w = Vec::new();
    let cov = 100.0 * r.coverage.fraction();
    if let Some(note) = r.observability.note(cov) {
        w.push(note);
    }
    if r.fit_quality.poor {
        w.push(format!(
            "poor fit, saved as asked: {}",
            r.fit_quality.complaint()
        ));
    }
    let (up, down) = r.coverage.hemisphere_fractions();
    if (up - down).abs() > 0.4 {
        w.push(format!(
            "one hemisphere is much better covered ({:.0} % against {:.0} %): turn the sensor upside down too",
            100.0 * up.max(down),
            100.0 * up.min(down)
        ));
    }
    let left = r.samples_left_out();
    if left * 10 > r.samples_total {
        w.push(format!(
            "{left} of {} samples were left out; see the reasons below",
            r.samples_total
        ));
    }
    if let Normalize::Field(f) = r.normalize
        && (rough_field_nt / f - 1.0).abs() > 0.1
    {
        w.push(format!(
            "the spin's own radius ({rough_field_nt:.0} nT) is {:.0} % off the expected field ({f:.0} nT): check the units and the place",
            100.0 * (rough_field_nt / f - 1.0)
        ));
    }
    if r.smear_s2 > 0.0 {
        let bias = smear_bias_nt(r.smear_s2, r.median_rate_deg_s.to_radians(), r.field_nt);
        if bias > 1.0 {
            w.push(format!(
                "the spin was fast for this sensor: about {bias:.1} nT of filter smear was compensated at the median rate of {:.0} °/s; spin more slowly for the best result",
                r.median_rate_deg_s
            ));
        }
    }
    w
}
