//! Reader of surveys that carry their own positions: CSV or whitespace-separated XYZ with
//! x/y (or easting/northing, or latitude/longitude, projected to UTM), a value (a total field,
//! a gradient) or a raw vector to calibrate, an optional line and time column. Geometrics-style
//! `.dat`/`.xyz` exports (a `LINE` column or `LINE n` blocks) and Geosoft-style XYZ (`/`
//! comment headers, `Line n` / `Tie n` headers) read alike; a UTF-8 byte-order mark is skipped.
//!
//! [`read_positioned`] reads the file whole (an export of a few MB); [`stream`] reads one of
//! any length a row at a time, by the same row rule, for the bounded map.

pub mod columns;
pub mod stream;
mod text;
pub mod write;

use crate::survey::geo::UtmZone;
use columns::{
    GRADIENT_NAMES, LAT_NAMES, LINE_NAMES, LON_NAMES, TIME_NAMES, VALUE_NAMES, X_NAMES, Y_NAMES,
    by_user, find, find_vector, normalise,
};
use std::borrow::Cow;
use std::path::Path;
pub(crate) use text::Separator;
use text::{LineKind, first_bad, header_of, line_kind, number, parse_time, split, unquote};

/// Why a positioned file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum PositionedError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error(
        "{path}: no header naming the columns (name them with --x --y --value, by 1-based number)"
    )]
    NoHeader { path: String },
    #[error("{path}: the file is empty (no header, no rows)")]
    Empty { path: String },
    #[error("{path}: no {what} column (columns: {columns}); name it with {flag}")]
    NoColumn {
        path: String,
        what: &'static str,
        flag: &'static str,
        columns: String,
    },
    #[error("{path}: no column '{name}' (columns: {columns})")]
    NoUserColumn {
        path: String,
        name: String,
        columns: String,
    },
    #[error("{path}: no rows with finite position and value{first}")]
    NoRows {
        path: String,
        /// The first row left out and why (`; line 2: no finite position`), or empty.
        first: String,
    },
}

/// The user's column choices (names or 1-based numbers); `None` lets the reader choose.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ColumnArgs {
    pub x: Option<String>,
    pub y: Option<String>,
    pub value: Option<String>,
    pub line: Option<String>,
}

/// What the value column holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ValueKind {
    TotalField,
    Gradient,
    /// |B| of a raw vector (calibrated by the caller).
    Vector,
}

/// Where the lines came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LinesFrom {
    Column,
    /// `Line n` headers between blocks.
    Headers,
    /// Found from the track's turns.
    Turns,
}

/// The columns used, by their names in the file, as the report says them.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ColumnChoice {
    pub x: String,
    pub y: String,
    pub value: String,
    pub value_kind: ValueKind,
    pub line: Option<String>,
    pub time: Option<String>,
    /// Positions were latitude/longitude, projected to this UTM zone.
    pub projected_to: Option<UtmZone>,
    pub lines_from: LinesFrom,
}

impl ColumnChoice {
    /// One sentence: "x = X, y = Y, value = TOP_RDG (total field), lines from LINE".
    pub fn describe(&self) -> String {
        let kind = match self.value_kind {
            ValueKind::TotalField => "total field",
            ValueKind::Gradient => "gradient",
            ValueKind::Vector => "|B| of the vector",
        };
        let lines = match (self.lines_from, &self.line) {
            (LinesFrom::Column, Some(c)) => format!("lines from {c}"),
            (LinesFrom::Headers, _) => "lines from the Line headers".into(),
            _ => "lines found from the track's turns".into(),
        };
        let proj = self
            .projected_to
            .map(|z| {
                format!(
                    " (lat/lon projected to UTM zone {}{})",
                    z.zone,
                    if z.north { "N" } else { "S" }
                )
            })
            .unwrap_or_default();
        let time = self
            .time
            .as_ref()
            .map(|t| format!(", time = {t}"))
            .unwrap_or_default();
        format!(
            "columns: x = {}, y = {}{proj}, value = {} ({kind}){time}, {lines}",
            self.x, self.y, self.value
        )
    }
}

/// A positioned survey as read: one entry per kept row, in file order.
#[derive(Clone, Debug, PartialEq)]
pub struct PositionedFile {
    pub x_m: Vec<f64>,
    pub y_m: Vec<f64>,
    /// The value, or NaN where a vector is given instead.
    pub value: Vec<f64>,
    /// The raw vector of each row, when the value is a vector's magnitude.
    pub vector: Option<Vec<[f64; 3]>>,
    /// Line label of each row (the column's text, or the header's).
    pub line_label: Option<Vec<String>>,
    pub t_s: Option<Vec<f64>>,
    pub columns: ColumnChoice,
    /// Rows left out: (1-based line in the file, reason).
    pub bad_rows: Vec<(usize, String)>,
    /// The 1-based line in the file of each kept row.
    pub row_lines: Vec<usize>,
}

