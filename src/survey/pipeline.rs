//! The whole chain on a recording: segment ▶ position ▶ bin ▶ level ▶ despike ▶ destagger ▶
//! grid ▶ targets. Bad input gives warnings and a map of what is there; only "nothing to map"
//! is an error.

use super::grid::{Grid, GridError, GridOptions, grid_points};
pub use super::map_warnings::{MapWarnings, WarningKind, outside_hull_warning};
use super::plan::{Plan, PlanError};
use super::position::{PositionMode, StillSpan, StripGeometry, strip_geometry, walked_clock};
use super::process::{
    BaseStation, Bin, Despike, Profile, bin_along_track, corrected_vectors, estimate_stagger,
    hampel, median, moving_average_centered, totals_nt,
};
use super::segment::{HeadingRule, SegmentMethod, Segmentation, StripSpan};
use super::targets::{TargetOptions, TargetReport, find_targets};
use crate::calib::Correction;
use crate::sample::{Marker, Sample};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;

/// How the anomaly is formed from |B|.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Levelling {
    /// Each strip's median removed (drift and heading error go with it).
    #[default]
    StripMedian,
    /// The mean of all scan samples removed (the study's).
    GlobalMean,
}

/// Everything `map_survey` needs besides the data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapOptions {
    pub plan: Plan,
    pub segment: SegmentMethod,
    pub heading: HeadingRule,
    pub position: PositionMode,
    /// Centred moving average of |B| before binning, s (0: none; bins average anyway).
    pub smooth_s: f64,
    /// Along-track bin, m (`None`: the smaller of 0.1 m — the sensor's footprint — and the cell).
    pub bin_m: Option<f64>,
    pub levelling: Levelling,
    /// The study's |deviation| instead of the signed one.
    pub absolute: bool,
    pub despike: Option<Despike>,
    pub destagger: bool,
    pub max_stagger_m: f64,
    /// Grid cell (`None`: the plan's default, min(0.25 m, spacing/4)).
    pub cell_m: Option<f64>,
    /// Gap mask: triangles with a longer edge stay blank (`None`: 2.5 × spacing).
    pub max_edge_m: Option<f64>,
    pub targets: TargetOptions,
}

impl Default for MapOptions {
    fn default() -> Self {
        MapOptions {
            plan: Plan::default(),
            segment: SegmentMethod::Heading,
            heading: HeadingRule::default(),
            position: PositionMode::Auto,
            smooth_s: 0.0,
            bin_m: None,
            levelling: Levelling::StripMedian,
            absolute: false,
            despike: Some(Despike::default()),
            destagger: false,
            max_stagger_m: 0.5,
            cell_m: None,
            max_edge_m: None,
            targets: TargetOptions::default(),
        }
    }
}

impl MapOptions {
    pub fn cell(&self) -> f64 {
        self.cell_m.unwrap_or_else(|| self.plan.default_cell_m())
    }
    pub fn bin(&self) -> f64 {
        self.bin_m.unwrap_or_else(|| self.cell().min(0.1))
    }
    pub fn grid_options(&self) -> GridOptions {
        GridOptions {
            cell_m: self.cell(),
            max_edge_m: Some(
                self.max_edge_m
                    .unwrap_or_else(|| (2.5 * self.plan.spacing_m).max(3.0 * self.bin())),
            ),
        }
    }
}

/// One positioned, levelled value (an along-track bin).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SurveyPoint {
    pub x_m: f64,
    pub y_m: f64,
    pub value_nt: f64,
    /// 0-based strip number.
    pub strip: usize,
    pub t: f64,
}

/// What happened to one strip.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StripReport {
    pub span: StripSpan,
    pub t_start: f64,
    pub t_end: f64,
    pub geometry: StripGeometry,
    /// Walked length at the planned pace, m.
    pub walked_m: f64,
    /// Level removed, nT.
    pub level_nt: f64,
    pub spikes: usize,
    pub bins: usize,
}

