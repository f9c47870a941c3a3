//! Exports of a survey map: ESRI ASCII grid, Surfer ASCII (DSAA) grid, CSV points and targets,
//! and a PNG image (drawn in `map_png`: ticks, north arrow, colour bar, scale bar).
//!
//! The PNG is encoded by the `png` crate, deflate-compressed: Graph 1's flat colours took
//! 1.5 MB as stored blocks and ~10 kB compressed, and a large map's image shrinks the same way.

pub use super::map_png::{PngOptions, diverging, map_image, map_png};
use crate::survey::grid::Grid;
use crate::survey::pipeline::SurveyPoint;
use crate::survey::targets::Target;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Grid text formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum GridFormat {
    /// ESRI ASCII raster (.asc).
    #[default]
    Esri,
    /// Surfer 6 ASCII grid (DSAA, .grd).
    Surfer,
}

/// ESRI's conventional no-data value.
pub const ESRI_NODATA: f64 = -9999.0;
/// Surfer's blanking value.
pub const SURFER_BLANK: f64 = 1.70141e38;

pub(crate) fn num(v: f64) -> String {
    // Enough digits for nT to 0.001 without noise digits.
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// ESRI ASCII grid text. Rows run north to south; the corner is the lower-left cell's edge.
pub fn esri_ascii(grid: &Grid) -> String {
    let mut s = String::with_capacity(grid.nx * grid.ny * 8 + 200);
    let half = 0.5 * grid.cell_m;
    let _ = writeln!(s, "ncols {}", grid.nx);
    let _ = writeln!(s, "nrows {}", grid.ny);
    let _ = writeln!(s, "xllcorner {}", num(grid.x0_m - half));
    let _ = writeln!(s, "yllcorner {}", num(grid.y0_m - half));
    let _ = writeln!(s, "cellsize {}", num(grid.cell_m));
    let _ = writeln!(s, "NODATA_value {}", num(ESRI_NODATA));
    for j in (0..grid.ny).rev() {
        let row = &grid.values[j * grid.nx..(j + 1) * grid.nx];
        push_row(&mut s, row, ESRI_NODATA, false);
    }
    s
}

fn push_row(s: &mut String, row: &[f64], blank: f64, sci_blank: bool) {
    for (i, v) in row.iter().enumerate() {
        if i > 0 {
            s.push(' ');
        }
        if v.is_finite() {
            s.push_str(&num(*v));
        } else if sci_blank {
            s.push_str("1.70141e38");
        } else {
            s.push_str(&num(blank));
        }
    }
    s.push('\n');
}

/// Surfer 6 ASCII (DSAA) grid text. Rows run south to north; blanks are 1.70141e38.
pub fn surfer_dsaa(grid: &Grid) -> String {
    let mut s = String::with_capacity(grid.nx * grid.ny * 8 + 200);
    let (lo, hi) = grid.range().unwrap_or((0.0, 0.0));
    let _ = writeln!(s, "DSAA");
    let _ = writeln!(s, "{} {}", grid.nx, grid.ny);
    let _ = writeln!(s, "{} {}", num(grid.x0_m), num(grid.x_of(grid.nx - 1)));
    let _ = writeln!(s, "{} {}", num(grid.y0_m), num(grid.y_of(grid.ny - 1)));
    let _ = writeln!(s, "{} {}", num(lo), num(hi));
    for j in 0..grid.ny {
        let row = &grid.values[j * grid.nx..(j + 1) * grid.nx];
        push_row(&mut s, row, SURFER_BLANK, true);
    }
    s
}

/// Grid text in the chosen format.
pub fn grid_text(grid: &Grid, format: GridFormat) -> String {
    match format {
        GridFormat::Esri => esri_ascii(grid),
        GridFormat::Surfer => surfer_dsaa(grid),
    }
}

/// The header of `targets.csv` (a contract).
pub const TARGETS_HEADER: &str = "x,y,amplitude_nt,depth_m,moment_am2,quality";

fn opt(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        String::new()
    }
}

/// Targets as CSV; unknown depth and moment (no dipole fit) are left empty.
pub fn targets_csv(targets: &[Target]) -> String {
    let mut s = String::from(TARGETS_HEADER);
    s.push('\n');
    for t in targets {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{}",
            opt(t.x_m, 3),
            opt(t.y_m, 3),
            opt(t.amplitude_nt, 2),
            opt(t.depth_m, 3),
            opt(t.moment_am2, 4),
            opt(t.quality, 4)
        );
    }
    s
}

