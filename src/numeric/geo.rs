//! WGS 84 latitude/longitude ↔ UTM easting/northing (Krüger's series to third order in n, as
//! given by Karney 2011: well under a millimetre inside a zone), with the zone's EPSG code.
//!
//! UTM is chosen over a local tangent plane because a map handed on must open in GIS at the
//! right place: a UTM grid is a projected CRS every GIS knows by its EPSG code (326zz north,
//! 327zz south), and over a survey field (tens to hundreds of metres) it is a metric frame whose
//! scale error (≤ 0.04 % near the central meridian) is far below what a walk resolves.

use std::f64::consts::PI;

/// WGS 84 semi-major axis, m.
const A_M: f64 = 6_378_137.0;
/// WGS 84 flattening.
const F: f64 = 1.0 / 298.257_223_563;
/// UTM's scale on the central meridian.
const K0: f64 = 0.9996;
const FALSE_EASTING_M: f64 = 500_000.0;
const FALSE_NORTHING_SOUTH_M: f64 = 10_000_000.0;

/// A UTM zone: 1–60 and the hemisphere.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct UtmZone {
    pub number: u8,
    pub north: bool,
}

impl UtmZone {
    /// The zone a point falls in (the standard 6° zones; Norway's and Svalbard's exceptions are
    /// not applied: a survey in one zone stays in it).
    pub fn of(lat_deg: f64, lon_deg: f64) -> UtmZone {
        let lon = (lon_deg + 180.0).rem_euclid(360.0);
        let number = ((lon / 6.0).floor() as i64).clamp(0, 59) as u8 + 1;
        UtmZone {
            number,
            north: lat_deg >= 0.0,
        }
    }

    /// EPSG code of WGS 84 / UTM in this zone (32601–32660 north, 32701–32760 south).
    pub fn epsg(&self) -> u32 {
        (if self.north { 32600 } else { 32700 }) + self.number as u32
    }

    /// Longitude of the zone's central meridian, degrees.
    pub fn central_meridian_deg(&self) -> f64 {
        -183.0 + 6.0 * self.number as f64
    }

    /// "33N", "19S".
    pub fn label(&self) -> String {
        format!("{}{}", self.number, if self.north { 'N' } else { 'S' })
    }
}

/// A point in UTM.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Utm {
    pub zone: UtmZone,
    pub easting_m: f64,
    pub northing_m: f64,
}

/// A latitude or longitude outside the globe, or not a number.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error(
    "latitude {lat_deg}, longitude {lon_deg}: not a place UTM covers (|lat| ≤ 84°, |lon| ≤ 180°)"
)]
pub struct GeoError {
    pub lat_deg: f64,
    pub lon_deg: f64,
}

struct Series {
    /// Rectifying radius times k0.
    ka: f64,
    alpha: [f64; 3],
    beta: [f64; 3],
    delta: [f64; 3],
    /// 2√n/(1+n): the conformal latitude's factor.
    e_conf: f64,
}

fn series() -> Series {
    let n = F / (2.0 - F);
    let (n2, n3) = (n * n, n * n * n);
    Series {
        ka: K0 * A_M / (1.0 + n) * (1.0 + n2 / 4.0 + n2 * n2 / 64.0),
        alpha: [
            n / 2.0 - 2.0 * n2 / 3.0 + 5.0 * n3 / 16.0,
            13.0 * n2 / 48.0 - 3.0 * n3 / 5.0,
            61.0 * n3 / 240.0,
        ],
        beta: [
            n / 2.0 - 2.0 * n2 / 3.0 + 37.0 * n3 / 96.0,
            n2 / 48.0 + n3 / 15.0,
            17.0 * n3 / 480.0,
        ],
        delta: [
            2.0 * n - 2.0 * n2 / 3.0 - 2.0 * n3,
            7.0 * n2 / 3.0 - 8.0 * n3 / 5.0,
            56.0 * n3 / 15.0,
        ],
        e_conf: 2.0 * n.sqrt() / (1.0 + n),
    }
}

/// Projects into the zone the point falls in.
pub fn to_utm(lat_deg: f64, lon_deg: f64) -> Result<Utm, GeoError> {
    to_utm_in(UtmZone::of(lat_deg, lon_deg), lat_deg, lon_deg)
}

/// Projects into a given zone (a survey that crosses a zone edge stays in the zone it began in).
pub fn to_utm_in(zone: UtmZone, lat_deg: f64, lon_deg: f64) -> Result<Utm, GeoError> {
    if !(lat_deg.is_finite() && lon_deg.is_finite() && lat_deg.abs() <= 84.0 + 1e-9)
        || lon_deg.abs() > 180.0
    {
        return Err(GeoError { lat_deg, lon_deg });
    }
    let s = series();
    let phi = lat_deg.to_radians();
    let mut dlon = (lon_deg - zone.central_meridian_deg()).rem_euclid(360.0);
    if dlon > 180.0 {
        dlon -= 360.0;
    }
    let dl = dlon.to_radians();
    let sp = phi.sin();
    let t = (sp.atanh() - s.e_conf * (s.e_conf * sp).atanh()).sinh();
    let xi_p = t.atan2(dl.cos());
    let eta_p = (dl.sin() / (1.0 + t * t).sqrt()).atanh();
    let (mut xi, mut eta) = (xi_p, eta_p);
    for (j, a) in s.alpha.iter().enumerate() {
        let k = 2.0 * (j + 1) as f64;
        xi += a * (k * xi_p).sin() * (k * eta_p).cosh();
        eta += a * (k * xi_p).cos() * (k * eta_p).sinh();
    }
    let false_n = if zone.north {
        0.0
    } else {
        FALSE_NORTHING_SOUTH_M
    };
    Ok(Utm {
        zone,
        easting_m: FALSE_EASTING_M + s.ka * eta,
        northing_m: false_n + s.ka * xi,
    })
}

