//! Map projections for positioned surveys: WGS 84 latitude/longitude to a Transverse Mercator
//! plane (UTM, or a local one centred on the survey) and back, and the placement of a local
//! survey frame (metres from the start corner) on a projected one.
//!
//! Written here rather than taken from a crate: one projection is needed, Snyder's series
//! (USGS Professional Paper 1395, §8) are accurate to millimetres within a UTM zone, and a
//! full projection library would bring C (PROJ) or far more than is used. The round trip and
//! the meridian arc are tested below.

use serde::{Deserialize, Serialize};

/// WGS 84 semi-major axis, m, and flattening.
pub const WGS84_A_M: f64 = 6_378_137.0;
pub const WGS84_INV_F: f64 = 298.257_223_563;
/// UTM's scale on the central meridian, false easting and (southern) false northing.
pub const UTM_K0: f64 = 0.9996;
pub const UTM_FALSE_EASTING_M: f64 = 500_000.0;
pub const UTM_FALSE_NORTHING_SOUTH_M: f64 = 10_000_000.0;

/// A Transverse Mercator projection on WGS 84.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TransverseMercator {
    pub latitude_of_origin_deg: f64,
    pub central_meridian_deg: f64,
    pub scale: f64,
    pub false_easting_m: f64,
    pub false_northing_m: f64,
}

/// A UTM zone (1 … 60) and hemisphere.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct UtmZone {
    pub zone: u8,
    pub north: bool,
}

impl UtmZone {
    /// The zone a longitude falls in (the Norway and Svalbard exceptions aside).
    pub fn of(lat_deg: f64, lon_deg: f64) -> UtmZone {
        let lon = (lon_deg + 180.0).rem_euclid(360.0) - 180.0;
        let zone = (((lon + 180.0) / 6.0).floor() as i64).clamp(0, 59) as u8 + 1;
        UtmZone {
            zone,
            north: lat_deg >= 0.0,
        }
    }

    /// Parses `33N`, `33n`, `33S` or `33` (north).
    pub fn parse(s: &str) -> Option<UtmZone> {
        let s = s.trim();
        let (num, north) = match s.chars().last()? {
            'N' | 'n' => (&s[..s.len() - 1], true),
            'S' | 's' => (&s[..s.len() - 1], false),
            _ => (s, true),
        };
        let zone: u8 = num.trim().parse().ok()?;
        (1..=60).contains(&zone).then_some(UtmZone { zone, north })
    }

    /// The EPSG code of this zone on WGS 84 (326zz north, 327zz south).
    pub fn epsg(&self) -> u32 {
        (if self.north { 32600 } else { 32700 }) + self.zone as u32
    }

    /// The zone an EPSG code names, if it is a WGS 84 UTM one.
    pub fn from_epsg(code: u32) -> Option<UtmZone> {
        match code {
            32601..=32660 => Some(UtmZone {
                zone: (code - 32600) as u8,
                north: true,
            }),
            32701..=32760 => Some(UtmZone {
                zone: (code - 32700) as u8,
                north: false,
            }),
            _ => None,
        }
    }

    pub fn projection(&self) -> TransverseMercator {
        TransverseMercator {
            latitude_of_origin_deg: 0.0,
            central_meridian_deg: -183.0 + 6.0 * self.zone as f64,
            scale: UTM_K0,
            false_easting_m: UTM_FALSE_EASTING_M,
            false_northing_m: if self.north {
                0.0
            } else {
                UTM_FALSE_NORTHING_SOUTH_M
            },
        }
    }
}

fn e2() -> f64 {
    let f = 1.0 / WGS84_INV_F;
    f * (2.0 - f)
}

/// Length of the meridian from the equator to latitude φ (radians), m.
pub fn meridian_arc_m(phi: f64) -> f64 {
    let e2 = e2();
    let (e4, e6) = (e2 * e2, e2 * e2 * e2);
    WGS84_A_M
        * ((1.0 - e2 / 4.0 - 3.0 * e4 / 64.0 - 5.0 * e6 / 256.0) * phi
            - (3.0 * e2 / 8.0 + 3.0 * e4 / 32.0 + 45.0 * e6 / 1024.0) * (2.0 * phi).sin()
            + (15.0 * e4 / 256.0 + 45.0 * e6 / 1024.0) * (4.0 * phi).sin()
            - (35.0 * e6 / 3072.0) * (6.0 * phi).sin())
}