impl PositionedFile {
    /// Keeps the rows `keep` says (by their index among the kept), the rest dropped from every
    /// column alike.
    pub fn retain_rows(&mut self, keep: impl Fn(usize) -> bool) {
        fn retain<T>(v: &mut Vec<T>, keep: &dyn Fn(usize) -> bool) {
            let mut i = 0;
            v.retain(|_| {
                i += 1;
                keep(i - 1)
            });
        }
        retain(&mut self.x_m, &keep);
        retain(&mut self.y_m, &keep);
        retain(&mut self.value, &keep);
        retain(&mut self.row_lines, &keep);
        if let Some(v) = self.vector.as_mut() {
            retain(v, &keep);
        }
        if let Some(v) = self.line_label.as_mut() {
            retain(v, &keep);
        }
        if let Some(v) = self.t_s.as_mut() {
            retain(v, &keep);
        }
    }
}

/// The columns to read, chosen by name or by the user.
struct Chosen {
    x: usize,
    y: usize,
    latlon: bool,
    value: Option<usize>,
    vector: Option<[usize; 3]>,
    kind: ValueKind,
    line: Option<usize>,
    time: Option<usize>,
}

fn choose(headers: &[String], args: &ColumnArgs, path: &str) -> Result<Chosen, PositionedError> {
    let missing = |what: &'static str, flag: &'static str| PositionedError::NoColumn {
        path: path.into(),
        what,
        flag,
        columns: headers.join(", "),
    };
    let user = |a: &Option<String>| match a {
        Some(name) => {
            by_user(headers, name)
                .map(Some)
                .ok_or_else(|| PositionedError::NoUserColumn {
                    path: path.into(),
                    name: name.clone(),
                    columns: headers.join(", "),
                })
        }
        None => Ok(None),
    };
    let ux = user(&args.x)?;
    let uy = user(&args.y)?;
    let (fx, fy) = (ux.or(find(headers, X_NAMES)), uy.or(find(headers, Y_NAMES)));
    let (x, y, latlon) = match (fx, fy) {
        (Some(x), Some(y)) => (x, y, false),
        _ => match (find(headers, LON_NAMES), find(headers, LAT_NAMES)) {
            (Some(lon), Some(lat)) => (lon, lat, true),
            (Some(_), None) => return Err(missing("latitude (lat)", "--x and --y")),
            (None, Some(_)) => return Err(missing("longitude (lon)", "--x and --y")),
            _ if fx.is_some() => return Err(missing("y/northing", "--y")),
            _ if fy.is_some() => return Err(missing("x/easting", "--x")),
            _ => return Err(missing("x/easting (or lat/lon)", "--x and --y")),
        },
    };
    let uv = user(&args.value)?;
    let (value, vector, kind) = match uv {
        Some(v) => {
            let grad = find(&headers[v..=v], GRADIENT_NAMES).is_some();
            (
                Some(v),
                None,
                if grad {
                    ValueKind::Gradient
                } else {
                    ValueKind::TotalField
                },
            )
        }
        None => match find(headers, VALUE_NAMES) {
            Some(v) => (Some(v), None, ValueKind::TotalField),
            None => match find(headers, GRADIENT_NAMES) {
                Some(v) => (Some(v), None, ValueKind::Gradient),
                None => match find_vector(headers) {
                    Some(v) => (None, Some(v), ValueKind::Vector),
                    None => {
                        return Err(missing(
                            "value (total field, gradient or bx,by,bz)",
                            "--value",
                        ));
                    }
                },
            },
        },
    };
    let line = user(&args.line)?.or(find(headers, LINE_NAMES));
    let time = find(headers, TIME_NAMES).filter(|t| ![x, y].contains(t));
    Ok(Chosen {
        x,
        y,
        latlon,
        value,
        vector,
        kind,
        line,
        time,
    })
}

/// Reads a positioned survey.
pub fn read_positioned(path: &Path, args: &ColumnArgs) -> Result<PositionedFile, PositionedError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| PositionedError::Io {
        path: name.clone(),
        source,
    })?;
    parse_positioned(&bytes, &name, args)
}

