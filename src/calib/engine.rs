//! The calibration engine: options, the offline `calibrate`, and the live calibrator.

use super::calibration::{Calibration, Correction, LeftOutCount};
use super::coverage::SphereCoverage;
use super::dynamics::{
    derivative_half_window, rate_for_bias_rad_s, smear_bias_nt, smear_prior_s2, spin_dynamics,
};
use super::error::CalibError;
use super::fit::{Ellipsoid, centroid_frame, fit_ellipsoid};
use super::moments::{Frame, Moments};
use super::parallel::{map_chunks, map_ranges};
use super::quality::{
    BLOCKS_PER_THREAD, Histogram, HistogramBins, Quality, QualitySums, SERIES_BLOCK,
    effective_window_len, median_spacing_by, window_len_at,
};
use super::refine::{RefineInput, UnitModel, refine};
use super::thin::{RUN, runs, thinned};
use crate::profile::SensorProfile;
use crate::sample::{Sample, norm3};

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
            min_coverage: 0.40,
            min_samples: 50,
            range_nt: None,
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
    /// Quality of the corrected readings with the smear of fast turns compensated (when the
    /// fit compensated dynamics): the calibration's own error on its training spin.
    pub quality_compensated: Option<Quality>,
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

/// Smear below which dynamics are not worth compensating: the bias of a one-turn-per-second
/// spin stays under this many nT.
const NEGLIGIBLE_SMEAR_BIAS_NT: f64 = 0.05;
/// Readings whose uncompensated smear would exceed this are left out as too fast.
const MAX_COMPENSATED_BIAS_NT: f64 = 50.0;
/// No hand turns a sensor faster than this; faster readings are glitches.
const MAX_HAND_RATE_RAD_S: f64 = 4.0 * std::f64::consts::PI;
/// The refinement works on at most this many points (a stride through the spin).
const MAX_REFINE_POINTS: usize = 200_000;
/// Samples per core below which a full pass over the samples stays on one thread.
const PASS_CHUNK: usize = 100_000;
/// Residuals beyond this many robust standard deviations are outliers.
const OUTLIER_SIGMAS: f64 = 8.0;
/// The smear fitted on a spin may differ from the profile's, but not by more than this factor
/// (and it is never negative: it is half a variance).
const MAX_SMEAR_OVER_PRIOR: f64 = 10.0;

/// Fits a calibration to one recording (or several united into one slice).
///
/// The stages: keep the finite readings and refuse hopeless geometry; a first algebraic fit;
/// screen the dynamics (smear prior, derivatives, too-fast readings); fit and refine, once more
/// without outliers; normalise the radius; check coverage; measure quality.
pub fn calibrate(samples: &[Sample], options: &CalibOptions) -> Result<CalibReport, CalibError> {
    let total = samples.len();
    let mut left_out = Vec::new();
    let (finite, moments) = finite_samples(samples, options, &mut left_out)?;
    let dt_s = median_spacing_by(finite.len(), |i| finite[i].t);

    let first = fit_moments_with_coverage_check(&finite, None, &moments, options)?;
    let frame = centroid_frame(&moments).ok();
    // (The fit succeeded, so the moments hold readings: the radius is a number.)
    let rough_field_nt = radius_from_moments(&moments, first.centre_nt).unwrap_or(f64::NAN);
    let mut screen = screen_dynamics(
        &finite,
        dt_s,
        &first,
        rough_field_nt,
        options,
        &mut left_out,
    )?;

    // What the screening left out is marked, not copied out: the fit works on the finite
    // readings with a mask, and the ones used are copied once, after it.
    let dd: Vec<[f64; 3]> = std::mem::take(&mut screen.second);
    let screened_out = screen.keep.iter().filter(|k| !**k).count();
    let start = if screened_out == 0 {
        first
    } else {
        let kept = moments_without(&finite, &moments, &screen.keep);
        fit_moments_with_coverage_check(&finite, Some(&screen.keep), &kept, options)?
    };
    let fit = fit_and_refine(
        &finite,
        &dd,
        &moments,
        screen.keep.clone(),
        start,
        frame,
        &screen,
        options,
    )?;
    let (used_copy, used_dd) = match &fit.inliers {
        Some(keep) => {
            push_left_out(
                &mut left_out,
                LeftOutReason::Outlier,
                keep.iter().filter(|k| !**k).count() - screened_out,
            );
            let dd_kept = if dd.is_empty() { dd } else { select(&dd, keep) };
            (select(&finite, keep), dd_kept)
        }
        None => (Vec::new(), dd),
    };
    let used: &[Sample] = if fit.inliers.is_some() {
        &used_copy
    } else {
        &finite
    };
    if used.len() < options.min_samples {
        return Err(CalibError::TooFewSamples {
            got: used.len(),
            need: options.min_samples,
        });
    }

    let (field_nt, correction) = normalised(&fit.unit, &fit.kept_moments, options.normalize)?;
    let coverage = coverage_of(used, &correction);
    if coverage.fraction() < options.min_coverage {
        return Err(CalibError::TooLittleCoverage {
            coverage_pct: 100.0 * coverage.fraction(),
            need_pct: 100.0 * options.min_coverage,
        });
    }
    let assessed = assess(
        used,
        &used_dd,
        &correction,
        field_nt,
        fit.smear_s2,
        options.window_s,
    );

    let mut report = CalibReport {
        correction,
        field_nt,
        normalize: options.normalize,
        method: fit.method,
        smear_s2: fit.smear_s2,
        samples_total: total,
        samples_used: used.len(),
        left_out,
        quality_before: assessed.before,
        quality_after: assessed.after,
        quality_compensated: assessed.compensated,
        coverage,
        condition_number: fit.ellipsoid.condition_number,
        residual_histogram: assessed.residuals,
        median_rate_deg_s: screen.median_rate_deg_s,
        warnings: Vec::new(),
    };
    report.warnings = warnings_for(&report, rough_field_nt);
    report.warnings.extend(screen.notes);
    Ok(report)
}

/// The finite, plausible readings (borrowed when all are) and their moments, with what was
/// left out counted into `left_out`; refuses empty, short, static and planar data. One pass
/// over the readings, on all cores, finds all of it.
fn finite_samples<'a>(
    samples: &'a [Sample],
    options: &CalibOptions,
    left_out: &mut Vec<LeftOut>,
) -> Result<(std::borrow::Cow<'a, [Sample]>, Moments), CalibError> {
    let test = Plausibility::of(samples, options.range_nt);
    let shares = map_chunks(samples, PASS_CHUNK, |chunk| test.screen(chunk));
    let mut all = Screened::new(test.frame);
    for share in &shares {
        all.merge(share);
    }
    push_left_out(left_out, LeftOutReason::NonFinite, all.non_finite);
    if all.non_finite == samples.len() {
        return Err(CalibError::NoFiniteValues);
    }
    push_left_out(left_out, LeftOutReason::Saturated, all.saturated);
    push_left_out(left_out, LeftOutReason::Glitch, all.glitches);
    if all.kept < options.min_samples {
        return Err(CalibError::TooFewSamples {
            got: all.kept,
            need: options.min_samples,
        });
    }
    all.geometry.check()?;
    let finite = if all.kept == samples.len() {
        std::borrow::Cow::Borrowed(samples)
    } else {
        std::borrow::Cow::Owned(
            samples
                .iter()
                .copied()
                .filter(|s| test.verdict(s).is_none())
                .collect(),
        )
    };
    Ok((finite, all.moments))
}

