//! A walk mapped by its GNSS track alone: a headless `record --gnss` session has samples and
//! fixes but no plan, so no pace and no strips. Each sample is placed by the fixes about its
//! time (`gnss_track::positions_at`: antenna offset, latency, dropouts), the lines are found
//! from the track's turns (`lines::TurnSplitter` over the fixes), and what is not on a line —
//! standing still, turning, a short leg — is left out and counted, as is every sample without
//! a fix good enough to map by (there is no pace to fall back to).

use super::gnss_map::StripPositioning;
use super::gnss_screen::SAME_TIME_APART_M;
use super::gnss_track::{Fix, TrackOptions};
use super::lines::TurnSplitter;
use super::positioned::Track;

pub mod stream;
pub use stream::{Kept, WalkTally, WalkTotals};

/// How the walk is cut into lines.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WalkOptions {
    pub track: TrackOptions,
    /// Slower than this over about a second is standing still, m/s.
    pub min_speed_m_s: f64,
    /// A step further than this from its line's direction is a turn, degrees.
    pub max_turn_deg: f64,
    /// A line shorter than this share of the median line is a leg between lines (or to the
    /// start), not a line.
    pub min_line_share: f64,
}

impl Default for WalkOptions {
    fn default() -> Self {
        WalkOptions {
            track: TrackOptions::default(),
            min_speed_m_s: 0.2,
            max_turn_deg: 35.0,
            min_line_share: 0.25,
        }
    }
}

/// Samples left out of the map, and why.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct LeftOut {
    /// Standing still (before, after or during the walk).
    pub standing: usize,
    /// Turning, or on a leg too short to be a line.
    pub off_line: usize,
    /// No fix about them (before the first, after the last, in a dropout).
    pub no_fix: usize,
    /// A fix, but not one to map by (not RTK and σ above the limit).
    pub not_mappable: usize,
}

/// A stretch of the walk without a fix about it (a dropout longer than the gap limit, or
/// before the first fix or after the last), where it fell among the lines.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Dropout {
    pub from_s: f64,
    pub to_s: f64,
    pub samples: usize,
    /// The lines (0-based in walking order, as `GnssWalk::lines`) before and after it.
    pub after_line: Option<usize>,
    pub before_line: Option<usize>,
}

/// One line found from the turns.
#[derive(Clone, Debug, PartialEq)]
pub struct WalkLine {
    /// How it was positioned (`strip` is its 0-based number in walking order).
    pub positioning: StripPositioning,
    /// Its samples mapped.
    pub kept: usize,
    /// Its samples without a mappable fix (no fix, or one worse than the limit), left out.
    pub unpositioned: usize,
    /// Its length along its direction, m.
    pub length_m: f64,
    /// Stretches along it without a sample while the fixes went on (the sensor silent), in
    /// the order of their times: a hole in the map when wider than the lines' spacing
    /// ([`LineGap::is_hole`]).
    pub gaps: Vec<LineGap>,
}

/// A stretch along a line without a sample: its ends are the samples either side of it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct LineGap {
    /// The samples' times either side, s.
    pub from_s: f64,
    pub to_s: f64,
    /// Where they lay (the fixes' local frame), m.
    pub from_xy_m: [f64; 2],
    pub to_xy_m: [f64; 2],
    /// Its length along the line, m.
    pub length_m: f64,
}

/// Gaps along a line shorter than this are not kept at all, m (a hole is judged against the
/// lines' spacing only once every line is walked: the candidates wait beside their line).
const GAP_KEPT_M: f64 = 0.1;

impl LineGap {
    /// A hole in the map: wider than `widest_gap_m` (the lines' spacing, as a planned strip's
    /// hole is judged: `pipeline::finish_map`).
    pub fn is_hole(&self, widest_gap_m: f64) -> bool {
        self.length_m > widest_gap_m
    }
}

