//! [`super::calibrate`] over a recording that is not held ([`SamplePasses`]): the same stages,
//! each a pass (or a few) over the samples, with state that does not grow with the recording:
//! sums, counts, the bounded thinned sets the stages already judge on, and the derivative
//! window's few dozen samples. The result is the in-memory fit's, digit for digit: each pass
//! sums in the same shares, batches and blocks as the pass over all cores does.
//!
//! What the in-memory fit marks per sample (screened out, cut as an outlier) is not kept: a
//! mark is decided again from the sample in each later pass (the same test on the same
//! numbers). Where an exact answer needs all samples:
//! - the median turn rate (dynamics on): found exactly over further passes, 16 leading bits of
//!   the middle rank(s) at a time ([`MedianByPasses`]);
//! - the samples left out of the moments (taken back out in the same batches as
//!   `Moments::remove_batch` takes them): a pass;
//! - the outlier cut's scale when part of the samples are cut already (every `stride`-th one
//!   still kept): a pass to pick them.
//!
//! The passes, in order: the plausibility test's thinned picks; the screening (moments,
//! geometry); the readings off the first fitted shell and the spacings; the dynamics (turn
//! rates, the refinement's thinned points); the median rate's narrowing (dynamics only); the
//! moments less what was left out; the outlier cut; the coverage, observability, scatter and
//! histogram edges; the quality blocks.

use super::calibration::Correction;
use super::coverage::SphereCoverage;
use super::error::CalibError;
use super::filter_model::FilterLead;
use super::fit::{Ellipsoid, centroid_frame, fit_ellipsoid};
use super::moments::Moments;
use super::observability::{OBSERVABILITY_POINTS, observability_of};
use super::outliers::{beyond_cut, cut_from, thinning_stride, unit_residual};
use super::passes::{Dyn, DynFeeder, DynFn, DynSetup, MedianByPasses, SamplePasses, Thin};
use super::passes_quality::{assess_in_passes, used_survey};
use super::pipeline::{
    MAX_SMEAR_OVER_PRIOR, RefinePoint, fit_quality_of, fit_refusal, less, normalised,
    refine_points, refusal_centre_nt, unobservable,
};
use super::quality::SpacingPicks;
use super::refine::MAX_REFINE_POINTS;
use super::report::{
    CalibOptions, CalibReport, LeftOutReason, TurnRatesFrom, add_left_out, push_left_out,
    warnings_for,
};
use super::screen::{
    DynamicsPlan, PLAUSIBILITY_POINTS, Plausibility, ScreenFeed, Screening, cheap_rate_step,
    cheap_turn_rate_rad_s, conclude_dynamics, conclude_screening, irregular_stamps_note, off_shell,
    time_base_notes, too_fast_at,
};
use crate::numeric::robust::median;
use crate::sample::Sample;

/// Which readings a stage sees: the plausible ones, less those off the first fitted shell
/// once they were taken out.
pub(super) struct Stage {
    test: Plausibility,
    shell: Option<Correction>,
    /// With dynamics: the derivative window's settings (the stages after the screening).
    dynamics: Option<DynSetup>,
}

impl Stage {
    #[inline]
    fn sees(&self, s: &Sample) -> bool {
        self.test.verdict(s).is_none() && !self.shell.as_ref().is_some_and(|u| off_shell(u, s.raw))
    }

    /// One pass: `f(j, stretch, place, dynamics)` for the `j`-th reading the stage sees.
    pub(super) fn walk(&self, src: &mut dyn SamplePasses, f: &mut DynFn) {
        match self.dynamics {
            None => {
                let mut j = 0;
                src.pass(&mut |block| {
                    for s in block.iter().filter(|s| self.sees(s)) {
                        f(j, std::slice::from_ref(s), 0, None);
                        j += 1;
                    }
                });
            }
            Some(setup) => {
                let mut feeder = DynFeeder::new(setup);
                src.pass(&mut |block| {
                    for s in block.iter().filter(|s| self.sees(s)) {
                        feeder.push(*s, f);
                    }
                });
                feeder.finish(f);
            }
        }
    }
}

