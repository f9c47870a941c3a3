//! A positioned survey too long to hold, processed in two passes over its rows so memory
//! follows the map's area and one line, not the file's length ([`super::process_track`] is the
//! whole-file chain this follows).
//!
//! - Pass 1 ([`TrackSketch`]): what needs the whole track, from **bounded sketches** (every
//!   k-th value kept, at most [`SKETCH_VALUES`], k doubling as the file goes on): the median
//!   step (lines from turns), the values' median and spread (an absolute field or an anomaly;
//!   `grid`'s median removed), the noise floor of the despiking (first differences).
//! - Pass 2 ([`LinePass`]): **one line at a time**, held while it is walked: despiked and
//!   levelled on the line's own values, so per-line levelling by median (or trend) is exact; then
//!   its points are folded into sub-cells ([`crate::survey::thin::SubCells`]: one
//!   representative per sub-cell for the triangulation, the rest folded into its mean and
//!   spread), one set for each walking direction so the stagger can be taken out of each after.
//!   The stagger is measured on each line's profile thinned to the same sub-cells.
//! - What the whole-file chain takes over every value, the walking directions' medians
//!   ([`LineLevelling::None`]) and the survey's median ([`LineLevelling::Off`]), comes from the
//!   sketches (pass 1's values, pass 2's per direction): within a few hundredths of the
//!   exact median on a survey of thousands of points, a constant over the whole map.
//!
//! Pure: the caller reads the file twice and hands the rows in, in order.

use super::super::lines::{TurnSplitter, turned_back, turned_back_warning};
use super::super::pipeline::SurveyPoint;
use super::super::process::{
    Profile, estimate_stagger_bracketed, hampel, median, remove_linear_trend,
};
use super::super::thin::SubCells;
use super::{Background, LineLevelling, PositionedOptions, level_how, looks_absolute};

/// Values a sketch holds at most (twice this before it halves).
pub const SKETCH_VALUES: usize = 40_000;

/// Every k-th value of a stream, k doubling whenever `2 × cap` are held: an evenly spread
/// sample of at most `2 × cap` values however long the stream.
#[derive(Clone, Debug)]
pub struct Decimated {
    cap: usize,
    every: usize,
    offered: usize,
    kept: Vec<f64>,
}

impl Decimated {
    pub fn new(cap: usize) -> Self {
        Decimated {
            cap: cap.max(1),
            every: 1,
            offered: 0,
            kept: Vec::new(),
        }
    }

    pub fn push(&mut self, v: f64) {
        let i = self.offered;
        self.offered += 1;
        if !i.is_multiple_of(self.every) {
            return;
        }
        self.kept.push(v);
        if self.kept.len() >= 2 * self.cap {
            let mut k = 0;
            self.kept.retain(|_| {
                k += 1;
                k % 2 == 1
            });
            self.every *= 2;
        }
    }

    pub fn values(&self) -> &[f64] {
        &self.kept
    }

    /// The median of the kept values (NaN when none).
    pub fn median(&self) -> f64 {
        if self.kept.is_empty() {
            f64::NAN
        } else {
            median(&self.kept)
        }
    }
}

/// Pass 1: the whole track's figures, from sketches.
#[derive(Clone, Debug)]
pub struct TrackSketch {
    steps: Decimated,
    values: Decimated,
    diffs: Decimated,
    prev: Option<(f64, f64, f64)>,
}

/// What pass 1 found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackFigures {
    pub median_step_m: f64,
    pub absolute: bool,
    pub median_nt: f64,
    /// The despiking's noise floor: the robust σ of first differences / √2.
    pub floor_sigma_nt: f64,
}

impl Default for TrackSketch {
    fn default() -> Self {
        TrackSketch {
            steps: Decimated::new(SKETCH_VALUES),
            values: Decimated::new(SKETCH_VALUES),
            diffs: Decimated::new(SKETCH_VALUES),
            prev: None,
        }
    }
}

impl TrackSketch {
    /// The next point and its value (after any calibration and base-station correction).
    pub fn push(&mut self, x: f64, y: f64, v: f64) {
        if let Some((px, py, pv)) = self.prev {
            let d = (x - px).hypot(y - py);
            if d.is_finite() {
                self.steps.push(d);
            }
            self.diffs.push(v - pv);
        }
        self.values.push(v);
        self.prev = Some((x, y, v));
    }

    pub fn figures(&self) -> TrackFigures {
        let step = self.steps.median();
        TrackFigures {
            median_step_m: if step.is_finite() { step } else { 0.0 },
            absolute: looks_absolute(self.values.values()),
            median_nt: self.values.median(),
            floor_sigma_nt: crate::numeric::robust::mad_sigma(self.diffs.values())
                / std::f64::consts::SQRT_2,
        }
    }
}

