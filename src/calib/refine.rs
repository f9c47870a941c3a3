//! Geometric refinement: Levenberg–Marquardt on the magnitude residual |L (u − c ü − u₀)| − 1.
//!
//! Started from the algebraic fit, in the unit frame of the moments. L is symmetric (six
//! parameters: the least-rotation correction), u₀ the centre, and c the dynamic smear (s²),
//! which is estimated only when the caller gives second derivatives.

use super::parallel::map_ranges;
use crate::numeric::lm::{LeastSquares, LmOptions, NormalEquations, Stop, minimize};
use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, SVector, Vector3};

/// Points of a spin in the unit frame, with their second derivatives when dynamics are on.
pub struct RefineInput<'a> {
    pub u: &'a [[f64; 3]],
    /// ü in unit-frame units per s², one per point (same length as `u`), or empty.
    pub u_dd: &'a [[f64; 3]],
}

/// A correction in the unit frame: |L (u − c ü − u₀)| = 1 on the sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnitModel {
    pub l: Matrix3<f64>,
    pub u0: Vector3<f64>,
    pub smear_s2: f64,
}

/// What the refinement did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefineOutcome {
    pub model: UnitModel,
    pub rms_before: f64,
    pub rms_after: f64,
    pub iterations: usize,
    /// Why the solver stopped.
    pub stop: Stop,
}

const NP: usize = 10;

impl UnitModel {
    fn params(&self) -> [f64; NP] {
        let l = &self.l;
        [
            l[(0, 0)],
            l[(1, 1)],
            l[(2, 2)],
            l[(0, 1)],
            l[(0, 2)],
            l[(1, 2)],
            self.u0[0],
            self.u0[1],
            self.u0[2],
            self.smear_s2,
        ]
    }

    fn from_params(p: &[f64]) -> Self {
        UnitModel {
            l: Matrix3::new(p[0], p[3], p[4], p[3], p[1], p[5], p[4], p[5], p[2]),
            u0: Vector3::new(p[6], p[7], p[8]),
            smear_s2: p[9],
        }
    }

    /// Residual |L (u − c ü − u₀)| − 1 of one point.
    #[inline]
    pub fn residual(&self, u: [f64; 3], u_dd: Option<[f64; 3]>) -> f64 {
        let w = self.centred(u, u_dd);
        (self.l * w).norm() - 1.0
    }

    #[inline]
    fn centred(&self, u: [f64; 3], u_dd: Option<[f64; 3]>) -> Vector3<f64> {
        let mut w = Vector3::new(u[0] - self.u0[0], u[1] - self.u0[1], u[2] - self.u0[2]);
        if let Some(a) = u_dd {
            w -= Vector3::new(a[0], a[1], a[2]) * self.smear_s2;
        }
        w
    }
}

/// The refinement works on at most this many points (runs thinned through the spin).
pub const MAX_REFINE_POINTS: usize = 200_000;

/// Points per core below which a pass of the refinement stays on one thread.
const POINTS_PER_THREAD: usize = 50_000;

fn rms(model: &UnitModel, input: &RefineInput) -> f64 {
    let n = input.u.len().max(1);
    let ss: f64 = map_ranges(input.u.len(), POINTS_PER_THREAD, |r| {
        r.map(|i| {
            model
                .residual(input.u[i], input.u_dd.get(i).copied())
                .powi(2)
        })
        .sum::<f64>()
    })
    .into_iter()
    .sum();
    (ss / n as f64).sqrt()
}

type Normal = (SMatrix<f64, NP, NP>, SVector<f64, NP>);

/// Accumulates JᵀJ and Jᵀr over all points, on all cores.
fn normal_equations(model: &UnitModel, input: &RefineInput, with_smear: bool) -> Normal {
    let shares = map_ranges(input.u.len(), POINTS_PER_THREAD, |r| {
        normal_equations_of(model, input, with_smear, r)
    });
    let mut jtj = SMatrix::<f64, NP, NP>::zeros();
    let mut jtr = SVector::<f64, NP>::zeros();
    for (a, b) in shares {
        jtj += a;
        jtr += b;
    }
    for p in 0..NP {
        for q in 0..p {
            jtj[(p, q)] = jtj[(q, p)];
        }
    }
    (jtj, jtr)
}

/// JᵀJ (upper triangle) and Jᵀr of the points in `range`.
fn normal_equations_of(
    model: &UnitModel,
    input: &RefineInput,
    with_smear: bool,
    range: std::ops::Range<usize>,
) -> Normal {
    let mut jtj = SMatrix::<f64, NP, NP>::zeros();
    let mut jtr = SVector::<f64, NP>::zeros();
    for i in range {
        let u = input.u[i];
        let dd = input.u_dd.get(i).copied();
        let w = model.centred(u, dd);
        let y = model.l * w;
        let n = y.norm();
        if n <= 0.0 {
            continue;
        }
        let r = n - 1.0;
        let g = y / n; // dr/dy
        let ly = model.l * g; // L symmetric: dr/dw = Lᵀ g
        let mut j = [0.0; NP];
        j[0] = g[0] * w[0];
        j[1] = g[1] * w[1];
        j[2] = g[2] * w[2];
        j[3] = g[0] * w[1] + g[1] * w[0];
        j[4] = g[0] * w[2] + g[2] * w[0];
        j[5] = g[1] * w[2] + g[2] * w[1];
        j[6] = -ly[0];
        j[7] = -ly[1];
        j[8] = -ly[2];
        if with_smear && let Some(a) = dd {
            j[9] = -(ly[0] * a[0] + ly[1] * a[1] + ly[2] * a[2]);
        }
        for p in 0..NP {
            jtr[p] += j[p] * r;
            for q in p..NP {
                jtj[(p, q)] += j[p] * j[q];
            }
        }
    }
    (jtj, jtr)
}

