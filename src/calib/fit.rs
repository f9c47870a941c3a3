//! The algebraic least-squares ellipsoid fit (the study's "RMS" method, after Petrov).
//!
//! In the moments' unit frame it solves, in the least-squares sense,
//! `a x² + b y² + c z² + 2d xy + 2e xz + 2f yz + 2g x + 2h y + 2i z = 1`,
//! then turns the quadric into a centre and a shape matrix. The frame's origin lies inside the
//! data (its mean), so the right-hand side 1 never makes the problem degenerate.

use super::calibration::Correction;
use super::error::CalibError;
use super::moments::{Frame, Moments, index_of};
use nalgebra::{Matrix3, SMatrix, SVector, SymmetricEigen, Vector3};

/// A fitted ellipsoid `(h − b)ᵀ Q (h − b) = 1` in raw nT.
#[derive(Clone, Debug, PartialEq)]
pub struct Ellipsoid {
    pub centre_nt: [f64; 3],
    /// Shape matrix Q, 1/nT².
    pub shape: Matrix3<f64>,
    /// Condition number of the design (square root of that of its normal matrix).
    pub condition_number: f64,
}

/// The design monomials of the fit, with their factors: (exponent, factor).
const DESIGN: [([u8; 3], f64); 9] = [
    ([2, 0, 0], 1.0),
    ([0, 2, 0], 1.0),
    ([0, 0, 2], 1.0),
    ([1, 1, 0], 2.0),
    ([1, 0, 1], 2.0),
    ([0, 1, 1], 2.0),
    ([1, 0, 0], 2.0),
    ([0, 1, 0], 2.0),
    ([0, 0, 1], 2.0),
];

/// Above this condition number the normal equations have lost too many digits to trust.
pub const MAX_CONDITION: f64 = 1e7;

/// Fits an ellipsoid to accumulated moments.
pub fn fit_ellipsoid(moments: &Moments) -> Result<Ellipsoid, CalibError> {
    let centred = moments.reframed(centroid_frame(moments)?);
    fit_in_frame(&centred)
}

/// The frame whose origin is the centroid of the readings and whose scale is their RMS spread:
/// the centroid of points on an ellipsoid lies inside it, where the `= 1` form is well posed.
pub fn centroid_frame(moments: &Moments) -> Result<Frame, CalibError> {
    let frame = moments.frame().ok_or(CalibError::NoFiniteValues)?;
    let n = moments.count();
    if n < 1.0 {
        return Err(CalibError::NoFiniteValues);
    }
    let mean = [
        moments.sum(index_of(1, 0, 0)) / n,
        moments.sum(index_of(0, 1, 0)) / n,
        moments.sum(index_of(0, 0, 1)) / n,
    ];
    let second = (moments.sum(index_of(2, 0, 0))
        + moments.sum(index_of(0, 2, 0))
        + moments.sum(index_of(0, 0, 2)))
        / n;
    let spread = (second - (mean[0] * mean[0] + mean[1] * mean[1] + mean[2] * mean[2]))
        .max(0.0)
        .sqrt();
    let s = frame.scale_nt;
    let scale = s * spread;
    if !(scale.is_finite() && scale > 0.0) {
        return Err(CalibError::Static { spread_deg: 0.0 });
    }
    Ok(Frame {
        centre_nt: [
            frame.centre_nt[0] + s * mean[0],
            frame.centre_nt[1] + s * mean[1],
            frame.centre_nt[2] + s * mean[2],
        ],
        scale_nt: scale,
    })
}