/// Back from UTM to latitude and longitude, degrees.
pub fn from_utm(p: &Utm) -> (f64, f64) {
    let s = series();
    let false_n = if p.zone.north {
        0.0
    } else {
        FALSE_NORTHING_SOUTH_M
    };
    let xi = (p.northing_m - false_n) / s.ka;
    let eta = (p.easting_m - FALSE_EASTING_M) / s.ka;
    let (mut xi_p, mut eta_p) = (xi, eta);
    for (j, b) in s.beta.iter().enumerate() {
        let k = 2.0 * (j + 1) as f64;
        xi_p -= b * (k * xi).sin() * (k * eta).cosh();
        eta_p -= b * (k * xi).cos() * (k * eta).sinh();
    }
    let chi = (xi_p.sin() / eta_p.cosh()).asin();
    let mut phi = chi;
    for (j, d) in s.delta.iter().enumerate() {
        phi += d * (2.0 * (j + 1) as f64 * chi).sin();
    }
    let lon = p.zone.central_meridian_deg() + eta_p.sinh().atan2(xi_p.cos()).to_degrees();
    let lon = (lon + 180.0).rem_euclid(360.0) - 180.0;
    (phi * 180.0 / PI, lon)
}

/// A local metric frame: UTM in one zone, less a false origin (so the numbers a map carries stay
/// small and its cells exact in f64). `x_m` is east, `y_m` north of the origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalFrame {
    pub zone: UtmZone,
    pub origin_e_m: f64,
    pub origin_n_m: f64,
}

impl LocalFrame {
    /// The frame whose origin is the whole metre at or below `lat, lon` in its zone.
    pub fn about(lat_deg: f64, lon_deg: f64) -> Result<LocalFrame, GeoError> {
        let u = to_utm(lat_deg, lon_deg)?;
        Ok(LocalFrame {
            zone: u.zone,
            origin_e_m: u.easting_m.floor(),
            origin_n_m: u.northing_m.floor(),
        })
    }

    /// (x east, y north) of a point, m.
    pub fn to_local(&self, lat_deg: f64, lon_deg: f64) -> Result<(f64, f64), GeoError> {
        let u = to_utm_in(self.zone, lat_deg, lon_deg)?;
        Ok((
            u.easting_m - self.origin_e_m,
            u.northing_m - self.origin_n_m,
        ))
    }

    /// Latitude and longitude of a local point.
    pub fn to_latlon(&self, x_m: f64, y_m: f64) -> (f64, f64) {
        from_utm(&Utm {
            zone: self.zone,
            easting_m: self.origin_e_m + x_m,
            northing_m: self.origin_n_m + y_m,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_equator_at_a_central_meridian_is_the_false_origin() {
        let u = to_utm(0.0, 3.0).unwrap();
        assert_eq!(
            u.zone,
            UtmZone {
                number: 31,
                north: true
            }
        );
        assert!((u.easting_m - 500_000.0).abs() < 1e-6 && u.northing_m.abs() < 1e-6);
    }

    #[test]
    fn a_known_point_and_zone_edges() {
        // (0°, 0°) lies 3° west of zone 31's meridian: E = 166 021.443 m (a textbook value).
        let u = to_utm(0.0, 0.0).unwrap();
        assert!((u.easting_m - 166_021.443).abs() < 0.01, "{u:?}");
        assert_eq!(UtmZone::of(60.0, 30.2).number, 36);
        assert_eq!(UtmZone::of(-33.9, 18.4).epsg(), 32734);
        assert_eq!(UtmZone::of(10.0, 180.0).number, 1);
        assert!(to_utm(85.0, 0.0).is_err() && to_utm(f64::NAN, 0.0).is_err());
    }

    #[test]
    fn round_trips_below_a_millimetre_across_a_zone() {
        for lat in [-80.0, -33.9, 0.0, 12.5, 45.0, 60.02, 83.9] {
            for dlon in [-3.0, -1.2, 0.0, 0.7, 2.99] {
                let zone = UtmZone::of(lat, 33.0);
                let lon = 33.0 + dlon;
                let u = to_utm_in(zone, lat, lon).unwrap();
                let (la, lo) = from_utm(&u);
                let back = to_utm_in(zone, la, lo).unwrap();
                let err = (back.easting_m - u.easting_m).hypot(back.northing_m - u.northing_m);
                assert!(err < 1e-3, "{lat},{lon}: {err}");
                assert!((la - lat).abs() < 1e-8 && (lo - lon).abs() < 1e-8);
            }
        }
    }

    #[test]
    fn a_local_frame_keeps_metres() {
        let f = LocalFrame::about(60.02, 30.23).unwrap();
        let (x, y) = f.to_local(60.02, 30.23).unwrap();
        assert!((0.0..1.0).contains(&x) && (0.0..1.0).contains(&y));
        let (la, lo) = f.to_latlon(10.0, 20.0);
        let (x2, y2) = f.to_local(la, lo).unwrap();
        assert!((x2 - 10.0).abs() < 1e-3 && (y2 - 20.0).abs() < 1e-3);
        // One minute of latitude is about 1 855 m at 60°N.
        let (_, y3) = f.to_local(60.02 + 1.0 / 60.0, 30.23).unwrap();
        assert!((y3 - y - 1855.0).abs() < 10.0, "{}", y3 - y);
    }
}