/// True when the file's header names positions and a value (peeks at the first 64 kB).
pub fn is_positioned_file(path: &Path) -> bool {
    use std::io::Read;
    let mut head = vec![0u8; 64 * 1024];
    let Ok(mut f) = std::fs::File::open(path) else {
        // A path that is not there is said so by the reader, before any calibration is asked.
        return std::fs::symlink_metadata(path)
            .is_err_and(|e| e.kind() == std::io::ErrorKind::NotFound);
    };
    let n = f.read(&mut head).unwrap_or(0);
    let text = String::from_utf8_lossy(&head[..n]);
    let text = text.trim_start_matches('\u{feff}');
    // An empty file (or a BOM alone) is said to be empty here, not asked for a calibration.
    let whole = f
        .metadata()
        .is_ok_and(|m| m.is_file() && m.len() == n as u64);
    if whole && text.trim().is_empty() {
        return true;
    }
    let lines: Vec<&str> = text.lines().take(200).collect();
    header_of(&lines).is_some_and(|(h, _, _)| {
        columns::looks_positioned(&h) || columns::looks_positioned_but_short(&h)
    })
}

/// Parses a positioned survey from its bytes (`name` names it in errors).
pub fn parse_positioned(
    bytes: &[u8],
    name: &str,
    args: &ColumnArgs,
) -> Result<PositionedFile, PositionedError> {
    let text = String::from_utf8_lossy(bytes);
    let text = text.trim_start_matches('\u{feff}');
    let lines: Vec<&str> = text.lines().collect();
    if text.trim().is_empty() {
        return Err(PositionedError::Empty { path: name.into() });
    }
    let (headers, sep, header_line) =
        header_of(&lines).ok_or_else(|| PositionedError::NoHeader { path: name.into() })?;
    let c = choose(&headers, args, name)?;
    let mut out = Rows::default();
    let mut block: Option<String> = None;
    for (k, l) in lines.iter().enumerate() {
        let t = match line_kind(l.trim(), k, header_line) {
            LineKind::Skip => continue,
            LineKind::Block(label) => {
                block = Some(label);
                out.blocks = true;
                continue;
            }
            LineKind::Data(t) => t,
        };
        let fields = split(t, sep);
        out.row(&fields, &c, &headers, k + 1, block.as_deref());
    }
    finish(out, &headers, &c, name)
}

#[derive(Default)]
struct Rows {
    x: Vec<f64>,
    y: Vec<f64>,
    v: Vec<f64>,
    vec: Vec<[f64; 3]>,
    label: Vec<String>,
    t: Vec<f64>,
    bad: Vec<(usize, String)>,
    lines: Vec<usize>,
    blocks: bool,
}

/// One row's values as read (before any projection).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RowValues {
    pub x: f64,
    pub y: f64,
    /// The value, or NaN where a vector is given instead.
    pub value: f64,
    pub vector: Option<[f64; 3]>,
    pub t_s: Option<f64>,
}

/// Parses one data row's fields; the reason when it is left out. The one row rule of both the
/// whole read and the streamed one. A quoted field that is no number (a spreadsheet's cell
/// written as text: a unit, a thousands separator) is named in the reason by its column, so
/// the surveyor can find it; a logger's bare dummy (`*`) is not a mistake to point at.
fn parse_row(f: &[&str], c: &Chosen, headers: &[String]) -> Result<RowValues, Cow<'static, str>> {
    let num = |i: usize| {
        f.get(i)
            .and_then(|s| number(unquote(s).0))
            .filter(|v| v.is_finite())
    };
    // `why`, and the first of `cols` that is quoted and not `noun` (`read` fails on it).
    let left_out = |why: &'static str, cols: &[usize], noun: &str, read: &dyn Fn(&str) -> bool| {
        cols.iter()
            .find_map(|&i| {
                let field = *f.get(i)?;
                let (inner, quoted) = unquote(field);
                (quoted && !read(inner)).then(|| {
                    let name = headers.get(i).map_or("", String::as_str);
                    Cow::Owned(format!(
                        "{why}: column {} ({name}) holds {field}, not {noun}",
                        i + 1
                    ))
                })
            })
            .unwrap_or(Cow::Borrowed(why))
    };
    let is_num = |s: &str| number(s).is_some();
    let (Some(x), Some(y)) = (num(c.x), num(c.y)) else {
        return Err(left_out(
            "no finite position",
            &[c.x, c.y],
            "a number",
            &is_num,
        ));
    };
    // Projected to UTM: a latitude past its ±84° or a longitude past ±180° is no position.
    if c.latlon && !((-84.0..=84.0).contains(&y) && (-180.0..=180.0).contains(&x)) {
        return Err(
            "latitude or longitude out of range (UTM needs |lat| ≤ 84°, |lon| ≤ 180°)".into(),
        );
    }
    let (value, vector) = match (c.value, c.vector) {
        // Loggers write a dummy (`*`, empty, 1e32) where a sensor dropped out.
        (Some(i), _) => match num(i) {
            Some(v) => (v, None),
            None => return Err(left_out("no finite value", &[i], "a number", &is_num)),
        },
        (None, Some([a, b, cc])) => match (num(a), num(b), num(cc)) {
            (Some(a), Some(b), Some(cc)) => (f64::NAN, Some([a, b, cc])),
            _ => {
                return Err(left_out(
                    "no finite vector",
                    &[a, b, cc],
                    "a number",
                    &is_num,
                ));
            }
        },
        _ => return Err("".into()),
    };
    if value.abs() > 1e30 {
        return Err("a dummy value".into());
    }
    let time = |s: &str| parse_time(s).is_some();
    let t_s = c
        .time
        .and_then(|i| f.get(i))
        .and_then(|s| parse_time(unquote(s).0));
    if let (Some(i), None) = (c.time, t_s) {
        return Err(left_out("no time", &[i], "a time", &time));
    }
    Ok(RowValues {
        x,
        y,
        value,
        vector,
        t_s,
    })
}