impl TransverseMercator {
    /// A plane centred on (lat, lon), scale 1, no false origin: metres east and north of it.
    pub fn local(lat_deg: f64, lon_deg: f64) -> TransverseMercator {
        TransverseMercator {
            latitude_of_origin_deg: lat_deg,
            central_meridian_deg: lon_deg,
            scale: 1.0,
            false_easting_m: 0.0,
            false_northing_m: 0.0,
        }
    }

    /// (latitude, longitude) in degrees → (easting, northing) in metres.
    pub fn forward(&self, lat_deg: f64, lon_deg: f64) -> (f64, f64) {
        let e2 = e2();
        let ep2 = e2 / (1.0 - e2);
        let phi = lat_deg.to_radians();
        let dl = (lon_deg - self.central_meridian_deg).to_radians();
        let (s, c) = phi.sin_cos();
        let n = WGS84_A_M / (1.0 - e2 * s * s).sqrt();
        let t = (s / c).powi(2);
        let cc = ep2 * c * c;
        let a = dl * c;
        let m = meridian_arc_m(phi);
        let m0 = meridian_arc_m(self.latitude_of_origin_deg.to_radians());
        let x = self.scale
            * n
            * (a + (1.0 - t + cc) * a.powi(3) / 6.0
                + (5.0 - 18.0 * t + t * t + 72.0 * cc - 58.0 * ep2) * a.powi(5) / 120.0);
        let y = self.scale
            * (m - m0
                + n * (s / c)
                    * (a * a / 2.0
                        + (5.0 - t + 9.0 * cc + 4.0 * cc * cc) * a.powi(4) / 24.0
                        + (61.0 - 58.0 * t + t * t + 600.0 * cc - 330.0 * ep2) * a.powi(6)
                            / 720.0));
        (x + self.false_easting_m, y + self.false_northing_m)
    }

    /// (easting, northing) in metres → (latitude, longitude) in degrees.
    pub fn inverse(&self, e_m: f64, n_m: f64) -> (f64, f64) {
        let e2 = e2();
        let ep2 = e2 / (1.0 - e2);
        let (x, y) = (e_m - self.false_easting_m, n_m - self.false_northing_m);
        let m = meridian_arc_m(self.latitude_of_origin_deg.to_radians()) + y / self.scale;
        let (e4, e6) = (e2 * e2, e2 * e2 * e2);
        let mu = m / (WGS84_A_M * (1.0 - e2 / 4.0 - 3.0 * e4 / 64.0 - 5.0 * e6 / 256.0));
        let r = (1.0 - e2).sqrt();
        let e1 = (1.0 - r) / (1.0 + r);
        let phi1 = mu
            + (3.0 * e1 / 2.0 - 27.0 * e1.powi(3) / 32.0) * (2.0 * mu).sin()
            + (21.0 * e1 * e1 / 16.0 - 55.0 * e1.powi(4) / 32.0) * (4.0 * mu).sin()
            + (151.0 * e1.powi(3) / 96.0) * (6.0 * mu).sin()
            + (1097.0 * e1.powi(4) / 512.0) * (8.0 * mu).sin();
        let (s1, c1) = phi1.sin_cos();
        let t1 = (s1 / c1).powi(2);
        let c1e = ep2 * c1 * c1;
        let w = 1.0 - e2 * s1 * s1;
        let n1 = WGS84_A_M / w.sqrt();
        let r1 = WGS84_A_M * (1.0 - e2) / w.powf(1.5);
        let d = x / (n1 * self.scale);
        let phi = phi1
            - (n1 * (s1 / c1) / r1)
                * (d * d / 2.0
                    - (5.0 + 3.0 * t1 + 10.0 * c1e - 4.0 * c1e * c1e - 9.0 * ep2) * d.powi(4)
                        / 24.0
                    + (61.0 + 90.0 * t1 + 298.0 * c1e + 45.0 * t1 * t1
                        - 252.0 * ep2
                        - 3.0 * c1e * c1e)
                        * d.powi(6)
                        / 720.0);
        let lam = (d - (1.0 + 2.0 * t1 + c1e) * d.powi(3) / 6.0
            + (5.0 - 2.0 * c1e + 28.0 * t1 - 3.0 * c1e * c1e + 8.0 * ep2 + 24.0 * t1 * t1)
                * d.powi(5)
                / 120.0)
            / c1;
        (
            phi.to_degrees(),
            self.central_meridian_deg + lam.to_degrees(),
        )
    }
}