/// Positioned, levelled points as CSV `x,y,value_nt,strip,t`.
pub fn points_csv(points: &[SurveyPoint]) -> String {
    let mut s = String::with_capacity(points.len() * 40 + 32);
    s.push_str("x,y,value_nt,strip,t\n");
    for p in points {
        let _ = writeln!(
            s,
            "{:.4},{:.4},{:.3},{},{:.4}",
            p.x_m,
            p.y_m,
            p.value_nt,
            p.strip + 1,
            p.t
        );
    }
    s
}

/// A file could not be written (the output module's error names the file and says why, once).
#[derive(Debug, thiserror::Error)]
#[error("cannot write {cause}")]
pub struct WriteError {
    pub path: PathBuf,
    pub cause: crate::io::output::OutputError,
}

/// Writes text or bytes by the output rules (atomically for a regular file), naming the file in
/// the error.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    crate::io::output::write_bytes(path, bytes).map_err(|cause| WriteError {
        path: path.to_path_buf(),
        cause,
    })
}

/// One file of a map bundle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BundlePart {
    /// The grid as text in this format.
    Grid(GridFormat),
    /// The PNG image (colour scale, colour bar, scale bar, targets).
    Png,
    /// `targets.csv` ([`TARGETS_HEADER`]).
    Targets,
    /// The positioned, levelled points (`x,y,value_nt,strip,t`).
    Points,
}

/// What a map bundle is made of: the grid, its targets and the points it was gridded from.
#[derive(Clone, Copy, Debug)]
pub struct MapBundle<'a> {
    pub grid: &'a Grid,
    pub targets: &'a [Target],
    pub points: &'a [SurveyPoint],
}

/// The live map's bundle as the TUI exports it into a session directory: ESRI grid, targets,
/// PNG, under fixed names.
pub fn session_bundle_files(dir: &Path) -> [(BundlePart, PathBuf); 3] {
    [
        (BundlePart::Grid(GridFormat::Esri), dir.join("map.asc")),
        (BundlePart::Targets, dir.join("targets.csv")),
        (BundlePart::Png, dir.join("map.png")),
    ]
}

/// The bytes of one part of a bundle.
pub fn bundle_part_bytes(bundle: &MapBundle<'_>, part: BundlePart) -> Vec<u8> {
    match part {
        BundlePart::Grid(format) => grid_text(bundle.grid, format).into_bytes(),
        BundlePart::Png => map_png(bundle.grid, bundle.targets, &PngOptions::default()),
        BundlePart::Targets => targets_csv(bundle.targets).into_bytes(),
        BundlePart::Points => points_csv(bundle.points).into_bytes(),
    }
}

/// Writes the parts of a map bundle asked for, all or none ([`crate::io::output::write_all_or_none`]);
/// returns the files written. `fluxmap map`/`grid` and the TUI's export both write through this.
pub fn write_map_bundle(
    bundle: &MapBundle<'_>,
    files: &[(BundlePart, PathBuf)],
) -> Result<Vec<PathBuf>, WriteError> {
    write_map_bundle_with(bundle, files, Vec::new())
}

/// [`write_map_bundle`] with other files of the same run (a placed map's `.prj`, world file,
/// GeoJSON: `extra`, their bytes made by the caller) in the same all-or-none set, so a failure
/// on a sidecar leaves the grid and PNG as they were too. Returns every file written.
pub fn write_map_bundle_with(
    bundle: &MapBundle<'_>,
    files: &[(BundlePart, PathBuf)],
    extra: Vec<(PathBuf, Vec<u8>)>,
) -> Result<Vec<PathBuf>, WriteError> {
    // All or none: a full disk on the last file leaves the others as they were.
    let all: Vec<(PathBuf, Vec<u8>)> = files
        .iter()
        .map(|(part, p)| (p.clone(), bundle_part_bytes(bundle, *part)))
        .chain(extra)
        .collect();
    let parts: Vec<(&Path, &[u8])> = all
        .iter()
        .map(|(p, b)| (p.as_path(), b.as_slice()))
        .collect();
    crate::io::output::write_all_or_none(&parts).map_err(|(i, cause)| WriteError {
        path: all[i].0.clone(),
        cause,
    })?;
    Ok(all.into_iter().map(|(p, _)| p).collect())
}

// ---------------------------------------------------------------------------------------------
// PNG

