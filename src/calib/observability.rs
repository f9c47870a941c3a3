//! What the spin's directions determine: the conditioning of the ellipsoid fit's normal
//! equations, in the frame centred on the fitted centre and scaled to the unit sphere.
//!
//! Cell coverage counts where the spin went; it does not say whether those directions fix the
//! nine parameters of the ellipsoid. Three rotations about the sensor's three axes (three
//! orthogonal great circles) cover 18 % of the cells and determine it well; one rotation (a
//! plane), a cone, or two great circles leave a quadric that vanishes on every direction seen
//! (z², z(z − c), xy) and so leave the fit free along it.
//!
//! The measure: the smallest eigenvalue of N = mean of d dᵀ over the unit directions, with
//! d = (x², y², z², √2xy, √2xz, √2yz, x, y, z), relative to its value for directions spread
//! evenly over the whole sphere (2/15). A full spin scores about 1; which turn is missing is
//! the axis whose great circle, added, would raise that eigenvalue most.

use nalgebra::{SMatrix, SymmetricEigen};

/// λ_min of N for directions spread evenly over the sphere: E[x⁴] − E[x²y²] = 1/5 − 1/15.
const FULL_SPHERE_MIN_EIGEN: f64 = 2.0 / 15.0;

/// Below this share of a full sphere's smallest eigenvalue the fit is refused: the spin leaves a
/// direction of the ellipsoid undetermined. Measured on evenly spread directions (test
/// `verdicts_of_partial_spins`): a full sphere 1.0, three orthogonal great circles 0.63, one
/// hemisphere missing 0.017, a 60° cap 0.0005, two great circles and one plane 0 (noise
/// only). The bound sits a factor of 4 under the hemisphere and 8 over the 60° cap; the
/// simulator's 60 s hand spins score 0.3–0.8 (`tests/calib/acceptance.rs` prints them).
pub const REFUSE_BELOW: f64 = 0.004;
/// Below this (and above `REFUSE_BELOW`) the fit is accepted with a note: it extrapolates.
pub const NOTE_BELOW: f64 = 0.1;

/// Under this cell coverage, percent, an accepted fit is noted as extrapolating.
pub const FEW_CELLS_PCT: f64 = 70.0;

/// Samples of directions the measure is taken over (a thinned copy of a long recording).
pub const OBSERVABILITY_POINTS: usize = 20_000;

/// The sensor axes, for naming the turn that is missing.
const AXES: [&str; 3] = ["x", "y", "z"];

/// The normal matrix of the directions seen, summed.
#[derive(Clone, Debug, PartialEq)]
pub struct DirectionMoments {
    n: f64,
    sum: SMatrix<f64, 9, 9>,
}

impl Default for DirectionMoments {
    fn default() -> Self {
        DirectionMoments {
            n: 0.0,
            sum: SMatrix::zeros(),
        }
    }
}

/// What the directions determine, and what to do about it.
#[derive(Clone, Debug, PartialEq)]
pub struct Observability {
    /// λ_min of the directions' normal matrix over that of a full sphere (1 = full spin).
    pub ratio: f64,
    /// The turn that would determine the fit best, e.g. "about its y axis", "about its x or y
    /// axis".
    pub missing_turn: String,
}

impl Observability {
    /// True when the directions leave the ellipsoid undetermined.
    pub fn refused(&self) -> bool {
        self.ratio.is_nan() || self.ratio < REFUSE_BELOW
    }

    /// True when the fit is accepted but extrapolates.
    pub fn needs_note(&self) -> bool {
        !self.refused() && self.ratio < NOTE_BELOW
    }

    /// The note of an accepted fit that extrapolates; `coverage_pct` is the cell coverage.
    /// A fit from few cells is noted too, though its directions determine it (three turns).
    pub fn note(&self, coverage_pct: f64) -> Option<String> {
        (self.needs_note() || (!self.refused() && coverage_pct < FEW_CELLS_PCT)).then(|| {
            format!(
                "the directions seen determine the calibration only in part (observability {:.1} % of a full spin, {coverage_pct:.0} % of cells covered): the fit is accepted but extrapolates to the rest; turn it {} for the best result",
                100.0 * self.ratio,
                self.missing_turn
            )
        })
    }
}

