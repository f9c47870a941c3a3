//! Does a recording look like a calibration spin rather than a walked survey?
//!
//! A walk carries the sensor held level and turns it about the vertical only: at strip ends
//! (the scan and idle orientations swap heading), on a turn of a GNSS walk, anywhere on a
//! meandering one. Turned about one axis, the field's direction in the sensor frame keeps its
//! angle to that axis: it stays on a cone about the sensor-frame vertical, and a walk that
//! keeps its heading keeps it at one or two spots of that cone. A spin turns the sensor over the
//! whole sphere, and no axis keeps that angle steady. The figure is the spread (standard
//! deviation) of the angle between each sample's field direction and the axis about which it is
//! steadiest, in degrees: the axis normal to the plane the directions lie closest to (the
//! least eigenvector of their covariance), which is the cone's axis for a walk.
//!
//! Measured (directions as read, or as corrected when the map has a calibration):
//!
//! | recording | spread |
//! |---|---|
//! | `simulate survey` (zig-zag, wobble 1.5° rms), parallel, 20 short strips | 1.5° |
//! | `simulate survey --inclination 5 --wobble 5` (a sloppy hand near the equator) | 5.0° |
//! | a meandering walk, every heading, 3° rms tilt, inclination 5°, 60°, 85° | 2.6–3.0° |
//! | the test walks of `tests/support/survey.rs`, a GNSS walk (`tests/support/gnss_walk.rs`) | see the tests |
//! | `simulate spin` 120 s / 30 s at 36 °/s | 33.1° / 31.5° |
//! | `simulate static --holds 10` (ten random orientations) | 23.9° |
//! | the real MEMS spin in `shared/data/real/`, raw (its offset is half the field) | 13.5° |
//!
//! [`SPIN_SPREAD_DEG`] = 10° lies twice the sloppiest walk's spread above it and 1.35 × below
//! the real spin's raw spread (its calibrated spread is larger still).

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// From this spread of the field's direction (degrees, see the module's table) a recording is
/// taken for a calibration spin rather than a survey.
pub const SPIN_SPREAD_DEG: f64 = 10.0;

/// The spread, degrees, of the angle between each vector's direction and the axis it keeps the
/// steadiest angle to; `None` for fewer than 3 usable (finite, non-zero) vectors.
pub fn direction_spread_deg(vectors: impl Iterator<Item = [f64; 3]> + Clone) -> Option<f64> {
    let unit = |v: [f64; 3]| {
        let n = crate::sample::norm3(v);
        (n.is_finite() && n > 0.0).then(|| Vector3::new(v[0] / n, v[1] / n, v[2] / n))
    };
    let mut count = 0usize;
    let mut sum = Vector3::zeros();
    for u in vectors.clone().filter_map(unit) {
        count += 1;
        sum += u;
    }
    if count < 3 {
        return None;
    }
    let mean = sum / count as f64;
    let mut cov = Matrix3::zeros();
    for u in vectors.clone().filter_map(unit) {
        let d = u - mean;
        cov += d * d.transpose();
    }
    let eig = SymmetricEigen::new(cov / count as f64);
    let k = eig.eigenvalues.imin();
    let axis: Vector3<f64> = eig.eigenvectors.column(k).into_owned();
    let (mut s, mut s2) = (0.0, 0.0);
    for u in vectors.filter_map(unit) {
        let angle = u.dot(&axis).clamp(-1.0, 1.0).acos();
        s += angle;
        s2 += angle * angle;
    }
    let n = count as f64;
    let var = (s2 / n - (s / n).powi(2)).max(0.0);
    Some(var.sqrt().to_degrees())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, Unit};

    fn field(inclination_deg: f64) -> Vector3<f64> {
        let i = inclination_deg.to_radians();
        Vector3::new(i.cos(), 0.0, i.sin()) * 45_000.0
    }

    /// A walk turned about the vertical (every heading in turn, as a meander or the turns at
    /// strip ends) keeps the field on a cone: no spread, whatever the inclination.
    #[test]
    fn turns_about_the_vertical_do_not_spread_it() {
        for inc in [0.0, 5.0, 60.0, 89.0] {
            let f = field(inc);
            let v: Vec<[f64; 3]> = (0..720)
                .map(|k| {
                    let r = Rotation3::from_axis_angle(&Vector3::z_axis(), k as f64 * 0.01);
                    let h = r.inverse() * f;
                    [h.x, h.y, h.z]
                })
                .collect();
            let s = direction_spread_deg(v.iter().copied()).unwrap();
            assert!(s < 0.01, "inclination {inc}: {s}");
        }
    }

    /// Orientations spread over the sphere (a golden-angle lattice of directions) spread it by
    /// the sphere's 39°.
    #[test]
    fn the_whole_sphere_spreads_it_by_39_degrees() {
        let n = 2000;
        let v: Vec<[f64; 3]> = (0..n)
            .map(|k| {
                let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
                let phi = k as f64 * 2.399_963;
                let r = (1.0 - z * z).sqrt();
                [r * phi.cos(), r * phi.sin(), z]
            })
            .collect();
        let s = direction_spread_deg(v.iter().copied()).unwrap();
        assert!((s - 39.2).abs() < 1.0, "{s}");
    }

    /// A tilted sensor keeps the tilt: a walk held 20° off level still keeps its cone.
    #[test]
    fn a_steady_tilt_is_no_spread() {
        let tilt =
            Rotation3::from_axis_angle(&Unit::new_normalize(Vector3::new(1.0, 1.0, 0.0)), 0.35);
        let f = field(60.0);
        let v: Vec<[f64; 3]> = (0..400)
            .map(|k| {
                let r = Rotation3::from_axis_angle(&Vector3::z_axis(), k as f64 * 0.02) * tilt;
                let h = r.inverse() * f;
                [h.x, h.y, h.z]
            })
            .collect();
        assert!(direction_spread_deg(v.iter().copied()).unwrap() < 0.01);
    }

    #[test]
    fn too_few_or_empty_vectors_say_nothing() {
        assert_eq!(direction_spread_deg([[0.0; 3]; 5].iter().copied()), None);
        assert_eq!(
            direction_spread_deg([[1.0, 0.0, 0.0]; 2].iter().copied()),
            None
        );
    }
}