/// An 8-bit RGB image.
#[derive(Clone, Debug, PartialEq)]
pub struct Rgb {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<[u8; 3]>,
}

impl Rgb {
    pub fn new(width: usize, height: usize, fill: [u8; 3]) -> Rgb {
        Rgb {
            width,
            height,
            pixels: vec![fill; width * height],
        }
    }
    pub fn set(&mut self, x: usize, y: usize, c: [u8; 3]) {
        if x < self.width && y < self.height {
            self.pixels[y * self.width + x] = c;
        }
    }
    pub(crate) fn rect(&mut self, x: usize, y: usize, w: usize, h: usize, c: [u8; 3]) {
        for yy in y..y + h {
            for xx in x..x + w {
                self.set(xx, yy, c);
            }
        }
    }
}

/// Encodes an RGB image as PNG, with `text` as tEXt chunks (keyword, value).
pub fn encode_png(img: &Rgb, text: &[(&str, String)]) -> Vec<u8> {
    let data: Vec<u8> = img.pixels.iter().flatten().copied().collect();
    let mut out = Vec::with_capacity(data.len() / 8 + 1024);
    // Writing into a Vec fails only on a size PNG cannot hold, which no image here reaches: the
    // map and the chart are a few thousand pixels a side.
    png_into(&mut out, img, &data, text).expect("an in-memory PNG of a bounded image");
    out
}

