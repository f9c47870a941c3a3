//! Readers for recordings: CSV (header `t,x,y,z`, extra columns ignored, optional `marker`;
//! or headerless with 3 or 4 numeric columns) and LabVIEW `.lvm` text files.

use crate::profile::Units;
use crate::sample::{Marker, Sample};
use std::path::{Path, PathBuf};

/// How to read a recording.
#[derive(Clone, Debug, PartialEq)]
pub struct ReadOptions {
    /// Units of the field columns.
    pub units: Units,
    /// mV/uT, needed for volts.
    pub scaling_mv_per_ut: Option<f64>,
    /// Names of the x, y, z columns (default `x`, `y`, `z`).
    pub columns: Option<[String; 3]>,
    /// Sample rate to stamp rows with when the file has no time column, Hz (an explicit
    /// `--rate`: it wins over a LabVIEW file's own `Delta_X`).
    pub rate_hz: Option<f64>,
    /// The sensor profile's usual rate: used for a file without time only when neither
    /// `rate_hz` nor the file itself says.
    pub default_rate_hz: Option<f64>,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            units: Units::NanoTesla,
            scaling_mv_per_ut: None,
            columns: None,
            rate_hz: None,
            default_rate_hz: None,
        }
    }
}

/// A row that was not taken, with its 1-based line number in the file.
#[derive(Clone, Debug, PartialEq)]
pub struct BadRow {
    pub line: usize,
    pub reason: String,
}

/// What a file held: the good samples (finite, in nT), the markers and the rows refused.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Recording {
    pub path: PathBuf,
    pub samples: Vec<Sample>,
    pub markers: Vec<Marker>,
    pub bad_rows: Vec<BadRow>,
    /// False when times were made up from the rate (no time column).
    pub has_time: bool,
    /// The rate the rows were stamped at when the file had no time column, Hz.
    pub assumed_rate_hz: Option<f64>,
}

/// A file that cannot be read at all.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: {reason}")]
    Format { path: String, reason: String },
    #[error("{path}: no valid rows ({bad} rows refused{first})")]
    NoValidRows {
        path: String,
        bad: usize,
        first: String,
    },
}

/// Reads a CSV or `.lvm` recording (by extension, or by its first line).
pub fn read_recording(path: &Path, options: &ReadOptions) -> Result<Recording, ReadError> {
    let bytes = std::fs::read(path).map_err(|source| ReadError::Io {
        path: path.display().to_string(),
        source,
    })?;
    parse_recording(&bytes, path, options)
}

/// Parses the bytes of a recording; `path` names it in errors.
pub fn parse_recording(
    bytes: &[u8],
    path: &Path,
    options: &ReadOptions,
) -> Result<Recording, ReadError> {
    let name = path.display().to_string();
    let factor = options
        .units
        .to_nt_factor(options.scaling_mv_per_ut)
        .map_err(|e| ReadError::Format {
            path: name.clone(),
            reason: e.to_string(),
        })?;
    let is_lvm = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("lvm"))
        || bytes.starts_with(b"LabVIEW Measurement");
    let layout = if is_lvm {
        lvm_layout(bytes, options, &name)?
    } else {
        csv_layout(bytes, options, &name)?
    };
    let mut rec = parse_rows(bytes, &layout, factor);
    rec.path = path.to_path_buf();
    if layout.time.is_none() {
        // An explicit rate, then the file's own Delta_X, then the profile's, then 1 Hz.
        let rate = options
            .rate_hz
            .or(layout.delta_x_s.map(|d| 1.0 / d))
            .or(options.default_rate_hz)
            .unwrap_or(1.0);
        rec.assumed_rate_hz = Some(rate);
        for (i, s) in rec.samples.iter_mut().enumerate() {
            s.t = i as f64 / rate;
        }
        for m in &mut rec.markers {
            m.t = m.index as f64 / rate;
        }
    }
    rec.has_time = layout.time.is_some();
    if rec.samples.is_empty() {
        let first = rec
            .bad_rows
            .first()
            .map(|b| format!("; first at line {}: {}", b.line, b.reason))
            .unwrap_or_default();
        return Err(ReadError::NoValidRows {
            path: name,
            bad: rec.bad_rows.len(),
            first,
        });
    }
    Ok(rec)
}