/// Readings a fit must never see: non-finite and saturated ones, and glitches — a reading
/// whose distance from the median reading is under a fifth or over three times the median
/// distance (no turn of a sensor in a steady field does that; a sentinel such as 2³¹ − 1, a
/// zero or a 1e12 does).
struct Plausibility {
    range_nt: Option<f64>,
    centre_nt: [f64; 3],
    median_distance_nt: f64,
    /// A frame for the moments of the plausible readings.
    frame: Option<Frame>,
}

/// Readings the medians of the plausibility test are taken from (a thinned copy of a long
/// recording: the test's bounds are a factor of 3 wide).
const PLAUSIBILITY_POINTS: usize = 50_000;

impl Plausibility {
    fn of(samples: &[Sample], range_nt: Option<f64>) -> Plausibility {
        let thinned: Vec<[f64; 3]> = thinned(samples.len(), PLAUSIBILITY_POINTS)
            .map(|i| &samples[i])
            .filter(|s| s.is_finite())
            .map(|s| s.raw)
            .collect();
        let axis_median = |a: usize| {
            let v: Vec<f64> = thinned.iter().map(|h| h[a]).collect();
            median_finite(&v)
        };
        let mut test = Plausibility {
            range_nt,
            centre_nt: [axis_median(0), axis_median(1), axis_median(2)],
            median_distance_nt: f64::NAN,
            frame: None,
        };
        let d: Vec<f64> = thinned.iter().map(|&h| test.distance_nt(h)).collect();
        test.median_distance_nt = median_finite(&d);
        let plausible: Vec<[f64; 3]> = thinned
            .into_iter()
            .filter(|h| test.verdict_raw(*h).is_none())
            .collect();
        test.frame = Frame::for_batch(&plausible);
        test
    }

    fn distance_nt(&self, h: [f64; 3]) -> f64 {
        let c = self.centre_nt;
        norm3([h[0] - c[0], h[1] - c[1], h[2] - c[2]])
    }

    /// Why a reading is left out, or None when it is usable.
    fn verdict(&self, s: &Sample) -> Option<LeftOutReason> {
        if !s.is_finite() {
            return Some(LeftOutReason::NonFinite);
        }
        self.verdict_raw(s.raw)
    }

    fn verdict_raw(&self, h: [f64; 3]) -> Option<LeftOutReason> {
        if self
            .range_nt
            .is_some_and(|r| h.iter().any(|v| v.abs() >= r))
        {
            return Some(LeftOutReason::Saturated);
        }
        let r = self.distance_nt(h);
        let d_med = self.median_distance_nt;
        let glitch = d_med > 0.0 && !(r >= 0.2 * d_med && r <= 3.0 * d_med);
        glitch.then_some(LeftOutReason::Glitch)
    }

    /// Counts one share of the readings and sums the usable ones.
    fn screen(&self, chunk: &[Sample]) -> Screened {
        let mut out = Screened::new(self.frame);
        let mut batch = [[0.0; 3]; 1024];
        let mut filled = 0;
        for s in chunk {
            match self.verdict(s) {
                None => {
                    out.geometry.add(s.raw);
                    batch[filled] = s.raw;
                    filled += 1;
                    if filled == batch.len() {
                        out.moments.add_batch(&batch);
                        filled = 0;
                    }
                }
                Some(LeftOutReason::NonFinite) => out.non_finite += 1,
                Some(LeftOutReason::Saturated) => out.saturated += 1,
                Some(_) => out.glitches += 1,
            }
        }
        out.moments.add_batch(&batch[..filled]);
        out.kept = out.geometry.n;
        out
    }
}

/// What the screening pass found in a share of the readings.
struct Screened {
    kept: usize,
    non_finite: usize,
    saturated: usize,
    glitches: usize,
    geometry: Geometry,
    moments: Moments,
}

impl Screened {
    fn new(frame: Option<Frame>) -> Screened {
        Screened {
            kept: 0,
            non_finite: 0,
            saturated: 0,
            glitches: 0,
            geometry: Geometry::default(),
            moments: frame.map_or_else(Moments::new, Moments::with_frame),
        }
    }

    fn merge(&mut self, other: &Screened) {
        self.kept += other.kept;
        self.non_finite += other.non_finite;
        self.saturated += other.saturated;
        self.glitches += other.glitches;
        self.geometry.merge(&other.geometry);
        self.moments.merge(&other.moments);
    }
}

/// What the dynamics screening found.
struct Screening {
    use_dynamics: bool,
    /// The smear the profile predicts, s².
    smear0: f64,
    /// ḧ per finite sample, zero where unknown (empty without dynamics).
    second: Vec<[f64; 3]>,
    keep: Vec<bool>,
    median_rate_deg_s: f64,
    /// Things the surveyor should know about the time base.
    notes: Vec<String>,
}

