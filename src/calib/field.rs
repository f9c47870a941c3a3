//! The expected field strength at a place and date, from the World Magnetic Model (WMM2025).

use world_magnetic_model::GeomagneticField;
use world_magnetic_model::time::{Date, Month};
use world_magnetic_model::uom::si::angle::degree;
use world_magnetic_model::uom::si::f32::{Angle, Length};
use world_magnetic_model::uom::si::length::meter;
use world_magnetic_model::uom::si::magnetic_flux_density::nanotesla;

/// The main field of the Earth at a place.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EarthField {
    pub total_nt: f64,
    pub inclination_deg: f64,
    pub declination_deg: f64,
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
    Ok(EarthField {
        total_nt: f.f().get::<nanotesla>() as f64,
        inclination_deg: f.inclination().get::<degree>() as f64,
        declination_deg: f.declination().get::<degree>() as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jerusalem_is_about_44000_nt() {
        let f = wmm_field(31.77, 35.21, (2026, 6, 1)).unwrap();
        assert!((43_000.0..46_500.0).contains(&f.total_nt), "{}", f.total_nt);
        assert!(f.inclination_deg > 40.0 && f.inclination_deg < 50.0);
    }

    #[test]
    fn bad_dates_and_places_are_refused() {
        assert!(parse_date("2026-13").is_err());
        assert!(wmm_field(31.0, 35.0, (2026, 2, 30)).is_err());
        assert!(wmm_field(95.0, 35.0, (2026, 2, 1)).is_err());
        assert!(wmm_field(31.0, 35.0, (2010, 2, 1)).is_err());
    }
}