/// The gaps along a line (its samples' track `along` and their `times`), found by the same
/// check a planned strip's holes are (`map_warnings::holes_along`) on the samples' positions
/// along the line's direction (its first positioned sample to its last).
fn gaps_along_line(along: &[Option<super::gnss_track::TrackPoint>], times: &[f64]) -> Vec<LineGap> {
    let placed: Vec<(f64, f64, f64)> = along
        .iter()
        .zip(times)
        .filter_map(|(a, &t)| a.map(|p| (p.x_m, p.y_m, t)))
        .collect();
    let (Some(first), Some(last)) = (placed.first(), placed.last()) else {
        return Vec::new();
    };
    let (dx, dy) = (last.0 - first.0, last.1 - first.1);
    let len = dx.hypot(dy);
    if len.is_nan() || len <= 0.0 {
        return Vec::new();
    }
    let (ux, uy) = (dx / len, dy / len);
    let s: Vec<f64> = placed
        .iter()
        .map(|p| (p.0 - first.0) * ux + (p.1 - first.1) * uy)
        .collect();
    let at = |v: f64| s.iter().position(|&x| x == v);
    let mut gaps: Vec<LineGap> = super::map_warnings::holes_along(&s, GAP_KEPT_M)
        .into_iter()
        .filter_map(|(from, to)| {
            let (mut i, mut j) = (at(from)?, at(to)?);
            if placed[i].2 > placed[j].2 {
                std::mem::swap(&mut i, &mut j);
            }
            Some(LineGap {
                from_s: placed[i].2,
                to_s: placed[j].2,
                from_xy_m: [placed[i].0, placed[i].1],
                to_xy_m: [placed[j].0, placed[j].1],
                length_m: to - from,
            })
        })
        .collect();
    gaps.sort_by(|a, b| a.from_s.total_cmp(&b.from_s));
    gaps
}

/// The walk as mapped: the kept samples positioned (the fixes' local frame) and lined.
#[derive(Clone, Debug, PartialEq)]
pub struct GnssWalk {
    /// The kept samples, in walking order (`line` 0-based, dense).
    pub track: Track,
    /// The σ of the fix at each kept sample, m.
    pub sigma_m: Vec<f64>,
    pub lines: Vec<WalkLine>,
    pub left_out: LeftOut,
    /// The stretches without a fix, in order.
    pub dropouts: Vec<Dropout>,
    /// Median σ of the fixes along the kept lines, m.
    pub median_sigma_m: f64,
}

/// What each interval between good fixes is.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Leg {
    /// Fixes too far apart: no position between them.
    Gap,
    /// A fix repeated at the time and place of the one before (an epoch sent twice).
    Repeat,
    Standing,
    Turn,
    /// On line n (the splitter's number).
    Line(u32),
}

/// Places the samples at `times` (their values `value`) by `fixes` and finds the lines: the
/// walk held whole ([`WalkTally`] a sample at a time, its kept samples collected).
pub fn walk_by_gnss(times: &[f64], value: &[f64], fixes: &[Fix], o: &WalkOptions) -> GnssWalk {
    let mut tally = WalkTally::new(fixes, o);
    let n = times.len().min(value.len());
    let mut track = Track {
        t_s: Some(Vec::new()),
        ..Track::default()
    };
    let mut sigma_m = Vec::new();
    for i in 0..n {
        let Some(k) = tally.push(times[i], value[i]) else {
            continue;
        };
        track.x_m.push(k.x_m);
        track.y_m.push(k.y_m);
        track.value.push(value[i]);
        track.line.push(k.line);
        if let Some(t) = track.t_s.as_mut() {
            t.push(times[i]);
        }
        sigma_m.push(k.sigma_m);
    }
    let totals = tally.finish();
    let median_sigma_m = upper_median(&sigma_m);
    GnssWalk {
        track,
        sigma_m,
        lines: totals.lines,
        left_out: totals.left_out,
        dropouts: totals.dropouts,
        median_sigma_m,
    }
}

/// The median σ as the report gives it: the upper middle of the sorted values (NaN when none).
pub fn upper_median(values: &[f64]) -> f64 {
    let mut s = values.to_vec();
    s.sort_by(f64::total_cmp);
    s.get(s.len() / 2).copied().unwrap_or(f64::NAN)
}

