//! Layout detection: where a recording's rows start, how their fields are separated, which
//! column holds what (a CSV header, `--columns`, a headerless file of 3 or 4 columns, a
//! LabVIEW channel line) and the factor from the file's units to nT.

use super::recording::{ReadError, ReadOptions};
use crate::io::row::RowFormat;
use std::path::Path;

/// The factor from the file's units to nT.
pub(super) fn unit_factor(options: &ReadOptions, name: &str) -> Result<f64, ReadError> {
    options
        .units
        .to_nt_factor(options.scaling_mv_per_ut)
        .map_err(|e| ReadError::Format {
            path: name.to_string(),
            reason: e.to_string(),
        })
}

/// Where the rows are and what their columns hold, from the start of the file.
pub(super) fn layout_of(
    bytes: &[u8],
    path: &Path,
    options: &ReadOptions,
    name: &str,
) -> Result<Layout, ReadError> {
    // A byte order mark before the first header field (Excel's "CSV UTF-8") would hide the
    // time column (`\u{feff}t`): the layout is found after it, the rows start after it.
    let body = crate::echo::strip_bom(bytes);
    let bom = bytes.len() - body.len();
    refuse_odd_line_ends(body, name)?;
    let is_lvm = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("lvm"))
        || body.starts_with(b"LabVIEW Measurement");
    let mut layout = if is_lvm {
        lvm_layout(body, options, name)
    } else {
        csv_layout(body, options, name)
    }?;
    layout.data_start += bom;
    Ok(layout)
}

/// Refuses, from its first line, a file whose lines do not end in LF (or CRLF) within the
/// line limit: a CR-only file (classic Mac) is refused rather than read, since its lines
/// would otherwise be one line of the whole file, and the rows' fast path reads LF ends only.
fn refuse_odd_line_ends(body: &[u8], name: &str) -> Result<(), ReadError> {
    let end = body.iter().position(|&b| b == b'\n').unwrap_or(body.len());
    let first = &body[..end];
    let first = first.strip_suffix(b"\r").unwrap_or(first);
    if first.contains(&b'\r') {
        return Err(format_err(
            name,
            "line 1: the lines end in CR only (an old Mac text file): convert the line ends to LF",
        ));
    }
    if end > super::block::LINE_LIMIT_BYTES {
        return Err(format_err(
            name,
            format!(
                "line 1: no line end within {} MB: not a text recording",
                super::block::LINE_LIMIT_BYTES >> 20
            ),
        ));
    }
    Ok(())
}

/// The names of a header line's fields, as columns are looked up: trimmed, lower case, a
/// byte order mark left out (every reader's header goes through here).
fn header_names(fields: &[&[u8]]) -> Vec<String> {
    fields
        .iter()
        .map(|f| {
            String::from_utf8_lossy(crate::echo::strip_bom(f.trim_ascii()))
                .trim()
                .to_ascii_lowercase()
        })
        .collect()
}

/// Where the numbers are: the byte offset and line number the data start at, the separator,
/// and which column holds what.
#[derive(Clone, Debug)]
pub(super) struct Layout {
    pub(super) data_start: usize,
    pub(super) first_line: usize,
    pub(super) separator: Separator,
    pub(super) decimal_comma: bool,
    pub(super) time: Option<usize>,
    pub(super) xyz: [usize; 3],
    pub(super) marker: Option<usize>,
    pub(super) names: [String; 3],
    pub(super) delta_x_s: Option<f64>,
}

