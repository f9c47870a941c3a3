//! The offline pipeline: from a recording to an accepted calibration and its report.
//!
//! The stages: screen the readings ([`super::screen`]); a first algebraic fit; screen the
//! dynamics; fit and refine, once more without outliers ([`super::outliers`]); normalise the
//! radius; check coverage; measure quality.
//!
//! [`super::pipeline_passes`] runs the same stages over a recording that is not held, to the
//! same digits: a change to a stage here is made there too (`tests/calib/passes.rs` holds the
//! two to each other, bit for bit).

use super::calibration::Correction;
use super::coverage::SphereCoverage;
use super::dynamics::{smear_bias_nt, smear_prior_s2};
use super::error::CalibError;
use super::filter_model::FilterLead;
use super::fit::{Ellipsoid, centroid_frame, fit_ellipsoid};
use super::gate::{FitQuality, judge, smear_left_nt, spin_scatter_nt};
use super::moments::{Frame, Moments};
use super::observability::{OBSERVABILITY_POINTS, Observability, observability_of};
use super::outliers::{Judged, cut_outliers};
use super::parallel::{PASS_CHUNK, map_chunks, map_ranges};
use super::quality::{
    BLOCKS_PER_THREAD, Histogram, HistogramBins, Quality, QualitySums, SERIES_BLOCK,
    effective_window_len, median_spacing_by, window_len_at,
};
use super::refine::{MAX_REFINE_POINTS, RefineInput, UnitModel, refine};
use super::report::add_left_out;
use super::report::{
    CalibOptions, CalibReport, LeftOutReason, Normalize, push_left_out, warnings_for,
};
use super::screen::{Screening, finite_samples, off_the_fitted_shell, screen_dynamics};
use super::thin::{RUN, runs, thinned};
use crate::sample::Sample;

/// The smear fitted on a spin may differ from the profile's, but not by more than this factor
/// (and it is never negative: it is half a variance).
pub(super) const MAX_SMEAR_OVER_PRIOR: f64 = 10.0;