/// What each interval between consecutive good fixes is: a gap, standing, a turn or a line.
fn legs_of(good: &[&Fix], ts: &[f64], o: &WalkOptions) -> Vec<Leg> {
    let n = good.len();
    if n < 2 {
        return Vec::new();
    }
    let mut legs: Vec<Leg> = (0..n - 1)
        .map(|i| {
            let span = ts[i + 1] - ts[i];
            if span == 0.0 && step(good, i) <= SAME_TIME_APART_M {
                // A fix repeated at its time and place (an epoch sent twice): no time passes,
                // nothing is walked, so no sample lies in it and no line breaks at it.
                Leg::Repeat
            } else if !(span > 0.0 && span <= o.track.max_gap_s) {
                Leg::Gap
            } else if speed_about(good, ts, i, o.track.max_gap_s) < o.min_speed_m_s {
                Leg::Standing
            } else {
                Leg::Line(0)
            }
        })
        .collect();
    // Lines from the turns of the moving track, a fix at a time.
    let steps: Vec<f64> = (0..n - 1)
        .filter(|&i| matches!(legs[i], Leg::Line(_)))
        .map(|i| step(good, i))
        .collect();
    let median_step = if steps.is_empty() {
        0.0
    } else {
        crate::numeric::robust::median(&steps)
    };
    let mut split = TurnSplitter::new(median_step);
    let mut fed: Option<usize> = None;
    // A gap (fixes too far apart to place a sample between) ends the line: the splitter takes
    // a jump onward along a line for a hole in it, and this one is too long to bridge.
    let mut gap_since_fed = false;
    for i in 0..n - 1 {
        if legs[i] == Leg::Repeat {
            // Its second fix stands for the first: fed already when the first was.
            if fed == Some(i) {
                fed = Some(i + 1);
            }
            continue;
        }
        if !matches!(legs[i], Leg::Line(_)) {
            gap_since_fed |= legs[i] == Leg::Gap;
            continue;
        }
        if fed != Some(i) {
            if std::mem::take(&mut gap_since_fed) && fed.is_some() {
                split.break_line();
            }
            split.line_of(good[i].x_m, good[i].y_m);
        }
        legs[i] = Leg::Line(split.line_of(good[i + 1].x_m, good[i + 1].y_m));
        fed = Some(i + 1);
    }
    cut_turned_back(good, &mut legs);
    trim_turns(good, &mut legs, o);
    legs
}

/// A line that goes out and back (`lines::turned_back`: a turn the splitter missed, two
/// strips as one) cut at its apex, so the turn trimming does not take the pair for one
/// sideways line and leave both out. The lines are numbered anew, in order.
fn cut_turned_back(good: &[&Fix], legs: &mut [Leg]) {
    let xs: Vec<f64> = good.iter().map(|f| f.x_m).collect();
    let ys: Vec<f64> = good.iter().map(|f| f.y_m).collect();
    // Each line's legs i..=j cover its fixes i..=j+1.
    let mut spans: Vec<(u32, usize, usize)> = Vec::new();
    for (i, l) in legs.iter().enumerate() {
        if let Leg::Line(n) = *l {
            match spans.last_mut() {
                Some(s) if s.0 == n => s.2 = i,
                _ => spans.push((n, i, i)),
            }
        }
    }
    let mut next = 0u32;
    for &(n, a, b) in &spans {
        let apex = super::lines::turned_back(&xs, &ys, (a, b + 2));
        for (i, leg) in legs.iter_mut().enumerate().take(b + 1).skip(a) {
            if *leg == Leg::Line(n) {
                let after = apex.is_some_and(|apex| i >= apex);
                *leg = Leg::Line(next + u32::from(after));
            }
        }
        next += 1 + u32::from(apex.is_some());
    }
}

/// Length of the step from fix `i` to `i + 1`, m.
fn step(good: &[&Fix], i: usize) -> f64 {
    (good[i + 1].x_m - good[i].x_m).hypot(good[i + 1].y_m - good[i].y_m)
}

/// Speed over about a second about the interval `i..i+1` (not across a gap), m/s.
fn speed_about(good: &[&Fix], ts: &[f64], i: usize, max_gap_s: f64) -> f64 {
    let mut lo = i;
    while lo > 0 && ts[i] - ts[lo - 1] <= 0.5 && ts[lo] - ts[lo - 1] <= max_gap_s {
        lo -= 1;
    }
    let mut hi = i + 1;
    while hi + 1 < ts.len() && ts[hi + 1] - ts[i + 1] <= 0.5 && ts[hi + 1] - ts[hi] <= max_gap_s {
        hi += 1;
    }
    let d = (good[hi].x_m - good[lo].x_m).hypot(good[hi].y_m - good[lo].y_m);
    d / (ts[hi] - ts[lo])
}

