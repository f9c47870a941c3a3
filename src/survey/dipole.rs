//! The point dipole: forward model of its total-field anomaly and a Levenberg–Marquardt fit.
//!
//! Coordinates: x and y on the survey plane (the sensor's height), z up; a dipole at depth d
//! sits at (x0, y0, −d). The Earth field's unit vector, from inclination I (positive down) and
//! declination D (from the grid's +y axis towards +x), is F̂ = (cos I sin D, cos I cos D, −sin I).
//! The total-field anomaly a total-field sensor sees is ΔT ≈ F̂·B_dipole.

use crate::numeric::{LeastSquares, LmOptions, NormalEquations, Stop, covariance, minimize};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// μ0/4π in nT·m³/(A·m²).
pub const MU0_4PI_NT: f64 = 100.0;

/// Direction of the Earth field over the survey.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FieldDirection {
    pub inclination_deg: f64,
    /// From the grid's +y axis (strip direction) towards +x.
    pub declination_deg: f64,
}

impl Default for FieldDirection {
    /// The default site's field (mid-latitude northern hemisphere), strips walked north.
    fn default() -> Self {
        FieldDirection {
            inclination_deg: crate::calib::field::DEFAULT_INCLINATION_DEG,
            declination_deg: crate::calib::field::DEFAULT_DECLINATION_DEG,
        }
    }
}

impl FieldDirection {
    pub fn unit(&self) -> [f64; 3] {
        let (i, d) = (
            self.inclination_deg.to_radians(),
            self.declination_deg.to_radians(),
        );
        [i.cos() * d.sin(), i.cos() * d.cos(), -i.sin()]
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Field of a dipole of moment `m` (A·m²) at offset `r` (m, from dipole to sensor), nT.
pub fn dipole_field_nt(m: [f64; 3], r: [f64; 3]) -> [f64; 3] {
    let r2 = dot(r, r);
    if r2 <= 0.0 {
        return [0.0; 3];
    }
    let rn = r2.sqrt();
    let r3 = r2 * rn;
    let mr = dot(m, r) / r2;
    [
        MU0_4PI_NT * (3.0 * mr * r[0] - m[0]) / r3,
        MU0_4PI_NT * (3.0 * mr * r[1] - m[1]) / r3,
        MU0_4PI_NT * (3.0 * mr * r[2] - m[2]) / r3,
    ]
}

/// A point dipole below the survey plane.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dipole {
    pub x_m: f64,
    pub y_m: f64,
    /// Below the sensor plane, m (positive).
    pub depth_m: f64,
    /// Moment vector, A·m².
    pub moment_am2: [f64; 3],
}

impl Dipole {
    /// An induced dipole: moment `moment_am2` along the Earth field.
    pub fn induced(x_m: f64, y_m: f64, depth_m: f64, moment_am2: f64, f: FieldDirection) -> Self {
        let u = f.unit();
        Dipole {
            x_m,
            y_m,
            depth_m,
            moment_am2: [u[0] * moment_am2, u[1] * moment_am2, u[2] * moment_am2],
        }
    }

    /// Total-field anomaly at (x, y) on the sensor plane, nT.
    pub fn anomaly_nt(&self, x: f64, y: f64, f: FieldDirection) -> f64 {
        let r = [x - self.x_m, y - self.y_m, self.depth_m];
        dot(f.unit(), dipole_field_nt(self.moment_am2, r))
    }

    pub fn moment_magnitude_am2(&self) -> f64 {
        crate::sample::norm3(self.moment_am2)
    }
}

/// How the moment is modelled in a fit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum MomentModel {
    /// Along the Earth field (induced magnetisation): one unknown.
    #[default]
    Induced,
    /// Any direction (remanence): three unknowns.
    Free,
}

/// The result of a fit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DipoleFit {
    pub dipole: Dipole,
    /// Constant background, nT.
    pub offset_nt: f64,
    /// Coefficient of determination over the fitted points.
    pub r2: f64,
    /// RMS residual, nT.
    pub rms_nt: f64,
    pub iterations: usize,
    /// 1-σ uncertainty of x, y and depth from the fit, m: s²(JᵀJ)⁻¹ at the solution (NaN when
    /// it cannot be formed).
    #[serde(default = "nan3")]
    pub sigma_m: [f64; 3],
    /// The depth ended on one of its limits: the data do not resolve it.
    #[serde(default)]
    pub depth_at_limit: bool,
}

fn nan3() -> [f64; 3] {
    [f64::NAN; 3]
}

/// Basis anomalies of unit moments at the points, plus a constant column.
fn design(
    pts: &[(f64, f64, f64)],
    p: [f64; 3],
    f: FieldDirection,
    model: MomentModel,
) -> DMatrix<f64> {
    let u = f.unit();
    let moments: Vec<[f64; 3]> = match model {
        MomentModel::Induced => vec![u],
        MomentModel::Free => vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    };
    let cols = moments.len() + 1;
    DMatrix::from_fn(pts.len(), cols, |i, c| {
        if c == cols - 1 {
            return 1.0;
        }
        let (x, y, _) = pts[i];
        dot(u, dipole_field_nt(moments[c], [x - p[0], y - p[1], p[2]]))
    })
}

