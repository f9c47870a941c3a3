//! Is one axis in another unit than the other two? The |B| band ([`super::units`]) judges the
//! typical magnitude, and a file whose z is in µT beside x and y in nT (x, y ~ 20,000, z ~ −40)
//! has the magnitude of x and y alone: often an Earth field, so it passed.
//!
//! Small values alone are no evidence: a sensor held level on a walk reads near 0 nT on the
//! axis across the field, with a sway of tens of nT. What holds up is the magnitude's
//! steadiness. A field's magnitude does not change as the sensor turns, so |B| as read is
//! steady wherever the units are right (a raw, uncalibrated spin within a few per cent; an
//! offset of thousands of nT within tens). With one axis a factor of 1000 off, |B| as read
//! swings as that axis's share of the field comes and goes — from nothing to the whole field
//! on a spin — and it is steady again once that axis is scaled back. So an axis is refused
//! when its readings are all a power of ten (≥ 100) below (or above) the others' and scaling
//! it by that power makes a |B| that swung wide at least four times steadier. A walk turns
//! only between strips, about the vertical: its |B| as read swings less (the odd axis's share
//! comes and goes in the turns alone, a tenth of the walk), so it is judged by a smaller swing
//! made far steadier still ([`WALK_MIN_SWING`], [`WALK_STEADIER`]): `map` refuses what
//! `calibrate` refuses. A walk held in one orientation throughout gives no swing (its |B| is
//! steady either way) and passes; so does a file turned only about the odd axis, whose share
//! of the field then never changes: the readings cannot tell it, and it passes (the header's
//! unit names are the only other witness).
//!
//! Pure: readings in, a verdict out.

use super::units::UnitsRefused;
use crate::sample::norm3;

/// How far below (or above) both others an axis's readings must lie, at their largest (the
/// 99th percentile of |value|), to be suspected: past any legitimately small axis of a spin
/// (each spans about ±|B|), and short of the factor of 1000 between nT and µT.
const SUSPECT_RATIO: f64 = 50.0;

/// |B| as read must swing by at least this share of its median (5th to 95th percentile) for
/// a unit to be told from it: a spin with one axis 1000× off swings by ~100 %; a right one,
/// raw, by a few per cent (the study's raw p-p: 652 nT of 45,000), and a MEMS with an offset
/// of half the field by tens.
const MIN_SWING: f64 = 0.25;

/// Scaling the suspect axis back must make |B| at least this many times steadier.
const STEADIER: f64 = 4.0;

/// The swing a walk's turns give |B| as read with one axis 1000× off: the simulated Mag-649
/// survey with x, y or z in µT beside the others in nT swings by 7, 11 and 15 % (read right,
/// raw, by 0.44 %: its heading error; a raw sensor's is a per cent or two of the field).
const WALK_MIN_SWING: f64 = 0.02;

/// ... and scaling the axis back must then make |B| this many times steadier (those walks: 16,
/// 25 and 34 times, as steady as the raw sensor reads). A legitimately small axis (a sway of
/// tens of nT across the field) scaled by 100 or more adds thousands of nT: it never steadies
/// |B| at all.
const WALK_STEADIER: f64 = 8.0;

/// Refuses readings (nT as read; a thinned set of a long recording will do) with one axis a
/// power of ten off the other two by the evidence above.
pub fn check_axis_units(readings: &[[f64; 3]]) -> Result<(), UnitsRefused> {
    let finite: Vec<[f64; 3]> = readings
        .iter()
        .copied()
        .filter(|h| h.iter().all(|v| v.is_finite()))
        .collect();
    if finite.len() < 10 {
        return Ok(());
    }
    let largest: Vec<f64> = (0..3)
        .map(|a| percentile(finite.iter().map(|h| h[a].abs()).collect(), 0.99))
        .collect();
    for axis in 0..3 {
        let others = [largest[(axis + 1) % 3], largest[(axis + 2) % 3]];
        let (lo, hi) = (others[0].min(others[1]), others[0].max(others[1]));
        let mine = largest[axis];
        let factor = if mine * SUSPECT_RATIO <= lo && mine > 0.0 {
            power_of_ten(lo.min(hi) / mine)
        } else if mine >= SUSPECT_RATIO * hi && hi > 0.0 {
            1.0 / power_of_ten(mine / hi)
        } else {
            continue;
        };
        let swing = relative_swing(finite.iter().map(|&h| norm3(h)).collect());
        let scaled = relative_swing(
            finite
                .iter()
                .map(|&h| {
                    let mut s = h;
                    s[axis] *= factor;
                    norm3(s)
                })
                .collect(),
        );
        let spin_like = swing >= MIN_SWING && scaled * STEADIER <= swing;
        let walk_like = swing >= WALK_MIN_SWING && scaled * WALK_STEADIER <= swing;
        if spin_like || walk_like {
            return Err(UnitsRefused::OneAxisOff {
                axis,
                factor,
                spread_pct: 100.0 * swing,
                spread_scaled_pct: 100.0 * scaled,
            });
        }
    }
    Ok(())
}

/// The power of ten nearest `ratio` (by its logarithm).
fn power_of_ten(ratio: f64) -> f64 {
    10f64.powi(ratio.log10().round() as i32)
}

/// The 5th-to-95th percentile spread of `m`, as a share of its median.
fn relative_swing(m: Vec<f64>) -> f64 {
    let mut m = m;
    m.sort_by(f64::total_cmp);
    let at = |q: f64| m[((m.len() - 1) as f64 * q).round() as usize];
    let median = at(0.5);
    if median > 0.0 {
        (at(0.95) - at(0.05)) / median
    } else {
        f64::INFINITY
    }
}