/// Turns and short legs off the lines: a step more than `max_turn_deg` from its line's
/// direction (its first fix to its last), and every step of a line shorter than
/// `min_line_share` of the median line (or than a metre).
fn trim_turns(good: &[&Fix], legs: &mut [Leg], o: &WalkOptions) {
    let cos_max = o.max_turn_deg.to_radians().cos();
    let mut spans: Vec<(u32, usize, usize)> = Vec::new();
    for (i, l) in legs.iter().enumerate() {
        if let Leg::Line(n) = l {
            match spans.last_mut() {
                Some(s) if s.0 == *n => s.2 = i,
                _ => spans.push((*n, i, i)),
            }
        }
    }
    let mut lengths = Vec::with_capacity(spans.len());
    for &(n, a, b) in &spans {
        let (x0, y0) = (good[a].x_m, good[a].y_m);
        let (dx, dy) = (good[b + 1].x_m - x0, good[b + 1].y_m - y0);
        let len = dx.hypot(dy);
        lengths.push(len);
        if len <= 0.0 {
            continue;
        }
        for i in a..=b {
            if legs[i] != Leg::Line(n) {
                continue;
            }
            let (sx, sy) = (good[i + 1].x_m - good[i].x_m, good[i + 1].y_m - good[i].y_m);
            let s = sx.hypot(sy);
            if s > 0.0 && (sx * dx + sy * dy) / (s * len) < cos_max {
                legs[i] = Leg::Turn;
            }
        }
    }
    if lengths.is_empty() {
        return;
    }
    let med = crate::numeric::robust::median(&lengths);
    for (&(n, a, b), &len) in spans.iter().zip(&lengths) {
        if len < (o.min_line_share * med).max(1.0) {
            for l in &mut legs[a..=b] {
                if *l == Leg::Line(n) {
                    *l = Leg::Turn;
                }
            }
        }
    }
}

/// The distance between neighbouring lines, m: the median gap between the lines' positions
/// across the walk's main axis (NaN with fewer than two lines).
pub fn line_spacing_m(track: &Track) -> f64 {
    let spans = super::lines::line_spans(&track.line);
    let axis = super::lines::main_axis(&track.x_m, &track.y_m, &spans);
    let across: Vec<f64> = spans
        .iter()
        .map(|&(a, b)| {
            let c: Vec<f64> = (a..b)
                .map(|i| across_of(track.x_m[i], track.y_m[i], axis))
                .collect();
            crate::numeric::robust::median(&c)
        })
        .collect();
    spacing_of_lines(across)
}

/// Where a point lies across the walk's main axis `axis`, m.
pub fn across_of(x_m: f64, y_m: f64, axis: [f64; 2]) -> f64 {
    x_m * axis[1] - y_m * axis[0]
}