/// One finished line: its direction, its walking-direction set, its thinned profile.
#[derive(Clone, Debug)]
struct LineSummary {
    dir: [f64; 2],
    set: usize,
    /// The line's points thinned to sub-cells (mean x, y, value), in walking order.
    profile: Vec<[f64; 3]>,
}

/// Pass 2: a line at a time, folded into sub-cells.
#[derive(Clone, Debug)]
pub struct LinePass {
    o: PositionedOptions,
    figures: TrackFigures,
    sub_m: f64,
    split: Option<TurnSplitter>,
    label: Option<String>,
    line_id: Option<u32>,
    xs: Vec<f64>,
    ys: Vec<f64>,
    vs: Vec<f64>,
    /// The points' times, s (0 where the rows have none): a sub-cell's representative keeps
    /// its first point's.
    ts: Vec<f64>,
    /// Sub-cells of the lines walked like the first (0) and against it (1).
    sets: [SubCells; 2],
    set_values: [Decimated; 2],
    lines: Vec<LineSummary>,
    /// The lines (0-based) that go out and back (`lines::turned_back`), said as the held map
    /// says them.
    turned_back: Vec<usize>,
    spikes: usize,
    /// Most points held at once (one line's).
    pub held_max: usize,
}

/// The processed survey: the sub-cells' representatives and what the report says.
#[derive(Clone, Debug)]
pub struct BoundedTrack {
    pub points: Vec<SurveyPoint>,
    pub lines: usize,
    pub background: Background,
    pub stagger_m: Option<f64>,
    pub destaggered: bool,
    pub spikes: usize,
    pub held_max: usize,
    /// The lines (0-based) that go out and back: each may be two strips as one.
    pub turned_back: Vec<usize>,
}

impl BoundedTrack {
    /// The processed track of the sub-cell representatives, as the held path hands it to the
    /// grid: `diurnal_range_nt` when a base station corrected it, and the run's `warnings`.
    pub fn into_track(
        self,
        diurnal_range_nt: Option<f64>,
        mut warnings: Vec<String>,
    ) -> super::ProcessedTrack {
        warnings.extend(turned_back_warning(&self.turned_back));
        super::ProcessedTrack {
            x_m: self.points.iter().map(|p| p.x_m).collect(),
            y_m: self.points.iter().map(|p| p.y_m).collect(),
            value: self.points.iter().map(|p| p.value_nt).collect(),
            line: self.points.iter().map(|p| p.strip as u32).collect(),
            lines: self.lines,
            background: self.background,
            stagger_m: self.stagger_m,
            destaggered: self.destaggered,
            spikes: self.spikes,
            diurnal_range_nt,
            warnings,
        }
    }
}

impl LinePass {
    /// `labels`: lines come from the rows' labels (else from the track's turns); `sub_m`: the
    /// sub-cell, m.
    pub fn new(o: PositionedOptions, figures: TrackFigures, labels: bool, sub_m: f64) -> Self {
        LinePass {
            o,
            figures,
            sub_m,
            split: (!labels).then(|| TurnSplitter::new(figures.median_step_m)),
            label: None,
            line_id: None,
            xs: Vec::new(),
            ys: Vec::new(),
            vs: Vec::new(),
            ts: Vec::new(),
            sets: [SubCells::new(sub_m), SubCells::new(sub_m)],
            set_values: [Decimated::new(SKETCH_VALUES), Decimated::new(SKETCH_VALUES)],
            lines: Vec::new(),
            turned_back: Vec::new(),
            spikes: 0,
            held_max: 0,
        }
    }

    /// The next point (the same points, in the same order, as pass 1's) and its row's label.
    pub fn push(&mut self, x: f64, y: f64, v: f64, label: &str) {
        let new_line = match &mut self.split {
            Some(s) => {
                let id = s.line_of(x, y);
                let new = self.line_id.is_some_and(|l| l != id);
                self.line_id = Some(id);
                new
            }
            None => {
                let new = self.label.as_deref().is_some_and(|l| l != label);
                if new || self.label.is_none() {
                    self.label = Some(label.to_string());
                }
                new
            }
        };
        if new_line {
            self.finish_line();
        }
        self.xs.push(x);
        self.ys.push(y);
        self.vs.push(v);
        self.ts.push(0.0);
    }

