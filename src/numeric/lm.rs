//! One Levenberg–Marquardt solver for every least-squares fit in the core: the calibration's
//! geometric refinement, the dipole fit of a target and the fit of a turn's shape.
//!
//! The problem and the solver are apart (argmin's `CostFunction`/`Jacobian` split): a problem
//! says what its cost and normal equations are at a point and which points are admissible; the
//! solver owns the damping schedule and says why it stopped ([`Stop`]).

use nalgebra::{DMatrix, DVector};

/// JᵀJ and Jᵀr at a point, with r the residuals and J = ∂r/∂p.
#[derive(Clone, Debug, PartialEq)]
pub struct NormalEquations {
    pub jtj: DMatrix<f64>,
    pub jtr: DVector<f64>,
}

/// A least-squares problem in `p`.
pub trait LeastSquares {
    /// The cost to lower at `p`: the sum of squared residuals or any increasing function of it
    /// (the RMS). `None` or a non-finite value where `p` is not admissible.
    fn cost(&self, p: &[f64]) -> Option<f64>;

    /// JᵀJ and Jᵀr at `p`; `None` where they cannot be formed (the solver stops there).
    fn normal_equations(&self, p: &[f64]) -> Option<NormalEquations>;

    /// Maps a trial point into the admissible set (a depth range, a positive duration).
    fn project(&self, _p: &mut [f64]) {}

    /// A parameter held where it starts (unobservable, or deliberately not fitted).
    fn frozen(&self, _k: usize) -> bool {
        false
    }
}

/// The damping schedule and the limits of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LmOptions {
    pub max_iterations: usize,
    /// Trial steps per iteration, each with ten times the damping of the last, before giving up.
    pub tries_per_iteration: usize,
    pub lambda_start: f64,
    pub lambda_min: f64,
    /// Marquardt scaling a_pp += λ·max(d_pp, floor) + floor: the floor keeps a parameter the
    /// data do not see where it is instead of letting it run off.
    pub damping_floor: f64,
    /// Stop once an accepted step lowers the cost by less than this share of it.
    pub relative_tolerance: f64,
}

impl Default for LmOptions {
    fn default() -> Self {
        LmOptions {
            max_iterations: 50,
            tries_per_iteration: 10,
            lambda_start: 1e-3,
            lambda_min: 1e-9,
            damping_floor: 0.0,
            relative_tolerance: 1e-10,
        }
    }
}

const LAMBDA_UP: f64 = 10.0;
const LAMBDA_DOWN: f64 = 0.3;

/// Why the solver stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// An accepted step lowered the cost by less than the relative tolerance.
    Converged,
    /// No trial step of any damping lowered the cost: a minimum to the precision of the
    /// arithmetic, or a point the problem's steps cannot leave.
    NoDescent,
    /// The iteration limit was reached while the cost still fell.
    MaxIterations,
    /// The cost or the normal equations could not be formed (at the start, or on the way).
    NotFormed,
}

/// Where the solver ended.
#[derive(Clone, Debug, PartialEq)]
pub struct LmOutcome {
    pub params: Vec<f64>,
    pub start_cost: f64,
    pub cost: f64,
    /// Iterations begun (each forms the normal equations once).
    pub iterations: usize,
    pub stop: Stop,
}