/// Fits a calibration to one recording (or several united into one slice).
///
/// The stages: keep the finite readings and refuse hopeless geometry; a first algebraic fit;
/// screen the dynamics (smear prior, derivatives, too-fast readings); fit and refine, once more
/// without outliers; normalise the radius; check coverage; measure quality.
pub fn calibrate(samples: &[Sample], options: &CalibOptions) -> Result<CalibReport, CalibError> {
    // Coarse stamps of a steady sampler are re-stamped at the rate's spacing before anything
    // takes a spacing or a derivative from them (`calib::coarse_stamps`).
    let coarse = super::coarse_stamps::steady_coarse_stamps(samples);
    let restamped;
    let samples = match &coarse {
        Some(c) => {
            restamped = c.restamp(samples);
            restamped.as_slice()
        }
        None => samples,
    };
    let total = samples.len();
    let mut left_out = Vec::new();
    let (mut finite, mut moments) = finite_samples(samples, options, &mut left_out)?;
    let dt_s = median_spacing_by(finite.len(), |i| finite[i].t);

    let mut first = fit_moments_with_coverage_check(&finite, None, &moments, options)?;
    // Fit, screen, fit again: glitches are judged about the fitted centre and shape.
    let off = off_the_fitted_shell(&finite, &first.unit_correction());
    if !off.is_empty() && off.len() * 2 < finite.len() {
        add_left_out(&mut left_out, LeftOutReason::Glitch, off.len());
        let out: Vec<[f64; 3]> = off.iter().map(|&i| finite[i].raw).collect();
        moments.remove_batch(&out);
        let mut keep = vec![true; finite.len()];
        off.iter().for_each(|&i| keep[i] = false);
        finite = std::borrow::Cow::Owned(select(&finite, &keep));
        first = fit_moments_with_coverage_check(&finite, None, &moments, options)?;
    }
    let frame = centroid_frame(&moments).ok();
    // (The fit succeeded, so the moments hold readings: the radius is a number.)
    let rough_field_nt = moments.rms_distance_nt(first.centre_nt).unwrap_or(f64::NAN);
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
    let observability = observability_of(
        thinned(used.len(), OBSERVABILITY_POINTS).map(|i| correction.apply(used[i].raw)),
    );
    if observability.refused() {
        return Err(unobservable(&observability, &coverage));
    }
    // The used samples' median spacing, taken once for the quality, the gate and the
    // compensated figures.
    let used_dt_s = median_spacing_by(used.len(), |i| used[i].t);
    let assessed = assess(
        used,
        used_dt_s,
        &used_dd,
        &correction,
        field_nt,
        fit.smear_s2,
        options.window_s,
    );

    let fit_quality = fit_quality_of(
        spin_scatter_nt(used, &correction),
        used_dt_s,
        &assessed,
        field_nt,
        fit.smear_s2,
        &screen,
        options,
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
        quality_compensated: None,
        compensated_left_out: None,
        coverage,
        condition_number: fit.ellipsoid.condition_number,
        residual_histogram: assessed.residuals,
        median_rate_deg_s: screen.median_rate_deg_s,
        median_spacing_s: dt_s,
        fit_quality,
        observability,
        per_spin: Vec::new(),
        warnings: Vec::new(),
        turn_rates: screen.turn_rates,
    };
    if report.fit_quality.poor && !options.accept_poor_fit {
        return Err(CalibError::PoorFit {
            sentence: report.fit_quality.complaint(),
        });
    }
    // The training spin's own error, the dynamics undone at every sample (`calib::compensated`).
    let compensated =
        super::compensated::compensated_quality_spaced(used, used_dt_s, &report, options);
    report.quality_compensated = compensated.map(|c| c.quality);
    report.compensated_left_out = compensated.map(|c| c.left_out);
    report.warnings = warnings_for(&report, rough_field_nt);
    report.warnings.extend(screen.notes);
    super::coarse_stamps::say_restamped(&mut report, coarse.as_ref());
    Ok(report)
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
            dyn_on.then_some(screen.lead).flatten().as_ref(),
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

/// The sphere's radius the options ask for, and the correction scaled onto it.
pub(super) fn normalised(
    unit: &Correction,
    used_moments: &Moments,
    normalize: Normalize,
) -> Result<(f64, Correction), CalibError> {
    let field_nt = match normalize {
        // The corrected sphere keeps the RMS distance of the raw readings from the centre
        // (NaN, refused below, only if nothing was summed).
        Normalize::Rms => used_moments
            .rms_distance_nt(unit.offset_nt)
            .unwrap_or(f64::NAN),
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
pub(super) struct Assessed {
    pub(super) before: Quality,
    pub(super) after: Quality,
    pub(super) compensated: Option<Quality>,
    pub(super) residuals: Histogram,
}

/// `dt_s`: the median spacing of `used` (`median_spacing_by`).
fn assess(
    used: &[Sample],
    dt_s: f64,
    used_dd: &[[f64; 3]],
    correction: &Correction,
    field_nt: f64,
    smear_s2: f64,
    window_s: f64,
) -> Assessed {
    let n = used.len();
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

/// The items `keep` marks, copied out.
fn select<T: Copy>(items: &[T], keep: &[bool]) -> Vec<T> {
    items
        .iter()
        .zip(keep)
        .filter(|(_, k)| **k)
        .map(|(x, _)| *x)
        .collect()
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
    fit_ellipsoid(m).map_err(|err| {
        let centre = refusal_centre_nt(m);
        let mut cov = SphereCoverage::default();
        let kept = |i: &usize| keep.is_none_or(|k| k[*i]);
        for s in (0..samples.len()).filter(kept).map(|i| &samples[i]) {
            cov.add(less(s.raw, centre));
        }
        // What the directions about the centroid determine names the missing turn.
        let seen = observability_of(
            thinned(samples.len(), OBSERVABILITY_POINTS)
                .filter(|i| kept(i))
                .map(|i| less(samples[i].raw, centre)),
        );
        fit_refusal(err, &seen, &cov, options)
    })
}

/// The point a failed fit's coverage is judged about: the readings' centroid.
pub(super) fn refusal_centre_nt(m: &Moments) -> [f64; 3] {
    centroid_frame(m).map(|f| f.centre_nt).unwrap_or([0.0; 3])
}

/// `h − c`.
pub(super) fn less(h: [f64; 3], c: [f64; 3]) -> [f64; 3] {
    [h[0] - c[0], h[1] - c[1], h[2] - c[2]]
}

/// Why a fit failed, in the surveyor's terms: a missing turn, too little coverage, or the
/// fit's own error.
pub(super) fn fit_refusal(
    err: CalibError,
    seen: &Observability,
    cov: &SphereCoverage,
    options: &CalibOptions,
) -> CalibError {
    if seen.refused() {
        unobservable(seen, cov)
    } else if cov.fraction() < options.min_coverage {
        CalibError::TooLittleCoverage {
            coverage_pct: 100.0 * cov.fraction(),
            need_pct: 100.0 * options.min_coverage,
        }
    } else {
        err
    }
}

/// The refusal of a spin whose directions leave the fit undetermined.
pub(super) fn unobservable(o: &Observability, cells: &SphereCoverage) -> CalibError {
    CalibError::Unobservable {
        observability_pct: 100.0 * o.ratio,
        coverage_pct: 100.0 * cells.fraction(),
        turn: o.missing_turn.clone(),
    }
}

/// The gate's measure of the accepted fit: its residual (smear compensated when it was)
/// against the noise (the profile's, or the spin's own scatter when larger or unknown) and the
/// smear the model predicts at the median rate.
pub(super) fn fit_quality_of(
    measured: f64,
    dt_s: f64,
    assessed: &Assessed,
    field_nt: f64,
    fit_smear_s2: f64,
    screen: &Screening,
    options: &CalibOptions,
) -> FitQuality {
    let compensated = assessed.compensated.is_some();
    let residual_nt = assessed
        .compensated
        .as_ref()
        .map_or(assessed.after.std_nt, |q| q.std_nt);
    let noise = match options.noise_nt {
        Some(n) if measured.is_nan() || measured <= n => (n, "profile"),
        _ => (
            if measured.is_finite() { measured } else { 0.0 },
            "spin's own scatter",
        ),
    };
    // Uncompensated (no dynamics asked, as in the plain fit), the smear the profile predicts
    // is still what the sensor explains.
    let prior = if dt_s > 0.0 {
        smear_prior_s2(
            options.bandwidth_hz,
            options.filter_order,
            options.internal_avg,
            1.0 / dt_s,
        )
    } else {
        0.0
    };
    let smear = if compensated {
        fit_smear_s2
    } else {
        screen.smear0.max(prior)
    };
    let rate = screen.median_rate_deg_s.to_radians();
    let bias = smear_bias_nt(smear, if rate.is_finite() { rate } else { 0.0 }, field_nt);
    judge(
        residual_nt,
        noise,
        smear_left_nt(bias, compensated),
        field_nt,
    )
}

/// LM refinement of the samples `keep` marks (all without it) in the centroid frame; returns the unit-sphere correction in raw
/// nT and the smear. Keeps the algebraic fit when refinement does not lower the residual.
/// With `lead`, the points refined on are the readings with the sensor's filter undone by its
/// exact model ([`super::filter_model`]), the smear left to fit being the averaging's.
#[allow(clippy::too_many_arguments)]
fn refine_in_frame(
    samples: &[Sample],
    second_nt: &[[f64; 3]],
    keep: Option<&[bool]>,
    start: &Ellipsoid,
    frame: Option<Frame>,
    smear0: f64,
    lead: Option<&FilterLead>,
    use_dynamics: bool,
) -> (Correction, f64) {
    // The points refined on: the same thinned set the first outlier cut judged, less those cut.
    let have_dd = use_dynamics && second_nt.len() == samples.len();
    let lead = lead.filter(|_| have_dd);
    let points: Vec<RefinePoint> = thinned(samples.len(), MAX_REFINE_POINTS)
        .filter(|&i| keep.is_none_or(|k| k[i]))
        .map(|i| RefinePoint {
            raw: samples[i].raw,
            led: match lead {
                Some(lead) => led_reading(samples, i, second_nt[i], lead),
                None => samples[i].raw,
            },
            second_nt: if have_dd { second_nt[i] } else { [0.0; 3] },
        })
        .collect();
    refine_points(&points, have_dd, start, frame, smear0, use_dynamics)
}

/// A reading the refinement fits: as read, with the filter's lead added (the reading itself
/// without an exact inverse), and its ḧ (zero without dynamics).
#[derive(Clone, Copy, Debug)]
pub(super) struct RefinePoint {
    pub(super) raw: [f64; 3],
    pub(super) led: [f64; 3],
    pub(super) second_nt: [f64; 3],
}

/// [`refine_in_frame`] of the points it refines on (`have_dd`: their ḧ are known).
pub(super) fn refine_points(
    points: &[RefinePoint],
    have_dd: bool,
    start: &Ellipsoid,
    frame: Option<Frame>,
    smear0: f64,
    use_dynamics: bool,
) -> (Correction, f64) {
    // The centroid frame of the readings (any well-scaled frame would do: it only keeps the
    // normal equations well conditioned), else that of the points refined on.
    let frame = frame.or_else(|| {
        let mut m = Moments::new();
        let raw: Vec<[f64; 3]> = points.iter().map(|p| p.raw).collect();
        m.add_batch(&raw);
        centroid_frame(&m).ok()
    });
    let Some(frame) = frame else {
        return (start.unit_correction(), 0.0);
    };
    let s = frame.scale_nt;
    let u: Vec<[f64; 3]> = points.iter().map(|p| frame.to_unit(p.led)).collect();
    let u_dd: Vec<[f64; 3]> = if have_dd {
        points.iter().map(|p| p.second_nt.map(|a| a / s)).collect()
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

/// Reading `i` with the filter's lead added (see [`FilterLead`]), nT.
pub(super) fn led_reading(
    samples: &[Sample],
    i: usize,
    second_nt: [f64; 3],
    lead: &FilterLead,
) -> [f64; 3] {
    let (r, d) = (samples[i].raw, lead.at(samples, i, second_nt));
    [r[0] + d[0], r[1] + d[1], r[2] + d[2]]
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