    /// The next point of line `line` (lines numbered by the caller, in walking order: a GNSS
    /// walk's from its track's turns), at time `t_s`. For a pass made with `labels`.
    pub fn push_on_line(&mut self, x: f64, y: f64, v: f64, t_s: f64, line: u32) {
        if self.line_id.is_some_and(|l| l != line) {
            self.finish_line();
        }
        self.line_id = Some(line);
        self.xs.push(x);
        self.ys.push(y);
        self.vs.push(v);
        self.ts.push(t_s);
    }

    fn finish_line(&mut self) {
        let n = self.xs.len();
        if n == 0 {
            return;
        }
        self.held_max = self.held_max.max(n);
        if turned_back(&self.xs, &self.ys, (0, n)).is_some() {
            self.turned_back.push(self.lines.len());
        }
        let mut v = std::mem::take(&mut self.vs);
        if let Some(d) = self.o.despike {
            self.spikes += hampel(&mut v, d, self.figures.floor_sigma_nt.max(1e-6));
        }
        let dir = [self.xs[n - 1] - self.xs[0], self.ys[n - 1] - self.ys[0]];
        match self.o.levelling {
            LineLevelling::Median => {
                let m = median(&v);
                v.iter_mut().for_each(|x| *x -= m);
            }
            LineLevelling::Trend => {
                // Along the line's own direction: a straight line's trend is the same along
                // any axis it is projected on.
                let len = dir[0].hypot(dir[1]).max(1e-12);
                let along: Vec<f64> = (0..n)
                    .map(|i| (self.xs[i] * dir[0] + self.ys[i] * dir[1]) / len)
                    .collect();
                remove_linear_trend(&along, &mut v);
            }
            LineLevelling::None | LineLevelling::Off => {}
        }
        let first = self.lines.first().map(|l| l.dir);
        let set = usize::from(first.is_some_and(|f| dir[0] * f[0] + dir[1] * f[1] < 0.0));
        let mut profile = SubCells::new(self.sub_m);
        let index = self.lines.len();
        for (((&x_m, &y_m), &value_nt), &t) in self.xs.iter().zip(&self.ys).zip(&v).zip(&self.ts) {
            let p = SurveyPoint {
                x_m,
                y_m,
                value_nt,
                strip: index,
                t,
            };
            self.sets[set].add(p);
            self.set_values[set].push(value_nt);
            if self.o.destagger {
                profile.add(p);
            }
        }
        self.lines.push(LineSummary {
            dir,
            set,
            profile: profile
                .points()
                .iter()
                .map(|p| [p.x_m, p.y_m, p.value_nt])
                .collect(),
        });
        self.xs.clear();
        self.ys.clear();
        self.ts.clear();
        self.vs = v;
        self.vs.clear();
    }

    /// The last line finished; the constant levels, the stagger taken out of each direction.
    pub fn finish(mut self) -> BoundedTrack {
        self.finish_line();
        let axis = main_axis_of(&self.lines);
        // A set is "up" when its lines run along the axis (the first line's set is 0).
        let set_up = |set: usize| {
            let f = self.lines.first().map_or([0.0, 1.0], |l| l.dir);
            let up0 = f[0] * axis[0] + f[1] * axis[1] >= 0.0;
            if set == 0 { up0 } else { !up0 }
        };
        let mut offsets = [0.0, 0.0];
        match self.o.levelling {
            LineLevelling::None => {
                for (s, o) in offsets.iter_mut().enumerate() {
                    let m = self.set_values[s].median();
                    *o = if m.is_finite() { m } else { 0.0 };
                }
            }
            LineLevelling::Off if self.figures.absolute => {
                offsets = [self.figures.median_nt; 2];
            }
            _ => {}
        }
        let stagger_m = if self.o.destagger {
            self.stagger(axis, &offsets, &set_up)
        } else {
            None
        };
        let destaggered = self.o.destagger && stagger_m.is_some();
        let mut points = Vec::new();
        for (s, set) in self.sets.iter().enumerate() {
            let shift = match (destaggered, stagger_m) {
                (true, Some(e)) if set_up(s) => -e,
                (true, Some(e)) => e,
                _ => 0.0,
            };
            points.extend(set.points().into_iter().map(|mut p| {
                p.x_m += shift * axis[0];
                p.y_m += shift * axis[1];
                p.value_nt -= offsets[s];
                p
            }));
        }
        let f = self.figures;
        let how = level_how(self.o.levelling);
        BoundedTrack {
            points,
            lines: self.lines.len(),
            background: Background {
                absolute: f.absolute,
                median: f.median_nt,
                how: if f.absolute {
                    format!(
                        "the values look like the absolute total field (median {:.1} nT): reduced to an anomaly by {how}",
                        f.median_nt
                    )
                } else {
                    format!("levelled by {how}")
                },
            },
            stagger_m,
            destaggered,
            spikes: self.spikes,
            held_max: self.held_max,
            turned_back: std::mem::take(&mut self.turned_back),
        }
    }