impl Layout {
    /// How the shared row parser reads this file's rows: its columns, its decimal mark, and
    /// the first bad value in the order t, x, y, z named (a NaN as soon as it is read).
    pub(super) fn row_format(&self) -> RowFormat {
        RowFormat {
            time: self.time,
            xyz: self.xyz,
            decimal_comma: self.decimal_comma,
            finite_only: true,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Separator {
    Byte(u8),
    Whitespace,
}

fn format_err(path: &str, reason: impl Into<String>) -> ReadError {
    ReadError::Format {
        path: path.to_string(),
        reason: reason.into(),
    }
}

/// Lines of a buffer with their byte offsets, `\r\n` tolerated.
fn lines_with_offsets(bytes: &[u8]) -> impl Iterator<Item = (usize, &[u8])> {
    let mut pos = 0;
    std::iter::from_fn(move || {
        if pos >= bytes.len() {
            return None;
        }
        let start = pos;
        let end = bytes[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |i| pos + i);
        pos = end + 1;
        let mut line = &bytes[start..end];
        if line.last() == Some(&b'\r') {
            line = &line[..line.len() - 1];
        }
        Some((start, line))
    })
}

fn split_fields(line: &[u8], sep: Separator) -> Vec<&[u8]> {
    match sep {
        Separator::Byte(b) => line.split(move |&c| c == b).collect(),
        Separator::Whitespace => line
            .split(|c| c.is_ascii_whitespace())
            .filter(|f| !f.is_empty())
            .collect(),
    }
}

/// Splits a line into `out` (reused between lines: no allocation per row), each field trimmed
/// of the spaces around it (a trailing `\r` too).
pub(super) fn split_into<'a>(line: &'a [u8], sep: Separator, out: &mut Vec<&'a [u8]>) {
    out.clear();
    match sep {
        Separator::Byte(b) => {
            let mut start = 0;
            for (i, &c) in line.iter().enumerate() {
                if c == b {
                    out.push(line[start..i].trim_ascii());
                    start = i + 1;
                }
            }
            out.push(line[start..].trim_ascii());
        }
        Separator::Whitespace => out.extend(
            line.split(|c| c.is_ascii_whitespace())
                .filter(|f| !f.is_empty()),
        ),
    }
}

fn detect_separator(line: &[u8]) -> Separator {
    for b in [b',', b'\t', b';'] {
        if line.contains(&b) {
            return Separator::Byte(b);
        }
    }
    Separator::Whitespace
}

/// A number in a header or a field of the file's head, spaces around it allowed.
fn parse_number(field: &[u8], decimal_comma: bool) -> Option<f64> {
    crate::io::row::parse_number(field.trim_ascii(), decimal_comma).ok()
}

fn wanted_names(options: &ReadOptions) -> [String; 3] {
    options
        .columns
        .clone()
        .unwrap_or_else(|| ["x".into(), "y".into(), "z".into()])
}

/// Indices of the named x, y, z columns in a header line, or an error naming the missing one.
fn map_columns(
    header: &[String],
    names: &[String; 3],
    path: &str,
    line: usize,
    hint: &str,
) -> Result<[usize; 3], ReadError> {
    let mut xyz = [0usize; 3];
    for (slot, n) in xyz.iter_mut().zip(names) {
        *slot = find_column(header, n).ok_or_else(|| {
            format_err(
                path,
                format!(
                    "line {line}: no column '{}' (columns: {}){hint}",
                    crate::echo::echo(n.as_bytes()),
                    crate::echo::echo(header.join(",").as_bytes())
                ),
            )
        })?;
    }
    Ok(xyz)
}

fn find_column(header: &[String], name: &str) -> Option<usize> {
    let n = name.trim().to_ascii_lowercase();
    header.iter().position(|h| *h == n)
}

pub(super) fn csv_layout(
    bytes: &[u8],
    options: &ReadOptions,
    path: &str,
) -> Result<Layout, ReadError> {
    let (line_idx, (offset, first)) = lines_with_offsets(bytes)
        .enumerate()
        .find(|(_, (_, l))| {
            let t = l.trim_ascii();
            !t.is_empty() && !t.starts_with(b"#")
        })
        .ok_or_else(|| format_err(path, "the file is empty"))?;
    let separator = detect_separator(first);
    let fields = split_fields(first, separator);
    let numeric = fields.iter().all(|f| parse_number(f, false).is_some());
    let names = wanted_names(options);
    if numeric {
        if options.columns.is_some() {
            return Err(format_err(
                path,
                "--columns names columns, but the file has no header line",
            ));
        }
        let (time, xyz) = match fields.len() {
            3 => (None, [0, 1, 2]),
            4 => (Some(0), [1, 2, 3]),
            n => {
                return Err(format_err(
                    path,
                    format!(
                        "line {}: a file without a header needs 3 (x,y,z) or 4 (t,x,y,z) columns, found {n}",
                        line_idx + 1
                    ),
                ));
            }
        };
        return Ok(Layout {
            data_start: offset,
            first_line: line_idx + 1,
            separator,
            decimal_comma: false,
            time,
            xyz,
            marker: None,
            names,
            delta_x_s: None,
        });
    }
    let header = header_names(&fields);
    let xyz = map_columns(
        &header,
        &names,
        path,
        line_idx + 1,
        "; use --columns to pick others",
    )?;
    let time = ["t", "time", "time_s", "t_s"]
        .iter()
        .find_map(|n| find_column(&header, n));
    let after = offset + first.len();
    let data_start = bytes[after..]
        .iter()
        .position(|&b| b == b'\n')
        .map_or(bytes.len(), |i| after + i + 1);
    Ok(Layout {
        data_start,
        first_line: line_idx + 2,
        separator,
        decimal_comma: false,
        time,
        xyz,
        marker: find_column(&header, "marker"),
        names,
        delta_x_s: None,
    })
}

/// The slowest and fastest rates a `Delta_X` may give, Hz: a sensor sampled every 1000 s or
/// at 10 MHz is already beyond any fluxgate; outside them the value is a writer's slip
/// (`1e-320` gives an infinite rate, `inf` a zero one).
const DELTA_X_RATES_HZ: (f64, f64) = (0.001, 1.0e7);

/// The sample interval a LabVIEW `Delta_X` value gives, s, or an error naming it.
fn delta_x_of(value: &str, decimal_comma: bool, line: usize, path: &str) -> Result<f64, ReadError> {
    let d = parse_number(value.as_bytes(), decimal_comma);
    let (slowest, fastest) = DELTA_X_RATES_HZ;
    match d {
        Some(d)
            if d.is_finite()
                && (1.0 / d).is_finite()
                && (slowest..=fastest).contains(&(1.0 / d)) =>
        {
            Ok(d)
        }
        _ => Err(format_err(
            path,
            format!(
                "line {line}: Delta_X '{}' gives no sample rate between {slowest} Hz and {} MHz",
                crate::echo::echo(value.as_bytes()),
                fastest / 1e6
            ),
        )),
    }
}

/// LabVIEW Measurement text: header blocks ending in `***End_of_Header***`, then a line of
/// channel names starting `X_Value`, then rows.
pub(super) fn lvm_layout(
    bytes: &[u8],
    options: &ReadOptions,
    path: &str,
) -> Result<Layout, ReadError> {
    let mut separator = Separator::Byte(b'\t');
    let mut decimal_comma = false;
    let mut delta_x_s = None;
    let mut names_line = None;
    for (idx, (offset, line)) in lines_with_offsets(bytes).enumerate() {
        let text = String::from_utf8_lossy(line);
        let (key, rest) = text.split_once(['\t', ',']).unwrap_or((&text, ""));
        let key = key.trim();
        let sep_char = match separator {
            Separator::Byte(b) => b as char,
            Separator::Whitespace => '\t',
        };
        let value = rest.split(sep_char).next().unwrap_or("").trim();
        match key {
            "Separator" => {
                separator = if value.eq_ignore_ascii_case("comma") {
                    Separator::Byte(b',')
                } else {
                    Separator::Byte(b'\t')
                }
            }
            "Decimal_Separator" => decimal_comma = value == ",",
            "Delta_X" if !value.is_empty() => {
                delta_x_s = Some(delta_x_of(value, decimal_comma, idx + 1, path)?)
            }
            "X_Value" => {
                names_line = Some((idx, offset, line));
                break;
            }
            _ => {}
        }
    }
    let (idx, offset, line) = names_line.ok_or_else(|| {
        format_err(
            path,
            "LabVIEW file without a channel line (X_Value ...) after its header",
        )
    })?;
    let header = header_names(&split_fields(line, separator));
    let names = wanted_names(options);
    let xyz = if let Some(cols) = &options.columns {
        map_columns(&header, cols, path, idx + 1, "")?
    } else {
        // The first three channels, skipping the X_Value columns (one per channel when the
        // file was written with `X_Columns Multi`) and a trailing Comment column.
        let chans: Vec<usize> = (0..header.len())
            .filter(|&i| header[i] != "comment" && header[i] != "x_value")
            .collect();
        if chans.len() < 3 {
            return Err(format_err(
                path,
                format!(
                    "line {}: a calibration needs 3 channels, the file has {}",
                    idx + 1,
                    chans.len()
                ),
            ));
        }
        [chans[0], chans[1], chans[2]]
    };
    let after = offset + line.len();
    let data_start = bytes[after..]
        .iter()
        .position(|&b| b == b'\n')
        .map_or(bytes.len(), |i| after + i + 1);
    // With `X_Columns No` the X_Value column is empty: time then comes from Delta_X.
    let first_row_has_time = lines_with_offsets(&bytes[data_start.min(bytes.len())..])
        .map(|(_, l)| l)
        .find(|l| !l.trim_ascii().is_empty())
        .and_then(|l| {
            split_fields(l, separator)
                .first()
                .map(|f| !f.trim_ascii().is_empty())
        })
        .unwrap_or(true);
    Ok(Layout {
        data_start,
        first_line: idx + 2,
        separator,
        decimal_comma,
        time: first_row_has_time.then_some(0),
        xyz,
        marker: None,
        names,
        delta_x_s,
    })
}