/// A row's line label: the line column's text, or the block header's.
fn label_of<'a>(f: &[&'a str], c: &Chosen, block: Option<&'a str>) -> &'a str {
    match c.line {
        Some(i) => f.get(i).map_or("", |s| unquote(s).0),
        None => block.unwrap_or(""),
    }
}

impl Rows {
    fn row(
        &mut self,
        f: &[&str],
        c: &Chosen,
        headers: &[String],
        line_no: usize,
        block: Option<&str>,
    ) {
        let r = match parse_row(f, c, headers) {
            Ok(r) => r,
            Err(why) if why.is_empty() => return,
            Err(why) => {
                self.bad.push((line_no, why.into_owned()));
                return;
            }
        };
        self.x.push(r.x);
        self.y.push(r.y);
        self.v.push(r.value);
        if let Some(vec) = r.vector {
            self.vec.push(vec);
        }
        if let Some(t) = r.t_s {
            self.t.push(t);
        }
        self.label.push(label_of(f, c, block).to_string());
        self.lines.push(line_no);
    }
}

fn finish(
    mut r: Rows,
    headers: &[String],
    c: &Chosen,
    name: &str,
) -> Result<PositionedFile, PositionedError> {
    if r.x.is_empty() {
        return Err(PositionedError::NoRows {
            path: name.into(),
            first: first_bad(&r.bad),
        });
    }
    let projected_to = c.latlon.then(|| {
        let zone = UtmZone::of(r.y[0], r.x[0]);
        let p = zone.projection();
        for i in 0..r.x.len() {
            let (e, n) = p.forward(r.y[i], r.x[i]);
            r.x[i] = e;
            r.y[i] = n;
        }
        zone
    });
    let columns = column_choice(headers, c, projected_to, r.blocks);
    let lines_from = columns.lines_from;
    Ok(PositionedFile {
        columns,
        x_m: r.x,
        y_m: r.y,
        value: r.v,
        vector: c.vector.map(|_| r.vec),
        line_label: (lines_from != LinesFrom::Turns).then_some(r.label),
        t_s: c.time.map(|_| r.t),
        bad_rows: r.bad,
        row_lines: r.lines,
    })
}

