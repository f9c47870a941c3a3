//! The Earth's main field at a place: one type for the calibration and the simulator, and its
//! value at a place and date from the World Magnetic Model (WMM2025).

use world_magnetic_model::GeomagneticField;
use world_magnetic_model::time::{Date, Month};
use world_magnetic_model::uom::si::angle::degree;
use world_magnetic_model::uom::si::f32::{Angle, Length};
use world_magnetic_model::uom::si::length::meter;
use world_magnetic_model::uom::si::magnetic_flux_density::nanotesla;

/// The study's approximation of the Earth field strength, nT.
pub const DEFAULT_FIELD_NT: f64 = 45_000.0;
/// The site's Earth-field inclination when none is given, degrees (positive down): the field
/// the simulator puts a survey in and the field direction `map`, `grid` and the live map fit
/// targets with, so a simulated survey maps with the field it was made in. Stated once here.
pub const DEFAULT_INCLINATION_DEG: f64 = 60.0;
/// The site's declination when none is given, degrees east (along the strips' +y).
pub const DEFAULT_DECLINATION_DEG: f64 = 0.0;

/// The main field of the Earth at a place, as a vector in the world frame (x east, y north,
/// z up). The calibration takes its strength for `--lat/--lon/--date`; the simulator moves a
/// sensor through it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EarthField {
    /// (east, north, up) components, nT.
    pub vector_nt: [f64; 3],
}

impl Default for EarthField {
    /// 45,000 nT at the default inclination and declination (a mid-latitude site).
    fn default() -> Self {
        EarthField::from_elements(
            DEFAULT_FIELD_NT,
            DEFAULT_INCLINATION_DEG,
            DEFAULT_DECLINATION_DEG,
        )
    }
}

impl EarthField {
    /// From total intensity, inclination (positive down, degrees) and declination (east of
    /// true north, degrees).
    pub fn from_elements(total_nt: f64, inclination_deg: f64, declination_deg: f64) -> Self {
        let (si, ci) = inclination_deg.to_radians().sin_cos();
        let (sd, cd) = declination_deg.to_radians().sin_cos();
        let horizontal = total_nt * ci;
        EarthField {
            vector_nt: [horizontal * sd, horizontal * cd, -total_nt * si],
        }
    }

    /// Total intensity |B|, nT.
    pub fn total_nt(&self) -> f64 {
        crate::sample::norm3(self.vector_nt)
    }

    /// The field's direction (unit vector).
    pub fn direction(&self) -> [f64; 3] {
        let t = self.total_nt();
        [
            self.vector_nt[0] / t,
            self.vector_nt[1] / t,
            self.vector_nt[2] / t,
        ]
    }

    /// Inclination, degrees, positive when the field points down.
    pub fn inclination_deg(&self) -> f64 {
        let [e, n, u] = self.vector_nt;
        (-u).atan2((e * e + n * n).sqrt()).to_degrees()
    }

    /// Declination, degrees east of north.
    pub fn declination_deg(&self) -> f64 {
        self.vector_nt[0].atan2(self.vector_nt[1]).to_degrees()
    }
}

/// Parses `YYYY-MM-DD`.
pub fn parse_date(text: &str) -> Result<(i32, u8, u8), String> {
    let parts: Vec<&str> = text.trim().split('-').collect();
    let bad = || format!("date '{text}' is not YYYY-MM-DD");
    if parts.len() != 3 {
        return Err(bad());
    }
    let y = parts[0].parse::<i32>().map_err(|_| bad())?;
    let m = parts[1].parse::<u8>().map_err(|_| bad())?;
    let d = parts[2].parse::<u8>().map_err(|_| bad())?;
    Ok((y, m, d))
}

/// The WMM field at `lat_deg`, `lon_deg` on the ground on a date (valid 2025–2029).
pub fn wmm_field(lat_deg: f64, lon_deg: f64, date: (i32, u8, u8)) -> Result<EarthField, String> {
    if !(-90.0..=90.0).contains(&lat_deg) || !(-180.0..=360.0).contains(&lon_deg) {
        return Err(format!(
            "latitude {lat_deg}° / longitude {lon_deg}° out of range (−90..90, −180..360)"
        ));
    }
    let month = Month::try_from(date.1).map_err(|_| format!("month {} is not 1..12", date.1))?;
    let day = Date::from_calendar_date(date.0, month, date.2)
        .map_err(|e| format!("date {}-{}-{}: {e}", date.0, date.1, date.2))?;
    let f = GeomagneticField::new(
        Length::new::<meter>(0.0),
        Angle::new::<degree>(lat_deg as f32),
        Angle::new::<degree>(lon_deg as f32),
        day,
    )
    .map_err(|e| format!("World Magnetic Model: {e}"))?;
    Ok(EarthField::from_elements(
        f.f().get::<nanotesla>() as f64,
        f.inclination().get::<degree>() as f64,
        f.declination().get::<degree>() as f64,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jerusalem_is_about_44000_nt() {
        let f = wmm_field(31.77, 35.21, (2026, 6, 1)).unwrap();
        assert!(
            (43_000.0..46_500.0).contains(&f.total_nt()),
            "{}",
            f.total_nt()
        );
        assert!(f.inclination_deg() > 40.0 && f.inclination_deg() < 50.0);
    }

    #[test]
    fn elements_give_the_vector() {
        let e = EarthField::from_elements(45_000.0, 60.0, 10.0);
        assert!((e.total_nt() - 45_000.0).abs() < 1e-9);
        assert!((e.inclination_deg() - 60.0).abs() < 1e-9);
        assert!((e.declination_deg() - 10.0).abs() < 1e-9);
        assert!(e.vector_nt[2] < 0.0, "the northern field points down");
    }

    #[test]
    fn bad_dates_and_places_are_refused() {
        assert!(parse_date("2026-13").is_err());
        assert!(wmm_field(31.0, 35.0, (2026, 2, 30)).is_err());
        assert!(wmm_field(95.0, 35.0, (2026, 2, 1)).is_err());
        assert!(wmm_field(31.0, 35.0, (2010, 2, 1)).is_err());
    }
}
