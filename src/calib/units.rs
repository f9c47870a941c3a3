//! Are the readings in the units assumed? A judgement made before any fit: the typical |B| of
//! the raw readings, in nT under the assumed units, must be an Earth field (or the field the
//! run was told to expect). A file in gauss read as nT is "field 0.5 nT"; one in µT is "field
//! 45.1 nT"; a sensor's counts are "field 1145.5 nT": each is refused with the unit its
//! magnitude points to, instead of being calibrated and saved with no remark.
//!
//! Pure: a magnitude, a unit and an expected field in, a verdict out.

use crate::profile::Units;

/// The plausible typical |B| of raw readings, nT: the Earth's main field at the surface runs
/// from ~22,000 nT (South Atlantic) to ~67,000 nT (near the magnetic poles), and the readings
/// are raw: an uncalibrated sensor's offset adds to a spin's typical |B| (a spin averages
/// `|b + F u|` over the sphere, `F + |b|²/3F` for `|b| < F`; the real MEMS spin in
/// `shared/data/real/` reads 62,100 nT in a 31,000 nT field) and can take from a hold's. The
/// band is widened for both, and stays narrower (6.7×) than the factor of 10 between the
/// nearest units a file may be in (mG ×100, µT ×1,000; G ×100,000), so one unit at most fits.
pub const EARTH_FIELD_RANGE_NT: (f64, f64) = (15_000.0, 100_000.0);

/// How far the typical raw |B| may be from a field the run names (the WMM's, `--field`): a
/// factor of 2.2 either way (the real spin's raw magnitude is 2.0× its field, by its offset);
/// the band's span, 4.8×, still short of the factor of 10 between units.
pub const EXPECTED_FIELD_FACTOR: f64 = 2.2;

/// The units a magnitude is tried in, in this order, when it is not plausible as assumed.
const CANDIDATES: [Units; 4] = [
    Units::NanoTesla,
    Units::MicroTesla,
    Units::MilliGauss,
    Units::Gauss,
];

/// Why the readings are not in the units assumed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum UnitsRefused {
    /// Their magnitude is no Earth field in these units; `likely` is the unit that would make
    /// it one (`None`: no fixed unit does, so they are probably a sensor's counts).
    #[error("{}", implausible_sentence(*.magnitude, *.assumed, *.likely, *.range_nt))]
    Implausible {
        /// The typical |B| in the assumed units (as the file holds it).
        magnitude: f64,
        assumed: Units,
        likely: Option<Units>,
        /// The band the magnitude had to be in, nT.
        range_nt: (f64, f64),
    },
    /// Counts are scaled to nT by a known field, and none was given.
    #[error(
        "readings in counts are scaled to nT by a known field: pass --field NT, or --lat, --lon and --date for the World Magnetic Model's"
    )]
    CountsNeedField,
    /// One axis reads a power of ten `factor` off the other two, and only with it scaled
    /// back is |B| a field's steady magnitude (see [`super::axis_units`]).
    #[error("{}", super::axis_units::one_axis_sentence(*.axis, *.factor, *.spread_pct, *.spread_scaled_pct))]
    OneAxisOff {
        /// 0 = x.
        axis: usize,
        /// What the axis's readings are to be multiplied by to match the others (1000: the
        /// axis in µT beside two in nT; 0.001: the other way about).
        factor: f64,
        /// The spread of |B| as read and with the axis scaled, % of its median.
        spread_pct: f64,
        spread_scaled_pct: f64,
    },
    /// Nothing to judge by (no reading, or only zeros and non-numbers).
    #[error("the readings' magnitude is {0}: not a field a sensor measures")]
    NoMagnitude(f64),
}

/// The band of plausible |B|, nT: about a field the run names, else the Earth's.
pub fn plausible_range_nt(expected_nt: Option<f64>) -> (f64, f64) {
    match expected_nt {
        Some(f) if f.is_finite() && f > 0.0 => {
            (f / EXPECTED_FIELD_FACTOR, f * EXPECTED_FIELD_FACTOR)
        }
        _ => EARTH_FIELD_RANGE_NT,
    }
}

