//! The map's GNSS branch: a survey mapped by pace (`pipeline::map_survey`) is re-positioned by
//! the GNSS track wherever the fix allows it (RTK fixed/float, or a stated σ at most the limit),
//! strip by strip, and the strips the fix does not allow keep their pace positions, carried
//! into the GNSS frame by the rigid motion (rotation, maybe a mirror, and shift) that best lays
//! the pace positions onto the track. The choice is recorded per strip; the map is then
//! re-gridded and its targets picked again in the GNSS frame (east, north of the frame's origin).

use super::gnss_track::{Fix, TrackOptions, TrackPoint, positions_at};
use super::pipeline::{
    MapOptions, MapWarnings, SurveyError, SurveyMap, SurveyPoint, WarningKind, grid_and_targets,
};

/// A strip is positioned by GNSS when at least this share of its points has a mappable fix.
pub const MIN_COVER: f64 = 0.9;

/// How one strip was positioned.
#[derive(Clone, Debug, PartialEq)]
pub struct StripPositioning {
    /// 0-based strip number in walking order.
    pub strip: usize,
    pub by_gnss: bool,
    /// Share of its points with a mappable fix.
    pub cover: f64,
    /// Median σ of the fixes along it, m (NaN without any).
    pub sigma_m: f64,
}

/// What the GNSS branch did.
#[derive(Clone, Debug, PartialEq)]
pub struct GnssPositioning {
    pub strips: Vec<StripPositioning>,
    /// Median σ of the fixes at the points of the strips placed by GNSS, m (NaN when none is:
    /// a map placed by pace is not as good as a receiver's figure for fixes it was not placed
    /// by, such as those before the receiver died).
    pub sigma_m: f64,
    /// RMS misfit of the pace positions laid onto the track, m (None when no strip was by pace
    /// or no fix covered one).
    pub pace_fit_rms_m: Option<f64>,
    /// The positions, not the field, limit the map: the median of its points' placement σ (the
    /// fix's for a strip by GNSS; for one by pace the pace fit's RMS misfit, or the fix's σ there
    /// when larger) exceeds half a cell.
    pub positions_limit: bool,
    /// σ of each target's position from the positions (the fixes nearest it), m.
    pub target_sigma_m: Vec<f64>,
    /// What was done (the strips by GNSS and by pace), then the warnings the map also carries.
    pub notes: Vec<String>,
}

/// Re-positions `map` by `fixes` (in the local frame), re-grids and re-picks its targets.
pub fn reposition_by_gnss(
    map: &mut SurveyMap,
    fixes: &[Fix],
    track: &TrackOptions,
    o: &MapOptions,
) -> Result<GnssPositioning, SurveyError> {
    reposition_by_gnss_thinned(map, fixes, track, o, None)
}