/// Best linear coefficients for position `p` and the residual vector.
fn linear_solve(
    pts: &[(f64, f64, f64)],
    p: [f64; 3],
    f: FieldDirection,
    model: MomentModel,
) -> Option<(DVector<f64>, DVector<f64>)> {
    let a = design(pts, p, f, model);
    let b = DVector::from_iterator(pts.len(), pts.iter().map(|q| q.2));
    let coef = a.clone().svd(true, true).solve(&b, 1e-12).ok()?;
    let res = b - &a * &coef;
    Some((coef, res))
}

/// The dipole fit's damping schedule and limits: Marquardt scaling with a small floor, so a
/// direction the points hardly see still has a damped step.
const OPTIONS: LmOptions = LmOptions {
    max_iterations: 60,
    tries_per_iteration: 10,
    lambda_start: 1e-2,
    lambda_min: 1e-9,
    damping_floor: 1e-12,
    relative_tolerance: 1e-10,
};

/// The dipole's position (x, y, depth) as a least-squares problem: at each position the moment
/// and the offset are solved linearly (variable projection), the residual is what they leave.
struct DipolePosition<'a> {
    pts: &'a [(f64, f64, f64)],
    field: FieldDirection,
    model: MomentModel,
    depth_limits_m: (f64, f64),
}

impl DipolePosition<'_> {
    /// Residuals data − model at `p`, the moment and offset solved for.
    fn residuals(&self, p: [f64; 3]) -> Option<DVector<f64>> {
        linear_solve(self.pts, p, self.field, self.model).map(|(_, res)| res)
    }
}

fn position(p: &[f64]) -> [f64; 3] {
    [p[0], p[1], p[2]]
}

impl LeastSquares for DipolePosition<'_> {
    fn cost(&self, p: &[f64]) -> Option<f64> {
        Some(self.residuals(position(p))?.norm_squared())
    }

    /// J by forward differences of the residuals r = data − model (the sign of r and J flip
    /// together, so Jᵀr is the solver's).
    fn normal_equations(&self, p: &[f64]) -> Option<NormalEquations> {
        let p = position(p);
        let res = self.residuals(p)?;
        let h = 1e-4 * (1.0 + p[2].abs());
        let mut jac = DMatrix::zeros(self.pts.len(), 3);
        for k in 0..3 {
            let mut q = p;
            q[k] += h;
            jac.set_column(k, &((self.residuals(q)? - &res) / h));
        }
        Some(NormalEquations {
            jtj: jac.transpose() * &jac,
            jtr: jac.transpose() * &res,
        })
    }

    fn project(&self, p: &mut [f64]) {
        p[2] = p[2].clamp(self.depth_limits_m.0, self.depth_limits_m.1);
    }
}

/// Fits a point dipole to points `(x, y, anomaly_nt)` from start position `start` (x, y, depth),
/// by Levenberg–Marquardt on the position with the moment and offset solved linearly at each
/// step (variable projection). Depth is kept within `depth_limits_m` (min, max).
pub fn fit_dipole(
    pts: &[(f64, f64, f64)],
    start: [f64; 3],
    f: FieldDirection,
    model: MomentModel,
    depth_limits_m: (f64, f64),
) -> Option<DipoleFit> {
    let n_lin = match model {
        MomentModel::Induced => 2,
        MomentModel::Free => 4,
    };
    if pts.len() < n_lin + 3 + 2 {
        return None;
    }
    let problem = DipolePosition {
        pts,
        field: f,
        model,
        depth_limits_m,
    };
    let out = minimize(&problem, &start, &OPTIONS);
    // A Jacobian that could not be formed on the way gives no fit; a start without a linear
    // solve gives none either (`finish` solves there again).
    if out.stop == Stop::NotFormed && out.iterations > 0 {
        return None;
    }
    let p = position(&out.params);
    let mut fit = finish(pts, p, f, model, out.iterations)?;
    if let Some(cov) = covariance(&problem, &p, pts.len(), 3 + n_lin) {
        fit.sigma_m = [cov[(0, 0)].sqrt(), cov[(1, 1)].sqrt(), cov[(2, 2)].sqrt()];
    }
    let (lo, hi) = depth_limits_m;
    fit.depth_at_limit = p[2] <= lo + 1e-3 * (hi - lo) || p[2] >= hi - 1e-3 * (hi - lo);
    Some(fit)
}