impl DirectionMoments {
    /// Adds one direction (need not be normalised; a zero or non-finite one is skipped).
    pub fn add(&mut self, v: [f64; 3]) {
        let r = crate::sample::norm3(v);
        if !(r.is_finite() && r > 0.0) {
            return;
        }
        let d = design([v[0] / r, v[1] / r, v[2] / r]);
        self.sum += d * d.transpose();
        self.n += 1.0;
    }

    pub fn count(&self) -> usize {
        self.n as usize
    }

    /// The measure and the turn that would raise it most.
    pub fn observability(&self) -> Observability {
        if self.n < 1.0 {
            return Observability {
                ratio: 0.0,
                missing_turn: "through every orientation, upside down too".into(),
            };
        }
        let mean = self.sum / self.n;
        let ratio = min_eigen(&mean) / FULL_SPHERE_MIN_EIGEN;
        // What a turn about each axis would add: a sixth of the spin again turned through a full
        // turn about it from where it was, and a sixth along the great circle about it (the
        // turn made from square to it); a turn already made adds nothing new.
        // Scored by the log-determinant (eigenvalues floored at the noise level), so that a
        // turn that fixes several missing directions at once wins over one that fixes one.
        let gains: Vec<f64> = (0..3)
            .map(|k| {
                log_det(&(mean * (2.0 / 3.0) + swept_about(&mean, k) / 6.0 + great_circle(k) / 6.0))
            })
            .collect();
        let best = gains.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let axes: Vec<&str> = (0..3)
            .filter(|&k| gains[k] >= best - TIE_LOG)
            .map(|k| AXES[k])
            .collect();
        let missing_turn = match axes.as_slice() {
            [one] => format!("about its {one} axis too"),
            [a, b] => format!("about its {a} or {b} axis too (upside down)"),
            _ => "through more orientations too, upside down as well".to_string(),
        };
        Observability {
            ratio: ratio.max(0.0),
            missing_turn,
        }
    }
}

/// The directions of `dirs` (about the fitted centre) and what they determine.
pub fn observability_of(dirs: impl IntoIterator<Item = [f64; 3]>) -> Observability {
    let mut m = DirectionMoments::default();
    for v in dirs {
        m.add(v);
    }
    m.observability()
}

fn design(u: [f64; 3]) -> SMatrix<f64, 9, 1> {
    let [x, y, z] = u;
    let r2 = std::f64::consts::SQRT_2;
    SMatrix::<f64, 9, 1>::from_column_slice(&[
        x * x,
        y * y,
        z * z,
        r2 * x * y,
        r2 * x * z,
        r2 * y * z,
        x,
        y,
        z,
    ])
}

/// Turns whose scores differ by less than this (a factor of 1.5 in the determinant) are named
/// together.
const TIE_LOG: f64 = 0.4;

/// Σ ln λ of the normal matrix, each eigenvalue floored at 1e-9 (below any noise).
fn log_det(m: &SMatrix<f64, 9, 9>) -> f64 {
    SymmetricEigen::new(*m)
        .eigenvalues
        .iter()
        .map(|l| l.max(1e-9).ln())
        .sum()
}

fn min_eigen(m: &SMatrix<f64, 9, 9>) -> f64 {
    SymmetricEigen::new(*m)
        .eigenvalues
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
}

/// The mean normal matrix of a full turn about axis `k` (the great circle perpendicular to it).
fn great_circle(k: usize) -> SMatrix<f64, 9, 9> {
    const STEPS: usize = 72;
    let mut sum = SMatrix::<f64, 9, 9>::zeros();
    for i in 0..STEPS {
        let a = i as f64 * std::f64::consts::TAU / STEPS as f64;
        let mut u = [0.0; 3];
        u[(k + 1) % 3] = a.cos();
        u[(k + 2) % 3] = a.sin();
        let d = design(u);
        sum += d * d.transpose();
    }
    sum / STEPS as f64
}