/// [`reposition_by_gnss`], the re-positioned points folded into sub-cells `sub_cell_m` on a
/// side ([`super::thin`]) before they are gridded when it is given (the bounded map's: its
/// triangulation follows the map's area, not the walk's length). Each strip's choice, the pace
/// fit and the median σ are made from every point first, as without; a representative's σ is
/// the fix's at its time (its first point's), as the point's own would be.
pub fn reposition_by_gnss_thinned(
    map: &mut SurveyMap,
    fixes: &[Fix],
    track: &TrackOptions,
    o: &MapOptions,
    sub_cell_m: Option<f64>,
) -> Result<GnssPositioning, SurveyError> {
    let times: Vec<f64> = map.points.iter().map(|p| p.t).collect();
    let at = positions_at(fixes, &times, track);
    let n_strips = map.points.iter().map(|p| p.strip + 1).max().unwrap_or(0);
    let mut strips = Vec::with_capacity(n_strips);
    for k in 0..n_strips {
        let along: Vec<Option<TrackPoint>> = (0..map.points.len())
            .filter(|&i| map.points[i].strip == k)
            .map(|i| at[i])
            .collect();
        strips.push(strip_positioning(k, &along));
    }
    let fit = fit_pace_to_track(&map.points, &at, &strips);
    let mut points = Vec::with_capacity(map.points.len());
    // The σ of the fix at each point kept (NaN where none), for the targets' σ.
    let mut point_sigma_m = Vec::with_capacity(map.points.len());
    for (p, a) in map.points.iter().zip(&at) {
        let by_gnss = strips.get(p.strip).is_some_and(|s| s.by_gnss);
        if by_gnss {
            if let Some(a) = a.filter(|a| a.mappable) {
                points.push(SurveyPoint {
                    x_m: a.x_m,
                    y_m: a.y_m,
                    ..*p
                });
                point_sigma_m.push(a.sigma_m);
            }
        } else if let Some(f) = &fit {
            let (x, y) = f.apply(p.x_m, p.y_m);
            points.push(SurveyPoint {
                x_m: x,
                y_m: y,
                ..*p
            });
            // Placed by pace laid onto the track: as good as that fit, and no better than the
            // fix there (where the track covers it); never a fix's σ alone.
            point_sigma_m.push(a.map_or(f.rms_m, |a| a.sigma_m.max(f.rms_m)));
        }
    }
    // What was done (a note) and what the user must heed (warnings, also in the map's).
    let by_gnss = strips.iter().filter(|s| s.by_gnss).count();
    let summary = format!(
        "positions: {by_gnss} of {} strips by GNSS, {} by pace",
        strips.len(),
        strips.len() - by_gnss
    );
    let mut said = MapWarnings::default();
    if fit.is_none() && by_gnss < strips.len() {
        said.push(
            "strips by pace could not be placed on the GNSS track (no fix along them): left out",
        );
    }
    if points.len() < 3 {
        return Err(SurveyError::NoSamples);
    }
    // How well the map is placed: the median of its points' placement σ (every point, before
    // any thinning, so the bounded map judges it as the held one).
    let mut placed: Vec<f64> = point_sigma_m
        .iter()
        .copied()
        .filter(|s| s.is_finite())
        .collect();
    let placed_sigma_m = median(&mut placed);
    if let Some(size_m) = sub_cell_m {
        points = super::thin::thin_points(&points, size_m);
        let placer = super::gnss_track::Placer::new(fixes, track);
        let pace_rms_m = fit.map_or(f64::NAN, |f| f.rms_m);
        point_sigma_m = points
            .iter()
            .map(|p| match strips.get(p.strip).is_some_and(|s| s.by_gnss) {
                true => placer.at(p.t).map_or(f64::NAN, |a| a.sigma_m),
                false => placer
                    .at(p.t)
                    .map_or(pace_rms_m, |a| a.sigma_m.max(pace_rms_m)),
            })
            .collect();
    }
    let (grid, targets) = grid_and_targets(&points, o)?;
    said.push_outside_hull(&targets);
    // The σ of the fixes the map was placed by: at the points of the strips by GNSS only.
    let mut by_fix: Vec<f64> = map
        .points
        .iter()
        .zip(&at)
        .filter(|(p, _)| strips.get(p.strip).is_some_and(|s| s.by_gnss))
        .filter_map(|(_, a)| a.map(|a| a.sigma_m))
        .collect();
    let sigma_m = median(&mut by_fix);
    let positions_limit = placed_sigma_m.is_finite() && placed_sigma_m > 0.5 * o.cell();
    if positions_limit {
        said.push(format!(
            "the positions limit this map: placed within σ {placed_sigma_m:.2} m against {:.2} m cells; targets carry that σ",
            o.cell()
        ));
    }
    let xy: Vec<(f64, f64)> = points.iter().map(|p| (p.x_m, p.y_m)).collect();
    let mut targets = targets;
    let target_sigma_m =
        targets_carry_sigma(&mut targets.targets, &xy, &point_sigma_m, placed_sigma_m);
    // A strip cut short was said as the pace placed it ("positioned by pace from its start"):
    // said again as it is placed now, by GNSS or by pace laid onto the track, and why.
    map.warnings.remove_kind(WarningKind::CutShort);
    for r in map.strips.iter().filter(|r| r.geometry.cut_short) {
        let k = r.geometry.index;
        let how = strips.get(k).map_or_else(
            || "positioned by pace from its start: no point of it was mapped".to_string(),
            StripPositioning::how,
        );
        said.push_kind(
            WarningKind::CutShort,
            format!(
                "strip {} is cut short ({:.1} m walked of {:.1} m planned): {how}",
                k + 1,
                r.walked_m,
                o.plan.length_m.unwrap_or(0.0)
            ),
        );
    }
    // The pace map's targets are replaced: its warning of those left out goes with them (the
    // GNSS map's own is among `said`), else the report says it twice, or a stale count.
    map.warnings.remove_kind(WarningKind::OutsideHull);
    map.points = points;
    map.grid = grid;
    map.targets = targets;
    map.warnings.append(&said);
    let notes = std::iter::once(summary)
        .chain(said.iter().cloned())
        .collect();
    Ok(GnssPositioning {
        strips,
        sigma_m,
        pace_fit_rms_m: fit.map(|f| f.rms_m),
        positions_limit,
        target_sigma_m,
        notes,
    })
}