/// Where a local survey frame (x across, y along the first strip, metres from the start
/// corner) lies on a projected one: its origin there and the bearing of its +y axis, degrees
/// clockwise from grid north.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    pub origin_e_m: f64,
    pub origin_n_m: f64,
    pub azimuth_deg: f64,
}

impl Placement {
    /// Local (x, y) → projected (E, N).
    pub fn place(&self, x_m: f64, y_m: f64) -> (f64, f64) {
        let (s, c) = self.azimuth_deg.to_radians().sin_cos();
        (
            self.origin_e_m + x_m * c + y_m * s,
            self.origin_n_m - x_m * s + y_m * c,
        )
    }
}

impl UtmZone {
    /// The zone's central meridian, degrees.
    pub fn central_meridian_deg(&self) -> f64 {
        -183.0 + 6.0 * self.zone as f64
    }

    /// `33N`, `33S`.
    pub fn label(&self) -> String {
        format!("{}{}", self.zone, if self.north { 'N' } else { 'S' })
    }
}

/// A point in a UTM zone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Utm {
    pub zone: UtmZone,
    pub easting_m: f64,
    pub northing_m: f64,
}

/// A latitude/longitude UTM does not cover (a receiver's nonsense, or a pole).
#[derive(Debug, thiserror::Error, PartialEq)]
#[error(
    "latitude {lat_deg}, longitude {lon_deg}: not a place UTM covers (|lat| ≤ 84°, |lon| ≤ 180°)"
)]
pub struct GeoError {
    pub lat_deg: f64,
    pub lon_deg: f64,
}

/// (lat, lon) in the UTM zone it falls in.
pub fn to_utm(lat_deg: f64, lon_deg: f64) -> Result<Utm, GeoError> {
    to_utm_in(UtmZone::of(lat_deg, lon_deg), lat_deg, lon_deg)
}

/// (lat, lon) in `zone` (a track that crosses a zone edge stays in its first zone).
pub fn to_utm_in(zone: UtmZone, lat_deg: f64, lon_deg: f64) -> Result<Utm, GeoError> {
    if !(lat_deg.is_finite() && lon_deg.is_finite() && lat_deg.abs() <= 84.0 + 1e-9)
        || lon_deg.abs() > 180.0
    {
        return Err(GeoError { lat_deg, lon_deg });
    }
    let (easting_m, northing_m) = zone.projection().forward(lat_deg, lon_deg);
    Ok(Utm {
        zone,
        easting_m,
        northing_m,
    })
}

/// A UTM point back to (lat, lon), degrees.
pub fn from_utm(p: &Utm) -> (f64, f64) {
    p.zone.projection().inverse(p.easting_m, p.northing_m)
}

/// A metric frame for a track: UTM minus a whole-metre origin near its first fix, so local
/// coordinates stay small and exact in f64 while the frame remains a known EPSG one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalFrame {
    pub zone: UtmZone,
    pub origin_e_m: f64,
    pub origin_n_m: f64,
}

impl LocalFrame {
    /// The frame about (lat, lon): its zone, the origin floored to whole metres.
    pub fn about(lat_deg: f64, lon_deg: f64) -> Result<LocalFrame, GeoError> {
        let u = to_utm(lat_deg, lon_deg)?;
        Ok(LocalFrame {
            zone: u.zone,
            origin_e_m: u.easting_m.floor(),
            origin_n_m: u.northing_m.floor(),
        })
    }

