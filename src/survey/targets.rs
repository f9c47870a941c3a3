//! Target picking: extrema of the anomaly above a threshold set from the robust noise σ, the
//! lobes of one dipole merged, and each position refined by fitting a point dipole.

use super::dipole::{Dipole, DipoleFit, FieldDirection, MomentModel, fit_dipole};
use super::grid::Grid;
use crate::numeric::robust::mad_sigma;
use serde::{Deserialize, Serialize};

/// How targets are picked and fitted.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetOptions {
    /// Threshold = `k_sigma` × robust noise σ…
    pub k_sigma: f64,
    /// …but never below this, nT.
    pub min_amplitude_nt: f64,
    /// An extremum must be the largest |value| within this radius, m.
    pub peak_radius_m: f64,
    /// Points within this radius of a peak enter its dipole fit, m.
    pub fit_radius_m: f64,
    pub field: FieldDirection,
    pub moment: MomentModel,
    /// Sensor height above ground, m: depths are reported below ground.
    pub sensor_height_m: f64,
    pub max_depth_m: f64,
    /// A fit below this R² keeps the peak position.
    pub min_fit_r2: f64,
    /// At most this many targets, strongest first.
    pub max_targets: usize,
}

impl Default for TargetOptions {
    fn default() -> Self {
        TargetOptions {
            k_sigma: 8.0,
            min_amplitude_nt: 2.0,
            peak_radius_m: 0.75,
            fit_radius_m: 2.0,
            field: FieldDirection::default(),
            moment: MomentModel::Induced,
            sensor_height_m: 0.0,
            max_depth_m: 5.0,
            min_fit_r2: 0.5,
            max_targets: 500,
        }
    }
}

/// One target.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// Best position: the dipole fit's when it held, else the peak's, m.
    pub x_m: f64,
    pub y_m: f64,
    /// Signed anomaly of the strongest lobe, nT.
    pub amplitude_nt: f64,
    /// Below ground, m (NaN when no fit).
    pub depth_m: f64,
    /// |m|, A·m² (NaN when no fit).
    pub moment_am2: f64,
    /// R² of the dipole fit (0 when no fit).
    pub quality: f64,
    /// Position of the strongest lobe's peak, m.
    pub peak_x_m: f64,
    pub peak_y_m: f64,
    /// Peaks of the other sign merged into this target.
    pub lobes: usize,
    pub fit: Option<DipoleFit>,
    /// 1-σ of x, y and depth from the dipole fit, m (NaN when no fit).
    #[serde(default = "nan")]
    pub sigma_x_m: f64,
    #[serde(default = "nan")]
    pub sigma_y_m: f64,
    #[serde(default = "nan")]
    pub sigma_depth_m: f64,
    /// The fit ran to its depth limit: the target is deeper than `depth_m`, not at it.
    #[serde(default)]
    pub depth_unresolved: bool,
}

fn nan() -> f64 {
    f64::NAN
}

/// A candidate extremum on the grid.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Peak {
    x: f64,
    y: f64,
    value: f64,
}

/// What the picker found: the targets and the noise level it used.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct TargetReport {
    pub targets: Vec<Target>,
    pub noise_sigma_nt: f64,
    pub threshold_nt: f64,
    /// Targets found but left out as outside the surveyed area ([`keep_within_hull`]).
    pub outside_hull: usize,
}