fn png_into(
    out: &mut Vec<u8>,
    img: &Rgb,
    data: &[u8],
    text: &[(&str, String)],
) -> Result<(), png::EncodingError> {
    let mut enc = png::Encoder::new(&mut *out, img.width as u32, img.height as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Balanced);
    for (k, v) in text {
        enc.add_text_chunk(k.to_string(), v.clone())?;
    }
    let mut writer = enc.write_header()?;
    writer.write_image_data(data)?;
    writer.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        let mut g = Grid::blank(0.0, 0.5, 0.0, 0.25, 0.25);
        g.values = vec![1.0, 2.0, f64::NAN, 4.0, 5.5, 6.0];
        g
    }

    #[test]
    fn esri_rows_run_north_to_south() {
        let t = esri_ascii(&grid());
        assert_eq!(
            t,
            "ncols 3\nnrows 2\nxllcorner -0.125\nyllcorner -0.125\ncellsize 0.25\nNODATA_value -9999\n4 5.5 6\n1 2 -9999\n"
        );
    }

    #[test]
    fn surfer_rows_run_south_to_north() {
        let t = surfer_dsaa(&grid());
        assert_eq!(
            t,
            "DSAA\n3 2\n0 0.5\n0 0.25\n1 6\n1 2 1.70141e38\n4 5.5 6\n"
        );
    }

    #[test]
    fn png_round_trips_through_a_reader() {
        let mut img = Rgb::new(300, 250, [1, 2, 3]);
        img.set(299, 249, [9, 8, 7]);
        let bytes = encode_png(&img, &[("Software", "test".into())]);
        let mut reader = png::Decoder::new(std::io::Cursor::new(&bytes[..]))
            .read_info()
            .expect("a PNG header");
        let text: Vec<(String, String)> = reader
            .info()
            .uncompressed_latin1_text
            .iter()
            .map(|t| (t.keyword.clone(), t.text.clone()))
            .collect();
        assert_eq!(text, [("Software".to_string(), "test".to_string())]);
        let mut buf = vec![0; reader.output_buffer_size().expect("a bounded image")];
        let frame = reader.next_frame(&mut buf).expect("the image data");
        assert_eq!((frame.width, frame.height), (300, 250));
        assert_eq!(frame.color_type, png::ColorType::Rgb);
        assert_eq!(&buf[..3], &[1, 2, 3]);
        assert_eq!(
            &buf[frame.buffer_size() - 3..frame.buffer_size()],
            &[9, 8, 7]
        );
        assert!(
            bytes.len() < 2_000,
            "flat colours compress: {} bytes",
            bytes.len()
        );
    }

    #[test]
    fn diverging_scale_is_white_at_zero_and_saturates() {
        assert_eq!(diverging(0.0), [247, 247, 247]);
        assert_eq!(diverging(5.0), [178, 24, 43]);
        assert_eq!(diverging(-1.0), [33, 102, 172]);
        assert_eq!(crate::survey::legend::scale_bar_m(20.0), 5.0);
        assert_eq!(crate::survey::legend::scale_bar_m(7.0), 1.0);
    }

    #[test]
    fn targets_csv_has_the_contract_header_and_blanks_for_unknowns() {
        let t = Target {
            x_m: 1.0,
            y_m: 2.0,
            amplitude_nt: -12.345,
            depth_m: f64::NAN,
            moment_am2: f64::NAN,
            quality: 0.0,
            peak_x_m: 1.0,
            peak_y_m: 2.0,
            lobes: 0,
            fit: None,
            sigma_x_m: f64::NAN,
            sigma_y_m: f64::NAN,
            sigma_depth_m: f64::NAN,
            depth_unresolved: false,
        };
        assert_eq!(
            targets_csv(&[t]),
            "x,y,amplitude_nt,depth_m,moment_am2,quality\n1.000,2.000,-12.35,,,0.0000\n"
        );
    }

    #[test]
    fn a_bundle_is_written_in_the_order_asked_with_each_part_s_text() {
        let dir = tempfile::tempdir().unwrap();
        let grid = Grid {
            x0_m: 0.0,
            y0_m: 0.0,
            cell_m: 0.5,
            nx: 2,
            ny: 2,
            values: vec![1.0, -2.0, f64::NAN, 4.0],
        };
        let points = [SurveyPoint {
            x_m: 0.0,
            y_m: 0.5,
            value_nt: 1.25,
            strip: 0,
            t: 2.0,
        }];
        let bundle = MapBundle {
            grid: &grid,
            targets: &[],
            points: &points,
        };
        let mut files = session_bundle_files(dir.path()).to_vec();
        files.push((BundlePart::Points, dir.path().join("points.csv")));
        let written = write_map_bundle(&bundle, &files).unwrap();
        let names: Vec<_> = written
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["map.asc", "targets.csv", "map.png", "points.csv"]);
        let read = |n: &str| std::fs::read(dir.path().join(n)).unwrap();
        assert_eq!(read("map.asc"), esri_ascii(&grid).into_bytes());
        assert_eq!(
            read("targets.csv"),
            format!("{TARGETS_HEADER}\n").into_bytes()
        );
        assert_eq!(read("map.png"), map_png(&grid, &[], &PngOptions::default()));
        assert_eq!(
            read("points.csv"),
            b"x,y,value_nt,strip,t\n0.0000,0.5000,1.250,1,2.0000\n"
        );
    }

    /// Seen (an attacker): `map … --grid-out r3.asc --png r3.png --targets-out FULL/t.csv`
    /// failed on the last (a full disk) after r3.asc and r3.png were written: the old files of
    /// those names were replaced by a refused run. The bundle is written all or none.
    #[test]
    fn a_bundle_that_fails_on_its_last_file_leaves_the_others_as_they_were() {
        let dir = tempfile::tempdir().unwrap();
        let grid = Grid::blank(0.0, 1.0, 0.0, 1.0, 0.5);
        let bundle = blank_bundle(&grid);
        let asc = dir.path().join("r3.asc");
        std::fs::write(&asc, b"yesterday's grid").unwrap();
        let png = dir.path().join("r3.png");
        let lost = dir.path().join("missing").join("t.csv");
        let e = write_map_bundle(
            &bundle,
            &[
                (BundlePart::Grid(GridFormat::Esri), asc.clone()),
                (BundlePart::Png, png.clone()),
                (BundlePart::Targets, lost.clone()),
            ],
        )
        .unwrap_err();
        assert_eq!(e.path, lost);
        assert_eq!(std::fs::read(&asc).unwrap(), b"yesterday's grid");
        assert!(!png.exists(), "the PNG of a refused run was written");
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(left.len(), 1, "a temporary was left: {left:?}");
    }

    /// A bundle of `grid` alone (no targets, no points).
    fn blank_bundle(grid: &Grid) -> MapBundle<'_> {
        MapBundle {
            grid,
            targets: &[],
            points: &[],
        }
    }

    #[test]
    fn a_bundle_that_cannot_be_written_names_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let grid = Grid::blank(0.0, 1.0, 0.0, 1.0, 0.5);
        let bundle = blank_bundle(&grid);
        let path = dir.path().join("missing").join("map.asc");
        let e = write_map_bundle(
            &bundle,
            &[(BundlePart::Grid(GridFormat::Esri), path.clone())],
        )
        .unwrap_err();
        assert_eq!(e.path, path);
        assert!(
            e.to_string()
                .starts_with(&format!("cannot write {}: ", path.display()))
        );
    }
}