/// Where the numbers are: the byte offset and line number the data start at, the separator,
/// and which column holds what.
#[derive(Clone, Debug)]
struct Layout {
    data_start: usize,
    first_line: usize,
    separator: Separator,
    decimal_comma: bool,
    time: Option<usize>,
    xyz: [usize; 3],
    marker: Option<usize>,
    names: [String; 3],
    delta_x_s: Option<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Separator {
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

/// Splits a line into `out` (reused between lines: no allocation per row).
fn split_into<'a>(line: &'a [u8], sep: Separator, out: &mut Vec<&'a [u8]>) {
    out.clear();
    match sep {
        Separator::Byte(b) => {
            let mut start = 0;
            for (i, &c) in line.iter().enumerate() {
                if c == b {
                    out.push(&line[start..i]);
                    start = i + 1;
                }
            }
            out.push(&line[start..]);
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

/// Parses a decimal number exactly. Plain decimals of up to 15 significant digits take the
/// exact fast path (an integer mantissa times an exactly representable power of ten: one
/// rounding, so the result is the correctly rounded value); anything else goes to std's parser.
pub fn parse_f64(field: &[u8]) -> Option<f64> {
    fast_decimal(field).or_else(|| std::str::from_utf8(field).ok()?.parse().ok())
}

/// Appends the decimal digits from `s[*i..]` to `mantissa` (wrapping: the caller checks the
/// count) and returns how many there were.
fn take_digits(s: &[u8], i: &mut usize, mantissa: &mut u64) -> usize {
    let start = *i;
    while *i < s.len() && s[*i].is_ascii_digit() {
        *mantissa = mantissa
            .wrapping_mul(10)
            .wrapping_add(u64::from(s[*i] - b'0'));
        *i += 1;
    }
    *i - start
}

fn fast_decimal(s: &[u8]) -> Option<f64> {
    const POW10: [f64; 23] = [
        1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
        1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
    ];
    let n = s.len();
    let (neg, mut i) = match s.first()? {
        b'-' => (true, 1),
        b'+' => (false, 1),
        _ => (false, 0),
    };
    let mut mantissa: u64 = 0;
    let mut digits = take_digits(s, &mut i, &mut mantissa);
    let mut frac_digits = 0usize;
    if i < n && s[i] == b'.' {
        i += 1;
        frac_digits = take_digits(s, &mut i, &mut mantissa);
        digits += frac_digits;
    }
    // 19 digits cannot overflow a u64; beyond 2^53 the mantissa is not exact in an f64.
    if digits == 0 || digits > 19 || mantissa > (1u64 << 53) {
        return None;
    }
    let mut exp: i64 = 0;
    if i < n {
        if s[i] != b'e' && s[i] != b'E' {
            return None;
        }
        i += 1;
        let eneg = match s.get(i) {
            Some(b'-') => {
                i += 1;
                true
            }
            Some(b'+') => {
                i += 1;
                false
            }
            _ => false,
        };
        if i >= n || n - i > 3 {
            return None;
        }
        while i < n {
            if !s[i].is_ascii_digit() {
                return None;
            }
            exp = exp * 10 + i64::from(s[i] - b'0');
            i += 1;
        }
        if eneg {
            exp = -exp;
        }
    }
    let e = exp - frac_digits as i64;
    let m = mantissa as f64;
    let v = if e >= 0 {
        m * *POW10.get(e as usize)?
    } else {
        m / *POW10.get((-e) as usize)?
    };
    Some(if neg { -v } else { v })
}

fn parse_number(field: &[u8], decimal_comma: bool) -> Option<f64> {
    let t = field.trim_ascii();
    if decimal_comma && t.contains(&b',') {
        let s: Vec<u8> = t
            .iter()
            .map(|&c| if c == b',' { b'.' } else { c })
            .collect();
        return parse_f64(&s);
    }
    parse_f64(t)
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
                    "line {line}: no column '{n}' (columns: {}){hint}",
                    header.join(",")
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

fn csv_layout(bytes: &[u8], options: &ReadOptions, path: &str) -> Result<Layout, ReadError> {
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
    let header: Vec<String> = fields
        .iter()
        .map(|f| String::from_utf8_lossy(f.trim_ascii()).to_ascii_lowercase())
        .collect();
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

/// LabVIEW Measurement text: header blocks ending in `***End_of_Header***`, then a line of
/// channel names starting `X_Value`, then rows.
fn lvm_layout(bytes: &[u8], options: &ReadOptions, path: &str) -> Result<Layout, ReadError> {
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
            "Delta_X" => {
                delta_x_s = parse_number(value.as_bytes(), decimal_comma).filter(|d| *d > 0.0)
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
    let header: Vec<String> = split_fields(line, separator)
        .iter()
        .map(|f| String::from_utf8_lossy(f.trim_ascii()).to_ascii_lowercase())
        .collect();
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

/// Parses the data rows, split across threads at line boundaries for large files.
fn parse_rows(bytes: &[u8], layout: &Layout, factor: f64) -> Recording {
    let data = &bytes[layout.data_start.min(bytes.len())..];
    let threads = if data.len() > 4 << 20 {
        std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .min(8)
    } else {
        1
    };
    let mut bounds = vec![0usize];
    for k in 1..threads {
        let guess = data.len() * k / threads;
        let cut = data[guess..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(data.len(), |i| guess + i + 1);
        if cut > *bounds.last().unwrap_or(&0) {
            bounds.push(cut);
        }
    }
    bounds.push(data.len());
    let chunks: Vec<&[u8]> = bounds.windows(2).map(|w| &data[w[0]..w[1]]).collect();
    // Each chunk numbers its lines from 0; the offsets are fixed up once all are done.
    let parts: Vec<(Recording, usize)> = if chunks.len() == 1 {
        vec![parse_chunk(chunks[0], layout, factor)]
    } else {
        std::thread::scope(|scope| {
            let handles: Vec<_> = chunks
                .iter()
                .map(|c| scope.spawn(move || parse_chunk(c, layout, factor)))
                .collect();
            handles
                .into_iter()
                .map(|h| match h.join() {
                    Ok(part) => part,
                    Err(panic) => std::panic::resume_unwind(panic),
                })
                .collect()
        })
    };
    let total: usize = parts.iter().map(|(r, _)| r.samples.len()).sum();
    let mut parts = parts.into_iter();
    let Some((mut out, mut lines)) = parts.next() else {
        return Recording::default();
    };
    out.samples.reserve_exact(total - out.samples.len());
    let first_line = layout.first_line;
    out.bad_rows.iter_mut().for_each(|b| b.line += first_line);
    for (p, n) in parts {
        let base = out.samples.len();
        out.samples.extend(p.samples);
        out.markers.extend(p.markers.into_iter().map(|mut m| {
            m.index += base;
            m
        }));
        out.bad_rows.extend(p.bad_rows.into_iter().map(|mut b| {
            b.line += first_line + lines;
            b
        }));
        lines += n;
    }
    out
}

/// Parses one chunk; bad rows carry 0-based line numbers within the chunk. Also returns the
/// number of lines in the chunk.
fn parse_chunk(chunk: &[u8], layout: &Layout, factor: f64) -> (Recording, usize) {
    let mut rec = Recording {
        samples: Vec::with_capacity(chunk.len() / 40),
        ..Recording::default()
    };
    let needed = layout
        .xyz
        .iter()
        .copied()
        .chain(layout.time)
        .max()
        .unwrap_or(0)
        + 1;
    let mut fields: Vec<&[u8]> = Vec::with_capacity(8);
    let mut lines = 0;
    match layout.separator {
        Separator::Byte(sep) => {
            // One pass over the bytes finds both the lines and their fields.
            let mut line_start = 0;
            let mut field_start = 0;
            for (i, &c) in chunk.iter().enumerate() {
                if c == sep {
                    fields.push(&chunk[field_start..i]);
                    field_start = i + 1;
                } else if c == b'\n' {
                    fields.push(&chunk[field_start..i]);
                    take_row(
                        &chunk[line_start..i],
                        &fields,
                        lines,
                        needed,
                        layout,
                        factor,
                        &mut rec,
                    );
                    fields.clear();
                    lines += 1;
                    line_start = i + 1;
                    field_start = i + 1;
                }
            }
            if line_start < chunk.len() {
                fields.push(&chunk[field_start..]);
                take_row(
                    &chunk[line_start..],
                    &fields,
                    lines,
                    needed,
                    layout,
                    factor,
                    &mut rec,
                );
                lines += 1;
            }
        }
        Separator::Whitespace => {
            for (_, line) in lines_with_offsets(chunk) {
                split_into(line, layout.separator, &mut fields);
                take_row(line, &fields, lines, needed, layout, factor, &mut rec);
                lines += 1;
            }
        }
    }
    (rec, lines)
}

/// Takes one split line into the recording: a sample (and its marker), or a bad row.
fn take_row(
    line: &[u8],
    fields: &[&[u8]],
    line_no: usize,
    needed: usize,
    layout: &Layout,
    factor: f64,
    rec: &mut Recording,
) {
    let t = line.trim_ascii();
    if t.is_empty() || t.starts_with(b"#") || t.starts_with(b"***") {
        return;
    }
    if fields.len() < needed {
        rec.bad_rows.push(BadRow {
            line: line_no,
            reason: format!("expected at least {needed} columns, found {}", fields.len()),
        });
        return;
    }
    match parse_row(fields, layout, factor) {
        Ok(s) => {
            if let Some(mc) = layout.marker
                && let Some(label) = fields.get(mc)
            {
                let label = label.trim_ascii();
                if !label.is_empty() {
                    rec.markers.push(Marker {
                        t: s.t,
                        index: rec.samples.len(),
                        label: String::from_utf8_lossy(label).into_owned(),
                    });
                }
            }
            rec.samples.push(s);
        }
        Err(reason) => rec.bad_rows.push(BadRow {
            line: line_no,
            reason,
        }),
    }
}

fn parse_row(fields: &[&[u8]], layout: &Layout, factor: f64) -> Result<Sample, String> {
    let value = |col: usize, name: &str| -> Result<f64, String> {
        let f = fields.get(col).copied().unwrap_or(b"");
        match parse_number(f, layout.decimal_comma) {
            Some(v) if v.is_finite() => Ok(v),
            Some(_) => Err(format!(
                "column '{name}' is not finite ({})",
                String::from_utf8_lossy(f.trim_ascii())
            )),
            None => Err(format!(
                "column '{name}' is not a number ('{}')",
                String::from_utf8_lossy(f.trim_ascii())
            )),
        }
    };
    let t = match layout.time {
        Some(c) => value(c, "t")?,
        None => 0.0,
    };
    let mut raw = [0.0; 3];
    for ((r, &col), name) in raw.iter_mut().zip(&layout.xyz).zip(&layout.names) {
        *r = value(col, name)? * factor;
    }
    Ok(Sample { t, raw })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str, name: &str, o: &ReadOptions) -> Result<Recording, ReadError> {
        parse_recording(text.as_bytes(), Path::new(name), o)
    }

    #[test]
    fn header_csv_with_extra_columns_and_marker() {
        let text = "t,x,y,z,temp,marker\n0,1,2,3,20,\n0.5,4,5,6,20,strip_start\n";
        let r = parse(text, "a.csv", &ReadOptions::default()).unwrap();
        assert_eq!(
            r.samples,
            vec![
                Sample::new(0.0, [1.0, 2.0, 3.0]),
                Sample::new(0.5, [4.0, 5.0, 6.0])
            ]
        );
        assert_eq!(r.markers.len(), 1);
        assert_eq!(
            (r.markers[0].index, r.markers[0].label.as_str()),
            (1, "strip_start")
        );
        assert!(r.has_time);
    }

    #[test]
    fn headerless_three_and_four_columns() {
        let r = parse(
            "1 2 3\n4 5 6\n",
            "a.csv",
            &ReadOptions {
                rate_hz: Some(10.0),
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(r.samples[1], Sample::new(0.1, [4.0, 5.0, 6.0]));
        assert!(!r.has_time);
        let r = parse("0,1,2,3\n1,4,5,6\n", "a.csv", &ReadOptions::default()).unwrap();
        assert_eq!(r.samples[1], Sample::new(1.0, [4.0, 5.0, 6.0]));
        assert!(parse("1,2\n", "a.csv", &ReadOptions::default()).is_err());
    }

    #[test]
    fn bad_rows_are_named_by_line_and_units_convert() {
        let text = "t,x,y,z\n0,1,2,3\n1,NaN,2,3\n2,1,zz,3\n3,1,2\n4,0.5,0.5,0.5\n";
        let o = ReadOptions {
            units: Units::Gauss,
            ..Default::default()
        };
        let r = parse(text, "a.csv", &o).unwrap();
        assert_eq!(r.samples.len(), 2);
        assert_eq!(r.samples[1].raw, [50_000.0; 3]);
        let lines: Vec<usize> = r.bad_rows.iter().map(|b| b.line).collect();
        assert_eq!(lines, vec![3, 4, 5]);
        assert!(
            r.bad_rows[0].reason.contains("not finite"),
            "{}",
            r.bad_rows[0].reason
        );
        assert!(
            r.bad_rows[1].reason.contains("'y'"),
            "{}",
            r.bad_rows[1].reason
        );
    }

    #[test]
    fn no_valid_rows_is_refused_with_the_first_reason() {
        let e = parse("t,x,y,z\n0,a,b,c\n", "bad.csv", &ReadOptions::default()).unwrap_err();
        let m = e.to_string();
        assert!(m.contains("bad.csv") && m.contains("line 2"), "{m}");
    }

    #[test]
    fn named_columns_and_missing_column() {
        let o = ReadOptions {
            columns: Some(["mx".into(), "my".into(), "mz".into()]),
            ..Default::default()
        };
        let r = parse("ax,mx,my,mz\n9,1,2,3\n", "a.csv", &o).unwrap();
        assert_eq!(r.samples[0].raw, [1.0, 2.0, 3.0]);
        let e = parse("ax,mx,my\n9,1,2\n", "a.csv", &o)
            .unwrap_err()
            .to_string();
        assert!(e.contains("'mz'"), "{e}");
    }

    #[test]
    fn labview_lvm_with_decimal_comma() {
        let text = "LabVIEW Measurement\t\nWriter_Version\t2\nSeparator\tTab\nDecimal_Separator\t,\n***End_of_Header***\t\n\nChannels\t3\nDelta_X\t0,001\t0,001\t0,001\n***End_of_Header***\t\nX_Value\tUntitled\tUntitled 1\tUntitled 2\tComment\n0,000\t1,5\t2,5\t3,5\n0,001\t4\t5\t6\n";
        let r = parse(text, "spin.lvm", &ReadOptions::default()).unwrap();
        assert_eq!(r.samples.len(), 2);
        assert_eq!(r.samples[0].raw, [1.5, 2.5, 3.5]);
        assert_eq!(r.samples[1].t, 0.001);
        // One X column per channel (X_Columns Multi): the channels are the non-X ones.
        let multi = "LabVIEW Measurement\t\nSeparator\tTab\n***End_of_Header***\t\nX_Value\tBx\tX_Value\tBy\tX_Value\tBz\n0\t1\t0\t2\t0\t3\n0.5\t4\t0.5\t5\t0.5\t6\n";
        let r = parse(multi, "m.lvm", &ReadOptions::default()).unwrap();
        assert_eq!(r.samples[1], Sample::new(0.5, [4.0, 5.0, 6.0]));
        // Without an X column, time comes from Delta_X.
        let no_x = text
            .replace("0,000\t1,5", "\t1,5")
            .replace("0,001\t4", "\t4");
        let r = parse(&no_x, "spin.lvm", &ReadOptions::default()).unwrap();
        assert_eq!(r.samples[1].t, 0.001);
        // ... even when the sensor profile has a usual rate of its own; --rate still wins.
        let profile_rate = ReadOptions {
            default_rate_hz: Some(3000.0),
            ..Default::default()
        };
        let r = parse(&no_x, "spin.lvm", &profile_rate).unwrap();
        assert_eq!((r.samples[1].t, r.assumed_rate_hz), (0.001, Some(1000.0)));
        let explicit = ReadOptions {
            rate_hz: Some(10.0),
            ..profile_rate
        };
        let r = parse(&no_x, "spin.lvm", &explicit).unwrap();
        assert_eq!(r.samples[1].t, 0.1);
        assert_eq!(r.samples[1].raw, [4.0, 5.0, 6.0]);
    }

    #[test]
    fn fast_parse_is_exact() {
        for text in [
            "0",
            "-0.5",
            "45000.125",
            "-27164.37888023",
            "1e3",
            "1.5E-2",
            "123456789012345",
            "0.000123",
            "+7.25",
            "3.14159265358979",
        ] {
            assert_eq!(
                parse_f64(text.as_bytes()),
                text.parse::<f64>().ok(),
                "{text}"
            );
        }
        // Beyond the fast path: std's parser.
        for text in [
            "1234567890.1234567890123",
            "1e300",
            "NaN",
            "inf",
            "-0.1e-30",
        ] {
            let a = parse_f64(text.as_bytes()).map(f64::to_bits);
            assert_eq!(a, text.parse::<f64>().ok().map(f64::to_bits), "{text}");
        }
        for text in ["", "-", ".", "1.2.3", "1e", "abc", "1,5", "--1"] {
            assert_eq!(parse_f64(text.as_bytes()), None, "{text}");
        }
    }

    #[test]
    fn large_files_parse_the_same_across_threads() {
        let mut text = String::from("t,x,y,z\n");
        for i in 0..200_000 {
            text.push_str(&format!(
                "{},{},{},{}\n",
                i,
                i as f64 * 0.5,
                -(i as f64),
                45000.125
            ));
        }
        text.push_str("oops\n");
        let r = parse(&text, "big.csv", &ReadOptions::default()).unwrap();
        assert_eq!(r.samples.len(), 200_000);
        assert!(
            r.samples
                .iter()
                .enumerate()
                .all(|(i, s)| s.t == i as f64 && s.raw[2] == 45000.125)
        );
        assert_eq!(r.bad_rows.len(), 1);
        assert_eq!(r.bad_rows[0].line, 200_002);
    }
}