/// The outlier cut over all samples, decided again from each sample.
#[derive(Clone, Copy, Debug)]
struct AllCut {
    unit: Correction,
    smear_s2: f64,
    cut: f64,
}

/// Which of a stage's readings are still kept: not screened out (too fast, a gap), not cut on
/// the thinned set, not cut over all.
#[derive(Clone, Debug, Default)]
pub(super) struct Mask {
    /// The too-fast limit, rad/s (dynamics only).
    limit: Option<f64>,
    /// Indices cut on the thinned set, ascending.
    thinned_cut: Vec<usize>,
    all_cut: Option<AllCut>,
}

impl Mask {
    /// Whether reading `j` is kept; `cursor` walks `thinned_cut` (start each pass at 0).
    #[inline]
    pub(super) fn keeps(&self, j: usize, s: &Sample, d: Option<&Dyn>, cursor: &mut usize) -> bool {
        if let (Some(limit), Some(d)) = (self.limit, d)
            && (!d.known || too_fast_at(d.rate_rad_s, limit))
        {
            return false;
        }
        while self.thinned_cut.get(*cursor).is_some_and(|&c| c < j) {
            *cursor += 1;
        }
        if self.thinned_cut.get(*cursor) == Some(&j) {
            return false;
        }
        match &self.all_cut {
            Some(c) => !beyond_cut(s, d.map(|d| &d.second), &c.unit, c.smear_s2, c.cut),
            None => true,
        }
    }
}

/// A point of the refinement's thinned set, with what the outlier cuts judge it by.
#[derive(Clone, Copy, Debug)]
struct Thinned {
    j: usize,
    point: RefinePoint,
    kept: bool,
}

impl Thinned {
    fn residual(&self, unit: &Correction, smear_s2: f64, dynamics: bool) -> f64 {
        let s = Sample::new(0.0, self.point.raw);
        unit_residual(
            &s,
            dynamics.then_some(&self.point.second_nt),
            unit,
            smear_s2,
        )
    }
}

/// Readings taken back out of moments in the batches `Moments::remove_batch` takes them.
struct Remover {
    moments: Moments,
    batch: Vec<[f64; 3]>,
    count: usize,
}

impl Remover {
    fn new(moments: Moments) -> Remover {
        Remover {
            moments,
            batch: Vec::with_capacity(1024),
            count: 0,
        }
    }

    #[inline]
    fn push(&mut self, raw: [f64; 3]) {
        self.batch.push(raw);
        self.count += 1;
        if self.batch.len() == 1024 {
            self.moments.remove_batch(&self.batch);
            self.batch.clear();
        }
    }

    fn finish(mut self) -> Moments {
        self.moments.remove_batch(&self.batch);
        self.moments
    }
}