    /// (lat, lon) as metres east and north of the origin.
    pub fn to_local(&self, lat_deg: f64, lon_deg: f64) -> Result<(f64, f64), GeoError> {
        let u = to_utm_in(self.zone, lat_deg, lon_deg)?;
        Ok((
            u.easting_m - self.origin_e_m,
            u.northing_m - self.origin_n_m,
        ))
    }

    /// Metres east and north of the origin back to (lat, lon).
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
    fn utm_on_the_central_meridian_is_the_scaled_meridian_arc() {
        let z = UtmZone::of(45.0, 15.2);
        assert_eq!(
            z,
            UtmZone {
                zone: 33,
                north: true
            }
        );
        assert_eq!(z.epsg(), 32633);
        let (e, n) = z.projection().forward(45.0, 15.0);
        assert!((e - 500_000.0).abs() < 1e-6);
        // The WGS 84 meridian arc to 45° is 4 984 944.378 m.
        assert!((n - 0.9996 * 4_984_944.378).abs() < 0.01, "{n}");
    }

    #[test]
    fn forward_and_inverse_agree_across_a_zone() {
        for (lat, lon) in [
            (52.1, 12.1),
            (-33.9, 18.4),
            (0.5, 2.9),
            (60.0, 14.9),
            (10.0, 17.9),
        ] {
            let p = UtmZone::of(lat, lon).projection();
            let (e, n) = p.forward(lat, lon);
            let (la, lo) = p.inverse(e, n);
            assert!(
                (la - lat).abs() < 1e-8 && (lo - lon).abs() < 1e-8,
                "{lat},{lon}: {la},{lo}"
            );
        }
        let l = TransverseMercator::local(48.0, 11.0);
        let (e, n) = l.forward(48.0009, 11.0012);
        // 0.0009° of latitude ≈ 100 m, 0.0012° of longitude ≈ 89 m at 48°.
        assert!((n - 100.0).abs() < 0.5 && (e - 89.5).abs() < 0.5, "{e} {n}");
    }

    #[test]
    fn placement_rotates_clockwise() {
        let p = Placement {
            origin_e_m: 1000.0,
            origin_n_m: 2000.0,
            azimuth_deg: 90.0,
        };
        let (e, n) = p.place(0.0, 10.0);
        assert!((e - 1010.0).abs() < 1e-9 && (n - 2000.0).abs() < 1e-9);
        let (e, n) = p.place(1.0, 0.0);
        assert!((e - 1000.0).abs() < 1e-9 && (n - 1999.0).abs() < 1e-9);
    }

    #[test]
    fn zones_parse() {
        assert_eq!(
            UtmZone::parse("33N"),
            Some(UtmZone {
                zone: 33,
                north: true
            })
        );
        assert_eq!(
            UtmZone::parse("1s"),
            Some(UtmZone {
                zone: 1,
                north: false
            })
        );
        assert_eq!(UtmZone::parse("61"), None);
        assert_eq!(
            UtmZone::from_epsg(32733),
            Some(UtmZone {
                zone: 33,
                north: false
            })
        );
    }

    // Known answers for the UTM helpers the GNSS track uses (Krüger/Karney textbook values).

    #[test]
    fn the_equator_at_a_central_meridian_is_the_false_origin() {
        let u = to_utm(0.0, 3.0).unwrap();
        assert_eq!(
            u.zone,
            UtmZone {
                zone: 31,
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
        assert_eq!(UtmZone::of(60.0, 30.2).zone, 36);
        assert_eq!(UtmZone::of(-33.9, 18.4).epsg(), 32734);
        assert_eq!(UtmZone::of(10.0, 180.0).zone, 1);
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
                // The way back in metres on the ground (Snyder's series: mm within a zone).
                let ground_m =
                    ((la - lat) * 111_320.0).hypot((lo - lon) * 111_320.0 * lat.to_radians().cos());
                assert!(ground_m < 1e-3, "{lat},{lon}: back {ground_m} m");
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
