//! Turn fitting: a turn's start and duration by least squares of its progress to the
//! minimum-jerk shape, on the shared Levenberg–Marquardt solver.

use crate::numeric::{LeastSquares, LmOptions, NormalEquations, Stop, min_jerk, minimize};
use nalgebra::{DMatrix, DVector};

/// The parameters, in order: the turn's start (s), its duration (s), an offset of the progress
/// (the slow hand wobble under the turn) and a slope of it, per s.
const START: usize = 0;
const DURATION: usize = 1;
const SLOPE: usize = 3;
const PARAMS: usize = 4;

/// The shortest duration a trial may take, s: the shape is undefined at zero.
const MIN_DURATION_S: f64 = 1e-3;

/// At most this many points: a turn has no detail finer than that, and kHz rates stay cheap.
const MAX_POINTS: usize = 400;

/// The turn fit's damping schedule and limits (as before the shared solver: Marquardt's
/// (1 + λ) scaling of the diagonal, no floor).
const OPTIONS: LmOptions = LmOptions {
    max_iterations: 30,
    tries_per_iteration: 8,
    lambda_start: 1e-3,
    lambda_min: 1e-9,
    damping_floor: 0.0,
    relative_tolerance: 1e-12,
};

/// A turn's progress samples `(t s, progress)` against the shape: the progress rises from 0 to
/// 1 (`rising`) or falls from 1 to 0 over the turn.
struct TurnShape {
    points: Vec<(f64, f64)>,
    /// The window's middle time, s: the slope's origin.
    centre_s: f64,
    rising: bool,
    /// Forward-difference steps of the Jacobian, one per parameter.
    steps: [f64; PARAMS],
}

impl TurnShape {
    fn model(&self, p: &[f64], t: f64) -> f64 {
        let g = min_jerk((t - p[START]) / p[DURATION]);
        (if self.rising { g } else { 1.0 - g }) + p[2] + p[SLOPE] * (t - self.centre_s)
    }

    /// ∂model/∂p at `t` by forward differences.
    fn gradient(&self, p: &[f64], t: f64) -> [f64; PARAMS] {
        let at = self.model(p, t);
        let mut j = [0.0; PARAMS];
        for (k, jk) in j.iter_mut().enumerate() {
            let mut q = [p[0], p[1], p[2], p[3]];
            q[k] += self.steps[k];
            *jk = (self.model(&q, t) - at) / self.steps[k];
        }
        j
    }
}

impl LeastSquares for TurnShape {
    fn cost(&self, p: &[f64]) -> Option<f64> {
        Some(
            self.points
                .iter()
                .map(|&(t, v)| (v - self.model(p, t)).powi(2))
                .sum(),
        )
    }

    fn normal_equations(&self, p: &[f64]) -> Option<NormalEquations> {
        let mut jtj = DMatrix::zeros(PARAMS, PARAMS);
        let mut jtr = DVector::zeros(PARAMS);
        for &(t, v) in &self.points {
            // The solver's residual is model − data, so J = ∂model/∂p.
            let r = self.model(p, t) - v;
            let j = self.gradient(p, t);
            for a in 0..PARAMS {
                jtr[a] += j[a] * r;
                for b in 0..PARAMS {
                    jtj[(a, b)] += j[a] * j[b];
                }
            }
        }
        Some(NormalEquations { jtj, jtr })
    }

    fn project(&self, p: &mut [f64]) {
        p[DURATION] = p[DURATION].max(MIN_DURATION_S);
    }

    /// The slope stays at 0: free, it trades against the duration and biases both ends
    /// (measured on the simulator: 3.5 samples at 250 Hz); the offset alone helps.
    fn frozen(&self, k: usize) -> bool {
        k == SLOPE
    }
}

/// Refines a turn's start `ts` and duration `tt` by least squares of its progress `f` to the
/// turn's shape plus an offset, over the samples `a..b`. `rising`: the progress goes from scan
/// (0) to idle (1).
pub(super) fn fit_turn(
    times: &[f64],
    f: &dyn Fn(usize) -> f64,
    a: usize,
    b: usize,
    ts: f64,
    tt: f64,
    rising: bool,
) -> Option<(f64, f64)> {
    if b <= a + 8 || tt.is_nan() || tt <= 0.0 {
        return None;
    }
    let stride = ((b - a) / MAX_POINTS).max(1);
    let problem = TurnShape {
        points: (a..b).step_by(stride).map(|i| (times[i], f(i))).collect(),
        centre_s: 0.5 * (times[a] + times[b - 1]),
        rising,
        steps: [1e-4 * tt, 1e-4 * tt, 1e-6, 1e-6],
    };
    let out = minimize(&problem, &[ts, tt, 0.0, 0.0], &OPTIONS);
    let (start, duration) = (out.params[START], out.params[DURATION]);
    // A converged fit is taken as it is. One that ran out of iterations or of steps, and
    // wandered far from the crossings' estimate, is not trusted.
    let near_estimate = (start - ts).abs() < 0.5 * tt && (duration / tt - 1.0).abs() < 0.5;
    (out.stop == Stop::Converged || near_estimate).then_some((start, duration))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A falling turn starting at 1.0 s and lasting 0.8 s, over a 0.02 offset, at 100 Hz.
    fn falling_turn() -> (Vec<f64>, Vec<f64>) {
        let times: Vec<f64> = (0..250).map(|i| i as f64 * 0.01).collect();
        let progress = times
            .iter()
            .map(|t| 1.0 - min_jerk((t - 1.0) / 0.8) + 0.02)
            .collect();
        (times, progress)
    }

    #[test]
    fn recovers_a_known_turn() {
        let (times, progress) = falling_turn();
        let f = |i: usize| progress[i];
        let (ts, tt) = fit_turn(&times, &f, 0, times.len(), 0.9, 0.9, false).unwrap();
        assert!((ts - 1.0).abs() < 1e-6, "{ts}");
        assert!((tt - 0.8).abs() < 1e-6, "{tt}");
    }

    #[test]
    fn too_few_samples_or_no_duration_give_no_fit() {
        let (times, progress) = falling_turn();
        let f = |i: usize| progress[i];
        assert_eq!(fit_turn(&times, &f, 0, 8, 0.9, 0.9, false), None);
        assert_eq!(fit_turn(&times, &f, 0, 250, 0.9, 0.0, false), None);
        assert_eq!(fit_turn(&times, &f, 0, 250, 0.9, f64::NAN, false), None);
    }
}
