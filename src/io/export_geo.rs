//! Georeferenced sidecars of a map bundle: the `.prj` (OGC WKT 1) beside a grid, the world
//! file (`.pgw`) beside the PNG, and the targets with projected and latitude/longitude
//! coordinates as CSV and GeoJSON. The grid and targets are already in the projected frame
//! (a local survey is placed before it is gridded); these files say which frame that is.

use super::export::num;
use super::map_png::{PngOptions, png_world_file};
use crate::survey::geo::{TransverseMercator, UtmZone};
use crate::survey::grid::Grid;
use crate::survey::targets::Target;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The projected frame the outputs are in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Crs {
    /// WGS 84 / UTM.
    Utm(UtmZone),
    /// A Transverse Mercator plane of our own on WGS 84 (a local survey centred on a point).
    Tm(TransverseMercator),
    /// An EPSG code this program has no definition of: no `.prj`, no latitude/longitude.
    Epsg(u32),
}

impl Crs {
    /// The projection, where it is known.
    pub fn projection(&self) -> Option<TransverseMercator> {
        match self {
            Crs::Utm(z) => Some(z.projection()),
            Crs::Tm(p) => Some(*p),
            Crs::Epsg(_) => None,
        }
    }

    /// A name for reports.
    pub fn name(&self) -> String {
        match self {
            Crs::Utm(z) => format!(
                "WGS 84 / UTM zone {}{} (EPSG:{})",
                z.zone,
                if z.north { "N" } else { "S" },
                z.epsg()
            ),
            Crs::Tm(p) => format!(
                "WGS 84 / local Transverse Mercator at {:.6}°, {:.6}°",
                p.latitude_of_origin_deg, p.central_meridian_deg
            ),
            Crs::Epsg(c) => format!("EPSG:{c}"),
        }
    }

    /// An EPSG code: WGS 84 UTM zones are known; others are kept as codes.
    pub fn from_epsg(code: u32) -> Crs {
        match UtmZone::from_epsg(code) {
            Some(z) => Crs::Utm(z),
            None => Crs::Epsg(code),
        }
    }
}

fn g(v: f64) -> String {
    // WKT numbers: shortest round-trip form.
    format!("{v}")
}

/// OGC WKT 1 of the frame (what `.prj` files hold and GDAL reads), `None` for an EPSG code
/// without a definition here.
pub fn wkt(crs: &Crs) -> Option<String> {
    let (name, p, authority) = match crs {
        Crs::Utm(z) => (
            format!(
                "WGS 84 / UTM zone {}{}",
                z.zone,
                if z.north { "N" } else { "S" }
            ),
            z.projection(),
            format!(",AUTHORITY[\"EPSG\",\"{}\"]", z.epsg()),
        ),
        Crs::Tm(p) => ("WGS 84 / fluxmap local TM".to_string(), *p, String::new()),
        Crs::Epsg(_) => return None,
    };
    Some(format!(
        "PROJCS[\"{name}\",GEOGCS[\"WGS 84\",DATUM[\"WGS_1984\",SPHEROID[\"WGS 84\",6378137,298.257223563,AUTHORITY[\"EPSG\",\"7030\"]],AUTHORITY[\"EPSG\",\"6326\"]],PRIMEM[\"Greenwich\",0,AUTHORITY[\"EPSG\",\"8901\"]],UNIT[\"degree\",0.0174532925199433,AUTHORITY[\"EPSG\",\"9122\"]],AUTHORITY[\"EPSG\",\"4326\"]],PROJECTION[\"Transverse_Mercator\"],PARAMETER[\"latitude_of_origin\",{}],PARAMETER[\"central_meridian\",{}],PARAMETER[\"scale_factor\",{}],PARAMETER[\"false_easting\",{}],PARAMETER[\"false_northing\",{}],UNIT[\"metre\",1,AUTHORITY[\"EPSG\",\"9001\"]],AXIS[\"Easting\",EAST],AXIS[\"Northing\",NORTH]{authority}]",
        g(p.latitude_of_origin_deg),
        g(p.central_meridian_deg),
        g(p.scale),
        g(p.false_easting_m),
        g(p.false_northing_m),
    ))
}

/// The world file of the PNG: pixel size, rotations, and the upper-left pixel's centre.
pub fn world_file_text(grid: &Grid, o: &PngOptions) -> String {
    let w = png_world_file(grid, o);
    w.iter().map(|v| format!("{}\n", num_long(*v))).collect()
}

fn num_long(v: f64) -> String {
    // World files want full precision (a 0.05 m pixel at an easting of 500 000 m).
    format!("{v:.10}")
        .trim_end_matches('0')
        .trim_end_matches('.')
        .to_string()
}