/// Local extrema of |value| above `threshold` that are the largest within `radius_cells`.
fn grid_peaks(grid: &Grid, threshold: f64, radius_cells: usize) -> Vec<Peak> {
    let mut out = Vec::new();
    let r = radius_cells as isize;
    for j in 0..grid.ny {
        for i in 0..grid.nx {
            let v = grid.values[j * grid.nx + i];
            if v.is_nan() || v.abs() <= threshold {
                continue;
            }
            let mut best = true;
            'win: for dj in -r..=r {
                for di in -r..=r {
                    if di * di + dj * dj > r * r || (di == 0 && dj == 0) {
                        continue;
                    }
                    let (ii, jj) = (i as isize + di, j as isize + dj);
                    if ii < 0 || jj < 0 {
                        continue;
                    }
                    let w = grid.get(ii as usize, jj as usize);
                    // Ties go to the first cell in scan order.
                    let later = (jj, ii) > (j as isize, i as isize);
                    if w.is_finite()
                        && w.signum() == v.signum()
                        && (w.abs() > v.abs() || (w.abs() == v.abs() && !later))
                    {
                        best = false;
                        break 'win;
                    }
                }
            }
            if best {
                out.push(Peak {
                    x: grid.x_of(i),
                    y: grid.y_of(j),
                    value: v,
                });
            }
        }
    }
    out.sort_by(|a, b| b.value.abs().total_cmp(&a.value.abs()));
    out
}

/// A coarse bucket index of points for window queries.
struct Buckets<'a> {
    pts: &'a [(f64, f64, f64)],
    x0: f64,
    y0: f64,
    size: f64,
    nx: usize,
    ny: usize,
    start: Vec<usize>,
    order: Vec<usize>,
}

impl<'a> Buckets<'a> {
    fn new(pts: &'a [(f64, f64, f64)], size: f64) -> Self {
        let (mut x0, mut y0, mut x1, mut y1) = (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        );
        for p in pts {
            x0 = x0.min(p.0);
            y0 = y0.min(p.1);
            x1 = x1.max(p.0);
            y1 = y1.max(p.1);
        }
        if pts.is_empty() {
            (x0, y0, x1, y1) = (0.0, 0.0, 0.0, 0.0);
        }
        let nx = (((x1 - x0) / size) as usize + 1).min(4096);
        let ny = (((y1 - y0) / size) as usize + 1).min(4096);
        let key = |p: &(f64, f64, f64)| {
            let i = (((p.0 - x0) / size) as usize).min(nx - 1);
            let j = (((p.1 - y0) / size) as usize).min(ny - 1);
            j * nx + i
        };
        let mut count = vec![0usize; nx * ny + 1];
        for p in pts {
            count[key(p) + 1] += 1;
        }
        for k in 1..count.len() {
            count[k] += count[k - 1];
        }
        let start = count.clone();
        let mut fill = count;
        let mut order = vec![0; pts.len()];
        for (idx, p) in pts.iter().enumerate() {
            let k = key(p);
            order[fill[k]] = idx;
            fill[k] += 1;
        }
        Buckets {
            pts,
            x0,
            y0,
            size,
            nx,
            ny,
            start,
            order,
        }
    }

    fn within(&self, x: f64, y: f64, r: f64) -> Vec<(f64, f64, f64)> {
        let mut out = Vec::new();
        let ci = |v: f64, o: f64, n: usize| {
            ((((v - o) / self.size).floor()).max(0.0) as usize).min(n - 1)
        };
        let (i0, i1) = (ci(x - r, self.x0, self.nx), ci(x + r, self.x0, self.nx));
        let (j0, j1) = (ci(y - r, self.y0, self.ny), ci(y + r, self.y0, self.ny));
        for j in j0..=j1 {
            for i in i0..=i1 {
                let k = j * self.nx + i;
                for &idx in &self.order[self.start[k]..self.start[k + 1]] {
                    let p = self.pts[idx];
                    if (p.0 - x).powi(2) + (p.1 - y).powi(2) <= r * r {
                        out.push(p);
                    }
                }
            }
        }
        out
    }
}

