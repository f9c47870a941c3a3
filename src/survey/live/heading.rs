//! The sensor's heading against the scan reference, for the walk screen's heading prompt.

use crate::sample::norm3;

/// The sensor's heading against the scan reference (see `StripTracker::heading_offset_deg`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeadingOffset {
    /// Turn this far left (negative: right) about the sensor's z axis to be back on heading.
    pub turn_left_deg: f64,
    /// The whole angle between the field now and the reference, degrees.
    pub total_deg: f64,
}

/// The offset of field vector `now` from `reference` (both corrected, sensor frame). Turning
/// the sensor left by θ about z turns the field it reads right by θ: the turn back is the
/// angle from the reference to now, measured counter-clockwise in the sensor's x–y plane.
pub fn heading_offset(reference: [f64; 3], now: [f64; 3]) -> HeadingOffset {
    let cross_z = reference[0] * now[1] - reference[1] * now[0];
    let dot_xy = reference[0] * now[0] + reference[1] * now[1];
    let turn_left_deg = cross_z.atan2(dot_xy).to_degrees();
    let dot: f64 = (0..3).map(|i| reference[i] * now[i]).sum();
    let cos = (dot / (norm3(reference) * norm3(now)).max(1e-12)).clamp(-1.0, 1.0);
    HeadingOffset {
        turn_left_deg,
        total_deg: cos.acos().to_degrees(),
    }
}

/// Per-axis median of some vectors (one glitch cannot move it).
pub(super) fn median_vector(vs: &[[f64; 3]]) -> [f64; 3] {
    let mut out = [0.0; 3];
    for (axis, o) in out.iter_mut().enumerate() {
        let mut a: Vec<f64> = vs.iter().map(|v| v[axis]).collect();
        *o = crate::survey::process::median_in_place(&mut a);
    }
    out
}