    /// The stagger from each line's thinned profile against its neighbours', lines ordered
    /// across the survey (as [`super::process_track`] measures it on every point).
    fn stagger(
        &self,
        axis: [f64; 2],
        offsets: &[f64; 2],
        set_up: &dyn Fn(usize) -> bool,
    ) -> Option<f64> {
        let across = |l: &LineSummary| {
            let n = l.profile.len().max(1) as f64;
            l.profile
                .iter()
                .map(|p| p[0] * axis[1] - p[1] * axis[0])
                .sum::<f64>()
                / n
        };
        let mut order: Vec<usize> = (0..self.lines.len())
            .filter(|&k| !self.lines[k].profile.is_empty())
            .collect();
        order.sort_by(|&i, &j| across(&self.lines[i]).total_cmp(&across(&self.lines[j])));
        let cols: Vec<(Vec<f64>, Vec<f64>, bool)> = order
            .iter()
            .map(|&k| {
                let l = &self.lines[k];
                let along = l.profile.iter().map(|p| p[0] * axis[0] + p[1] * axis[1]);
                let values = l.profile.iter().map(|p| p[2] - offsets[l.set]);
                (along.collect(), values.collect(), set_up(l.set))
            })
            .collect();
        let profiles: Vec<Profile<'_>> = cols
            .iter()
            .map(|(ys, values, up)| Profile {
                ys,
                values,
                goes_up: *up,
            })
            .collect();
        estimate_stagger_bracketed(&profiles, self.o.max_stagger_m)
    }
}

/// [`super::super::lines::main_axis`] from the lines' directions.
fn main_axis_of(lines: &[LineSummary]) -> [f64; 2] {
    let xs: Vec<f64> = lines.iter().flat_map(|l| [0.0, l.dir[0]]).collect();
    let ys: Vec<f64> = lines.iter().flat_map(|l| [0.0, l.dir[1]]).collect();
    let spans: Vec<(usize, usize)> = (0..lines.len()).map(|k| (2 * k, 2 * k + 2)).collect();
    super::super::lines::main_axis(&xs, &ys, &spans)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A zig-zag site of `lines` × 20 m walked with `per_m` points a metre; its pass-2 result.
    fn site(per_m: usize) -> BoundedTrack {
        let lines = 10;
        let n = 20 * per_m;
        let pts: Vec<(f64, f64, f64)> = (0..lines)
            .flat_map(|l| {
                (0..n).map(move |k| {
                    let along = k as f64 / per_m as f64;
                    let y = if l % 2 == 0 { along } else { 20.0 - along };
                    let x = l as f64;
                    let r2 = (x - 4.5).powi(2) + (y - 10.0).powi(2);
                    (x, y, 45_460.0 + 100.0 * (-r2).exp())
                })
            })
            .collect();
        let mut sketch = TrackSketch::default();
        for &(x, y, v) in &pts {
            sketch.push(x, y, v);
        }
        let o = PositionedOptions::default();
        let mut pass = LinePass::new(o, sketch.figures(), false, 0.125);
        for &(x, y, v) in &pts {
            pass.push(x, y, v, "");
        }
        pass.finish()
    }

    #[test]
    fn the_points_kept_follow_the_area_not_the_density() {
        let (once, five) = (site(10), site(50));
        assert_eq!((once.lines, five.lines), (10, 10));
        // One line held at a time.
        assert_eq!((once.held_max, five.held_max), (200, 1000));
        assert!(
            five.points.len() as f64 <= 1.05 * once.points.len() as f64,
            "{} vs {}",
            five.points.len(),
            once.points.len()
        );
        assert!(once.background.absolute);
        // Each line's median removed: the peak (the lines 0.5 m either side of the source, so
        // 100·e^-0.25 nT) stands out of a flat zero.
        let peak = five
            .points
            .iter()
            .map(|p| p.value_nt)
            .fold(f64::MIN, f64::max);
        assert!((peak - 100.0 * (-0.25f64).exp()).abs() < 0.5, "{peak}");
    }

    #[test]
    fn a_decimated_sketch_stays_bounded_and_even() {
        let mut d = Decimated::new(100);
        for i in 0..100_000 {
            d.push(i as f64);
        }
        let v = d.values();
        assert!(v.len() >= 100 && v.len() < 200, "{}", v.len());
        let step = v[1] - v[0];
        assert!(v.windows(2).all(|w| w[1] - w[0] == step));
        assert!((d.median() - 50_000.0).abs() <= step);
    }
}
