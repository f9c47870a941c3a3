//! What a map says to heed, each line with its kind: a line said of one stage's result (the
//! targets left out as outside the surveyed area) goes with that result when a later stage
//! replaces it (the GNSS branch picks the targets again), found by its kind, not its words.

use super::targets::TargetReport;
use serde::{Deserialize, Serialize};

/// Which warning a line is, where a later stage needs to tell it from the others.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum WarningKind {
    /// Targets fitted outside the surveyed area were left out ([`outside_hull_warning`]).
    OutsideHull,
    /// A strip cut short, said as the pace placed it: the GNSS branch says again how it was
    /// placed ([`cut_short_by_pace_warning`]).
    CutShort,
    /// Any other.
    Other,
}

/// The warnings of a map, in the order they were said. Written out (serde) as their lines, as
/// the `Vec<String>` it replaced was: the kinds are for the stages, not the reader, and a list
/// read back has lines of no particular kind.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(into = "Vec<String>", from = "Vec<String>")]
pub struct MapWarnings(Vec<(WarningKind, String)>);

impl From<MapWarnings> for Vec<String> {
    fn from(w: MapWarnings) -> Self {
        w.0.into_iter().map(|(_, line)| line).collect()
    }
}

impl MapWarnings {
    /// Adds a line of no particular kind.
    pub fn push(&mut self, line: impl Into<String>) {
        self.0.push((WarningKind::Other, line.into()));
    }

    /// Adds the line saying how many of `targets` were left out as outside the surveyed area,
    /// if any were.
    pub fn push_outside_hull(&mut self, targets: &TargetReport) {
        if let Some(line) = outside_hull_warning(targets) {
            self.0.push((WarningKind::OutsideHull, line));
        }
    }

    /// Adds a line of `kind`.
    pub fn push_kind(&mut self, kind: WarningKind, line: impl Into<String>) {
        self.0.push((kind, line.into()));
    }

    /// Leaves out every line of `kind`.
    pub fn remove_kind(&mut self, kind: WarningKind) {
        self.0.retain(|(k, _)| *k != kind);
    }

    /// Adds `other`'s lines after these, each with its kind.
    pub fn append(&mut self, other: &MapWarnings) {
        self.0.extend(other.0.iter().cloned());
    }

    /// The lines, in order.
    pub fn iter(&self) -> impl Iterator<Item = &String> {
        self.0.iter().map(|(_, line)| line)
    }

