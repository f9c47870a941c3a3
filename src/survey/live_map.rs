//! The walk screen's map, updated strip by strip: a finished strip is triangulated with its two
//! neighbours only and painted into the grid there, and the targets are picked again only in a
//! window of strips around it. The cost of a strip follows the size of a few strips, not the
//! hours already walked ([`UpdateCost`] says what one update touched).
//!
//! Delaunay triangles are local, so the cells between two strips come out of the neighbours'
//! triangulation as out of the whole survey's; the targets' noise level is the window's.

use super::grid::{Grid, GridError, grid_points};
use super::legend::robust_clip_nt;
use super::pipeline::{MapOptions, SurveyPoint, keep_surveyed_targets};
use super::targets::{Target, find_targets};
use std::collections::BTreeMap;

/// Strips on each side of a finished one whose targets are picked again.
const TARGET_WINDOW: usize = 2;

/// What one update touched.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct UpdateCost {
    /// Points triangulated and searched for targets.
    pub points: usize,
    /// Grid cells painted or searched.
    pub cells: usize,
}

/// The map of the strips finished so far.
#[derive(Clone, Debug)]
pub struct LiveMap {
    options: MapOptions,
    strips: BTreeMap<usize, Vec<SurveyPoint>>,
    grid: Option<Grid>,
    targets: Vec<Target>,
    /// Targets fitted outside the walked area, left out as `map` leaves them out (and counted,
    /// as it counts them: `map_warnings::outside_hull_warning`).
    outside: Vec<Target>,
    /// The first and the last strip (walk order) put on the map: the points of the strips
    /// no later update reads are let go, these are not forgotten.
    walked: Option<(usize, usize)>,
    last: UpdateCost,
    /// The grid's colour range, found at the first look after an update (every cell read).
    clip: std::cell::OnceCell<f64>,
}

impl LiveMap {
    pub fn new(options: MapOptions) -> Self {
        LiveMap {
            options,
            strips: BTreeMap::new(),
            grid: None,
            targets: Vec::new(),
            outside: Vec::new(),
            walked: None,
            last: UpdateCost::default(),
            clip: std::cell::OnceCell::new(),
        }
    }

    pub fn grid(&self) -> Option<&Grid> {
        self.grid.as_ref()
    }

    pub fn targets(&self) -> &[Target] {
        &self.targets
    }

    /// How many targets were fitted outside the walked area and left out.
    pub fn targets_outside(&self) -> usize {
        self.outside.len()
    }

    /// The grid's colour range as `survey::legend::robust_clip_nt` finds it (1 nT without a
    /// grid): found once after each update, so a screen redrawn 20 times a second does not read
    /// every cell of a day's map each time.
    pub fn clip_nt(&self) -> f64 {
        *self
            .clip
            .get_or_init(|| self.grid.as_ref().map_or(1.0, robust_clip_nt))
    }

    /// What the last update touched.
    pub fn last_update(&self) -> UpdateCost {
        self.last
    }

    /// Strips whose points the map still holds: only those a later strip's update reads.
    pub fn strips_held(&self) -> usize {
        self.strips.len()
    }

    /// Starts again from `points` (after an undo renumbered the strips), strip by strip.
    pub fn rebuild(&mut self, points: &[SurveyPoint]) {
        let mut by_strip: BTreeMap<usize, Vec<SurveyPoint>> = BTreeMap::new();
        for p in points {
            by_strip.entry(p.strip).or_default().push(*p);
        }
        *self = LiveMap::new(self.options.clone());
        for (s, pts) in by_strip {
            self.add_strip(s, pts);
        }
    }

    /// Puts finished strip `strip` (walk order) on the map and picks the targets near it again.
    /// Strips come in walk order (an undo renumbers them: [`rebuild`](Self::rebuild)); the
    /// points of strips no later update reads are let go, so the map holds a few strips'
    /// points however long the walk (the grid and the targets keep what they gave).
    pub fn add_strip(&mut self, strip: usize, points: Vec<SurveyPoint>) -> UpdateCost {
        self.strips.insert(strip, points);
        self.walked = Some(
            self.walked
                .map_or((strip, strip), |(a, b)| (a.min(strip), b.max(strip))),
        );
        self.clip = std::cell::OnceCell::new();
        let mut cost = UpdateCost::default();
        let near = self.points_of(strip.saturating_sub(1), strip + 1);
        cost.points += near.len();
        if let Ok(local) = grid_of(&near, &self.options) {
            cost.cells += local.values.len();
            self.paint(&local);
        }
        cost = self.pick_targets_near(strip, cost);
        self.last = cost;
        // The next strip reads its neighbours (grid) and TARGET_WINDOW strips each side.
        self.strips = self.strips.split_off(&strip.saturating_sub(TARGET_WINDOW));
        cost
    }