/// Decides whether the smear is worth compensating, measures turn rates, and leaves out what
/// turns too fast (or sits where the rate cannot be measured).
fn screen_dynamics(
    finite: &[Sample],
    dt_s: f64,
    first: &Ellipsoid,
    rough_field_nt: f64,
    options: &CalibOptions,
    left_out: &mut Vec<LeftOut>,
) -> Result<Screening, CalibError> {
    let rate_hz = if dt_s.is_finite() && dt_s > 0.0 {
        1.0 / dt_s
    } else {
        f64::NAN
    };
    let smear0 = if options.dynamics {
        smear_prior_s2(
            options.bandwidth_hz,
            options.filter_order,
            options.internal_avg,
            rate_hz,
        )
    } else {
        0.0
    };
    let use_dynamics = options.dynamics
        && rate_hz.is_finite()
        && smear_bias_nt(smear0, 2.0 * std::f64::consts::PI, rough_field_nt)
            > NEGLIGIBLE_SMEAR_BIAS_NT;
    let half = derivative_half_window(if rate_hz.is_finite() { rate_hz } else { 1.0 });
    let mut keep = vec![true; finite.len()];
    if !use_dynamics {
        let rates = cheap_turn_rates_rad_s(finite, first.centre_nt, half);
        return Ok(Screening {
            use_dynamics,
            smear0,
            second: Vec::new(),
            keep,
            median_rate_deg_s: median_finite(&rates).to_degrees(),
            notes: time_base_notes(dt_s, options),
        });
    }
    let centre = first.centre_nt;
    let mut d = spin_dynamics(finite, dt_s, half, true, centre);
    let mut notes = Vec::new();
    let gaps = d.known.iter().filter(|k| !**k).count();
    if gaps * 2 > finite.len() {
        // Most spacings are off the median: coarse (e.g. millisecond) or jittery stamps of a
        // converter that runs steadily. Take the samples as evenly spaced instead.
        d = spin_dynamics(finite, dt_s, half, false, centre);
        notes.push(format!(
            "the time stamps are irregular ({gaps} of {} samples sit next to an uneven spacing): turn rates were taken from the sample order at {:.0} Hz",
            finite.len(),
            1.0 / dt_s
        ));
    }
    let rates = &d.rate_rad_s;
    let limit = rate_for_bias_rad_s(smear0, MAX_COMPENSATED_BIAS_NT, rough_field_nt)
        .min(MAX_HAND_RATE_RAD_S);
    let (mut too_fast, mut gap) = (0, 0);
    for (i, k) in keep.iter_mut().enumerate() {
        if !d.known[i] {
            *k = false;
            gap += 1;
        } else if rates[i].is_nan() || rates[i] > limit {
            *k = false;
            too_fast += 1;
        }
    }
    push_left_out(left_out, LeftOutReason::TimeGap, gap);
    if too_fast * 2 > finite.len() {
        return Err(CalibError::TooFast {
            left_out: too_fast,
            total: finite.len(),
        });
    }
    push_left_out(left_out, LeftOutReason::TooFast, too_fast);
    Ok(Screening {
        use_dynamics,
        smear0,
        median_rate_deg_s: median_finite(rates).to_degrees(),
        second: d.second,
        keep,
        notes,
    })
}

/// Warnings about a time base the dynamics could not use.
fn time_base_notes(dt_s: f64, options: &CalibOptions) -> Vec<String> {
    let mut notes = Vec::new();
    let wants_dynamics =
        options.dynamics && (options.bandwidth_hz.is_some() || options.internal_avg > 1);
    if !(dt_s.is_finite() && dt_s > 0.0) {
        if wants_dynamics {
            notes.push(
                "the time stamps do not increase, so the sensor's filter smear could not be compensated: check the t column, or drop it and give --rate".into(),
            );
        }
    } else if dt_s > 0.5 {
        notes.push(format!(
            "the samples are {dt_s:.3} s apart: if the t column is not in seconds (milliseconds?), give the rate with --rate and drop the column"
        ));
    }
    notes
}

/// The fitted correction onto the unit sphere, and how it was found.
struct Fitted {
    unit: Correction,
    smear_s2: f64,
    ellipsoid: Ellipsoid,
    method: String,
    /// Which of the used samples survived the outlier cut (None: all did).
    inliers: Option<Vec<bool>>,
    /// The moments of the samples used: of all of them, less those left out.
    kept_moments: Moments,
}

/// Refines the algebraic fit, then cuts outliers against it and fits once more without them.
#[allow(clippy::too_many_arguments)]
fn fit_and_refine(
    used: &[Sample],
    used_dd: &[[f64; 3]],
    used_moments: &Moments,
    mut keep: Vec<bool>,
    start: Ellipsoid,
    frame: Option<Frame>,
    screen: &Screening,
    options: &CalibOptions,
) -> Result<Fitted, CalibError> {
    // `keep` marks what the screening kept; `used_moments` are the moments of all of `used`.
    let masked = keep.iter().any(|k| !k);
    let mut fitted = Fitted {
        unit: start.unit_correction(),
        smear_s2: 0.0,
        ellipsoid: start,
        method: String::from("ellipsoid-rms"),
        inliers: None,
        kept_moments: if masked {
            moments_without(used, used_moments, &keep)
        } else {
            used_moments.clone()
        },
    };
    if !options.refine {
        fitted.inliers = masked.then_some(keep);
        return Ok(fitted);
    }
    fitted.method.push_str(" + lm-refine");
    if screen.use_dynamics {
        fitted.method.push_str(" + dynamics");
    }
    let dyn_on = screen.use_dynamics;
    // Outliers (spikes, a passing tool) are cut twice: first against the algebraic fit with
    // the profile's smear, among the points the refinement will see, so that a spike (and the
    // neighbours whose second derivative it spoils) cannot steer the estimate of the smear;
    // then against the refined fit, among all.
    let mut any_cut = cut_outliers(
        used,
        used_dd,
        &fitted.unit,
        screen.smear0,
        &mut keep,
        Judged::Refined,
    );
    let mut smear_start = screen.smear0;
    for pass in 0..2 {
        // The samples still kept are marked, not copied; their moments are those of all less
        // the few cut.
        if any_cut {
            let kept = moments_without(used, used_moments, &keep);
            fitted.ellipsoid = fit_moments_with_coverage_check(used, Some(&keep), &kept, options)?;
            fitted.kept_moments = kept;
        }
        let mask = (masked || any_cut).then_some(keep.as_slice());
        (fitted.unit, fitted.smear_s2) = refine_in_frame(
            used,
            used_dd,
            mask,
            &fitted.ellipsoid,
            frame,
            smear_start,
            dyn_on,
        );
        fitted.smear_s2 = fitted
            .smear_s2
            .clamp(0.0, MAX_SMEAR_OVER_PRIOR * screen.smear0);
        if pass == 1 {
            break;
        }
        if !cut_outliers(
            used,
            used_dd,
            &fitted.unit,
            fitted.smear_s2,
            &mut keep,
            Judged::All,
        ) {
            break;
        }
        any_cut = true;
        // Start again from the profile's smear: the first estimate saw the outliers.
        smear_start = screen.smear0;
    }
    if keep.iter().any(|k| !k) {
        fitted.inliers = Some(keep);
    }
    Ok(fitted)
}

/// The moments of the samples `keep` marks, from the moments of all of them: the ones left
/// out are taken back out (moments are sums), with no pass over the ones kept.
fn moments_without(samples: &[Sample], all: &Moments, keep: &[bool]) -> Moments {
    let out: Vec<[f64; 3]> = samples
        .iter()
        .zip(keep)
        .filter(|(_, k)| !**k)
        .map(|(s, _)| s.raw)
        .collect();
    let mut m = all.clone();
    m.remove_batch(&out);
    m
}

/// Which samples an outlier cut judges.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Judged {
    /// Only the thinned set the refinement fits (`thin::thinned`).
    Refined,
    /// Every sample still kept.
    All,
}

/// The step between the samples the refinement fits, so that at most `MAX_REFINE_POINTS` are.
fn thinning_stride(n: usize) -> usize {
    n.div_ceil(MAX_REFINE_POINTS).max(1)
}