/// Picks targets from a grid, fitting dipoles to the (positioned, levelled) points.
pub fn find_targets(grid: &Grid, points: &[(f64, f64, f64)], o: &TargetOptions) -> TargetReport {
    let vals: Vec<f64> = if points.is_empty() {
        grid.values
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .collect()
    } else {
        points.iter().map(|p| p.2).collect()
    };
    let sigma = mad_sigma(&vals);
    let sigma = if sigma.is_finite() { sigma } else { 0.0 };
    let threshold = (o.k_sigma * sigma).max(o.min_amplitude_nt);
    let radius_cells = ((o.peak_radius_m / grid.cell_m).round() as usize).max(1);
    let peaks = grid_peaks(grid, threshold, radius_cells);
    let buckets = Buckets::new(points, o.fit_radius_m.max(0.1));
    let mut targets: Vec<Target> = Vec::new();
    for pk in peaks {
        if targets.len() >= o.max_targets {
            break;
        }
        if explained_by(&targets, &pk, o) {
            if let Some(t) = nearest_opposite(&mut targets, &pk, o.fit_radius_m) {
                t.lobes += 1;
            }
            continue;
        }
        targets.push(refine(pk, &buckets, o));
    }
    TargetReport {
        targets,
        noise_sigma_nt: sigma,
        threshold_nt: threshold,
        outside_hull: 0,
    }
}

/// True when an accepted target accounts for this peak: its fitted dipole predicts at least
/// half the peak's value with the same sign there, or it is a weaker opposite-sign peak within
/// the reach of the stronger one's lobes — the other lobe of the same dipole (a dipole's lobes
/// lie about a depth and a half apart; without a fit, the fit radius).
fn explained_by(targets: &[Target], pk: &Peak, o: &TargetOptions) -> bool {
    targets.iter().any(|t| {
        let d2 = (t.peak_x_m - pk.x).powi(2) + (t.peak_y_m - pk.y).powi(2);
        let opposite =
            pk.value.signum() != t.amplitude_nt.signum() && pk.value.abs() < t.amplitude_nt.abs();
        let reach = match &t.fit {
            Some(f) => o.fit_radius_m.max(2.0 * f.dipole.depth_m),
            None => o.fit_radius_m,
        };
        let lobe = opposite && d2 <= reach * reach;
        lobe || t.fit.as_ref().is_some_and(|f| {
            let pred = f.dipole.anomaly_nt(pk.x, pk.y, o.field);
            pred.signum() == pk.value.signum() && pred.abs() >= 0.5 * pk.value.abs()
        })
    })
}

/// Drops the targets outside the surveyed hull (more than `tolerance_m` beyond its edge): a
/// peak the gridding extrapolated, or a fit that wandered off the data. Returns how many.
pub fn keep_within_hull(
    report: &mut TargetReport,
    hull: &super::hull::Hull,
    tolerance_m: f64,
) -> usize {
    let before = report.targets.len();
    report
        .targets
        .retain(|t| hull.contains(t.x_m, t.y_m, tolerance_m));
    before - report.targets.len()
}

fn nearest_opposite<'t>(targets: &'t mut [Target], pk: &Peak, r: f64) -> Option<&'t mut Target> {
    targets
        .iter_mut()
        .filter(|t| (t.peak_x_m - pk.x).powi(2) + (t.peak_y_m - pk.y).powi(2) <= (2.0 * r).powi(2))
        .min_by(|a, b| {
            let da = (a.peak_x_m - pk.x).powi(2) + (a.peak_y_m - pk.y).powi(2);
            let db = (b.peak_x_m - pk.x).powi(2) + (b.peak_y_m - pk.y).powi(2);
            da.total_cmp(&db)
        })
}