    /// The points of strips `from..=to`.
    fn points_of(&self, from: usize, to: usize) -> Vec<SurveyPoint> {
        self.strips
            .range(from..=to)
            .flat_map(|(_, p)| p.iter().copied())
            .collect()
    }

    /// Copies the painted cells of `local` into the map's grid, growing it when needed.
    fn paint(&mut self, local: &Grid) {
        self.cover(local);
        let Some(g) = self.grid.as_mut() else {
            return;
        };
        let cell = g.cell_m;
        let di = ((local.x0_m - g.x0_m) / cell).round() as usize;
        let dj = ((local.y0_m - g.y0_m) / cell).round() as usize;
        if di + local.nx > g.nx || dj + local.ny > g.ny {
            return; // cannot happen once covered; a map left as it was rather than a panic
        }
        for j in 0..local.ny {
            for i in 0..local.nx {
                let v = local.values[j * local.nx + i];
                if v.is_finite() {
                    g.values[(j + dj) * g.nx + i + di] = v;
                }
            }
        }
    }

    /// Makes the grid cover `local`: a new grid is at least half as large again as the old one
    /// (and at first the plan's area), so it is re-made a few times in a walk, not every strip.
    fn cover(&mut self, local: &Grid) {
        let cell = local.cell_m;
        let want = (
            local.x0_m,
            local.x_of(local.nx - 1),
            local.y0_m,
            local.y_of(local.ny - 1),
        );
        let (x0, x1, y0, y1) = match &self.grid {
            Some(g) => {
                let have = (g.x0_m, g.x_of(g.nx - 1), g.y0_m, g.y_of(g.ny - 1));
                if want.0 >= have.0 && want.1 <= have.1 && want.2 >= have.2 && want.3 <= have.3 {
                    return;
                }
                let (w, h) = (0.5 * (have.1 - have.0), 0.5 * (have.3 - have.2));
                (
                    grown_low_edge(want.0, have.0, w),
                    -grown_low_edge(-want.1, -have.1, w),
                    grown_low_edge(want.2, have.2, h),
                    -grown_low_edge(-want.3, -have.3, h),
                )
            }
            None => {
                let plan = &self.options.plan;
                let xs = [plan.strip_x_m(0), plan.strip_x_m(plan.strips.max(1) - 1)];
                let len = plan.length_m.unwrap_or(0.0);
                (
                    want.0.min(xs[0].min(xs[1])),
                    want.1.max(xs[0].max(xs[1])),
                    want.2.min(0.0),
                    want.3.max(len),
                )
            }
        };
        // Origins on multiples of the cell, as `grid_points` snaps them: cells line up.
        let (x0, y0) = ((x0 / cell).floor() * cell, (y0 / cell).floor() * cell);
        let mut g = Grid::blank(x0, x1 + cell, y0, y1 + cell, cell);
        if let Some(old) = &self.grid {
            let fits = |o0: f64, n0: usize, g0: f64, n: usize| {
                let d = ((o0 - g0) / cell).round();
                d >= 0.0 && d as usize + n0 <= n
            };
            if !(fits(old.x0_m, old.nx, g.x0_m, g.nx) && fits(old.y0_m, old.ny, g.y0_m, g.ny)) {
                return;
            }
            let di = ((old.x0_m - g.x0_m) / cell).round() as usize;
            let dj = ((old.y0_m - g.y0_m) / cell).round() as usize;
            for j in 0..old.ny {
                let from = &old.values[j * old.nx..(j + 1) * old.nx];
                let at = (j + dj) * g.nx + di;
                g.values[at..at + old.nx].copy_from_slice(from);
            }
        }
        self.grid = Some(g);
    }

    /// Picks the targets in the window of strips around `strip` again: those of its neighbours
    /// (within one strip) are replaced, those further off are left to the updates near them.
    fn pick_targets_near(&mut self, strip: usize, mut cost: UpdateCost) -> UpdateCost {
        let (from, to) = (strip.saturating_sub(TARGET_WINDOW), strip + TARGET_WINDOW);
        let window = self.points_of(from, to);
        let Some(grid) = self.grid.as_ref() else {
            return cost;
        };
        let Some(sub) = window_of(grid, &window) else {
            return cost;
        };
        cost.points += window.len();
        cost.cells += sub.values.len();
        let pts: Vec<(f64, f64, f64)> = window.iter().map(|p| (p.x_m, p.y_m, p.value_nt)).collect();
        let mut found = find_targets(&sub, &pts, &self.options.targets);
        let band = self.x_band(strip.saturating_sub(1), strip + 1);
        let inside = |t: &Target| band.is_some_and(|(a, b)| t.x_m >= a && t.x_m < b);
        // Those fitted outside the walked area are left out as `map` leaves them out (the
        // window's hull is the survey's near the strips whose targets are picked here), and
        // kept aside to be counted as `map` counts them. One fitted beyond the first or the
        // last strip is this window's when it holds that strip (no band lies beyond it).
        let fitted = found.targets.clone();
        keep_surveyed_targets(&mut found, &window, &self.options);
        let open = self.open_band(band, strip);
        let owned = |t: &Target| open.is_some_and(|(a, b)| t.x_m >= a && t.x_m < b);
        let outside: Vec<Target> = fitted
            .into_iter()
            .filter(|t| owned(t) && !found.targets.contains(t))
            .collect();
        self.outside.retain(|t| !owned(t));
        self.outside.extend(outside);
        found.targets.retain(inside);
        self.targets.retain(|t| !inside(t));
        self.targets.extend(found.targets);
        self.targets
            .sort_by(|a, b| b.amplitude_nt.abs().total_cmp(&a.amplitude_nt.abs()));
        cost
    }