/// Marks as outliers (in `keep`) the samples whose residual against the unit correction lies
/// beyond `OUTLIER_SIGMAS` robust standard deviations (judged on a thinned set of the samples
/// still kept); true when any was cut. Residuals are computed where needed and never stored.
fn cut_outliers(
    samples: &[Sample],
    second_nt: &[[f64; 3]],
    unit: &Correction,
    smear_s2: f64,
    keep: &mut [bool],
    judged: Judged,
) -> bool {
    let residual = |i: usize| unit_residual(&samples[i], second_nt.get(i), unit, smear_s2);
    let n = samples.len();
    let kept = keep.iter().filter(|k| **k).count();
    let thinned_at: Vec<usize> = if kept == n || judged == Judged::Refined {
        thinned(n, MAX_REFINE_POINTS).collect()
    } else {
        keep.iter()
            .enumerate()
            .filter(|(_, k)| **k)
            .step_by(thinning_stride(kept))
            .map(|(i, _)| i)
            .collect()
    };
    let thinned: Vec<(usize, f64)> = thinned_at
        .into_iter()
        .filter(|&i| keep[i])
        .map(|i| (i, residual(i)))
        .collect();
    let mut abs: Vec<f64> = thinned.iter().map(|(_, r)| r.abs()).collect();
    let sigma = 1.4826 * median_finite_in_place(&mut abs);
    if !(sigma > 0.0 && sigma.is_finite()) {
        return false;
    }
    let cut = OUTLIER_SIGMAS * sigma;
    let beyond: Vec<usize> = match judged {
        Judged::Refined => thinned
            .into_iter()
            .filter(|(_, r)| r.abs() > cut)
            .map(|(i, _)| i)
            .collect(),
        Judged::All => {
            let still: &[bool] = keep;
            map_ranges(n, PASS_CHUNK, |r| {
                outliers_in(
                    &samples[r.clone()],
                    second_nt,
                    r.start,
                    still,
                    unit,
                    smear_s2,
                    cut,
                )
            })
            .concat()
        }
    };
    for &i in &beyond {
        keep[i] = false;
    }
    !beyond.is_empty()
}

/// Indices (from `first`) of the samples of `chunk` still kept whose |residual| exceeds `cut`.
fn outliers_in(
    chunk: &[Sample],
    second_nt: &[[f64; 3]],
    first: usize,
    keep: &[bool],
    unit: &Correction,
    smear_s2: f64,
    cut: f64,
) -> Vec<usize> {
    let keep = &keep[first..first + chunk.len()];
    let Some(dd) = second_nt.get(first..first + chunk.len()) else {
        // |m − 1| > cut compared as m² against (1 ± cut)²: no square root per sample (a NaN
        // residual is kept either way).
        let (hi, lo) = (
            (1.0 + cut).powi(2),
            if cut < 1.0 { (1.0 - cut).powi(2) } else { -1.0 },
        );
        return chunk
            .iter()
            .zip(keep)
            .enumerate()
            .filter(|(_, (s, k))| {
                let m2 = norm3_sq(unit.apply(s.raw));
                **k && (m2 > hi || m2 < lo)
            })
            .map(|(j, _)| first + j)
            .collect::<Vec<_>>();
    };
    (0..chunk.len())
        .filter(|&j| keep[j] && unit_residual(&chunk[j], Some(&dd[j]), unit, smear_s2).abs() > cut)
        .map(|j| first + j)
        .collect()
}

fn norm3_sq(v: [f64; 3]) -> f64 {
    v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
}

/// The sphere's radius the options ask for, and the correction scaled onto it.
fn normalised(
    unit: &Correction,
    used_moments: &Moments,
    normalize: Normalize,
) -> Result<(f64, Correction), CalibError> {
    let field_nt = match normalize {
        // The corrected sphere keeps the RMS distance of the raw readings from the centre
        // (NaN, refused below, only if nothing was summed).
        Normalize::Rms => radius_from_moments(used_moments, unit.offset_nt).unwrap_or(f64::NAN),
        // The equal-volume radius of the ellipsoid the unit correction maps to the sphere.
        Normalize::Volume => super::fit::from_rows(&unit.matrix)
            .determinant()
            .abs()
            .powf(-1.0 / 3.0),
        Normalize::Field(f) => f,
    };
    let correction = unit.scaled(field_nt);
    if !(field_nt.is_finite() && field_nt > 0.0 && correction.is_finite()) {
        return Err(CalibError::NotAnEllipsoid {
            shape: "degenerate",
        });
    }
    Ok((field_nt, correction))
}

/// Quality of the used samples before and after, and with the smear compensated.
struct Assessed {
    before: Quality,
    after: Quality,
    compensated: Option<Quality>,
    residuals: Histogram,
}

fn assess(
    used: &[Sample],
    used_dd: &[[f64; 3]],
    correction: &Correction,
    field_nt: f64,
    smear_s2: f64,
    window_s: f64,
) -> Assessed {
    let n = used.len();
    let dt_s = median_spacing_by(n, |i| used[i].t);
    let asked_len = window_len_at(dt_s, window_s, n);
    let len = effective_window_len(n, asked_len);
    // With dynamics, the same readings with the filter's smear taken out: what is left is the
    // calibration's own error, not the smear of fast turns.
    let compensate = smear_s2 > 0.0 && used_dd.len() == n;
    let compensated_nt = |i: usize| {
        let (s, a) = (&used[i], &used_dd[i]);
        correction.magnitude_nt([
            s.raw[0] - smear_s2 * a[0],
            s.raw[1] - smear_s2 * a[1],
            s.raw[2] - smear_s2 * a[2],
        ])
    };
    let edges = HistogramBins::of_thinned(n, 21, |r, out| {
        out.extend(
            used[r]
                .iter()
                .map(|s| correction.magnitude_nt(s.raw) - field_nt),
        );
    });
    // One block-wise pass over the samples on all cores measures everything; no |B| series
    // is kept.
    let parts = map_ranges(n.div_ceil(SERIES_BLOCK), BLOCKS_PER_THREAD, |range| {
        let mut sums = [QualitySums::default(); 3];
        let mut counts = vec![0usize; edges.map_or(0, |e| e.bins())];
        let mut series: [Vec<f64>; 3] =
            std::array::from_fn(|_| Vec::with_capacity(SERIES_BLOCK + len));
        let mut scratch = Vec::with_capacity(SERIES_BLOCK);
        for block in range {
            let a = block * SERIES_BLOCK;
            let b = (a + SERIES_BLOCK).min(n);
            let span = a..QualitySums::block_end(b, len, n);
            let [raw, cor, comp] = &mut series;
            raw.clear();
            raw.extend(used[span.clone()].iter().map(Sample::magnitude_nt));
            cor.clear();
            cor.extend(
                used[span.clone()]
                    .iter()
                    .map(|s| correction.magnitude_nt(s.raw)),
            );
            sums[0].add_block(raw, b - a, len, &mut scratch);
            sums[1].add_block(cor, b - a, len, &mut scratch);
            if compensate {
                comp.clear();
                comp.extend(span.map(compensated_nt));
                sums[2].add_block(comp, b - a, len, &mut scratch);
            }
            if let Some(e) = &edges {
                // Residuals from the corrected |B| already at hand.
                scratch.clear();
                scratch.extend(cor[..b - a].iter().map(|m| m - field_nt));
                e.count(&scratch, &mut counts);
            }
        }
        (sums, counts)
    });
    let mut sums = [QualitySums::default(); 3];
    let mut all_counts = Vec::with_capacity(parts.len());
    for (part, counts) in parts {
        for (t, p) in sums.iter_mut().zip(part) {
            *t = t.merge(p);
        }
        all_counts.push(counts);
    }
    let quality = |k: usize| sums[k].quality(asked_len, window_s);
    Assessed {
        before: quality(0),
        after: quality(1),
        compensated: compensate.then(|| quality(2)),
        residuals: edges.map_or_else(Histogram::default, |e| e.histogram(all_counts)),
    }
}