    pub fn len(&self) -> usize {
        self.0.len()
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

impl Extend<String> for MapWarnings {
    fn extend<I: IntoIterator<Item = String>>(&mut self, lines: I) {
        self.0
            .extend(lines.into_iter().map(|l| (WarningKind::Other, l)));
    }
}

impl From<Vec<String>> for MapWarnings {
    fn from(lines: Vec<String>) -> Self {
        let mut w = MapWarnings::default();
        w.extend(lines);
        w
    }
}

/// The report's line for targets left out as outside the surveyed area, if any.
pub fn outside_hull_warning(targets: &TargetReport) -> Option<String> {
    outside_hull_line(targets.outside_hull)
}

/// The line for `count` targets left out as outside the surveyed area (None for none): the
/// map screen says it of its live map as `map` says it of its report.
pub fn outside_hull_line(count: usize) -> Option<String> {
    (count > 0).then(|| {
        format!(
            "{count} target(s) fitted outside the surveyed area were left out (a source beyond \
             the last strip: walk further to place it)"
        )
    })
}

/// The report's line for strip `strip` (1-based) cut short, `walked_m` of `planned_m`,
/// placed by pace from its start (not stretched between the plan's ends).
pub fn cut_short_by_pace_warning(strip: usize, walked_m: f64, planned_m: f64) -> String {
    format!(
        "strip {strip} is cut short ({walked_m:.1} m walked of {planned_m:.1} m planned): \
         positioned by pace from its start"
    )
}

/// How many times the plan's time a strip may take before it is said: a walker's pace varies
/// by a fifth or so; a strip taking half again as long holds a pause, an outage or the turn
/// after it, and its samples are spread over the planned length as if walked evenly.
pub const OVERLONG_FACTOR: f64 = 1.5;

/// The report's line for strip `strip` (1-based) that took the time of `walked_m` at the
/// planned pace for a `planned_m` strip, when that is over [`OVERLONG_FACTOR`] times as long.
pub fn overlong_strip_warning(strip: usize, walked_m: f64, planned_m: f64) -> Option<String> {
    let ratio = walked_m / planned_m;
    (planned_m > 0.0 && ratio > OVERLONG_FACTOR).then(|| {
        format!(
            "strip {strip} took {ratio:.1}× the planned time ({walked_m:.1} m at the planned pace \
             for {planned_m:.1} m): far longer than planned: a pause, an outage or a turn inside \
             it puts its samples in the wrong place along it (walk it again)"
        )
    })
}

/// How many of the strip's own typical steps a gap must span to be a hole: a sensor sampling
/// sparser than the line spacing (2 Hz at 1 m/s over strips 0.25 m apart) leaves every step
/// wider than the spacing, which is its sampling, not a loss.
const HOLE_STEPS: f64 = 3.0;

/// The stretches along a strip with no samples, longer than `min_gap_m` and than
/// [`HOLE_STEPS`] of the strip's median step between bins: (from, to) in the bins'
/// along-track coordinate, m, in increasing order. `ys` are the strip's bins' along-track
/// positions, in any order (a strip walked south has them decreasing).
pub fn holes_along(ys: &[f64], min_gap_m: f64) -> Vec<(f64, f64)> {
    let mut sorted: Vec<f64> = ys.iter().copied().filter(|y| y.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let mut steps_m: Vec<f64> = sorted.windows(2).map(|w| w[1] - w[0]).collect();
    let typical_step_m = if steps_m.is_empty() {
        0.0
    } else {
        let mid = steps_m.len() / 2;
        *steps_m.select_nth_unstable_by(mid, f64::total_cmp).1
    };
    let widest_m = min_gap_m.max(HOLE_STEPS * typical_step_m);
    sorted
        .windows(2)
        .filter(|w| w[1] - w[0] > widest_m)
        .map(|w| (w[0], w[1]))
        .collect()
}

/// The report's line for a hole along strip `strip` (1-based) from `from_m` to `to_m`.
pub fn hole_warning(strip: usize, from_m: f64, to_m: f64) -> String {
    format!(
        "strip {strip} has no samples for {:.1} m along it (y {from_m:.1} m to {to_m:.1} m): the \
         map there is filled in from the strips beside it; walk that stretch again to map it",
        to_m - from_m
    )
}

/// The report's line for a hole along line `line` (1-based) of a walk mapped by its positions:
/// `gap` with its ends in the frame whose origin is (`origin_e_m`, `origin_n_m`), and the
/// `cells_emptied` of the grid it leaves empty. Worded as [`hole_warning`], placed by easting
/// and northing and by time (the walk has no along-strip coordinate).
pub fn walk_hole_warning(
    line: usize,
    gap: &super::gnss_walk::LineGap,
    (origin_e_m, origin_n_m): (f64, f64),
    cells_emptied: usize,
) -> String {
    format!(
        "line {line} has no samples for {:.1} m along it (E {:.2} N {:.2} to E {:.2} N {:.2}, \
         {:.1}–{:.1} s: the sensor sent nothing while the fixes went on): its {cells_emptied} \
         cells are left empty, not filled in from the lines beside it; walk that stretch again \
         to map it",
        gap.length_m,
        origin_e_m + gap.from_xy_m[0],
        origin_n_m + gap.from_xy_m[1],
        origin_e_m + gap.to_xy_m[0],
        origin_n_m + gap.to_xy_m[1],
        gap.from_s,
        gap.to_s,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holes_wider_than_the_spacing_are_found_walked_either_way() {
        let north: Vec<f64> = (0..100)
            .map(|k| 0.1 * k as f64)
            .filter(|y| !(3.0..7.0).contains(y))
            .collect();
        let holes = holes_along(&north, 1.0);
        assert_eq!(holes.len(), 1);
        assert!((holes[0].0 - 2.9).abs() < 1e-9 && (holes[0].1 - 7.0).abs() < 1e-9);
        let south: Vec<f64> = north.iter().rev().copied().collect();
        assert_eq!(holes_along(&south, 1.0), holes);
        // A hole narrower than the spacing, and an evenly sampled strip: nothing.
        assert!(holes_along(&north, 5.0).is_empty());
        let whole: Vec<f64> = (0..100).map(|k| 0.1 * k as f64).collect();
        assert!(holes_along(&whole, 0.15).is_empty());
        assert!(hole_warning(3, 2.9, 7.0).starts_with("strip 3 has no samples for 4.1 m along it"));
    }

    #[test]
    fn a_sparse_strip_s_own_steps_are_no_holes() {
        // Bins every 0.5 m over a 0.25 m spacing: its sampling. A 4 m loss in it is a hole.
        let sparse: Vec<f64> = (0..41).map(|k| 0.5 * k as f64).collect();
        assert!(holes_along(&sparse, 0.25).is_empty());
        let lost: Vec<f64> = sparse
            .iter()
            .copied()
            .filter(|y| !(6.0..10.0).contains(y))
            .collect();
        assert_eq!(holes_along(&lost, 0.25), vec![(5.5, 10.0)]);
    }

    #[test]
    fn warnings_are_written_out_as_their_lines() {
        let mut w = MapWarnings::from(vec!["first".to_string()]);
        w.push_outside_hull(&TargetReport {
            outside_hull: 1,
            ..TargetReport::default()
        });
        let json = serde_json::to_value(&w).unwrap();
        let lines = json.as_array().unwrap();
        assert_eq!(lines.len(), 2);
        assert_eq!(lines[0], "first");
        assert!(lines[1].as_str().unwrap().starts_with("1 target(s)"));
        let back: MapWarnings = serde_json::from_value(json).unwrap();
        assert_eq!(
            back.iter().collect::<Vec<_>>(),
            w.iter().collect::<Vec<_>>()
        );
    }

    #[test]
    fn a_line_is_removed_by_its_kind_whatever_its_words() {
        let mut targets = TargetReport {
            outside_hull: 2,
            ..TargetReport::default()
        };
        let mut w = MapWarnings::from(vec!["first".to_string()]);
        w.push_outside_hull(&targets);
        w.push("last");
        assert_eq!(w.len(), 3);
        // Another report's count: the kind, not the text, finds the line.
        targets.outside_hull = 5;
        let mut again = MapWarnings::default();
        again.push_outside_hull(&targets);
        w.remove_kind(WarningKind::OutsideHull);
        w.append(&again);
        let lines: Vec<&String> = w.iter().collect();
        assert_eq!(lines.len(), 3);
        assert_eq!((lines[0].as_str(), lines[1].as_str()), ("first", "last"));
        assert!(
            lines[2].starts_with("5 target(s) fitted outside"),
            "{lines:?}"
        );
        targets.outside_hull = 0;
        let mut none = MapWarnings::default();
        none.push_outside_hull(&targets);
        assert!(none.is_empty());
    }
}