/// The fit in the moments' own frame (whose origin must lie inside the data).
fn fit_in_frame(moments: &Moments) -> Result<Ellipsoid, CalibError> {
    let frame = moments.frame().ok_or(CalibError::NoFiniteValues)?;
    let mut n = SMatrix::<f64, 9, 9>::zeros();
    let mut rhs = SVector::<f64, 9>::zeros();
    for (p, (ep, fp)) in DESIGN.iter().enumerate() {
        rhs[p] = fp * moments.sum(index_of(ep[0], ep[1], ep[2]));
        for (q, (eq, fq)) in DESIGN.iter().enumerate() {
            n[(p, q)] =
                fp * fq * moments.sum(index_of(ep[0] + eq[0], ep[1] + eq[1], ep[2] + eq[2]));
        }
    }
    let eig = SymmetricEigen::new(n);
    let (lo, hi) = eig
        .eigenvalues
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    let condition = if lo > 0.0 {
        (hi / lo).sqrt()
    } else {
        f64::INFINITY
    };
    if !(condition.is_finite() && condition < MAX_CONDITION) {
        return Err(CalibError::IllConditioned { condition });
    }
    // Solve through the eigen-decomposition (already computed, and symmetric).
    let qt_rhs = eig.eigenvectors.transpose() * rhs;
    let scaled = SVector::<f64, 9>::from_iterator(
        qt_rhs
            .iter()
            .zip(eig.eigenvalues.iter())
            .map(|(r, l)| r / l),
    );
    let v = eig.eigenvectors * scaled;
    let a = Matrix3::new(v[0], v[3], v[4], v[3], v[1], v[5], v[4], v[5], v[2]);
    let g = Vector3::new(v[6], v[7], v[8]);
    quadric_to_ellipsoid(a, g, frame.centre_nt, frame.scale_nt, condition)
}

/// Centre and shape of `uᵀ A u + 2 gᵀ u = 1` in the unit frame, mapped back to raw nT.
fn quadric_to_ellipsoid(
    a: Matrix3<f64>,
    g: Vector3<f64>,
    frame_centre_nt: [f64; 3],
    frame_scale_nt: f64,
    condition: f64,
) -> Result<Ellipsoid, CalibError> {
    let eig = SymmetricEigen::new(a);
    let positives = eig.eigenvalues.iter().filter(|&&l| l > 0.0).count();
    if positives != 3 && eig.eigenvalues.iter().filter(|&&l| l < 0.0).count() != 3 {
        return Err(CalibError::NotAnEllipsoid {
            shape: if eig.eigenvalues.iter().any(|&l| l == 0.0) {
                "a cylinder"
            } else {
                "a hyperboloid"
            },
        });
    }
    let a_inv = a.try_inverse().ok_or(CalibError::NotAnEllipsoid {
        shape: "degenerate",
    })?;
    let u0 = -(a_inv * g);
    let k = 1.0 + (u0.transpose() * a * u0)[(0, 0)];
    let q_unit = a / k;
    let q_eig = SymmetricEigen::new(q_unit);
    if q_eig
        .eigenvalues
        .iter()
        .any(|&l| !(l > 0.0 && l.is_finite()))
    {
        return Err(CalibError::NotAnEllipsoid {
            shape: "an empty (imaginary) ellipsoid",
        });
    }
    let s = frame_scale_nt;
    let centre = [
        frame_centre_nt[0] + s * u0[0],
        frame_centre_nt[1] + s * u0[1],
        frame_centre_nt[2] + s * u0[2],
    ];
    Ok(Ellipsoid {
        centre_nt: centre,
        shape: q_unit / (s * s),
        condition_number: condition,
    })
}

impl Ellipsoid {
    /// Semi-axes, nT, smallest first.
    pub fn semi_axes_nt(&self) -> [f64; 3] {
        let e = SymmetricEigen::new(self.shape);
        let mut ax: Vec<f64> = e.eigenvalues.iter().map(|l| 1.0 / l.sqrt()).collect();
        ax.sort_by(f64::total_cmp);
        [ax[0], ax[1], ax[2]]
    }

    /// Radius of the sphere of equal volume, nT.
    pub fn equal_volume_radius_nt(&self) -> f64 {
        let a = self.semi_axes_nt();
        (a[0] * a[1] * a[2]).cbrt()
    }

    /// The correction onto the unit sphere with the least rotation: M = Q^½ (symmetric).
    pub fn unit_correction(&self) -> Correction {
        let m = symmetric_sqrt(&self.shape);
        Correction {
            matrix: to_rows(&m),
            offset_nt: self.centre_nt,
        }
    }
}

/// Symmetric square root of a symmetric positive definite matrix.
pub fn symmetric_sqrt(q: &Matrix3<f64>) -> Matrix3<f64> {
    let e = SymmetricEigen::new(*q);
    let d = Matrix3::from_diagonal(&e.eigenvalues.map(|l| l.max(0.0).sqrt()));
    e.eigenvectors * d * e.eigenvectors.transpose()
}

pub fn to_rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [
        [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
        [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
        [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
    ]
}

pub fn from_rows(r: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::new(
        r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2],
    )
}