fn push_left_out(list: &mut Vec<LeftOut>, reason: LeftOutReason, count: usize) {
    if count > 0 {
        list.push(LeftOut { reason, count });
    }
}

fn select<T: Copy>(items: &[T], keep: &[bool]) -> Vec<T> {
    items
        .iter()
        .zip(keep)
        .filter(|(_, k)| **k)
        .map(|(x, _)| *x)
        .collect()
}

/// First and second sums of the readings, for refusing static and planar spins before any fit
/// is tried. Sums are taken relative to an origin (the first reading a share sees) so the
/// digits survive at 45,000 nT.
#[derive(Clone, Copy, Debug, Default)]
struct Geometry {
    n: usize,
    origin: [f64; 3],
    s1: [f64; 3],
    /// xx, yy, zz, xy, xz, yz
    s2: [f64; 6],
}

impl Geometry {
    #[inline]
    fn add(&mut self, h: [f64; 3]) {
        if self.n == 0 {
            self.origin = h;
        }
        self.n += 1;
        let o = self.origin;
        let d = [h[0] - o[0], h[1] - o[1], h[2] - o[2]];
        self.s1[0] += d[0];
        self.s1[1] += d[1];
        self.s1[2] += d[2];
        self.s2[0] += d[0] * d[0];
        self.s2[1] += d[1] * d[1];
        self.s2[2] += d[2] * d[2];
        self.s2[3] += d[0] * d[1];
        self.s2[4] += d[0] * d[2];
        self.s2[5] += d[1] * d[2];
    }

    /// Adds another share's sums, moved to this share's origin.
    fn merge(&mut self, other: &Geometry) {
        if other.n == 0 {
            return;
        }
        if self.n == 0 {
            *self = *other;
            return;
        }
        // Σ(h − o) = Σ(h − o') + n (o' − o), and likewise for the products.
        let m = other.n as f64;
        let e: [f64; 3] = std::array::from_fn(|a| other.origin[a] - self.origin[a]);
        let t = other.s1;
        let pairs = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];
        for (k, (a, b)) in pairs.into_iter().enumerate() {
            self.s2[k] += other.s2[k] + e[a] * t[b] + e[b] * t[a] + m * e[a] * e[b];
        }
        for a in 0..3 {
            self.s1[a] += t[a] + m * e[a];
        }
        self.n += other.n;
    }

    /// Refuses readings that hardly turned (static) or turned about one axis only (planar).
    fn check(&self) -> Result<(), CalibError> {
        let n = self.n.max(1) as f64;
        let (o, s1, s2) = (self.origin, self.s1, self.s2);
        let m = [s1[0] / n, s1[1] / n, s1[2] / n];
        let c = |k: usize, a: usize, b: usize| s2[k] / n - m[a] * m[b];
        let cov = nalgebra::Matrix3::new(
            c(0, 0, 0),
            c(3, 0, 1),
            c(4, 0, 2),
            c(3, 0, 1),
            c(1, 1, 1),
            c(5, 1, 2),
            c(4, 0, 2),
            c(5, 1, 2),
            c(2, 2, 2),
        );
        let mean = [o[0] + m[0], o[1] + m[1], o[2] + m[2]];
        let spread = cov.trace().max(0.0).sqrt();
        let spread_deg = spread.atan2(norm3(mean)).to_degrees();
        if spread_deg < 3.0 {
            return Err(CalibError::Static { spread_deg });
        }
        let eig = nalgebra::SymmetricEigen::new(cov);
        let lo = eig.eigenvalues.min().max(0.0);
        let hi = eig.eigenvalues.max();
        let thin_pct = 100.0 * (lo / hi).sqrt();
        if thin_pct < 5.0 {
            return Err(CalibError::Planar { thin_pct });
        }
        Ok(())
    }
}

/// The algebraic fit from the moments of the samples `keep` marks (all without it); when it
/// fails on a spin that covered too little of the sphere, says that instead (the surveyor can
/// fix coverage, not a quadric).
fn fit_moments_with_coverage_check(
    samples: &[Sample],
    keep: Option<&[bool]>,
    m: &Moments,
    options: &CalibOptions,
) -> Result<Ellipsoid, CalibError> {
    match fit_ellipsoid(m) {
        Ok(e) => Ok(e),
        Err(err) => {
            let centre = centroid_frame(m).map(|f| f.centre_nt).unwrap_or([0.0; 3]);
            let mut cov = SphereCoverage::default();
            let kept = |i: &usize| keep.is_none_or(|k| k[*i]);
            for s in (0..samples.len()).filter(kept).map(|i| &samples[i]) {
                cov.add([
                    s.raw[0] - centre[0],
                    s.raw[1] - centre[1],
                    s.raw[2] - centre[2],
                ]);
            }
            if cov.fraction() < options.min_coverage {
                Err(CalibError::TooLittleCoverage {
                    coverage_pct: 100.0 * cov.fraction(),
                    need_pct: 100.0 * options.min_coverage,
                })
            } else {
                Err(err)
            }
        }
    }
}