/// Lowers `problem`'s cost from `start` (projected first). The result is never worse than the
/// projected start: a step is taken only when it lowers the cost.
pub fn minimize<P: LeastSquares + ?Sized>(
    problem: &P,
    start: &[f64],
    options: &LmOptions,
) -> LmOutcome {
    let mut p = start.to_vec();
    problem.project(&mut p);
    let start_cost = problem.cost(&p).unwrap_or(f64::NAN);
    let mut outcome = LmOutcome {
        params: p,
        start_cost,
        cost: start_cost,
        iterations: 0,
        stop: Stop::NotFormed,
    };
    if !start_cost.is_finite() {
        return outcome;
    }
    let mut lambda = options.lambda_start;
    outcome.stop = Stop::MaxIterations;
    for _ in 0..options.max_iterations {
        if outcome.cost == 0.0 {
            // Nothing left to lower: an exact fit.
            outcome.stop = Stop::Converged;
            return outcome;
        }
        outcome.iterations += 1;
        let Some(normal) = problem.normal_equations(&outcome.params) else {
            outcome.stop = Stop::NotFormed;
            return outcome;
        };
        match descend(problem, &normal, &mut outcome, &mut lambda, options) {
            Some(gain) if gain >= options.relative_tolerance => {}
            Some(_) => {
                outcome.stop = Stop::Converged;
                return outcome;
            }
            None => {
                outcome.stop = Stop::NoDescent;
                return outcome;
            }
        }
    }
    outcome
}

/// Tries steps of rising damping until one lowers the cost; takes it and returns its relative
/// gain, or `None` when none did.
fn descend<P: LeastSquares + ?Sized>(
    problem: &P,
    normal: &NormalEquations,
    at: &mut LmOutcome,
    lambda: &mut f64,
    options: &LmOptions,
) -> Option<f64> {
    for _ in 0..options.tries_per_iteration {
        let Some(step) = damped_step(problem, normal, *lambda, options.damping_floor) else {
            *lambda *= LAMBDA_UP;
            continue;
        };
        let mut trial: Vec<f64> = at
            .params
            .iter()
            .zip(step.iter())
            .map(|(a, b)| a + b)
            .collect();
        problem.project(&mut trial);
        match problem.cost(&trial) {
            Some(c) if c.is_finite() && c < at.cost => {
                let gain = (at.cost - c) / at.cost.max(1e-300);
                at.params = trial;
                at.cost = c;
                *lambda = (*lambda * LAMBDA_DOWN).max(options.lambda_min);
                return Some(gain);
            }
            _ => *lambda *= LAMBDA_UP,
        }
    }
    None
}

/// Solves (JᵀJ + λ D) δ = −Jᵀr, frozen parameters held at δ = 0.
fn damped_step<P: LeastSquares + ?Sized>(
    problem: &P,
    normal: &NormalEquations,
    lambda: f64,
    floor: f64,
) -> Option<DVector<f64>> {
    let n = normal.jtr.len();
    let mut a = normal.jtj.clone();
    let mut rhs = -&normal.jtr;
    for k in 0..n {
        a[(k, k)] += lambda * normal.jtj[(k, k)].max(floor) + floor;
    }
    for k in (0..n).filter(|&k| problem.frozen(k)) {
        a.row_mut(k).fill(0.0);
        a.column_mut(k).fill(0.0);
        a[(k, k)] = 1.0;
        rhs[k] = 0.0;
    }
    let step = match a.clone().cholesky() {
        Some(c) => c.solve(&rhs),
        None => a.lu().solve(&rhs)?,
    };
    step.iter().all(|x| x.is_finite()).then_some(step)
}