    /// `band` (of the window around `strip`) open beyond the first or the last strip walked
    /// when the window holds it.
    fn open_band(&self, band: Option<(f64, f64)>, strip: usize) -> Option<(f64, f64)> {
        let (a, b) = band?;
        let (first, last) = self.walked?;
        let plan = &self.options.plan;
        // Which side is "first" in x depends on the plan's start corner: by x, not by index.
        let (lo_x, hi_x) = {
            let (x0, x1) = (plan.strip_x_m(first), plan.strip_x_m(last));
            (x0.min(x1), x0.max(x1))
        };
        let xs: Vec<f64> = (strip.saturating_sub(1)..=strip + 1)
            .filter(|s| self.strips.contains_key(s))
            .map(|s| plan.strip_x_m(s))
            .collect();
        let holds = |x: f64| xs.iter().any(|&v| (v - x).abs() < 1e-9);
        Some((
            if holds(lo_x) { f64::NEG_INFINITY } else { a },
            if holds(hi_x) { f64::INFINITY } else { b },
        ))
    }

    /// The x range the strips `from..=to` own: up to half way to the strips beside them.
    fn x_band(&self, from: usize, to: usize) -> Option<(f64, f64)> {
        let plan = &self.options.plan;
        let half = 0.5 * plan.spacing_m;
        let xs = (from..=to).filter(|s| self.strips.contains_key(s));
        let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
            let x = plan.strip_x_m(s);
            (lo.min(x), hi.max(x))
        });
        (lo <= hi).then_some((lo - half, hi + half))
    }
}

/// The grid of `points` alone, on the map's cell and gap mask.
fn grid_of(points: &[SurveyPoint], o: &MapOptions) -> Result<Grid, GridError> {
    let xs: Vec<f64> = points.iter().map(|p| p.x_m).collect();
    let ys: Vec<f64> = points.iter().map(|p| p.y_m).collect();
    let vs: Vec<f64> = points.iter().map(|p| p.value_nt).collect();
    grid_points(&xs, &ys, &vs, &o.grid_options())
}

/// The cells of `grid` over the bounding box of `points` (a copy: the search reads a window).
fn window_of(grid: &Grid, points: &[SurveyPoint]) -> Option<Grid> {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in points {
        x0 = x0.min(p.x_m);
        x1 = x1.max(p.x_m);
        y0 = y0.min(p.y_m);
        y1 = y1.max(p.y_m);
    }
    if !(x0 <= x1 && y0 <= y1) {
        return None;
    }
    let c = grid.cell_m;
    let ci = |x: f64, o: f64, n: usize| (((x - o) / c).round().max(0.0) as usize).min(n - 1);
    let (i0, i1) = (ci(x0, grid.x0_m, grid.nx), ci(x1, grid.x0_m, grid.nx));
    let (j0, j1) = (ci(y0, grid.y0_m, grid.ny), ci(y1, grid.y0_m, grid.ny));
    let (nx, ny) = (i1 - i0 + 1, j1 - j0 + 1);
    let mut values = Vec::with_capacity(nx * ny);
    for j in j0..=j1 {
        values.extend_from_slice(&grid.values[j * grid.nx + i0..=j * grid.nx + i1]);
    }
    Some(Grid {
        x0_m: grid.x_of(i0),
        y0_m: grid.y_of(j0),
        cell_m: c,
        nx,
        ny,
        values,
    })
}

/// A grid's lower edge (m) made to reach `want_m`: kept where it already does, else moved past
/// it by at least `margin_m` (half the old grid's size), so a walk re-makes the grid a few times,
/// not every strip. The upper edge is the same rule on negated values.
fn grown_low_edge(want_m: f64, have_m: f64, margin_m: f64) -> f64 {
    if want_m < have_m {
        want_m.min(have_m - margin_m)
    } else {
        have_m
    }
}