/// The columns used, as the report says them.
fn column_choice(
    headers: &[String],
    c: &Chosen,
    projected_to: Option<UtmZone>,
    blocks: bool,
) -> ColumnChoice {
    let lines_from = if c.line.is_some() {
        LinesFrom::Column
    } else if blocks {
        LinesFrom::Headers
    } else {
        LinesFrom::Turns
    };
    // A name two columns share is said with the column's number: the report must say which.
    let name = |i: usize| {
        let n = normalise(&headers[i]);
        let same = headers.iter().filter(|h| normalise(h) == n).count();
        if same > 1 {
            format!("{} (column {}; {same} columns so named)", headers[i], i + 1)
        } else {
            headers[i].clone()
        }
    };
    let value_name = match (c.value, c.vector) {
        (Some(i), _) => name(i),
        (None, Some(v)) => format!("{},{},{}", name(v[0]), name(v[1]), name(v[2])),
        _ => String::new(),
    };
    ColumnChoice {
        x: name(c.x),
        y: name(c.y),
        value: value_name,
        value_kind: c.kind,
        line: c.line.map(name),
        time: c.time.map(name),
        projected_to,
        lines_from,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geometrics_layout_with_a_bom_reads() {
        let text = "\u{feff}X,Y,TOP_RDG,BOT_RDG,VRT_GRAD,LINE\n0,0,45460.1,45461,2,1\n0,0.1,45460.2,45461,2,1\n1,0.1,45460.3,45461,2,2\n";
        let f = parse_positioned(text.as_bytes(), "g.csv", &ColumnArgs::default()).unwrap();
        assert_eq!(f.x_m.len(), 3);
        assert_eq!(f.columns.value, "TOP_RDG");
        assert_eq!(f.columns.line.as_deref(), Some("LINE"));
        assert_eq!(f.line_label.unwrap(), vec!["1", "1", "2"]);
    }

    #[test]
    fn geosoft_blocks_read() {
        let text = "/ Geosoft XYZ\n/ X Y MAG\nLine 10\n0 0 1.5\n0 1 1.6\nLine 20\n1 1 1.7\n1 0 *\n";
        let f = parse_positioned(text.as_bytes(), "g.xyz", &ColumnArgs::default()).unwrap();
        assert_eq!(f.x_m.len(), 3);
        assert_eq!(f.columns.lines_from, LinesFrom::Headers);
        assert_eq!(f.line_label.unwrap(), vec!["line 10", "line 10", "line 20"]);
        assert_eq!(f.bad_rows, vec![(8, "no finite value".to_string())]);
    }

    #[test]
    fn user_columns_override_and_missing_ones_are_named() {
        let text = "a b c\n1 2 3\n";
        let e = parse_positioned(text.as_bytes(), "u.txt", &ColumnArgs::default()).unwrap_err();
        assert!(e.to_string().contains("--x and --y"), "{e}");
        let args = ColumnArgs {
            x: Some("1".into()),
            y: Some("b".into()),
            value: Some("C".into()),
            line: None,
        };
        let f = parse_positioned(text.as_bytes(), "u.txt", &args).unwrap();
        assert_eq!((f.x_m[0], f.y_m[0], f.value[0]), (1.0, 2.0, 3.0));
    }

    #[test]
    fn lat_lon_is_projected_to_utm() {
        let text = "lat,lon,mag\n45.0,15.0,45000\n45.0001,15.0,45001\n";
        let f = parse_positioned(text.as_bytes(), "ll.csv", &ColumnArgs::default()).unwrap();
        assert_eq!(f.columns.projected_to.map(|z| z.epsg()), Some(32633));
        assert!((f.x_m[0] - 500_000.0).abs() < 1e-6);
        assert!((f.y_m[1] - f.y_m[0] - 11.1).abs() < 0.1);
    }

    /// Seen: `"512345,12","4987654,30","48213,7"` was split at every comma (x 512345, y 12,
    /// value 4987654): a comma inside quotes is the field's own.
    #[test]
    fn quoted_decimal_commas_in_a_comma_separated_file_are_one_number_each() {
        let text = "X,Y,MAG,LINE\n\"512345,12\",\"4987654,30\",\"48213,7\",\"L1\"\n\"512345,62\",\"4987654,30\",\"48213,9\",L1\n";
        let f = parse_positioned(text.as_bytes(), "eu.csv", &ColumnArgs::default()).unwrap();
        assert_eq!(f.x_m, vec![512_345.12, 512_345.62]);
        assert_eq!(f.y_m, vec![4_987_654.3, 4_987_654.3]);
        assert_eq!(f.value, vec![48_213.7, 48_213.9]);
        assert_eq!(f.line_label.unwrap(), vec!["L1", "L1"]);
        assert!(f.bad_rows.is_empty(), "{:?}", f.bad_rows);
        assert_eq!(
            split("\"a,b\" , 2,\"c\"\"d\"", Separator::Comma),
            vec!["\"a,b\"", "2", "\"c\"\"d\""]
        );
        // Not a number: the row is left out naming the column; a file of nothing else refused.
        let bad = "X,Y,MAG\n\"1,5\",\"2,0\",\"45 460,7\"\n";
        let e = parse_positioned(bad.as_bytes(), "eu.csv", &ColumnArgs::default()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "eu.csv: no rows with finite position and value; line 2: no finite value: column 3 (MAG) holds \"45 460,7\", not a number"
        );
    }
}