/// LM refinement of the samples `keep` marks (all without it) in the centroid frame; returns the unit-sphere correction in raw
/// nT and the smear. Keeps the algebraic fit when refinement does not lower the residual.
fn refine_in_frame(
    samples: &[Sample],
    second_nt: &[[f64; 3]],
    keep: Option<&[bool]>,
    start: &Ellipsoid,
    frame: Option<Frame>,
    smear0: f64,
    use_dynamics: bool,
) -> (Correction, f64) {
    // The points refined on: the same thinned set the first outlier cut judged, less those cut.
    let points =
        || thinned(samples.len(), MAX_REFINE_POINTS).filter(|&i| keep.is_none_or(|k| k[i]));
    // The centroid frame of the readings (any well-scaled frame would do: it only keeps the
    // normal equations well conditioned), else that of the points refined on.
    let frame = frame.or_else(|| {
        let mut m = Moments::new();
        let raw: Vec<[f64; 3]> = points().map(|i| samples[i].raw).collect();
        m.add_batch(&raw);
        centroid_frame(&m).ok()
    });
    let Some(frame) = frame else {
        return (start.unit_correction(), 0.0);
    };
    let s = frame.scale_nt;
    let u: Vec<[f64; 3]> = points().map(|i| frame.to_unit(samples[i].raw)).collect();
    let u_dd: Vec<[f64; 3]> = if use_dynamics && second_nt.len() == samples.len() {
        points().map(|i| second_nt[i].map(|a| a / s)).collect()
    } else {
        Vec::new()
    };
    // The algebraic fit in this frame: L = s · M_raw, u₀ = (b − c) / s.
    let unit = start.unit_correction();
    let l = super::fit::from_rows(&unit.matrix) * s;
    let u0 = nalgebra::Vector3::new(
        (unit.offset_nt[0] - frame.centre_nt[0]) / s,
        (unit.offset_nt[1] - frame.centre_nt[1]) / s,
        (unit.offset_nt[2] - frame.centre_nt[2]) / s,
    );
    let start_model = UnitModel {
        l,
        u0,
        smear_s2: if use_dynamics { smear0 } else { 0.0 },
    };
    let out = refine(start_model, &RefineInput { u: &u, u_dd: &u_dd }, 50);
    let model = if out.rms_after < out.rms_before {
        out.model
    } else {
        start_model
    };
    let l_raw = model.l / s;
    let b = [
        frame.centre_nt[0] + s * model.u0[0],
        frame.centre_nt[1] + s * model.u0[1],
        frame.centre_nt[2] + s * model.u0[2],
    ];
    (
        Correction {
            matrix: super::fit::to_rows(&l_raw),
            offset_nt: b,
        },
        model.smear_s2,
    )
}

/// |M (h − c ḧ − b)| − 1 of one sample for a unit-sphere correction.
#[inline]
fn unit_residual(
    s: &Sample,
    second_nt: Option<&[f64; 3]>,
    unit: &Correction,
    smear_s2: f64,
) -> f64 {
    let h = match second_nt {
        Some(a) => [
            s.raw[0] - smear_s2 * a[0],
            s.raw[1] - smear_s2 * a[1],
            s.raw[2] - smear_s2 * a[2],
        ],
        None => s.raw,
    };
    unit.magnitude_nt(h) - 1.0
}

/// RMS of |h − centre| over the samples summed in `moments`, nT.
fn radius_from_moments(moments: &Moments, centre_nt: [f64; 3]) -> Option<f64> {
    moments.mean_square_distance_nt2(centre_nt).map(f64::sqrt)
}

/// Coverage of the corrected directions; a long recording is thinned to about 200,000 samples
/// (a cell is still covered only where the spin dwelt).
fn coverage_of(samples: &[Sample], correction: &Correction) -> SphereCoverage {
    let runs: Vec<std::ops::Range<usize>> = runs(samples.len(), MAX_REFINE_POINTS).collect();
    let shares = map_chunks(&runs, PASS_CHUNK / 4 / RUN, |some| {
        let mut c = SphereCoverage::default();
        for s in some.iter().flat_map(|r| &samples[r.clone()]) {
            c.add(correction.apply(s.raw));
        }
        c
    });
    let mut total = SphereCoverage::default();
    for share in &shares {
        total.merge(share);
    }
    total
}

/// Turn rates the median of the report is taken from, at most this many.
const RATE_POINTS: usize = 50_000;

/// Turn rates from the angle between readings `half` samples either side (no smoothing), for
/// every `half`-th sample (or sparser, at most `RATE_POINTS`): enough for the median the
/// report shows.
fn cheap_turn_rates_rad_s(samples: &[Sample], centre_nt: [f64; 3], half: usize) -> Vec<f64> {
    let n = samples.len();
    let dir = |s: &Sample| {
        let v = [
            s.raw[0] - centre_nt[0],
            s.raw[1] - centre_nt[1],
            s.raw[2] - centre_nt[2],
        ];
        let r = norm3(v);
        [v[0] / r, v[1] / r, v[2] / r]
    };
    (0..n)
        .step_by(half.max(n.div_ceil(RATE_POINTS)).max(1))
        .map(|i| {
            if i < half || i + half >= n {
                return f64::NAN;
            }
            let (a, b) = (&samples[i - half], &samples[i + half]);
            let dt = b.t - a.t;
            let (da, db) = (dir(a), dir(b));
            let cos = (da[0] * db[0] + da[1] * db[1] + da[2] * db[2]).clamp(-1.0, 1.0);
            if dt > 0.0 { cos.acos() / dt } else { f64::NAN }
        })
        .collect()
}

fn median_finite(v: &[f64]) -> f64 {
    median_finite_in_place(&mut v.to_vec())
}

/// The median of the finite values, reordering them (NaN when there is none).
fn median_finite_in_place(v: &mut Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return f64::NAN;
    }
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, f64::total_cmp).1
}