/// The fit over passes: what [`super::calibrate`] gives for the same samples.
pub fn calibrate_in_passes(
    src: &mut dyn SamplePasses,
    options: &CalibOptions,
) -> Result<CalibReport, CalibError> {
    // As `calibrate`: coarse stamps of a steady sampler re-stamped at the rate's spacing.
    let coarse = super::coarse_stamps::steady_coarse_in_passes(src);
    let mut restamped;
    let src: &mut dyn SamplePasses = match coarse {
        Some(c) => {
            restamped = super::coarse_stamps::Restamped {
                inner: src,
                coarse: c,
            };
            &mut restamped
        }
        None => src,
    };
    let total = src.len();
    let mut left_out = Vec::new();
    let test = plausibility(src, options);
    let mut feed = ScreenFeed::new(test, total);
    src.pass(&mut |block| block.iter().for_each(|s| feed.push(s)));
    let (all, test) = feed.finish();
    conclude_screening(&all, total, options, &mut left_out)?;
    let n1 = all.kept;
    let mut moments = all.moments;
    let mut stage = Stage {
        test,
        shell: None,
        dynamics: None,
    };
    let none = Mask::default();
    let mut first = fit_in_passes(src, &stage, &none, n1, &moments, options)?;

    // Fit, screen, fit again: glitches are judged about the fitted centre and shape.
    let unit0 = first.unit_correction();
    let mut off = Remover::new(moments.clone());
    let mut spacings = SpacingPicks::new(n1);
    stage.walk(src, &mut |_, s, k, _| {
        spacings.push(s[k].t);
        if off_shell(&unit0, s[k].raw) {
            off.push(s[k].raw);
        }
    });
    let dt_s = spacings.median_s();
    let mut n = n1;
    if off.count > 0 && off.count * 2 < n1 {
        add_left_out(&mut left_out, LeftOutReason::Glitch, off.count);
        n -= off.count;
        moments = off.finish();
        stage.shell = Some(unit0);
        first = fit_in_passes(src, &stage, &none, n, &moments, options)?;
    }
    let frame = centroid_frame(&moments).ok();
    let rough_field_nt = moments.rms_distance_nt(first.centre_nt).unwrap_or(f64::NAN);

    let plan = DynamicsPlan::of(dt_s, rough_field_nt, options);
    let (lead, limit) = plan.lead_and_limit(dt_s, rough_field_nt, options);
    let dyn_on = plan.use_dynamics;
    let (screen, mut points, screened_out, mut mask) = if dyn_on {
        let lead = lead.filter(|_| options.refine);
        let mut setup = DynSetup {
            dt_s,
            half: plan.half,
            check_gaps: true,
            centre_nt: first.centre_nt,
        };
        stage.dynamics = Some(setup);
        let mut found = screen_pass(src, &stage, n, limit, lead.as_ref());
        let mut notes = Vec::new();
        let gaps = found.gaps;
        let mut turn_rates = TurnRatesFrom::Stamps;
        if gaps * 2 > n {
            // Most spacings are off the median: take the samples as evenly spaced instead.
            turn_rates = TurnRatesFrom::RowOrder;
            setup.check_gaps = false;
            stage.dynamics = Some(setup);
            found = screen_pass(src, &stage, n, limit, lead.as_ref());
            notes.push(irregular_stamps_note(gaps, n, dt_s));
        }
        let (gap, too_fast) = (found.gaps, found.too_fast);
        conclude_dynamics(gap, too_fast, n, &mut left_out)?;
        let median_rate = median_rate_rad_s(src, &stage, found.rates);
        let screen = Screening {
            use_dynamics: true,
            smear0: plan.smear0,
            lead,
            second: Vec::new(),
            keep: Vec::new(),
            median_rate_deg_s: median_rate.to_degrees(),
            notes,
            turn_rates,
        };
        let mask = Mask {
            limit: Some(limit),
            ..Mask::default()
        };
        (screen, found.points, gap + too_fast, mask)
    } else {
        let (rates, points) = cheap_rates_and_points(src, &stage, n, first.centre_nt, plan.half);
        let screen = Screening {
            use_dynamics: false,
            smear0: plan.smear0,
            lead: None,
            second: Vec::new(),
            keep: Vec::new(),
            median_rate_deg_s: median(&rates).to_degrees(),
            notes: time_base_notes(dt_s, options),
            turn_rates: TurnRatesFrom::NotUsed,
        };
        (screen, points, 0, Mask::default())
    };

    // The fit works on the readings the screening kept, their moments those of all less the
    // ones left out.
    let masked = screened_out > 0;
    let mut kept_moments = if masked {
        moments_kept(src, &stage, &mask, &moments)
    } else {
        moments.clone()
    };
    let start = if masked {
        fit_in_passes(src, &stage, &mask, n, &kept_moments, options)?
    } else {
        first
    };
    let mut unit = start.unit_correction();
    let mut smear_s2 = 0.0;
    let mut ellipsoid = start;
    let mut method = String::from("ellipsoid-rms");
    let mut cut_count = 0;
    if options.refine {
        method.push_str(" + lm-refine");
        if dyn_on {
            method.push_str(" + dynamics");
        }
        // Cut first against the algebraic fit with the profile's smear, on the thinned set
        // the refinement sees (as `cut_outliers(.., Judged::Refined)`).
        let cut = cut_from(
            points
                .iter()
                .filter(|p| p.kept)
                .map(|p| p.residual(&unit, screen.smear0, dyn_on)),
        );
        if let Some(cut) = cut {
            for p in points.iter_mut().filter(|p| p.kept) {
                if p.residual(&unit, screen.smear0, dyn_on).abs() > cut {
                    p.kept = false;
                    mask.thinned_cut.push(p.j);
                }
            }
        }
        cut_count = mask.thinned_cut.len();
        let mut any_cut = cut_count > 0;
        let mut removed_all: Option<Moments> = None;
        for pass in 0..2 {
            if any_cut {
                let kept = match removed_all.take() {
                    Some(m) => m,
                    None => moments_kept(src, &stage, &mask, &moments),
                };
                ellipsoid = fit_in_passes(src, &stage, &mask, n, &kept, options)?;
                kept_moments = kept;
            }
            let refined: Vec<RefinePoint> =
                points.iter().filter(|p| p.kept).map(|p| p.point).collect();
            (unit, smear_s2) =
                refine_points(&refined, dyn_on, &ellipsoid, frame, screen.smear0, dyn_on);
            smear_s2 = smear_s2.clamp(0.0, MAX_SMEAR_OVER_PRIOR * screen.smear0);
            if pass == 1 {
                break;
            }
            // Then against the refined fit, among all (as `Judged::All`).
            let kept_n = n - screened_out - cut_count;
            let cut = if kept_n == n {
                cut_from(
                    points
                        .iter()
                        .filter(|p| p.kept)
                        .map(|p| p.residual(&unit, smear_s2, dyn_on)),
                )
            } else {
                cut_from(strided_residuals(src, &stage, &mask, kept_n, &unit, smear_s2).into_iter())
            };
            let Some(cut) = cut else { break };
            let all = AllCut {
                unit,
                smear_s2,
                cut,
            };
            let (beyond, kept) = cut_everywhere(src, &stage, &mask, all, &moments);
            if beyond == 0 {
                break;
            }
            mask.all_cut = Some(all);
            for p in points.iter_mut().filter(|p| p.kept) {
                let s = Sample::new(0.0, p.point.raw);
                let dd = dyn_on.then_some(&p.point.second_nt);
                if beyond_cut(&s, dd, &all.unit, all.smear_s2, all.cut) {
                    p.kept = false;
                }
            }
            cut_count += beyond;
            removed_all = Some(kept);
            any_cut = true;
        }
    }
    let inliers = screened_out + cut_count > 0;
    if inliers {
        push_left_out(&mut left_out, LeftOutReason::Outlier, cut_count);
    }
    let used_n = n - screened_out - cut_count;
    if used_n < options.min_samples {
        return Err(CalibError::TooFewSamples {
            got: used_n,
            need: options.min_samples,
        });
    }

    let (field_nt, correction) = normalised(&unit, &kept_moments, options.normalize)?;
    let seen = used_survey(src, &stage, &mask, used_n, &correction, field_nt);
    let observability = observability_of(seen.directions.iter().copied());
    if observability.refused() {
        return Err(unobservable(&observability, &seen.coverage));
    }
    let compensate = smear_s2 > 0.0 && dyn_on;
    let assessed = assess_in_passes(
        src,
        &stage,
        &mask,
        used_n,
        &seen,
        &correction,
        field_nt,
        smear_s2,
        compensate,
        options.window_s,
    );
    let fit_quality = fit_quality_of(
        seen.scatter_nt,
        seen.dt_s,
        &assessed,
        field_nt,
        smear_s2,
        &screen,
        options,
    );
    let mut report = CalibReport {
        correction,
        field_nt,
        normalize: options.normalize,
        method,
        smear_s2,
        samples_total: total,
        samples_used: used_n,
        left_out,
        quality_before: assessed.before,
        quality_after: assessed.after,
        quality_compensated: None,
        compensated_left_out: None,
        coverage: seen.coverage,
        condition_number: ellipsoid.condition_number,
        residual_histogram: assessed.residuals,
        median_rate_deg_s: screen.median_rate_deg_s,
        median_spacing_s: seen.dt_s,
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
    // The training spin's own error, the dynamics undone at every sample, as the held fit
    // takes it (`calib::compensated`), over further passes of the readings used.
    let mut used_pass = |f: &mut dyn FnMut(&Sample)| {
        let mut cursor = 0;
        stage.walk(src, &mut |j, s, k, d| {
            if mask.keeps(j, &s[k], d, &mut cursor) {
                f(&s[k]);
            }
        });
    };
    let compensated = super::compensated_passes::compensated_quality_in_passes(
        &mut used_pass,
        used_n,
        &report,
        options,
    );
    report.quality_compensated = compensated.map(|c| c.quality);
    report.compensated_left_out = compensated.map(|c| c.left_out);
    report.warnings = warnings_for(&report, rough_field_nt);
    report.warnings.extend(screen.notes);
    super::coarse_stamps::say_restamped(&mut report, coarse.as_ref());
    Ok(report)
}

/// The plausibility test from the thinned picks of all the readings.
fn plausibility(src: &mut dyn SamplePasses, options: &CalibOptions) -> Plausibility {
    let thin = Thin::new(src.len(), PLAUSIBILITY_POINTS);
    let mut picks = Vec::new();
    let mut i = 0;
    src.pass(&mut |block| {
        for s in block {
            if thin.contains(i) && s.is_finite() {
                picks.push(s.raw);
            }
            i += 1;
        }
    });
    Plausibility::of_picks(picks, options.range_nt)
}

/// The algebraic fit from the moments of the `n` readings of the stage the mask keeps; when it
/// fails, a pass says why in the surveyor's terms (as `fit_moments_with_coverage_check`).
fn fit_in_passes(
    src: &mut dyn SamplePasses,
    stage: &Stage,
    mask: &Mask,
    n: usize,
    m: &Moments,
    options: &CalibOptions,
) -> Result<Ellipsoid, CalibError> {
    let err = match fit_ellipsoid(m) {
        Ok(e) => return Ok(e),
        Err(e) => e,
    };
    let centre = refusal_centre_nt(m);
    let thin = Thin::new(n, OBSERVABILITY_POINTS);
    let mut cov = SphereCoverage::default();
    let mut dirs = Vec::new();
    let mut cursor = 0;
    stage.walk(src, &mut |j, s, k, d| {
        if mask.keeps(j, &s[k], d, &mut cursor) {
            cov.add(less(s[k].raw, centre));
            if thin.contains(j) {
                dirs.push(less(s[k].raw, centre));
            }
        }
    });
    Err(fit_refusal(err, &observability_of(dirs), &cov, options))
}

/// The moments of the readings the mask keeps: those of all, less the ones it leaves out.
fn moments_kept(src: &mut dyn SamplePasses, stage: &Stage, mask: &Mask, all: &Moments) -> Moments {
    let mut out = Remover::new(all.clone());
    let mut cursor = 0;
    stage.walk(src, &mut |j, s, k, d| {
        if !mask.keeps(j, &s[k], d, &mut cursor) {
            out.push(s[k].raw);
        }
    });
    out.finish()
}

/// What the dynamics pass found.
struct Screened {
    gaps: usize,
    too_fast: usize,
    rates: MedianByPasses,
    points: Vec<Thinned>,
}

/// The dynamics screening's pass: gaps, too-fast readings, the turn rates' first count, and
/// the refinement's thinned points (with the filter's lead where it is undone exactly).
fn screen_pass(
    src: &mut dyn SamplePasses,
    stage: &Stage,
    n: usize,
    limit: f64,
    lead: Option<&FilterLead>,
) -> Screened {
    let thin = Thin::new(n, MAX_REFINE_POINTS);
    let mut out = Screened {
        gaps: 0,
        too_fast: 0,
        rates: MedianByPasses::new(),
        points: Vec::new(),
    };
    stage.walk(src, &mut |j, s, k, d| {
        let Some(d) = d else { return };
        let kept = if !d.known {
            out.gaps += 1;
            false
        } else if too_fast_at(d.rate_rad_s, limit) {
            out.too_fast += 1;
            false
        } else {
            true
        };
        out.rates.push(d.rate_rad_s);
        if thin.contains(j) {
            let raw = s[k].raw;
            let led = match lead {
                Some(lead) => {
                    let a = lead.at(s, k, d.second);
                    [raw[0] + a[0], raw[1] + a[1], raw[2] + a[2]]
                }
                None => raw,
            };
            out.points.push(Thinned {
                j,
                point: RefinePoint {
                    raw,
                    led,
                    second_nt: d.second,
                },
                kept,
            });
        }
    });
    out
}

/// The median turn rate: the count of the screening pass, narrowed over more passes.
fn median_rate_rad_s(src: &mut dyn SamplePasses, stage: &Stage, mut rates: MedianByPasses) -> f64 {
    loop {
        if let Some(m) = rates.conclude() {
            return m;
        }
        stage.walk(src, &mut |_, _, _, d| {
            if let Some(d) = d {
                rates.push(d.rate_rad_s);
            }
        });
    }
}

/// Without dynamics: the sparse turn rates the report's median is taken from (as
/// `cheap_turn_rates_rad_s`) and the refinement's thinned points.
fn cheap_rates_and_points(
    src: &mut dyn SamplePasses,
    stage: &Stage,
    n: usize,
    centre_nt: [f64; 3],
    half: usize,
) -> (Vec<f64>, Vec<Thinned>) {
    let thin = Thin::new(n, MAX_REFINE_POINTS);
    let step = cheap_rate_step(n, half);
    let window = 2 * half + 1;
    let mut ring: Vec<Sample> = Vec::with_capacity(window);
    let (mut rates, mut points) = (Vec::new(), Vec::new());
    stage.walk(src, &mut |j, s, k, _| {
        let s = s[k];
        if ring.len() == window {
            ring.remove(0);
        }
        ring.push(s);
        // Sample i = j − half is measured from i − half and i + half = j.
        if let Some(i) = j.checked_sub(half)
            && i >= half
            && i.is_multiple_of(step)
        {
            rates.push(cheap_turn_rate_rad_s(&ring[0], &s, centre_nt));
        }
        if thin.contains(j) {
            points.push(Thinned {
                j,
                point: RefinePoint {
                    raw: s.raw,
                    led: s.raw,
                    second_nt: [0.0; 3],
                },
                kept: true,
            });
        }
    });
    (rates, points)
}

/// The residuals of every `stride`-th reading still kept (the thinned set the outlier cut over
/// all judges its scale on, once some are cut).
fn strided_residuals(
    src: &mut dyn SamplePasses,
    stage: &Stage,
    mask: &Mask,
    kept_n: usize,
    unit: &Correction,
    smear_s2: f64,
) -> Vec<f64> {
    let stride = thinning_stride(kept_n);
    let (mut rank, mut cursor) = (0, 0);
    let mut out = Vec::new();
    stage.walk(src, &mut |j, s, k, d| {
        if mask.keeps(j, &s[k], d, &mut cursor) {
            if rank % stride == 0 {
                out.push(unit_residual(&s[k], d.map(|d| &d.second), unit, smear_s2));
            }
            rank += 1;
        }
    });
    out
}

/// The outlier cut over all kept readings: how many it cuts, and the moments of what is left.
fn cut_everywhere(
    src: &mut dyn SamplePasses,
    stage: &Stage,
    mask: &Mask,
    all: AllCut,
    moments: &Moments,
) -> (usize, Moments) {
    let after = Mask {
        all_cut: Some(all),
        ..mask.clone()
    };
    let mut out = Remover::new(moments.clone());
    let (mut beyond, mut c1, mut c2) = (0, 0, 0);
    stage.walk(src, &mut |j, s, k, d| {
        let before = mask.keeps(j, &s[k], d, &mut c1);
        let kept = after.keeps(j, &s[k], d, &mut c2);
        beyond += usize::from(before && !kept);
        if !kept {
            out.push(s[k].raw);
        }
    });
    (beyond, out.finish())
}