fn percentile(mut v: Vec<f64>, q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// The refusal in words: which axis, by how much, the evidence, and the unit it is likely in.
pub(super) fn one_axis_sentence(
    axis: usize,
    factor: f64,
    spread_pct: f64,
    spread_scaled_pct: f64,
) -> String {
    let names = ["x", "y", "z"];
    let (me, a, b) = (
        names[axis],
        names[(axis + 1) % 3].min(names[(axis + 2) % 3]),
        names[(axis + 1) % 3].max(names[(axis + 2) % 3]),
    );
    let (how, times, hint) = if factor >= 1.0 {
        let unit = match factor as u64 {
            100 => format!("{me} in mG beside {a} and {b} in nT?"),
            1000 => format!("{me} in µT beside {a} and {b} in nT?"),
            100_000 => format!("{me} in gauss beside {a} and {b} in nT?"),
            _ => format!("{me} in a unit {factor} times the others'?"),
        };
        ("less", factor, unit)
    } else {
        let unit = match (1.0 / factor).round() as u64 {
            100 => format!("{me} in nT beside {a} and {b} in mG?"),
            1000 => format!("{me} in nT beside {a} and {b} in µT?"),
            _ => format!("{a} and {b} in a unit {} times {me}'s?", 1.0 / factor),
        };
        ("more", 1.0 / factor, unit)
    };
    format!(
        "{me} reads about {times} times {how} than {a} and {b}, and |B| as read swings by {spread_pct:.0} % of itself as the sensor turns, {spread_scaled_pct:.1} % with {me} scaled by {factor}: a field's magnitude does not swing ({hint} convert that column to the others' unit; one --units applies to all three)"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Directions over the sphere (a spin) of a 45,000 nT field with an offset.
    fn spin() -> Vec<[f64; 3]> {
        (0..4000)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / 4000.0;
                let r = (1.0 - z * z).sqrt();
                let a = i as f64 * 2.399_963;
                [r * a.cos(), r * a.sin(), z].map(|u| 45_000.0 * u + 150.0)
            })
            .collect()
    }

    #[test]
    fn a_spin_with_one_axis_in_microtesla_is_refused_and_a_right_one_passes() {
        assert_eq!(check_axis_units(&spin()), Ok(()));
        let ut: Vec<[f64; 3]> = spin().iter().map(|h| [h[0], h[1], h[2] / 1000.0]).collect();
        let e = check_axis_units(&ut).unwrap_err();
        assert!(
            matches!(e, UnitsRefused::OneAxisOff { axis: 2, factor, .. } if factor == 1000.0),
            "{e:?}"
        );
        assert!(
            e.to_string().contains("z in µT beside x and y in nT?"),
            "{e}"
        );
        let nt_beside_ut: Vec<[f64; 3]> = spin()
            .iter()
            .map(|h| [h[0] / 1000.0, h[1], h[2] / 1000.0])
            .collect();
        let e = check_axis_units(&nt_beside_ut).unwrap_err();
        assert!(
            e.to_string().contains("y in nT beside x and z in µT?"),
            "{e}"
        );
    }

    #[test]
    fn a_walk_held_level_with_an_axis_near_zero_passes() {
        // x along the walk, y across the field (a sway of ±30 nT), z down; strips walked back
        // and forth turning the sensor about z (x and y change sign).
        let walk: Vec<[f64; 3]> = (0..6000)
            .map(|i| {
                let t = i as f64 / 100.0;
                let sign = if (t / 10.0) as i64 % 2 == 0 {
                    1.0
                } else {
                    -1.0
                };
                let sway = 30.0 * (t * 1.7).sin();
                [
                    sign * 20_000.0,
                    sign * sway,
                    40_000.0 + 30.0 * (t * 0.3).cos(),
                ]
            })
            .collect();
        assert_eq!(check_axis_units(&walk), Ok(()));
        // The same walk with z in µT: turned only about z, z's share of the field never
        // changes, so the readings cannot tell it (and it passes, as said above).
        let ut: Vec<[f64; 3]> = walk.iter().map(|h| [h[0], h[1], h[2] / 1000.0]).collect();
        assert_eq!(check_axis_units(&ut), Ok(()));
    }

    #[test]
    fn a_walk_turning_between_strips_with_one_axis_in_microtesla_is_refused() {
        // 10 s strips at 100 Hz, a 1 s turn about z between them: x along the walk carries the
        // horizontal field, y takes it during the turns.
        let walk: Vec<[f64; 3]> = (0..11_000)
            .map(|i| {
                let t = i as f64 / 100.0;
                let (k, u) = ((t / 11.0) as i64, t % 11.0);
                let turn = ((u - 10.0).max(0.0) + k as f64) * std::f64::consts::PI;
                let sway = 30.0 * (t * 1.7).sin();
                [
                    20_000.0 * turn.cos(),
                    20_000.0 * turn.sin() + sway,
                    40_000.0,
                ]
            })
            .collect();
        assert_eq!(check_axis_units(&walk), Ok(()));
        for axis in 0..3 {
            let ut: Vec<[f64; 3]> = walk
                .iter()
                .map(|h| {
                    let mut h = *h;
                    h[axis] /= 1000.0;
                    h
                })
                .collect();
            let e = check_axis_units(&ut);
            if axis == 2 {
                // Turned about z: its share never changes (as above).
                assert_eq!(e, Ok(()));
            } else {
                assert!(
                    matches!(e, Err(UnitsRefused::OneAxisOff { axis: a, .. }) if a == axis),
                    "{axis}: {e:?}"
                );
            }
        }
    }
}