fn finish(
    pts: &[(f64, f64, f64)],
    p: [f64; 3],
    f: FieldDirection,
    model: MomentModel,
    iterations: usize,
) -> Option<DipoleFit> {
    let (coef, res) = linear_solve(pts, p, f, model)?;
    let u = f.unit();
    let moment = match model {
        MomentModel::Induced => [u[0] * coef[0], u[1] * coef[0], u[2] * coef[0]],
        MomentModel::Free => [coef[0], coef[1], coef[2]],
    };
    let offset_nt = coef[coef.len() - 1];
    let mean = pts.iter().map(|q| q.2).sum::<f64>() / pts.len() as f64;
    let ss_tot: f64 = pts.iter().map(|q| (q.2 - mean).powi(2)).sum();
    let ss_res = res.norm_squared();
    let r2 = if ss_tot > 0.0 {
        1.0 - ss_res / ss_tot
    } else {
        0.0
    };
    Some(DipoleFit {
        dipole: Dipole {
            x_m: p[0],
            y_m: p[1],
            depth_m: p[2],
            moment_am2: moment,
        },
        offset_nt,
        r2,
        rms_nt: (ss_res / pts.len() as f64).sqrt(),
        iterations,
        sigma_m: nan3(),
        depth_at_limit: false,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vertical_dipole_peak_is_textbook() {
        // A vertical field and a 1 A·m² dipole 1 m below: ΔT = 2·100·1/1³ = 200 nT right above.
        let f = FieldDirection {
            inclination_deg: 90.0,
            declination_deg: 0.0,
        };
        let d = Dipole::induced(0.0, 0.0, 1.0, 1.0, f);
        assert!((d.anomaly_nt(0.0, 0.0, f) - 200.0).abs() < 1e-9);
        // and changes sign at r = √2·d off axis... (3cos²θ − 1 = 0 at tan θ = √2)
        assert!(d.anomaly_nt(2f64.sqrt(), 0.0, f).abs() < 1e-9);
    }

    #[test]
    fn fit_recovers_a_known_dipole() {
        let f = FieldDirection::default();
        let truth = Dipole::induced(1.3, 2.2, 0.7, 1.5, f);
        let mut pts = Vec::new();
        for s in 0..9 {
            for k in 0..40 {
                let (x, y) = (s as f64 * 0.5 - 0.7, k as f64 * 0.1);
                pts.push((x, y, truth.anomaly_nt(x, y, f) + 3.0));
            }
        }
        for model in [MomentModel::Induced, MomentModel::Free] {
            let fit = fit_dipole(&pts, [1.0, 1.8, 0.4], f, model, (0.05, 5.0)).unwrap();
            assert!((fit.dipole.x_m - 1.3).abs() < 1e-3, "{fit:?}");
            assert!((fit.dipole.y_m - 2.2).abs() < 1e-3, "{fit:?}");
            assert!((fit.dipole.depth_m - 0.7).abs() < 1e-3, "{fit:?}");
            assert!(
                (fit.dipole.moment_magnitude_am2() - 1.5).abs() < 1e-2,
                "{fit:?}"
            );
            assert!((fit.offset_nt - 3.0).abs() < 1e-3);
            assert!(fit.r2 > 0.999999);
            assert!(!fit.depth_at_limit);
        }
    }

    /// σ from the fit matches the scatter of fits over noise draws (within a factor 1.5).
    #[test]
    fn sigma_matches_the_scatter_of_noisy_fits() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let f = FieldDirection::default();
        let truth = Dipole::induced(1.0, 2.0, 1.0, 1.0, f);
        let noise = Normal::new(0.0, 2.0).unwrap();
        let mut rng = rand::rngs::SmallRng::seed_from_u64(3);
        let (mut zs, mut sig) = (Vec::new(), Vec::new());
        for _ in 0..40 {
            let mut pts = Vec::new();
            for s in 0..9 {
                for k in 0..40 {
                    let (x, y) = (s as f64 * 0.5 - 1.0, k as f64 * 0.1);
                    pts.push((x, y, truth.anomaly_nt(x, y, f) + noise.sample(&mut rng)));
                }
            }
            let fit =
                fit_dipole(&pts, [1.1, 1.9, 0.8], f, MomentModel::Induced, (0.05, 5.0)).unwrap();
            zs.push(fit.dipole.depth_m);
            sig.push(fit.sigma_m[2]);
        }
        let mean = zs.iter().sum::<f64>() / zs.len() as f64;
        let sd =
            (zs.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / (zs.len() - 1) as f64).sqrt();
        let s = crate::numeric::median(&sig);
        assert!(s > sd / 1.5 && s < sd * 1.5, "σ {s} vs scatter {sd}");
    }

    #[test]
    fn a_depth_the_data_cannot_reach_is_flagged() {
        let f = FieldDirection::default();
        let truth = Dipole::induced(1.0, 2.0, 4.0, 50.0, f);
        let mut pts = Vec::new();
        for s in 0..5 {
            for k in 0..30 {
                let (x, y) = (s as f64 * 0.5, k as f64 * 0.1 + 0.5);
                pts.push((x, y, truth.anomaly_nt(x, y, f)));
            }
        }
        let fit = fit_dipole(&pts, [1.0, 2.0, 0.5], f, MomentModel::Induced, (0.05, 1.5)).unwrap();
        assert!(fit.depth_at_limit, "{fit:?}");
    }
}