impl StripPositioning {
    /// Why it was positioned as it was, in words: its share of samples with a mappable fix
    /// against [`MIN_COVER`].
    pub fn why(&self) -> String {
        let pct = 100.0 * self.cover;
        let need = 100.0 * MIN_COVER;
        if self.by_gnss {
            format!(
                "{pct:.0} % of its samples with a mappable fix, σ {:.3} m",
                self.sigma_m
            )
        } else if self.cover == 0.0 && self.sigma_m.is_nan() {
            format!("no fix along it ({need:.0} % of its samples with a mappable fix needed)")
        } else if self.cover == 0.0 {
            format!("no mappable fix along it ({need:.0} % of its samples needed one)")
        } else {
            format!("only {pct:.0} % of its samples with a mappable fix ({need:.0} % needed)")
        }
    }

    /// How it was positioned and why, in words.
    pub fn how(&self) -> String {
        if self.by_gnss {
            format!("positioned by GNSS as walked ({})", self.why())
        } else {
            format!(
                "positioned by pace from its start, laid onto the GNSS track ({})",
                self.why()
            )
        }
    }
}

/// How strip `strip` is positioned, from the track at each of its points (`None`: no fix):
/// by GNSS when at least [`MIN_COVER`] of them have a mappable fix.
pub fn strip_positioning(strip: usize, at: &[Option<TrackPoint>]) -> StripPositioning {
    let ok = at.iter().filter(|a| a.is_some_and(|p| p.mappable)).count();
    let mut sig: Vec<f64> = at.iter().filter_map(|a| a.map(|p| p.sigma_m)).collect();
    let cover = if at.is_empty() {
        0.0
    } else {
        ok as f64 / at.len() as f64
    };
    StripPositioning {
        strip,
        by_gnss: !at.is_empty() && cover >= MIN_COVER,
        cover,
        sigma_m: median(&mut sig),
    }
}

/// Each target's σ from the positions — the σ of the fix at the point nearest it (`points`
/// and `point_sigma_m` side by side; `fallback_m` where that point had none) — carried into its
/// x and y σ; the σ of each, m.
pub fn targets_carry_sigma(
    targets: &mut [super::targets::Target],
    points: &[(f64, f64)],
    point_sigma_m: &[f64],
    fallback_m: f64,
) -> Vec<f64> {
    let mut out = Vec::with_capacity(targets.len());
    for t in targets.iter_mut() {
        let s = sigma_near(points, point_sigma_m, t.x_m, t.y_m)
            .filter(|s| s.is_finite())
            .unwrap_or(fallback_m);
        carry_position_sigma(t, s);
        out.push(s);
    }
    out
}

