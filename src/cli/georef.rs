//! Georeferencing flags shared by `map` and `grid`: where a local survey lies (`--origin`,
//! `--azimuth`), which projected frame the coordinates are in (`--epsg`, `--utm-zone`), and
//! the targets as GeoJSON.

use crate::echo::Num;
use crate::io::export_geo::Crs;
use crate::survey::geo::{Placement, UtmZone};
use anyhow::bail;
use std::path::PathBuf;

/// The largest easting or northing an `--origin` may have, m: a UTM northing is at most
/// 10,000 km, other projected frames on the Earth stay within some 40,000 km; beyond this is a
/// typo (at 1e300 the map's triangulation gave out, naming no flag; at 1e17 a 0.25 m cell is
/// below f64's resolution).
const MAX_PROJECTED_M: f64 = 1e8;

#[derive(Debug, Default, Clone, clap::Args)]
pub struct GeorefArgs {
    /// Place a local survey: the projected easting,northing of its origin (x = 0, y = 0), m.
    #[arg(long, value_name = "E,N", allow_hyphen_values = true)]
    pub origin: Option<String>,
    /// With --origin: bearing of the survey's +y axis, degrees clockwise from grid north.
    #[arg(
        long,
        value_name = "DEG",
        allow_hyphen_values = true,
        requires = "origin"
    )]
    pub azimuth: Option<f64>,
    /// The projected frame of the coordinates (or of --origin), as an EPSG code (WGS 84 / UTM
    /// zones 32601–32660, 32701–32760 get a .prj and lat/lon).
    #[arg(long, value_name = "CODE", conflicts_with = "utm_zone")]
    pub epsg: Option<u32>,
    /// The projected frame as a WGS 84 UTM zone, e.g. 33N.
    #[arg(long, value_name = "ZONE")]
    pub utm_zone: Option<String>,
    /// Where to write the targets as GeoJSON (lon/lat when the frame is known).
    #[arg(long, value_name = "FILE.geojson")]
    pub targets_geojson: Option<PathBuf>,
}

impl GeorefArgs {
    /// True when any of these flags was given.
    pub fn asked(&self) -> bool {
        self.origin.is_some()
            || self.azimuth.is_some()
            || self.epsg.is_some()
            || self.utm_zone.is_some()
            || self.targets_geojson.is_some()
    }

    /// The placement `--origin`/`--azimuth` ask for.
    pub fn placement(&self) -> anyhow::Result<Option<Placement>> {
        let Some(o) = &self.origin else {
            return Ok(None);
        };
        let parts: Vec<&str> = o.split(',').map(str::trim).collect();
        let nums: Vec<f64> = parts.iter().filter_map(|p| p.parse().ok()).collect();
        if parts.len() != 2 || nums.len() != 2 || !nums.iter().all(|v| v.is_finite()) {
            bail!("--origin needs two numbers E,N (m), got '{o}'");
        }
        if let Some(v) = nums.iter().find(|v| v.abs() > MAX_PROJECTED_M) {
            bail!(
                "--origin: {} m is beyond any projected coordinate (|E|, |N| ≤ {} m); give the survey origin's easting,northing",
                Num(*v),
                Num(MAX_PROJECTED_M)
            );
        }
        let az = self.azimuth.unwrap_or(0.0);
        if !az.is_finite() {
            bail!(
                "--azimuth must be a number of degrees, got {}",
                crate::echo::Num(az)
            );
        }
        Ok(Some(Placement {
            origin_e_m: nums[0],
            origin_n_m: nums[1],
            azimuth_deg: az,
        }))
    }

    /// The frame `--epsg`/`--utm-zone` name, or `found` (a file's lat/lon projected to UTM).
    pub fn crs(&self, found: Option<UtmZone>) -> anyhow::Result<Option<Crs>> {
        if let Some(z) = &self.utm_zone {
            return match UtmZone::parse(z) {
                Some(z) => Ok(Some(Crs::Utm(z))),
                None => bail!("--utm-zone must be 1…60 with N or S, e.g. 33N; got '{z}'"),
            };
        }
        if let Some(c) = self.epsg {
            return Ok(Some(Crs::from_epsg(c)));
        }
        Ok(found.map(Crs::Utm))
    }
}