/// Fits a dipole around a peak from a few start depths; keeps the best fit that is plausible.
fn refine(pk: Peak, buckets: &Buckets<'_>, o: &TargetOptions) -> Target {
    let pts = buckets.within(pk.x, pk.y, o.fit_radius_m);
    let limits = (0.05, o.max_depth_m.max(0.1) + o.sensor_height_m);
    let mut best: Option<DipoleFit> = None;
    for d0 in [0.3, 0.6, 1.0, 1.6] {
        let start = [pk.x, pk.y, d0 + o.sensor_height_m];
        if let Some(f) = fit_dipole(&pts, start, o.field, o.moment, limits)
            && best.is_none_or(|b| f.r2 > b.r2)
        {
            best = Some(f);
        }
    }
    let plausible = best.filter(|f| {
        let moved = ((f.dipole.x_m - pk.x).powi(2) + (f.dipole.y_m - pk.y).powi(2)).sqrt();
        let sign_ok = match o.moment {
            // An induced dipole has its moment along the field: the fitted coefficient is > 0.
            MomentModel::Induced => {
                let u = o.field.unit();
                let m = f.dipole.moment_am2;
                u[0] * m[0] + u[1] * m[1] + u[2] * m[2] > 0.0
            }
            MomentModel::Free => true,
        };
        f.r2 >= o.min_fit_r2 && moved <= o.fit_radius_m && sign_ok
    });
    match plausible {
        Some(f) => Target {
            x_m: f.dipole.x_m,
            y_m: f.dipole.y_m,
            amplitude_nt: pk.value,
            depth_m: f.dipole.depth_m - o.sensor_height_m,
            moment_am2: f.dipole.moment_magnitude_am2(),
            quality: f.r2,
            peak_x_m: pk.x,
            peak_y_m: pk.y,
            lobes: 0,
            fit: Some(f),
            sigma_x_m: f.sigma_m[0],
            sigma_y_m: f.sigma_m[1],
            sigma_depth_m: f.sigma_m[2],
            depth_unresolved: f.depth_at_limit,
        },
        None => Target {
            x_m: pk.x,
            y_m: pk.y,
            amplitude_nt: pk.value,
            depth_m: f64::NAN,
            moment_am2: f64::NAN,
            quality: best.map_or(0.0, |f| f.r2.max(0.0)),
            peak_x_m: pk.x,
            peak_y_m: pk.y,
            lobes: 0,
            fit: None,
            sigma_x_m: f64::NAN,
            sigma_y_m: f64::NAN,
            sigma_depth_m: f64::NAN,
            depth_unresolved: false,
        },
    }
}

/// The anomaly of a list of dipoles at (x, y), nT (for tests and residual maps).
pub fn model_anomaly_nt(dipoles: &[Dipole], x: f64, y: f64, f: FieldDirection) -> f64 {
    dipoles.iter().map(|d| d.anomaly_nt(x, y, f)).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::survey::grid::tests::grid_of;

    #[test]
    fn two_dipoles_on_a_clean_field_are_found_and_fitted() {
        let f = FieldDirection::default();
        let truth = [
            Dipole::induced(2.0, 3.0, 0.6, 1.0, f),
            Dipole::induced(6.0, 7.0, 0.8, 2.0, f),
        ];
        let mut pts = Vec::new();
        for s in 0..17 {
            for k in 0..100 {
                let (x, y) = (s as f64 * 0.5, k as f64 * 0.1);
                pts.push((x, y, model_anomaly_nt(&truth, x, y, f)));
            }
        }
        let (xs, ys, vs): (Vec<f64>, Vec<f64>, Vec<f64>) = (
            pts.iter().map(|p| p.0).collect(),
            pts.iter().map(|p| p.1).collect(),
            pts.iter().map(|p| p.2).collect(),
        );
        let g = grid_of(&xs, &ys, &vs, 0.1, None);
        let rep = find_targets(&g, &pts, &TargetOptions::default());
        assert_eq!(rep.targets.len(), 2, "{:#?}", rep.targets);
        for d in &truth {
            let t = rep
                .targets
                .iter()
                .min_by(|a, b| {
                    let da = (a.x_m - d.x_m).hypot(a.y_m - d.y_m);
                    let db = (b.x_m - d.x_m).hypot(b.y_m - d.y_m);
                    da.total_cmp(&db)
                })
                .unwrap();
            assert!(
                (t.x_m - d.x_m).abs() < 0.02 && (t.y_m - d.y_m).abs() < 0.02,
                "{t:?}"
            );
            assert!((t.depth_m - d.depth_m).abs() < 0.02, "{t:?}");
            assert!(t.quality > 0.99);
        }
    }

    #[test]
    fn flat_field_has_no_targets() {
        let g = Grid::blank(0.0, 5.0, 0.0, 5.0, 0.25);
        let rep = find_targets(&g, &[], &TargetOptions::default());
        assert!(rep.targets.is_empty());
    }
}