/// The refinement as a least-squares problem for the shared solver: the cost is the RMS of
/// the residuals, and the smear (parameter 9) is frozen when there are no second derivatives.
struct Refinement<'a> {
    input: &'a RefineInput<'a>,
    with_smear: bool,
}

impl LeastSquares for Refinement<'_> {
    fn cost(&self, p: &[f64]) -> Option<f64> {
        Some(rms(&UnitModel::from_params(p), self.input))
    }

    fn normal_equations(&self, p: &[f64]) -> Option<NormalEquations> {
        let (jtj, jtr) = normal_equations(&UnitModel::from_params(p), self.input, self.with_smear);
        Some(NormalEquations {
            jtj: DMatrix::from_column_slice(NP, NP, jtj.as_slice()),
            jtr: DVector::from_column_slice(jtr.as_slice()),
        })
    }

    fn frozen(&self, k: usize) -> bool {
        k == SMEAR && !self.with_smear
    }
}

/// Index of the smear among the parameters.
const SMEAR: usize = 9;

/// The refinement's damping: Marquardt scaling with a floor so an unobservable parameter
/// stays put, and a stop once a step gains less than 1e-10 of the RMS.
fn lm_options(max_iterations: usize) -> LmOptions {
    LmOptions {
        max_iterations,
        tries_per_iteration: 10,
        lambda_start: 1e-3,
        lambda_min: 1e-12,
        damping_floor: 1e-30,
        relative_tolerance: 1e-10,
    }
}

/// Refines `start` by Levenberg–Marquardt; keeps the start if nothing lowers the residual.
pub fn refine(start: UnitModel, input: &RefineInput, max_iterations: usize) -> RefineOutcome {
    let with_smear = !input.u_dd.is_empty();
    let mut start = start;
    if !with_smear {
        start.smear_s2 = 0.0;
    }
    let problem = Refinement { input, with_smear };
    let out = minimize(&problem, &start.params(), &lm_options(max_iterations));
    RefineOutcome {
        model: UnitModel::from_params(&out.params),
        rms_before: out.start_cost,
        rms_after: out.cost,
        iterations: out.iterations,
        stop: out.stop,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A symmetric correction and a centre, and points u with |L (u − c ü − u₀)| = 1 exactly.
    fn known_spin(smear_s2: f64) -> (UnitModel, Vec<[f64; 3]>, Vec<[f64; 3]>) {
        let l = Matrix3::new(1.05, 0.02, -0.01, 0.02, 0.97, 0.03, -0.01, 0.03, 1.01);
        let truth = UnitModel {
            l,
            u0: Vector3::new(0.03, -0.02, 0.01),
            smear_s2,
        };
        let l_inv = l.try_inverse().unwrap();
        let n = 4000;
        let (mut u, mut u_dd) = (Vec::new(), Vec::new());
        for i in 0..n {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let (r, phi) = ((1.0 - z * z).sqrt(), i as f64 * 2.4);
            let dd = Vector3::new((i as f64 * 0.7).sin(), (i as f64 * 1.3).cos(), 0.5);
            let p =
                l_inv * Vector3::new(r * phi.cos(), r * phi.sin(), z) + truth.u0 + dd * smear_s2;
            u.push([p[0], p[1], p[2]]);
            u_dd.push([dd[0], dd[1], dd[2]]);
        }
        (truth, u, u_dd)
    }

    fn sphere() -> UnitModel {
        UnitModel {
            l: Matrix3::identity(),
            u0: Vector3::zeros(),
            smear_s2: 0.0,
        }
    }

    #[test]
    fn recovers_a_known_correction_with_the_smear_frozen() {
        let (truth, u, _) = known_spin(0.0);
        let input = RefineInput { u: &u, u_dd: &[] };
        let mut start = sphere();
        start.smear_s2 = 0.5; // No second derivatives: the smear is held at zero.
        let out = refine(start, &input, 50);
        assert!(
            matches!(out.stop, Stop::Converged | Stop::NoDescent),
            "{out:?}"
        );
        assert!(
            out.rms_after < 1e-9 && out.rms_after < out.rms_before,
            "{out:?}"
        );
        assert!((out.model.l - truth.l).abs().max() < 1e-7, "{out:?}");
        assert!((out.model.u0 - truth.u0).abs().max() < 1e-7, "{out:?}");
        assert_eq!(out.model.smear_s2, 0.0);
    }

    #[test]
    fn recovers_a_known_smear() {
        let (truth, u, u_dd) = known_spin(0.002);
        let input = RefineInput { u: &u, u_dd: &u_dd };
        let out = refine(sphere(), &input, 50);
        assert!(out.rms_after < 1e-9, "{out:?}");
        assert!((out.model.smear_s2 - 0.002).abs() < 1e-8, "{out:?}");
        assert!((out.model.l - truth.l).abs().max() < 1e-7, "{out:?}");
    }
}