/// The header of the georeferenced targets CSV: the plain targets' columns first.
pub const GEO_TARGETS_HEADER: &str = "x,y,amplitude_nt,depth_m,moment_am2,quality,easting,northing,lat,lon,sigma_x_m,sigma_y_m,sigma_depth_m,depth_note";

fn opt(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        String::new()
    }
}

/// Latitude and longitude of a target, where the frame is known.
fn lat_lon(crs: Option<&Crs>, t: &Target) -> (f64, f64) {
    crs.and_then(|c| c.projection())
        .map(|p| p.inverse(t.x_m, t.y_m))
        .unwrap_or((f64::NAN, f64::NAN))
}

/// "deeper than 5.00 m (unresolved)", "" otherwise.
pub fn depth_note(t: &Target) -> String {
    if t.depth_unresolved && t.depth_m.is_finite() {
        format!("deeper than {:.2} m (unresolved)", t.depth_m)
    } else {
        String::new()
    }
}

/// Targets with projected and lat/lon coordinates and their σ. A depth at the fit's limit is
/// left empty in `depth_m`, and said in `depth_note`.
pub fn targets_geo_csv(targets: &[Target], crs: Option<&Crs>) -> String {
    let mut s = String::from(GEO_TARGETS_HEADER);
    s.push('\n');
    for t in targets {
        let (lat, lon) = lat_lon(crs, t);
        let depth = if t.depth_unresolved {
            f64::NAN
        } else {
            t.depth_m
        };
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            opt(t.x_m, 3),
            opt(t.y_m, 3),
            opt(t.amplitude_nt, 2),
            opt(depth, 3),
            opt(t.moment_am2, 4),
            opt(t.quality, 4),
            opt(t.x_m, 3),
            opt(t.y_m, 3),
            opt(lat, 8),
            opt(lon, 8),
            opt(t.sigma_x_m, 3),
            opt(t.sigma_y_m, 3),
            opt(t.sigma_depth_m, 3),
            depth_note(t),
        );
    }
    s
}

fn json_num(v: f64) -> serde_json::Value {
    serde_json::Number::from_f64(v).map_or(serde_json::Value::Null, serde_json::Value::Number)
}

/// Targets as a GeoJSON FeatureCollection: points in WGS 84 longitude/latitude (RFC 7946)
/// where the frame is known, else in the survey's own metres (and then said in `crs_note`).
pub fn targets_geojson(targets: &[Target], crs: Option<&Crs>) -> String {
    let known = crs.and_then(|c| c.projection()).is_some();
    let features: Vec<serde_json::Value> = targets
        .iter()
        .map(|t| {
            let (lat, lon) = lat_lon(crs, t);
            let coords = if known { [lon, lat] } else { [t.x_m, t.y_m] };
            serde_json::json!({
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": [json_num(coords[0]), json_num(coords[1])]},
                "properties": {
                    "easting": json_num(t.x_m),
                    "northing": json_num(t.y_m),
                    "amplitude_nt": json_num(t.amplitude_nt),
                    "depth_m": json_num(if t.depth_unresolved { f64::NAN } else { t.depth_m }),
                    "depth_note": depth_note(t),
                    "moment_am2": json_num(t.moment_am2),
                    "quality": json_num(t.quality),
                    "sigma_x_m": json_num(t.sigma_x_m),
                    "sigma_y_m": json_num(t.sigma_y_m),
                    "sigma_depth_m": json_num(t.sigma_depth_m),
                }
            })
        })
        .collect();
    let mut fc = serde_json::json!({"type": "FeatureCollection", "features": features});
    if !known {
        fc["crs_note"] = serde_json::Value::String(match crs {
            Some(c) => format!(
                "coordinates in {} metres (no definition here to convert to lat/lon)",
                c.name()
            ),
            None => "coordinates in the survey's local metres (place it with --origin and --epsg)"
                .into(),
        });
    }
    serde_json::to_string_pretty(&fc).unwrap_or_default() + "\n"
}

/// `map.asc` → `map.prj`; `map.png` → `map.pgw`.
pub fn sidecar(path: &Path, ext: &str) -> PathBuf {
    path.with_extension(ext)
}

/// Header fields of an ESRI ASCII grid (for checks): ncols, nrows, xllcorner, yllcorner,
/// cellsize.
pub fn esri_corner(grid: &Grid) -> (f64, f64) {
    let half = 0.5 * grid.cell_m;
    (grid.x0_m - half, grid.y0_m - half)
}

/// Rounded like the grid header writes it, for reports.
pub fn corner_text(grid: &Grid) -> String {
    let (x, y) = esri_corner(grid);
    format!("({}, {})", num(x), num(y))
}
