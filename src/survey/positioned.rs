//! Processing of a survey whose points carry their own positions (a logger's fiducials, a
//! GNSS track): diurnal correction, the absolute field reduced to an anomaly, per-line
//! despike and levelling, heading offsets per direction, and the stagger measured and removed.
//! The strip functions of `process` (Hampel, the stagger estimator, trends) do the work, so
//! time-positioned and positioned surveys are processed alike.

use super::lines::{goes_up, line_spans, main_axis, turned_back, turned_back_warning};
use super::process::{
    BaseStation, Despike, Profile, estimate_stagger_bracketed, hampel, median, remove_linear_trend,
};
use serde::{Deserialize, Serialize};

pub mod bounded;

/// A positioned survey: one entry per point, in walking order.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Track {
    pub x_m: Vec<f64>,
    pub y_m: Vec<f64>,
    /// The value mapped (a total field or a gradient), nT or nT/m.
    pub value: Vec<f64>,
    /// 0-based line index of each point.
    pub line: Vec<u32>,
    /// Time of each point, s (needed for a base-station correction).
    pub t_s: Option<Vec<f64>>,
}

/// How each line is levelled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum LineLevelling {
    /// Each line's median removed.
    #[default]
    Median,
    /// Each line's robust straight-line trend removed.
    Trend,
    /// Only the survey's median and each walking direction's offset removed.
    None,
    /// Nothing levelled: only an absolute field's median removed (`grid`'s way).
    Off,
}

/// Processing of a positioned survey.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionedOptions {
    pub levelling: LineLevelling,
    pub despike: Option<Despike>,
    /// Measure the stagger and move the points back by it.
    pub destagger: bool,
    /// Largest stagger searched, m.
    pub max_stagger_m: f64,
}

impl Default for PositionedOptions {
    fn default() -> Self {
        PositionedOptions {
            levelling: LineLevelling::Median,
            despike: Some(Despike::default()),
            destagger: true,
            max_stagger_m: 1.0,
        }
    }
}

/// Earth's total field at the surface lies within this range, nT.
pub const EARTH_FIELD_RANGE_NT: (f64, f64) = (20_000.0, 70_000.0);

/// What the values were before levelling, as the report says it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Background {
    /// The values looked like an absolute total field.
    pub absolute: bool,
    /// Their median, nT.
    pub median: f64,
    /// How they were reduced to an anomaly.
    pub how: String,
}

/// The processed survey.
#[derive(Clone, Debug, PartialEq)]
pub struct ProcessedTrack {
    pub x_m: Vec<f64>,
    pub y_m: Vec<f64>,
    /// The anomaly, nT (or nT/m for a gradient).
    pub value: Vec<f64>,
    pub line: Vec<u32>,
    pub lines: usize,
    pub background: Background,
    /// Stagger measured (m, logged position ahead of the sensor along the walk), if any.
    pub stagger_m: Option<f64>,
    /// Whether it was removed from the positions.
    pub destaggered: bool,
    pub spikes: usize,
    /// Base-station correction applied, and its range, nT.
    pub diurnal_range_nt: Option<f64>,
    pub warnings: Vec<String>,
}

/// True when values look like an absolute total field rather than an anomaly: their median
/// within the Earth-field range and their spread (5–95 %) small against it.
pub fn looks_absolute(values: &[f64]) -> bool {
    let mut v: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if v.is_empty() {
        return false;
    }
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    let med = q(0.5);
    (EARTH_FIELD_RANGE_NT.0..=EARTH_FIELD_RANGE_NT.1).contains(&med)
        && q(0.95) - q(0.05) < 0.05 * med
}

/// Noise floor for the Hampel filter: the robust σ of first differences / √2 (the sensor's
/// noise, not the anomalies').
fn difference_sigma(values: &[f64]) -> f64 {
    let d: Vec<f64> = values.windows(2).map(|w| w[1] - w[0]).collect();
    crate::numeric::robust::mad_sigma(&d) / std::f64::consts::SQRT_2
}