/// Judges the typical raw |B| of a recording, `magnitude_nt` (as read: the file's numbers
/// times the assumed unit's factor, `factor_to_nt`), against the plausible band. Counts pass:
/// the fit scales them to the known field.
pub fn check_units(
    magnitude_nt: f64,
    assumed: Units,
    factor_to_nt: f64,
    expected_nt: Option<f64>,
) -> Result<(), UnitsRefused> {
    let magnitude = magnitude_nt / factor_to_nt;
    if !(magnitude.is_finite() && magnitude > 0.0) {
        return Err(UnitsRefused::NoMagnitude(magnitude));
    }
    if !assumed.is_physical() {
        return Ok(());
    }
    let range_nt = plausible_range_nt(expected_nt);
    if in_range(magnitude_nt, range_nt) {
        return Ok(());
    }
    Err(UnitsRefused::Implausible {
        magnitude,
        assumed,
        likely: likely_unit(magnitude, range_nt),
        range_nt,
    })
}

/// The first unit with a fixed factor that puts a magnitude (the file's number) in the band.
pub fn likely_unit(magnitude: f64, range_nt: (f64, f64)) -> Option<Units> {
    CANDIDATES.into_iter().find(|u| {
        u.to_nt_factor(None)
            .is_ok_and(|k| in_range(magnitude * k, range_nt))
    })
}

fn in_range(v: f64, (lo, hi): (f64, f64)) -> bool {
    (lo..=hi).contains(&v)
}

/// The refusal as the user reads it: what the magnitude is, what it should be, and the flag.
fn implausible_sentence(
    magnitude: f64,
    assumed: Units,
    likely: Option<Units>,
    (lo, hi): (f64, f64),
) -> String {
    let counts = "--units counts --field NT";
    let hint = match likely {
        Some(u) => format!(
            "{}? pass --units {u} (or, if these are a sensor's counts, {counts})",
            unit_name(u)
        ),
        None => format!("a sensor's counts? pass {counts} (or --lat, --lon and --date)"),
    };
    format!(
        "the readings' magnitude is {} (read as {assumed}: {} nT, not an Earth field of {}–{} nT): {hint}",
        significant(magnitude),
        significant(magnitude * assumed.to_nt_factor(None).unwrap_or(1.0)),
        thousands(lo),
        thousands(hi),
    )
}

/// A unit as a person names it in a question ("gauss?").
fn unit_name(u: Units) -> &'static str {
    match u {
        Units::NanoTesla => "nT",
        Units::MicroTesla => "µT",
        Units::MilliGauss => "mG",
        Units::Gauss => "gauss",
        Units::Volt => "volts",
        Units::Counts => "counts",
    }
}

/// Three significant digits, without an exponent for the sizes a field file holds.
fn significant(v: f64) -> String {
    let a = v.abs();
    if a >= 1e7 || (a > 0.0 && a < 1e-3) {
        return format!("{v:.2e}");
    }
    let digits = if a >= 100.0 {
        0
    } else {
        (2 - a.log10().floor() as i32).max(0) as usize
    };
    if a >= 1000.0 {
        thousands(v)
    } else {
        format!("{v:.digits$}")
    }
}