/// [`line_spacing_m`] from each line's median position across the main axis.
pub fn spacing_of_lines(mut across: Vec<f64>) -> f64 {
    across.sort_by(f64::total_cmp);
    let gaps: Vec<f64> = across
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|g| *g > 1e-3)
        .collect();
    if gaps.is_empty() {
        f64::NAN
    } else {
        crate::numeric::robust::median(&gaps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::survey::gnss_track::FixQuality;

    /// A zig-zag of `lines` lines 10 m long, 1 m apart, at 1 m/s with 5 fixes a second, 2 s
    /// standing before it and a 2 s side step between lines.
    fn zigzag_fixes(lines: usize) -> Vec<Fix> {
        let mut out = Vec::new();
        let mut t = 0.0;
        let mut push = |t: f64, x: f64, y: f64| {
            out.push(Fix::test_at(
                t,
                x,
                y,
                FixQuality::RtkFixed,
                Some(0.8),
                Some(0.02),
            ))
        };
        for _ in 0..10 {
            push(t, 0.0, 0.0);
            t += 0.2;
        }
        for l in 0..lines {
            let x = l as f64;
            for k in 0..50 {
                let y = 0.2 * k as f64;
                push(t, x, if l % 2 == 0 { y } else { 10.0 - y });
                t += 0.2;
            }
            let y_end = if l % 2 == 0 { 10.0 } else { 0.0 };
            for k in 0..5 {
                push(t, x + 0.2 * k as f64, y_end);
                t += 0.2;
            }
        }
        out
    }

    #[test]
    fn a_zigzag_walk_is_its_lines_without_standing_and_turns() {
        let fixes = zigzag_fixes(4);
        let t_end = fixes.last().unwrap().t;
        let times: Vec<f64> = (0..(t_end * 100.0) as usize)
            .map(|k| k as f64 * 0.01)
            .collect();
        let value = vec![1.0; times.len()];
        let w = walk_by_gnss(&times, &value, &fixes, &WalkOptions::default());
        assert_eq!(w.lines.len(), 4, "{:?}", w.lines);
        assert!(w.lines.iter().all(|l| l.positioning.by_gnss));
        assert!(
            w.lines.iter().all(|l| (l.length_m - 9.8).abs() < 0.5),
            "{:?}",
            w.lines
        );
        assert!(w.left_out.standing >= 150, "{:?}", w.left_out);
        assert!(w.left_out.off_line >= 250, "{:?}", w.left_out);
        assert_eq!(w.left_out.not_mappable, 0);
        // Every kept sample lies on its line's x.
        for (x, l) in w.track.x_m.iter().zip(&w.track.line) {
            assert!((x - *l as f64).abs() < 0.05, "{x} on line {l}");
        }
        assert!((line_spacing_m(&w.track) - 1.0).abs() < 0.05);
    }

    #[test]
    fn two_strips_taken_as_one_line_are_cut_at_their_apex() {
        // Two strips and the side step between them as one line (a turn missed).
        let fixes: Vec<Fix> = zigzag_fixes(2).into_iter().skip(10).collect();
        let good: Vec<&Fix> = fixes.iter().collect();
        let mut legs = vec![Leg::Line(0); good.len() - 1];
        cut_turned_back(&good, &mut legs);
        // The apex: strip 1's first fix, the farthest from strip 0's first.
        let cut = 55;
        assert!(legs[..cut].iter().all(|l| *l == Leg::Line(0)), "{legs:?}");
        assert!(legs[cut..].iter().all(|l| *l == Leg::Line(1)), "{legs:?}");
        // The walk's own lines are left as they are (the side steps go across, not back).
        let fixes = zigzag_fixes(4);
        let good: Vec<&Fix> = fixes.iter().collect();
        let ts: Vec<f64> = fixes.iter().map(|f| f.t).collect();
        let o = WalkOptions::default();
        let before = legs_of(&good, &ts, &o);
        let lines: std::collections::BTreeSet<u32> = before
            .iter()
            .filter_map(|l| match l {
                Leg::Line(n) => Some(*n),
                _ => None,
            })
            .collect();
        assert_eq!(lines.len(), 4, "{lines:?}");
    }

    #[test]
    fn samples_without_a_mappable_fix_are_left_out_and_counted_by_line() {
        let mut fixes = zigzag_fixes(3);
        // Line 2's second half autonomous, and a 4 s dropout on line 1.
        for f in fixes.iter_mut().skip(10 + 110 + 25).take(25) {
            f.quality = FixQuality::Autonomous;
            f.sigma_m = Some(1.5);
        }
        let (a, b) = (fixes[10 + 55 + 20].t, fixes[10 + 55 + 40].t);
        fixes.retain(|f| !(f.t > a && f.t < b));
        let times: Vec<f64> = (0..3300).map(|k| k as f64 * 0.01).collect();
        let value = vec![1.0; times.len()];
        let w = walk_by_gnss(&times, &value, &fixes, &WalkOptions::default());
        assert!(w.left_out.no_fix > 300, "{:?}", w.left_out);
        // The dropout on line 1 split it: it lies between the line's two parts.
        let d = w
            .dropouts
            .iter()
            .find(|d| d.samples > 300)
            .expect("the dropout");
        assert_eq!((d.after_line, d.before_line), (Some(1), Some(2)), "{d:?}");
        assert!((d.to_s - d.from_s - 4.0).abs() < 0.05, "{d:?}");
        assert!(w.left_out.not_mappable > 400, "{:?}", w.left_out);
        assert!(w.lines.iter().any(|l| !l.positioning.by_gnss));
    }

    #[test]
    fn the_walk_tallied_a_sample_at_a_time_holds_one_line_at_a_time() {
        let fixes = zigzag_fixes(6);
        let t_end = fixes.last().unwrap().t;
        let n = (t_end * 100.0) as usize;
        let mut tally = WalkTally::new(&fixes, &WalkOptions::default());
        let mut lines_seen = Vec::new();
        for k in 0..n {
            if let Some(kept) = tally.push(k as f64 * 0.01, 1.0)
                && lines_seen.last() != Some(&kept.line)
            {
                lines_seen.push(kept.line);
            }
        }
        let totals = tally.finish();
        // Dense, in order, one per line.
        assert_eq!(lines_seen, (0..6).collect::<Vec<u32>>());
        assert_eq!(totals.lines.len(), 6);
        // A line is about 10 s of samples (1,000 at 100 Hz, its ends a little more): never
        // more than one line held.
        assert!(
            totals.held_max <= 1_100 && totals.held_max * 5 < n,
            "{} of {n}",
            totals.held_max
        );
        let whole = walk_by_gnss(
            &(0..n).map(|k| k as f64 * 0.01).collect::<Vec<_>>(),
            &vec![1.0; n],
            &fixes,
            &WalkOptions::default(),
        );
        assert_eq!(totals.kept, whole.track.x_m.len());
        assert_eq!(totals.lines, whole.lines);
    }
}