/// Runs the processing chain on a track.
pub fn process_track(
    track: &Track,
    base: Option<&BaseStation>,
    o: &PositionedOptions,
) -> ProcessedTrack {
    let mut warnings = Vec::new();
    let mut value = track.value.clone();
    let diurnal_range_nt = diurnal(track, base, &mut value, &mut warnings);
    let spans = line_spans(&track.line);
    // A line out and back is likely two strips as one: the map is wrong there, so it is said.
    let doubled: Vec<usize> = (0..spans.len())
        .filter(|&k| turned_back(&track.x_m, &track.y_m, spans[k]).is_some())
        .collect();
    warnings.extend(turned_back_warning(&doubled));
    let axis = main_axis(&track.x_m, &track.y_m, &spans);
    let ups: Vec<bool> = spans
        .iter()
        .map(|&s| goes_up(&track.x_m, &track.y_m, s, axis))
        .collect();
    let absolute = looks_absolute(&value);
    let med = median(&value);
    let mut spikes = 0;
    if let Some(d) = o.despike {
        let floor = difference_sigma(&value).max(1e-6);
        for &(a, b) in &spans {
            spikes += hampel(&mut value[a..b], d, floor);
        }
    }
    let along: Vec<f64> = (0..value.len())
        .map(|i| track.x_m[i] * axis[0] + track.y_m[i] * axis[1])
        .collect();
    let how = level(&mut value, &along, &spans, &ups, o.levelling);
    let background = Background {
        absolute,
        median: med,
        how: if absolute {
            format!(
                "the values look like the absolute total field (median {med:.1} nT): reduced to an anomaly by {how}"
            )
        } else {
            format!("levelled by {how}")
        },
    };
    let (mut x_m, mut y_m) = (track.x_m.clone(), track.y_m.clone());
    // Measured only when it is to be removed: `grid` maps the points as they are.
    let stagger_m = if o.destagger {
        measure_stagger(&along, &value, &spans, &ups, &x_m, &y_m, axis, o)
    } else {
        None
    };
    let destaggered = o.destagger && stagger_m.is_some();
    if let (true, Some(e)) = (destaggered, stagger_m) {
        for (&(a, b), &up) in spans.iter().zip(&ups) {
            let s = if up { -e } else { e };
            for i in a..b {
                x_m[i] += s * axis[0];
                y_m[i] += s * axis[1];
            }
        }
    }
    ProcessedTrack {
        x_m,
        y_m,
        value,
        line: track.line.clone(),
        lines: spans.len(),
        background,
        stagger_m,
        destaggered,
        spikes,
        diurnal_range_nt,
        warnings,
    }
}

/// Said when a base station is given for a survey without times.
pub const NO_TIME_FOR_BASE_WARNING: &str =
    "the base station was not applied: the survey has no time column to match it by";

/// Subtracts the base station's variation at each point's time; the range removed, nT.
fn diurnal(
    track: &Track,
    base: Option<&BaseStation>,
    value: &mut [f64],
    warnings: &mut Vec<String>,
) -> Option<f64> {
    let base = base.filter(|b| !b.is_empty())?;
    let Some(t) = &track.t_s else {
        warnings.push(NO_TIME_FOR_BASE_WARNING.into());
        return None;
    };
    let before = value.to_vec();
    base.correct(t, value);
    let (lo, hi) = before
        .iter()
        .zip(value.iter())
        .map(|(a, b)| a - b)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), d| {
            (lo.min(d), hi.max(d))
        });
    Some(hi - lo)
}

/// How `how` levels, as the report says it.
pub fn level_how(how: LineLevelling) -> &'static str {
    match how {
        LineLevelling::Median => "each line's median",
        LineLevelling::Trend => "each line's straight-line trend",
        LineLevelling::None => {
            "the survey's median and each walking direction's offset (heading correction)"
        }
        LineLevelling::Off => "the survey's median",
    }
}

/// Levels each line as asked; says how.
fn level(
    value: &mut [f64],
    along: &[f64],
    spans: &[(usize, usize)],
    ups: &[bool],
    how: LineLevelling,
) -> &'static str {
    match how {
        LineLevelling::Median => {
            for &(a, b) in spans {
                let m = median(&value[a..b]);
                value[a..b].iter_mut().for_each(|v| *v -= m);
            }
        }
        LineLevelling::Trend => {
            for &(a, b) in spans {
                remove_linear_trend(&along[a..b], &mut value[a..b]);
            }
        }
        LineLevelling::None => {
            remove_direction_offsets(value, spans, ups);
        }
        LineLevelling::Off => {
            if looks_absolute(value) {
                let m = median(value);
                value.iter_mut().for_each(|v| *v -= m);
            }
        }
    }
    level_how(how)
}

/// Heading correction per direction: the median of the lines walked each way removed, so a
/// sensor's heading error (one offset up, another down) leaves no stripes.
pub fn remove_direction_offsets(value: &mut [f64], spans: &[(usize, usize)], ups: &[bool]) {
    for dir in [true, false] {
        let vals: Vec<f64> = spans
            .iter()
            .zip(ups)
            .filter(|(_, u)| **u == dir)
            .flat_map(|(&(a, b), _)| value[a..b].to_vec())
            .collect();
        if vals.is_empty() {
            continue;
        }
        let m = median(&vals);
        for (&(a, b), _) in spans.iter().zip(ups).filter(|(_, u)| **u == dir) {
            value[a..b].iter_mut().for_each(|v| *v -= m);
        }
    }
}