/// A target's x and y σ with the positions' horizontal σ added (half its square on each axis:
/// the fit's σ says how well the anomaly is placed among the points, this how well the points
/// are placed on the ground).
fn carry_position_sigma(t: &mut super::targets::Target, horizontal_sigma_m: f64) {
    if !horizontal_sigma_m.is_finite() {
        return;
    }
    let axis = horizontal_sigma_m / std::f64::consts::SQRT_2;
    let add = |fit: f64| {
        if fit.is_finite() {
            fit.hypot(axis)
        } else {
            axis
        }
    };
    t.sigma_x_m = add(t.sigma_x_m);
    t.sigma_y_m = add(t.sigma_y_m);
}

/// σ of the fix at the point nearest (x, y).
fn sigma_near(points: &[(f64, f64)], point_sigma_m: &[f64], x: f64, y: f64) -> Option<f64> {
    let k = (0..points.len().min(point_sigma_m.len())).min_by(|&a, &b| {
        let d = |i: usize| (points[i].0 - x).hypot(points[i].1 - y);
        d(a).total_cmp(&d(b))
    })?;
    Some(point_sigma_m[k])
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// x' = c + R·(mirror?·p): pace coordinates into the GNSS frame.
#[derive(Clone, Copy, Debug)]
struct Rigid {
    cos: f64,
    sin: f64,
    mirror: bool,
    px: f64,
    py: f64,
    qx: f64,
    qy: f64,
    rms_m: f64,
}

impl Rigid {
    fn apply(&self, x: f64, y: f64) -> (f64, f64) {
        let (mut dx, dy) = (x - self.px, y - self.py);
        if self.mirror {
            dx = -dx;
        }
        (
            self.qx + self.cos * dx - self.sin * dy,
            self.qy + self.sin * dx + self.cos * dy,
        )
    }
}

/// The rigid motion laying the pace positions of the points with any fix onto those fixes
/// (the better of a rotation and a mirrored rotation: a walk that started on the right is the
/// plan's mirror image).
fn fit_pace_to_track(
    points: &[SurveyPoint],
    at: &[Option<TrackPoint>],
    _strips: &[StripPositioning],
) -> Option<Rigid> {
    let pairs: Vec<((f64, f64), (f64, f64))> = points
        .iter()
        .zip(at)
        .filter_map(|(p, a)| a.map(|a| ((p.x_m, p.y_m), (a.x_m, a.y_m))))
        .collect();
    if pairs.len() < 3 {
        return None;
    }
    let n = pairs.len() as f64;
    let (px, py) = pairs
        .iter()
        .fold((0.0, 0.0), |s, (p, _)| (s.0 + p.0, s.1 + p.1));
    let (qx, qy) = pairs
        .iter()
        .fold((0.0, 0.0), |s, (_, q)| (s.0 + q.0, s.1 + q.1));
    let (px, py, qx, qy) = (px / n, py / n, qx / n, qy / n);
    let best = [false, true]
        .into_iter()
        .map(|mirror| {
            let (mut sc, mut ss) = (0.0, 0.0);
            for ((x, y), (u, v)) in &pairs {
                let mut dx = x - px;
                if mirror {
                    dx = -dx;
                }
                let (dy, du, dv) = (y - py, u - qx, v - qy);
                sc += dx * du + dy * dv;
                ss += dx * dv - dy * du;
            }
            let th = ss.atan2(sc);
            let mut r = Rigid {
                cos: th.cos(),
                sin: th.sin(),
                mirror,
                px,
                py,
                qx,
                qy,
                rms_m: 0.0,
            };
            let sq: f64 = pairs
                .iter()
                .map(|((x, y), (u, v))| {
                    let (a, b) = r.apply(*x, *y);
                    (a - u).powi(2) + (b - v).powi(2)
                })
                .sum();
            r.rms_m = (sq / n).sqrt();
            r
        })
        .min_by(|a, b| a.rms_m.total_cmp(&b.rms_m))?;
    Some(best)
}