fn warnings_for(r: &CalibReport, rough_field_nt: f64) -> Vec<String> {
    let mut w = Vec::new();
    let cov = 100.0 * r.coverage.fraction();
    if cov < 70.0 {
        w.push(format!(
            "only {cov:.0} % of orientations covered: the fit extrapolates to the rest; spin again through the missing directions"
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

/// A live fit of the spin so far, from the accumulated moments.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveFit {
    pub correction: Correction,
    pub field_nt: f64,
    /// RMS of |B| − field over the samples so far, nT (from the moments, to first order).
    pub residual_rms_nt: f64,
    pub samples: usize,
    pub condition_number: f64,
}

/// The rate above which the live screen asks the surveyor to slow down, °/s: where the filter's
/// smear would reach this many nT before compensation, and never above a steady hand's pace.
const SLOWER_BIAS_NT: f64 = 10.0;
const SLOWER_MAX_DEG_S: f64 = 180.0;
/// The live centre estimate is trusted for the coverage picture until it moves this far
/// (as a share of the field); then the picture is redrawn around the new centre.
const RECENTRE_SHARE: f64 = 0.02;

/// Feeds a spin a batch at a time; re-fits from moments without re-reading old samples.
///
/// It also keeps the samples (a 60 s spin at 3 kHz is 180,000 of them) so that the final,
/// refined fit of the review screen can run [`calibrate`] on them, and so that "add another
/// spin" simply keeps feeding the same calibrator (united data).
#[derive(Clone, Debug)]
pub struct LiveCalibrator {
    options: CalibOptions,
    samples: Vec<Sample>,
    moments: Moments,
    coverage: SphereCoverage,
    centre_nt: [f64; 3],
    rate_deg_s: f64,
    rate_hz: f64,
    non_finite: usize,
    /// Median |h| of the first readings, nT: later readings far from it are glitches, which
    /// moments could never forget.
    reference_radius_nt: Option<f64>,
    glitches: usize,
}

impl LiveCalibrator {
    pub fn new(options: CalibOptions) -> Self {
        LiveCalibrator {
            options,
            samples: Vec::new(),
            moments: Moments::new(),
            coverage: SphereCoverage::default(),
            centre_nt: [0.0; 3],
            rate_deg_s: 0.0,
            rate_hz: f64::NAN,
            non_finite: 0,
            reference_radius_nt: None,
            glitches: 0,
        }
    }

    pub fn options(&self) -> &CalibOptions {
        &self.options
    }

    /// Adds a batch of samples; non-finite ones are counted and skipped.
    pub fn push(&mut self, batch: &[Sample]) {
        let finite: Vec<Sample> = batch.iter().copied().filter(Sample::is_finite).collect();
        self.non_finite += batch.len() - finite.len();
        // Glitches are judged by the distance from the origin, a frame that never moves (the
        // live centre does, and an early fit of a short arc can put it anywhere).
        if self.reference_radius_nt.is_none() && finite.len() >= 5 {
            let r: Vec<f64> = finite.iter().map(|s| norm3(s.raw)).collect();
            self.reference_radius_nt = Some(median_finite(&r)).filter(|r| *r > 0.0);
        }
        let range = self.options.range_nt;
        let reference = self.reference_radius_nt;
        let good: Vec<Sample> = finite
            .into_iter()
            .filter(|s| {
                let saturated = range.is_some_and(|r| s.raw.iter().any(|v| v.abs() >= r));
                let r = norm3(s.raw);
                let far = reference.is_some_and(|r0| !(r >= 0.2 * r0 && r <= 3.0 * r0));
                let bad = saturated || far;
                self.glitches += usize::from(bad);
                !bad
            })
            .collect();
        let (Some(first), Some(last)) = (good.first(), good.last()) else {
            return;
        };
        // Turn rate over the batch, smoothed: the gauge should not flicker.
        let prev = self.samples.last().copied().unwrap_or(*first);
        let dt = last.t - prev.t;
        if dt > 0.0 {
            let a = self.direction(prev.raw);
            let b = self.direction(last.raw);
            let cos = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]).clamp(-1.0, 1.0);
            let now = cos.acos().to_degrees() / dt;
            self.rate_deg_s = if self.samples.is_empty() {
                now
            } else {
                0.7 * self.rate_deg_s + 0.3 * now
            };
            let n = good.len() as f64 + if self.samples.is_empty() { -1.0 } else { 0.0 };
            if n > 0.0 {
                self.rate_hz = n / dt;
            }
        }
        for s in &good {
            self.coverage.add(self.offset_from_centre(s.raw));
        }
        let raw: Vec<[f64; 3]> = good.iter().map(|s| s.raw).collect();
        self.moments.add_batch(&raw);
        self.samples.extend_from_slice(&good);
    }

    fn offset_from_centre(&self, h: [f64; 3]) -> [f64; 3] {
        [
            h[0] - self.centre_nt[0],
            h[1] - self.centre_nt[1],
            h[2] - self.centre_nt[2],
        ]
    }

    fn direction(&self, h: [f64; 3]) -> [f64; 3] {
        let v = self.offset_from_centre(h);
        let r = norm3(v).max(f64::MIN_POSITIVE);
        [v[0] / r, v[1] / r, v[2] / r]
    }

    /// All samples fed so far.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// Non-finite samples skipped so far.
    pub fn non_finite(&self) -> usize {
        self.non_finite
    }

    /// Saturated readings and glitches skipped so far.
    pub fn glitches(&self) -> usize {
        self.glitches
    }

    /// Coverage of the sphere so far (directions about the current centre estimate).
    pub fn coverage(&self) -> &SphereCoverage {
        &self.coverage
    }

    /// Smoothed angular rate over the last batches, °/s.
    pub fn angular_rate_deg_s(&self) -> f64 {
        self.rate_deg_s
    }

    /// The fastest turn the sensor's bandwidth and averaging take without noticeable smear, °/s.
    pub fn rate_limit_deg_s(&self) -> f64 {
        let rate_hz = if self.rate_hz.is_finite() {
            self.rate_hz
        } else {
            1.0e3
        };
        let smear = smear_prior_s2(
            self.options.bandwidth_hz,
            self.options.filter_order,
            self.options.internal_avg,
            rate_hz,
        );
        let field = if norm3(self.centre_nt) > 0.0 || !self.samples.is_empty() {
            self.samples
                .last()
                .map_or(45_000.0, |s| norm3(self.offset_from_centre(s.raw)))
        } else {
            45_000.0
        };
        rate_for_bias_rad_s(smear, SLOWER_BIAS_NT, field)
            .to_degrees()
            .min(SLOWER_MAX_DEG_S)
    }

    /// Algebraic fit of everything so far, from the moments (cheap: no sample is re-read unless
    /// the centre moved enough to redraw the coverage picture).
    pub fn fit(&mut self) -> Result<LiveFit, CalibError> {
        if self.samples.len() < self.options.min_samples {
            return Err(CalibError::TooFewSamples {
                got: self.samples.len(),
                need: self.options.min_samples,
            });
        }
        let e = fit_ellipsoid(&self.moments)?;
        let unit = e.unit_correction();
        let field_nt = match self.options.normalize {
            Normalize::Field(f) => f,
            Normalize::Volume => e.equal_volume_radius_nt(),
            Normalize::Rms => self.rms_radius_from_moments(e.centre_nt),
        };
        let residual_rms_nt = 0.5 * field_nt * self.unit_residual_rms(&e);
        let moved = norm3([
            e.centre_nt[0] - self.centre_nt[0],
            e.centre_nt[1] - self.centre_nt[1],
            e.centre_nt[2] - self.centre_nt[2],
        ]);
        if moved > RECENTRE_SHARE * field_nt {
            self.centre_nt = e.centre_nt;
            self.coverage.clear();
            for i in 0..self.samples.len() {
                let v = self.offset_from_centre(self.samples[i].raw);
                self.coverage.add(v);
            }
        }
        Ok(LiveFit {
            correction: unit.scaled(field_nt),
            field_nt,
            residual_rms_nt,
            samples: self.samples.len(),
            condition_number: e.condition_number,
        })
    }

    /// sqrt(mean |h − b|²) from the moments, nT.
    fn rms_radius_from_moments(&self, b: [f64; 3]) -> f64 {
        radius_from_moments(&self.moments, b).unwrap_or(f64::NAN)
    }

    /// RMS of q = |M (h − b)|² − 1 over the samples, exactly, from the degree-4 moments.
    fn unit_residual_rms(&self, e: &Ellipsoid) -> f64 {
        let Some(f) = self.moments.frame() else {
            return f64::NAN;
        };
        let frame = super::moments::Frame {
            centre_nt: e.centre_nt,
            scale_nt: f.scale_nt,
        };
        let m = self.moments.reframed(frame);
        let q = e.shape * (f.scale_nt * f.scale_nt);
        // q(u) = uᵀ Q u − 1 in the frame centred on b: coefficients on monomials of degree ≤ 2.
        let terms: [([u8; 3], f64); 7] = [
            ([0, 0, 0], -1.0),
            ([2, 0, 0], q[(0, 0)]),
            ([0, 2, 0], q[(1, 1)]),
            ([0, 0, 2], q[(2, 2)]),
            ([1, 1, 0], 2.0 * q[(0, 1)]),
            ([1, 0, 1], 2.0 * q[(0, 2)]),
            ([0, 1, 1], 2.0 * q[(1, 2)]),
        ];
        let mut ss = 0.0;
        for (ea, ca) in &terms {
            for (eb, cb) in &terms {
                ss += ca
                    * cb
                    * m.sum(super::moments::index_of(
                        ea[0] + eb[0],
                        ea[1] + eb[1],
                        ea[2] + eb[2],
                    ));
            }
        }
        (ss / m.count()).max(0.0).sqrt()
    }

    /// The full offline fit (refinement and dynamics) of everything so far.
    pub fn finish(&self) -> Result<CalibReport, CalibError> {
        calibrate(&self.samples, &self.options)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle_spin(n: usize) -> Vec<Sample> {
        // A spiral over the whole sphere of an offset, slightly squashed sensor.
        (0..n)
            .map(|i| {
                let t = i as f64 / 100.0;
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
                let r = (1.0 - z * z).sqrt();
                let phi = i as f64 * 0.3;
                let h = [
                    45_000.0 * r * phi.cos(),
                    45_000.0 * r * phi.sin(),
                    45_000.0 * z,
                ];
                Sample::new(t, [1.004 * h[0] + 120.0, 0.997 * h[1] - 40.0, h[2] + 75.0])
            })
            .collect()
    }

    #[test]
    fn geometry_of_shares_merges_into_the_geometry_of_the_whole() {
        let pts: Vec<[f64; 3]> = (0..1000)
            .map(|i| {
                let a = i as f64 * 0.1;
                [
                    45_000.0 * a.cos() + 30.0,
                    45_000.0 * a.sin() - 7.0,
                    100.0 * (i % 13) as f64,
                ]
            })
            .collect();
        let mut whole = Geometry::default();
        pts.iter().for_each(|&h| whole.add(h));
        for cut in [0, 1, 400, 1000] {
            let (mut a, mut b) = (Geometry::default(), Geometry::default());
            pts[..cut].iter().for_each(|&h| a.add(h));
            pts[cut..].iter().for_each(|&h| b.add(h));
            // The later share first, so the merged sums are about another origin.
            b.merge(&a);
            assert_eq!(b.n, whole.n);
            let n = b.n as f64;
            let cov = |g: &Geometry| {
                let m: Vec<f64> = g.s1.iter().map(|v| v / n).collect();
                let pairs = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];
                let c: Vec<f64> = pairs
                    .iter()
                    .enumerate()
                    .map(|(k, &(i, j))| g.s2[k] / n - m[i] * m[j])
                    .collect();
                let mean: Vec<f64> = (0..3).map(|k| g.origin[k] + m[k]).collect();
                (c, mean)
            };
            let ((c1, m1), (c2, m2)) = (cov(&b), cov(&whole));
            for k in 0..6 {
                assert!(
                    (c1[k] - c2[k]).abs() < 1e-6 * (1.0 + c2[k].abs()),
                    "{cut}: {c1:?} vs {c2:?}"
                );
            }
            for k in 0..3 {
                assert!((m1[k] - m2[k]).abs() < 1e-9 * (1.0 + m2[k].abs()), "{cut}");
            }
            assert_eq!(b.check().is_ok(), whole.check().is_ok());
        }
        let mut planar = Geometry::default();
        pts.iter()
            .map(|h| [h[0], h[1], 0.0])
            .for_each(|h| planar.add(h));
        assert!(matches!(planar.check(), Err(CalibError::Planar { .. })));
    }

    #[test]
    fn live_fit_in_batches_matches_the_offline_algebraic_fit() {
        let s = circle_spin(6000);
        let opts = CalibOptions {
            dynamics: false,
            refine: false,
            ..CalibOptions::default()
        };
        let mut live = LiveCalibrator::new(opts.clone());
        for chunk in s.chunks(137) {
            live.push(chunk);
        }
        let fit = live.fit().unwrap();
        let offline = calibrate(&s, &opts).unwrap();
        for k in 0..3 {
            assert!((fit.correction.offset_nt[k] - offline.correction.offset_nt[k]).abs() < 1e-6);
        }
        assert!(fit.residual_rms_nt < 1e-3, "{}", fit.residual_rms_nt);
        assert!(
            live.coverage().fraction() > 0.9,
            "{}",
            live.coverage().fraction()
        );
        assert!(live.angular_rate_deg_s() > 0.0);
        assert_eq!(live.samples().len(), 6000);
        assert!(live.finish().is_ok());
    }

    #[test]
    fn live_residual_reports_noise() {
        let mut s = circle_spin(6000);
        for (i, x) in s.iter_mut().enumerate() {
            x.raw[0] += if i % 2 == 0 { 1.0 } else { -1.0 };
        }
        let mut live = LiveCalibrator::new(CalibOptions::default());
        live.push(&s);
        let fit = live.fit().unwrap();
        // ±1 nT on one axis: about 0.58 nT rms along the field direction.
        assert!(
            fit.residual_rms_nt > 0.3 && fit.residual_rms_nt < 0.9,
            "{}",
            fit.residual_rms_nt
        );
    }

    #[test]
    fn too_early_to_fit_says_so() {
        let mut live = LiveCalibrator::new(CalibOptions::default());
        live.push(&circle_spin(6000)[..10]);
        assert!(matches!(
            live.fit(),
            Err(CalibError::TooFewSamples { got: 10, .. })
        ));
        live.push(&[Sample::new(1.0, [f64::NAN; 3])]);
        assert_eq!(live.non_finite(), 1);
    }

    #[test]
    fn narrow_band_sensor_has_a_rate_limit() {
        let opts = CalibOptions {
            bandwidth_hz: Some(5.0),
            ..CalibOptions::default()
        };
        let live = LiveCalibrator::new(opts);
        let lim = live.rate_limit_deg_s();
        assert!(lim > 10.0 && lim < 180.0, "{lim}");
        let wide = LiveCalibrator::new(CalibOptions {
            bandwidth_hz: Some(1000.0),
            ..CalibOptions::default()
        });
        assert_eq!(wide.rate_limit_deg_s(), 180.0);
    }
}