/// The stagger from each line against its neighbours, lines ordered across the survey.
#[allow(clippy::too_many_arguments)]
fn measure_stagger(
    along: &[f64],
    value: &[f64],
    spans: &[(usize, usize)],
    ups: &[bool],
    xs: &[f64],
    ys: &[f64],
    axis: [f64; 2],
    o: &PositionedOptions,
) -> Option<f64> {
    let across = |&(a, b): &(usize, usize)| {
        let n = (b - a) as f64;
        (a..b)
            .map(|i| xs[i] * axis[1] - ys[i] * axis[0])
            .sum::<f64>()
            / n
    };
    let mut order: Vec<usize> = (0..spans.len()).collect();
    order.sort_by(|&i, &j| across(&spans[i]).total_cmp(&across(&spans[j])));
    let profiles: Vec<Profile<'_>> = order
        .iter()
        .map(|&k| {
            let (a, b) = spans[k];
            Profile {
                ys: &along[a..b],
                values: &value[a..b],
                goes_up: ups[k],
            }
        })
        .collect();
    estimate_stagger_bracketed(&profiles, o.max_stagger_m)
}

/// The side of the sub-cells a positioned survey's points are folded into for the
/// triangulation, for a grid of `cell_m`: half a cell. One rule for the held and the bounded
/// reads ([`bounded::LinePass`] folds into these), so both grid the same points.
pub fn grid_sub_cell_m(cell_m: f64) -> f64 {
    0.5 * cell_m
}

/// The points a held track's grid is triangulated from: its points folded into sub-cells of
/// `sub_m` (one set for the lines walked like the first, one for those walked against it), in
/// the order and by the rule the bounded pass folds them ([`bounded::LinePass`]). Gridding every
/// point instead gave the held grid another edge than the bounded one (41 × 49 cells against
/// 41 × 47 on one walk's points: a sub-cell's mean lies inside the walk's outermost points).
/// A bounded read's track is already its sub-cells (in set order, not by line): folding it
/// again can merge the two sets' representatives of one sub-cell, so `map FILE`/`grid FILE`
/// fold only the held one. The targets are still fitted on every point.
pub fn folded_for_grid(track: &ProcessedTrack, sub_m: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    use super::pipeline::SurveyPoint;
    use super::thin::SubCells;
    let n = track
        .x_m
        .len()
        .min(track.y_m.len())
        .min(track.value.len())
        .min(track.line.len());
    let mut sets = [SubCells::new(sub_m), SubCells::new(sub_m)];
    let mut first: Option<[f64; 2]> = None;
    for (a, b) in line_spans(&track.line[..n]) {
        let dir = [
            track.x_m[b - 1] - track.x_m[a],
            track.y_m[b - 1] - track.y_m[a],
        ];
        let f = *first.get_or_insert(dir);
        let set = usize::from(dir[0] * f[0] + dir[1] * f[1] < 0.0);
        for i in a..b {
            sets[set].add(SurveyPoint {
                x_m: track.x_m[i],
                y_m: track.y_m[i],
                value_nt: track.value[i],
                strip: track.line[i] as usize,
                t: 0.0,
            });
        }
    }
    let (mut xs, mut ys, mut vs) = (Vec::new(), Vec::new(), Vec::new());
    for c in sets.iter().flat_map(|s| s.cells()) {
        xs.push(c.point.x_m);
        ys.push(c.point.y_m);
        vs.push(c.point.value_nt);
    }
    (xs, ys, vs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_earth_field_looks_absolute_and_an_anomaly_does_not() {
        let abs: Vec<f64> = (0..100)
            .map(|i| 45_460.0 + (i as f64 * 0.3).sin() * 20.0)
            .collect();
        assert!(looks_absolute(&abs));
        let anom: Vec<f64> = abs.iter().map(|v| v - 45_460.0).collect();
        assert!(!looks_absolute(&anom));
    }

    #[test]
    fn direction_offsets_are_removed() {
        let mut v = vec![1.0, 1.0, -1.0, -1.0, 1.0, 1.0];
        remove_direction_offsets(&mut v, &[(0, 2), (2, 4), (4, 6)], &[true, false, true]);
        assert!(v.iter().all(|x| x.abs() < 1e-12));
    }
}