/// The parameters' covariance at a solution `p`: s²·(JᵀJ)⁻¹ with s² = cost/(n − k), the
/// residuals' variance left after `n_residuals` residuals fitted `k` parameters in all (the
/// problem's own and any solved linearly inside it). `None` when JᵀJ is singular, the problem's
/// cost is not a plain sum of squares' worth of residuals, or nothing is left over.
pub fn covariance<P: LeastSquares + ?Sized>(
    problem: &P,
    p: &[f64],
    n_residuals: usize,
    k: usize,
) -> Option<DMatrix<f64>> {
    if n_residuals <= k {
        return None;
    }
    let ssr = problem.cost(p)?;
    let ne = problem.normal_equations(p)?;
    let inv = ne.jtj.try_inverse()?;
    let s2 = ssr / (n_residuals - k) as f64;
    let cov = inv * s2;
    cov.iter().all(|v| v.is_finite()).then_some(cov)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// y = a·exp(b·t) sampled with a small deterministic ripple.
    struct Exponential {
        t: Vec<f64>,
        y: Vec<f64>,
        freeze_b: bool,
    }

    impl Exponential {
        fn new(a: f64, b: f64) -> Self {
            let t: Vec<f64> = (0..40).map(|i| i as f64 * 0.05).collect();
            // A small ripple, so the minimum is not an exact zero.
            let y = t
                .iter()
                .enumerate()
                .map(|(i, t)| a * (b * t).exp() + 1e-4 * ((i as f64) * 2.1).sin())
                .collect();
            Exponential {
                t,
                y,
                freeze_b: false,
            }
        }
    }

    impl LeastSquares for Exponential {
        fn cost(&self, p: &[f64]) -> Option<f64> {
            let ss = self
                .t
                .iter()
                .zip(&self.y)
                .map(|(t, y)| (p[0] * (p[1] * t).exp() - y).powi(2))
                .sum();
            Some(ss)
        }

        fn normal_equations(&self, p: &[f64]) -> Option<NormalEquations> {
            let mut jtj = DMatrix::zeros(2, 2);
            let mut jtr = DVector::zeros(2);
            for (t, y) in self.t.iter().zip(&self.y) {
                let e = (p[1] * t).exp();
                let r = p[0] * e - y;
                let j = [e, p[0] * t * e];
                for a in 0..2 {
                    jtr[a] += j[a] * r;
                    for b in 0..2 {
                        jtj[(a, b)] += j[a] * j[b];
                    }
                }
            }
            Some(NormalEquations { jtj, jtr })
        }

        fn project(&self, p: &mut [f64]) {
            p[0] = p[0].max(0.0);
        }

        fn frozen(&self, k: usize) -> bool {
            self.freeze_b && k == 1
        }
    }

    #[test]
    fn recovers_a_known_exponential() {
        let problem = Exponential::new(2.5, -1.3);
        let out = minimize(&problem, &[1.0, 0.0], &LmOptions::default());
        // At the minimum either the last gain was tiny or no step lowered the cost further.
        assert!(
            matches!(out.stop, Stop::Converged | Stop::NoDescent),
            "{out:?}"
        );
        assert!((out.params[0] - 2.5).abs() < 1e-4, "{out:?}");
        assert!((out.params[1] + 1.3).abs() < 1e-4, "{out:?}");
        assert!(out.cost < 1e-6 && out.cost < out.start_cost);
    }

    #[test]
    fn a_frozen_parameter_stays_put() {
        let mut problem = Exponential::new(2.5, -1.3);
        problem.freeze_b = true;
        let out = minimize(&problem, &[1.0, -1.3], &LmOptions::default());
        assert_eq!(out.params[1], -1.3);
        assert!((out.params[0] - 2.5).abs() < 1e-4, "{out:?}");
    }

    #[test]
    fn the_start_is_projected_and_never_worsened() {
        let problem = Exponential::new(2.5, -1.3);
        let options = LmOptions {
            max_iterations: 1,
            ..LmOptions::default()
        };
        let out = minimize(&problem, &[-4.0, 0.0], &options);
        assert!(out.params[0] >= 0.0);
        assert!(out.cost <= out.start_cost);
        assert_eq!(out.iterations, 1);
    }

    #[test]
    fn a_start_without_a_cost_is_not_formed() {
        struct Nowhere;
        impl LeastSquares for Nowhere {
            fn cost(&self, _p: &[f64]) -> Option<f64> {
                None
            }
            fn normal_equations(&self, _p: &[f64]) -> Option<NormalEquations> {
                None
            }
        }
        let out = minimize(&Nowhere, &[1.0], &LmOptions::default());
        assert_eq!(out.stop, Stop::NotFormed);
        assert_eq!(out.iterations, 0);
    }
}