/// An integer with thousands separated by commas (`45,000`).
fn thousands(v: f64) -> String {
    let n = v.round() as i64;
    let digits = n.unsigned_abs().to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    if n < 0 { format!("-{out}") } else { out }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The refusal of a magnitude read as nT.
    fn refused_as_nt(magnitude: f64) -> UnitsRefused {
        check_units(magnitude, Units::NanoTesla, 1.0, None).unwrap_err()
    }

    #[test]
    fn an_earth_field_in_the_units_assumed_passes() {
        assert_eq!(check_units(45_000.0, Units::NanoTesla, 1.0, None), Ok(()));
        // 0.452 G read as gauss: 45,200 nT.
        assert_eq!(check_units(45_200.0, Units::Gauss, 1e5, None), Ok(()));
        // The real MEMS spin: 0.621 G typical raw |B| (its offset adds to its 0.31 G field).
        assert_eq!(check_units(62_100.0, Units::Gauss, 1e5, None), Ok(()));
        // Counts are scaled by the fit: any magnitude.
        assert_eq!(check_units(1_145.5, Units::Counts, 1.0, None), Ok(()));
    }

    #[test]
    fn gauss_read_as_nt_is_refused_with_the_gauss_hint() {
        let e = refused_as_nt(0.452);
        assert_eq!(
            e,
            UnitsRefused::Implausible {
                magnitude: 0.452,
                assumed: Units::NanoTesla,
                likely: Some(Units::Gauss),
                range_nt: EARTH_FIELD_RANGE_NT,
            }
        );
        let m = e.to_string();
        assert!(
            m.starts_with("the readings' magnitude is 0.452 (")
                && m.contains("gauss? pass --units G"),
            "{m}"
        );
    }

    #[test]
    fn each_unit_is_told_by_its_magnitude() {
        let likely = |m: f64| match refused_as_nt(m) {
            UnitsRefused::Implausible { likely, .. } => likely,
            e => panic!("{e}"),
        };
        assert_eq!(likely(45.1), Some(Units::MicroTesla));
        assert_eq!(likely(452.0), Some(Units::MilliGauss));
        assert_eq!(likely(0.452), Some(Units::Gauss));
        // A QMC5883L's ~1,100 counts: no fixed unit makes them an Earth field.
        assert_eq!(likely(1_145.5), None);
        // The band never holds two units: each magnitude has one answer at most.
        let (lo, hi) = EARTH_FIELD_RANGE_NT;
        assert!(hi / lo < 10.0);
        let (lo, hi) = plausible_range_nt(Some(45_000.0));
        assert!(hi / lo < 10.0);
        let m = refused_as_nt(45.1).to_string();
        assert!(m.contains("µT? pass --units uT"), "{m}");
        let m = refused_as_nt(1_145.5).to_string();
        assert!(
            m.contains("is 1,146 (read as nT: 1,146 nT") && m.contains("--units counts --field NT"),
            "{m}"
        );
        // nT read as µT: 45,000 µT is 45 mT; the hint is nT.
        let e = check_units(45e6, Units::MicroTesla, 1e3, None).unwrap_err();
        assert!(e.to_string().contains("pass --units nT"), "{e}");
    }

    #[test]
    fn a_named_field_narrows_the_band() {
        // 60,000 nT where the WMM says 25,000: beyond a factor of 2.2, refused.
        assert!(check_units(60_000.0, Units::NanoTesla, 1.0, Some(25_000.0)).is_err());
        assert_eq!(
            check_units(50_000.0, Units::NanoTesla, 1.0, Some(25_000.0)),
            Ok(())
        );
        // 10,000 nT is no Earth field, but it is a coil's when the run names 10,000 nT.
        assert!(check_units(10_000.0, Units::NanoTesla, 1.0, None).is_err());
        assert_eq!(
            check_units(10_000.0, Units::NanoTesla, 1.0, Some(10_000.0)),
            Ok(())
        );
        // A coil's 100 µT, named: plausible though beyond the Earth's band.
        assert_eq!(
            check_units(100_000.0, Units::NanoTesla, 1.0, Some(100_000.0)),
            Ok(())
        );
        assert_eq!(plausible_range_nt(Some(f64::NAN)), EARTH_FIELD_RANGE_NT);
    }

    #[test]
    fn nothing_to_judge_is_refused() {
        assert!(matches!(
            check_units(0.0, Units::NanoTesla, 1.0, None),
            Err(UnitsRefused::NoMagnitude(_))
        ));
        assert!(check_units(f64::NAN, Units::Counts, 1.0, None).is_err());
    }

    #[test]
    fn figures_read_as_a_person_writes_them() {
        assert_eq!(significant(0.452), "0.452");
        assert_eq!(significant(45.1), "45.1");
        assert_eq!(significant(452.0), "452");
        assert_eq!(significant(45_200.0), "45,200");
        assert_eq!(thousands(-1_234_567.0), "-1,234,567");
    }
}