/// The mean normal matrix of the same directions turned through a full turn about axis `k`:
/// d(R u) = T(R) d(u) is linear, so N turns as T N Tᵀ.
fn swept_about(mean: &SMatrix<f64, 9, 9>, k: usize) -> SMatrix<f64, 9, 9> {
    const STEPS: usize = 24;
    let mut sum = SMatrix::<f64, 9, 9>::zeros();
    for i in 0..STEPS {
        let a = i as f64 * std::f64::consts::TAU / STEPS as f64;
        let t = design_transform(&rotation(k, a));
        sum += t * mean * t.transpose();
    }
    sum / STEPS as f64
}

fn rotation(k: usize, a: f64) -> nalgebra::Matrix3<f64> {
    let axis = nalgebra::Vector3::from_fn(|i, _| if i == k { 1.0 } else { 0.0 });
    *nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(axis), a).matrix()
}

/// T(R) with d(R u) = T(R) d(u): column j is the design of the basis element j turned.
fn design_transform(r: &nalgebra::Matrix3<f64>) -> SMatrix<f64, 9, 9> {
    let r2 = std::f64::consts::SQRT_2;
    let pairs = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];
    let mut t = SMatrix::<f64, 9, 9>::zeros();
    for (j, &(a, b)) in pairs.iter().enumerate() {
        let mut e = nalgebra::Matrix3::<f64>::zeros();
        if a == b {
            e[(a, a)] = 1.0;
        } else {
            e[(a, b)] = 1.0 / r2;
            e[(b, a)] = 1.0 / r2;
        }
        let turned = r * e * r.transpose();
        for (i, &(c, d)) in pairs.iter().enumerate() {
            t[(i, j)] = if c == d {
                turned[(c, c)]
            } else {
                r2 * turned[(c, d)]
            };
        }
    }
    for j in 0..3 {
        for i in 0..3 {
            t[(6 + i, 6 + j)] = r[(i, j)];
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spiral(n: usize, keep: impl Fn([f64; 3]) -> bool) -> Vec<[f64; 3]> {
        (0..n)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
                let r = (1.0 - z * z).sqrt();
                let phi = i as f64 * 2.399_963;
                [r * phi.cos(), r * phi.sin(), z]
            })
            .filter(|u| keep(*u))
            .collect()
    }

    fn circle(k: usize, n: usize) -> Vec<[f64; 3]> {
        (0..n)
            .map(|i| {
                let a = i as f64 * std::f64::consts::TAU / n as f64;
                let mut u = [0.0; 3];
                u[(k + 1) % 3] = a.cos();
                u[(k + 2) % 3] = a.sin();
                u
            })
            .collect()
    }

    #[test]
    fn verdicts_of_partial_spins() {
        let full = observability_of(spiral(20_000, |_| true));
        assert!((full.ratio - 1.0).abs() < 0.02, "{full:?}");
        let hemi = observability_of(spiral(20_000, |u| u[2] > 0.0));
        let cap = observability_of(spiral(20_000, |u| u[2] > 60f64.to_radians().cos()));
        let three: Vec<[f64; 3]> = (0..3).flat_map(|k| circle(k, 2000)).collect();
        let three = observability_of(three);
        let two: Vec<[f64; 3]> = (0..2).flat_map(|k| circle(k, 2000)).collect();
        let two = observability_of(two);
        let one = observability_of(circle(2, 2000));
        for (name, o) in [
            ("hemisphere", &hemi),
            ("cap", &cap),
            ("three", &three),
            ("two", &two),
            ("one", &one),
        ] {
            eprintln!("{name}: {:.4} {}", o.ratio, o.missing_turn);
        }
        assert!(hemi.needs_note(), "{hemi:?}");
        assert!(hemi.missing_turn.contains("x or y"), "{hemi:?}");
        assert!(cap.refused(), "{cap:?}");
        assert!(!three.refused() && three.note(18.0).is_some(), "{three:?}");
        assert!(
            two.refused() && two.missing_turn == "about its z axis too",
            "{two:?}"
        );
        assert!(
            one.refused() && one.missing_turn.contains("x or y"),
            "{one:?}"
        );
    }
}