/// A processed strip: its report and its bins (values are raw |B| until levelled).
#[derive(Clone, Debug, PartialEq)]
pub struct ProcessedStrip {
    pub report: StripReport,
    pub bins: Vec<Bin>,
}

/// The map of a survey.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SurveyMap {
    pub segmentation: Segmentation,
    pub strips: Vec<StripReport>,
    pub points: Vec<SurveyPoint>,
    pub grid: Grid,
    pub targets: TargetReport,
    /// Stagger removed, m (when destaggering found one).
    pub stagger_m: Option<f64>,
    pub warnings: MapWarnings,
}

/// Nothing could be mapped.
#[derive(Debug, thiserror::Error)]
pub enum SurveyError {
    #[error(transparent)]
    Plan(#[from] PlanError),
    #[error("the recording has no samples with finite time and field")]
    NoSamples,
    #[error("no strips found ({0}); check --segment, the markers, or the scan/idle turns")]
    NoStrips(String),
    #[error("gridding: {0}")]
    Grid(#[from] GridError),
    #[error(transparent)]
    Extent(#[from] super::extent::ExtentError),
}

/// Positions, smooths and bins one strip (`times` and `totals` are its samples). `index` is its
/// 0-based number in walking order; `prev_end_y` where the previous strip ended.
#[allow(clippy::too_many_arguments)]
pub fn process_strip(
    plan: &Plan,
    index: usize,
    span: StripSpan,
    times: &[f64],
    totals_nt: &[f64],
    mode: PositionMode,
    prev_end_y: Option<f64>,
    smooth_s: f64,
    bin_m: f64,
) -> ProcessedStrip {
    let s = StripSamples { times, totals_nt };
    process_strip_still(plan, index, span, s, mode, prev_end_y, smooth_s, bin_m, &[])
}

/// A strip's samples: their times and |B|, side by side.
#[derive(Clone, Copy, Debug)]
pub struct StripSamples<'a> {
    pub times: &'a [f64],
    pub totals_nt: &'a [f64],
}

/// [`process_strip`] with the spans the operator held still (`still`: the source lost, the walk
/// screen saying "keep still"): they advance neither the pace nor the stretch along the strip,
/// so the samples after an outage lie where they were taken, not as far on as it lasted (and
/// no hole is made up there to send the operator back over covered ground). The bins keep
/// their own times (the GNSS placement reads them).
#[allow(clippy::too_many_arguments)]
pub fn process_strip_still(
    plan: &Plan,
    index: usize,
    span: StripSpan,
    samples: StripSamples<'_>,
    mode: PositionMode,
    prev_end_y: Option<f64>,
    smooth_s: f64,
    bin_m: f64,
    still: &[StillSpan],
) -> ProcessedStrip {
    let StripSamples { times, totals_nt } = samples;
    let n = times.len().min(totals_nt.len());
    let (t0, t1) = match (times.first(), times.get(n.saturating_sub(1))) {
        (Some(a), Some(b)) => (*a, *b),
        _ => (0.0, 0.0),
    };
    let walked = |t: f64| walked_clock(t, still);
    let (w0, w1) = (walked(t0), walked(t1));
    let geometry = strip_geometry(plan, index, w0, w1, mode, prev_end_y);
    let smoothed;
    let values = if smooth_s > 0.0 && n > 2 {
        let dt = (w1 - w0) / (n - 1) as f64;
        let len = if dt > 0.0 {
            (smooth_s / dt).round() as usize | 1
        } else {
            1
        };
        smoothed = moving_average_centered(&totals_nt[..n], len);
        &smoothed[..]
    } else {
        &totals_nt[..n]
    };
    // Bin along the walking direction so bins follow the walk order.
    let along: Vec<f64> = times[..n]
        .iter()
        .map(|&t| (walked(t) - w0) * plan.speed_m_s)
        .collect();
    let mut bins = bin_along_track(&along, &times[..n], values, bin_m);
    for b in &mut bins {
        b.y_m = geometry.y_at(walked(b.t), w0, w1);
    }
    ProcessedStrip {
        report: StripReport {
            span,
            t_start: t0,
            t_end: t1,
            geometry,
            walked_m: (w1 - w0) * plan.speed_m_s,
            level_nt: 0.0,
            spikes: 0,
            bins: bins.len(),
        },
        bins,
    }
}

/// Removes a strip's median (or `level`), despikes, and returns the level removed.
pub fn level_and_despike(
    s: &mut ProcessedStrip,
    level: Option<f64>,
    despike: Option<Despike>,
    absolute: bool,
) {
    let vals: Vec<f64> = s.bins.iter().map(|b| b.value_nt).collect();
    let lv = level.unwrap_or_else(|| median(&vals));
    let mut v: Vec<f64> = vals.iter().map(|x| x - lv).collect();
    if let Some(d) = despike {
        s.report.spikes = hampel(&mut v, d, 0.5);
    }
    for (b, x) in s.bins.iter_mut().zip(v) {
        b.value_nt = if absolute { x.abs() } else { x };
    }
    s.report.level_nt = lv;
}

/// Keeps finite samples and moves marker indices to match (borrowing when all are finite: an
/// hour at 3 kHz is 350 MB not worth copying).
fn finite_only<'a>(
    samples: &'a [Sample],
    markers: &'a [Marker],
) -> (Cow<'a, [Sample]>, Cow<'a, [Marker]>, usize) {
    if samples.iter().all(Sample::is_finite) {
        return (Cow::Borrowed(samples), Cow::Borrowed(markers), 0);
    }
    let kept: Vec<usize> = (0..samples.len())
        .filter(|&i| samples[i].is_finite())
        .collect();
    let dropped = samples.len() - kept.len();
    let s = kept.iter().map(|&i| samples[i]).collect();
    let m = markers
        .iter()
        .map(|m| Marker {
            index: kept.partition_point(|&k| k < m.index),
            ..m.clone()
        })
        .collect();
    (Cow::Owned(s), Cow::Owned(m), dropped)
}

/// Runs the whole chain. `base` is an optional base-station record for diurnal correction.
pub fn map_survey(
    samples: &[Sample],
    markers: &[Marker],
    correction: &Correction,
    base: Option<&BaseStation>,
    o: &MapOptions,
) -> Result<SurveyMap, SurveyError> {
    o.plan.validate()?;
    let mut warnings = Vec::new();
    let (samples, markers, dropped) = finite_only(samples, markers);
    if dropped > 0 {
        warnings.push(format!(
            "{dropped} samples with a non-finite time or field left out"
        ));
    }
    if samples.is_empty() {
        return Err(SurveyError::NoSamples);
    }
    let vectors = corrected_vectors(&samples, correction);
    let times: Vec<f64> = samples.iter().map(|s| s.t).collect();
    let mut totals = totals_nt(&vectors);
    drop(vectors);
    if let Some(b) = base {
        b.correct(&times, &mut totals);
    }
    // Segmented on the bounded map's sketch (the vectors averaged to at most 100 Hz; at 100 Hz
    // or less, the samples themselves), strips back in full-rate indices: one rule for the
    // held and the bounded map, so above 100 Hz their strips, grids and targets are the same
    // to the digit. Segmenting every sample held found each strip end up to half a sketch
    // sample (5 ms) elsewhere than the bounded map could, and the grids were up to 2.6 nT
    // apart beside a 260 nT anomaly. Turns last a second or more: 100 Hz resolves them.
    let mut sketch = super::bounded::SegmentSketch::new(*correction, o.plan.rate_hz);
    sketch.push(&samples, &markers);
    let seg = sketch.segment(o);
    segmentation_warnings(&seg, o.plan.strips, &mut warnings)?;
    let strips = process_all(&seg.strips, &times, &totals, o);
    finish_map(seg, strips, warnings, o)
}

fn process_all(
    spans: &[StripSpan],
    times: &[f64],
    totals: &[f64],
    o: &MapOptions,
) -> Vec<ProcessedStrip> {
    let mut out: Vec<ProcessedStrip> = Vec::with_capacity(spans.len());
    let global = match o.levelling {
        Levelling::GlobalMean => {
            let (s, c) = spans.iter().fold((0.0, 0usize), |(s, c), sp| {
                (
                    s + totals[sp.start..sp.end].iter().sum::<f64>(),
                    c + sp.len(),
                )
            });
            Some(s / c.max(1) as f64)
        }
        Levelling::StripMedian => None,
    };
    for (k, sp) in spans.iter().enumerate() {
        let prev = out.last().map(|p| p.report.geometry.y_end_m);
        let mut s = process_strip(
            &o.plan,
            k,
            *sp,
            &times[sp.start..sp.end],
            &totals[sp.start..sp.end],
            o.position,
            prev,
            o.smooth_s,
            o.bin(),
        );
        level_and_despike(&mut s, global, o.despike, o.absolute);
        out.push(s);
    }
    out
}

/// Destaggers, grids and picks targets from processed strips (shared with the live tracker).
/// What the segmentation says to the user, added to `warnings`: its notes, where the methods
/// disagree, and strips found beyond the plan. No strip at all is an error. Shared by the
/// in-memory and the bounded map.
pub(super) fn segmentation_warnings(
    seg: &Segmentation,
    planned_strips: usize,
    warnings: &mut Vec<String>,
) -> Result<(), SurveyError> {
    if seg.strips.is_empty() {
        return Err(SurveyError::NoStrips(seg.summary()));
    }
    warnings.extend(seg.notes.iter().cloned());
    warnings.extend(seg.disagreements.iter().map(|d| d.to_string()));
    if seg.found() > planned_strips {
        warnings.push(format!(
            "more strips found than planned: strips beyond {planned_strips} are placed past the planned area"
        ));
    }
    Ok(())
}

pub fn finish_map(
    seg: Segmentation,
    mut strips: Vec<ProcessedStrip>,
    mut warnings: Vec<String>,
    o: &MapOptions,
) -> Result<SurveyMap, SurveyError> {
    // A hole along a strip wider than the line spacing (a sensor unplugged, samples dropped):
    // the grid fills it from the strips beside it, so it looks mapped; it is said instead.
    let widest_gap_m = o.plan.spacing_m.max(2.0 * o.bin());
    for s in &strips {
        let ys: Vec<f64> = s.bins.iter().map(|b| b.y_m).collect();
        for (from, to) in super::map_warnings::holes_along(&ys, widest_gap_m) {
            warnings.push(super::map_warnings::hole_warning(
                s.report.geometry.index + 1,
                from,
                to,
            ));
        }
    }
    let mut warnings = MapWarnings::from(warnings);
    if let Some(planned_m) = o.plan.length_m {
        for s in &strips {
            if let Some(line) = super::map_warnings::overlong_strip_warning(
                s.report.geometry.index + 1,
                s.report.walked_m,
                planned_m,
            ) {
                warnings.push(line);
            }
        }
    }
    for s in &strips {
        if s.report.geometry.cut_short {
            // Of its kind: a map re-positioned by GNSS says again how the strip was placed.
            warnings.push_kind(
                super::map_warnings::WarningKind::CutShort,
                super::map_warnings::cut_short_by_pace_warning(
                    s.report.geometry.index + 1,
                    s.report.walked_m,
                    o.plan.length_m.unwrap_or(0.0),
                ),
            );
        }
    }
    super::extent::check_extent(&strips, o.cell(), o.max_stagger_m)?;
    let stagger_m = if o.destagger {
        destagger(&mut strips, o.max_stagger_m)
    } else {
        None
    };
    if o.destagger && stagger_m.is_none() {
        warnings.push("destagger: no clear offset between opposite strips; none applied");
    }
    // The bins as they are, held or bounded: a strip's bins are one a bin's length walked and
    // its x is its own, so folding them into sub-cells left out nothing but a strip's short
    // last bin, folded into the one before — the walk's edge moved in by a few cm, and the
    // bounded grid lost the held one's edge row. (The bins are held either way: each strip's
    // median is taken over them.)
    let points = points_of(&strips);
    let (grid, targets) = grid_and_targets(&points, o)?;
    warnings.push_outside_hull(&targets);
    Ok(SurveyMap {
        segmentation: seg,
        strips: strips.into_iter().map(|s| s.report).collect(),
        points,
        grid,
        targets,
        stagger_m,
        warnings,
    })
}

/// Grids points and picks targets from them.
pub fn grid_and_targets(
    points: &[SurveyPoint],
    o: &MapOptions,
) -> Result<(Grid, TargetReport), SurveyError> {
    let xs: Vec<f64> = points.iter().map(|p| p.x_m).collect();
    let ys: Vec<f64> = points.iter().map(|p| p.y_m).collect();
    let vs: Vec<f64> = points.iter().map(|p| p.value_nt).collect();
    let grid = grid_points(&xs, &ys, &vs, &o.grid_options())?;
    let pts: Vec<(f64, f64, f64)> = points.iter().map(|p| (p.x_m, p.y_m, p.value_nt)).collect();
    let mut targets = find_targets(&grid, &pts, &o.targets);
    targets.outside_hull = keep_surveyed_targets(&mut targets, points, o);
    Ok((grid, targets))
}

/// Leaves out of `targets` those fitted outside the hull of `points` (within a cell); how many.
/// A fit that lands beyond the walked area (a source off the side of the last strip, seen
/// only on its flank) is no target the data can place: left out, counted, and said. The live
/// map picks by this too, so the walk screen and `map` list the same targets.
pub fn keep_surveyed_targets(
    targets: &mut TargetReport,
    points: &[SurveyPoint],
    o: &MapOptions,
) -> usize {
    let xs: Vec<f64> = points.iter().map(|p| p.x_m).collect();
    let ys: Vec<f64> = points.iter().map(|p| p.y_m).collect();
    let hull = super::hull::Hull::of(&xs, &ys);
    if !hull.contains_anything() {
        return 0;
    }
    super::targets::keep_within_hull(targets, &hull, o.cell())
}

/// Estimates and removes the stagger between up and down strips; returns it.
fn destagger(strips: &mut [ProcessedStrip], max_m: f64) -> Option<f64> {
    let cols: Vec<(Vec<f64>, Vec<f64>)> = strips
        .iter()
        .map(|s| {
            (
                s.bins.iter().map(|b| b.y_m).collect(),
                s.bins.iter().map(|b| b.value_nt).collect(),
            )
        })
        .collect();
    let profiles: Vec<Profile<'_>> = cols
        .iter()
        .zip(strips.iter())
        .map(|((ys, vs), s)| Profile {
            ys,
            values: vs,
            goes_up: s.report.geometry.goes_up,
        })
        .collect();
    let e = estimate_stagger(&profiles, max_m)?;
    for s in strips.iter_mut() {
        let dir = if s.report.geometry.goes_up { 1.0 } else { -1.0 };
        for b in &mut s.bins {
            b.y_m -= e * dir;
        }
    }
    Some(e)
}

/// The positioned points of processed strips, strip by strip (the offline map and the live
/// walk screen grid the same points).
pub(crate) fn points_of(strips: &[ProcessedStrip]) -> Vec<SurveyPoint> {
    strips
        .iter()
        .flat_map(|s| {
            let g = s.report.geometry;
            s.bins.iter().map(move |b| SurveyPoint {
                x_m: g.x_m,
                y_m: b.y_m,
                value_nt: b.value_nt,
                strip: g.index,
                t: b.t,
            })
        })
        .collect()
}
