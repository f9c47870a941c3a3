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
    refuse_binary(body, name)?;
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

/// How much of a file's start is looked at to tell text from binary.
const SNIFF_BYTES: usize = 8192;

/// Signatures of the binary files a recording is most often mistaken for, and what to say.
const SIGNATURES: [(&[u8], &str); 6] = [
    (
        b"MATLAB",
        "a MATLAB .mat file: save the data as CSV (writematrix) and read that",
    ),
    (
        b"\x89HDF\r\n\x1a\n",
        "an HDF5 file (or a MATLAB v7.3 .mat file): export the data as CSV and read that",
    ),
    (
        b"PK\x03\x04",
        "a zip archive (an Excel .xlsx workbook?): save the sheet as CSV and read that",
    ),
    (
        b"\xD0\xCF\x11\xE0",
        "an old Excel .xls workbook: save the sheet as CSV and read that",
    ),
    (
        b"\x1f\x8b",
        "a gzip-compressed file: decompress it (gunzip) and read that",
    ),
    (
        b"TDSm",
        "a LabVIEW TDMS file: export it as a .lvm text file or CSV and read that",
    ),
];

/// Refuses a file that is not text, in one sentence that names the file and what it looks
/// like, without a byte of it (a binary header echoed would garble the terminal). Told by a
/// known signature, then by NUL or other control bytes that no text recording holds.
pub(super) fn refuse_binary(body: &[u8], name: &str) -> Result<(), ReadError> {
    let head = &body[..body.len().min(SNIFF_BYTES)];
    // MATLAB v5 files start with a text header, "MATLAB 5.0 MAT-file, ...".
    if let Some((_, what)) = SIGNATURES.iter().find(|(sig, _)| head.starts_with(sig))
        && (!head.starts_with(b"MATLAB") || head.windows(8).any(|w| w == b"MAT-file"))
    {
        return Err(format_err(
            name,
            format!("not a text recording: it looks like {what}"),
        ));
    }
    if let Some(at) = head.iter().position(|&b| b == 0) {
        let line = head[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        return Err(format_err(
            name,
            format!(
                "line {line} holds NUL bytes: not a text recording (a binary file?); give the data as CSV or .lvm text"
            ),
        ));
    }
    let control = head
        .iter()
        .filter(|&&b| b < 0x20 && !matches!(b, b'\n' | b'\r' | b'\t' | 0x0c))
        .count();
    // A text file has none; a few (an escape code a logger wrote, a garbled line) are let by
    // to be refused as rows by their lines. Binary data have them everywhere.
    const FEW: usize = 16;
    if control > FEW && control * 10 > head.len() {
        return Err(format_err(
            name,
            "not a text recording: its first bytes are many control characters (a binary file?); give the data as CSV or .lvm text",
        ));
    }
    Ok(())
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
    /// Lines of text before the header that were not the header (a logger's `Fs,50.00`):
    /// skipped because a header with the wanted columns follows them.
    pub(super) preamble_lines: usize,
    /// The fields of the header (or of a headerless file's first row) every row must have: a
    /// row with more is two lines run together (a logger's lost newline), one with fewer is
    /// cut short. None where rows may differ (a LabVIEW file's trailing tabs).
    pub(super) columns: Option<usize>,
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

/// A file without a content line: empty, or (a logger's notes, a recording that never
/// began) comments only, counted: they were read, and none was a sample or a reject.
fn nothing_to_read(bytes: &[u8], path: &str) -> ReadError {
    let comments = lines_with_offsets(bytes)
        .filter(|(_, l)| !l.trim_ascii().is_empty())
        .count();
    if comments == 0 {
        return format_err(path, "the file is empty");
    }
    let s = if comments == 1 { "" } else { "s" };
    format_err(
        path,
        format!(
            "no rows: the file holds only comments ({comments} comment line{s} read; 0 samples, 0 rejects)"
        ),
    )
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

/// The names a header's field columns go by when `--columns` does not say: `x,y,z` first, then
/// what common loggers write (`mx,my,mz` beside an accelerometer's `ax,ay,az`, `magX`, `Bx`).
const FIELD_NAME_SETS: [[&str; 3]; 6] = [
    ["x", "y", "z"],
    ["mx", "my", "mz"],
    ["magx", "magy", "magz"],
    ["mag_x", "mag_y", "mag_z"],
    ["bx", "by", "bz"],
    ["hx", "hy", "hz"],
];

/// The field columns a header holds: the `--columns` names, or the first of
/// [`FIELD_NAME_SETS`] whose three names are all there; `None` when it holds none of them.
fn field_names_in(header: &[String], options: &ReadOptions) -> Option<[String; 3]> {
    let all_there = |names: &[String; 3]| names.iter().all(|n| find_column(header, n).is_some());
    match &options.columns {
        Some(cols) => all_there(cols).then(|| cols.clone()),
        None => FIELD_NAME_SETS
            .iter()
            .map(|set| set.map(String::from))
            .find(all_there),
    }
}

/// Keys a logger's preamble gives its sampling rate under (`Fs,50.00`), compared lower-case.
const PREAMBLE_RATE_KEYS: [&str; 8] = [
    "fs",
    "fs (hz)",
    "rate",
    "rate_hz",
    "sample rate",
    "sample_rate",
    "sampling rate",
    "sampling_rate",
];

/// The sampling rate a preamble line states, Hz (`Fs,50.00`), when it is a plausible one.
fn preamble_rate_hz(fields: &[&[u8]]) -> Option<f64> {
    let key = String::from_utf8_lossy(fields.first()?.trim_ascii()).to_ascii_lowercase();
    if !PREAMBLE_RATE_KEYS.contains(&key.as_str()) {
        return None;
    }
    let rate = parse_number(fields.get(1)?, false)?;
    (DELTA_X_RATES_HZ.0..=DELTA_X_RATES_HZ.1)
        .contains(&rate)
        .then_some(rate)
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

/// Refuses a header in which a column that is read (`used`, by index) has its name twice
/// (`t,x,y,z,x`): the first would be read and the other silently left, which may be the one
/// meant.
fn refuse_repeated_columns<'a>(
    header: &[String],
    used: impl Iterator<Item = &'a usize>,
    path: &str,
    line: usize,
) -> Result<(), ReadError> {
    for &i in used {
        let name = &header[i];
        if header.iter().filter(|h| *h == name).count() > 1 {
            return Err(format_err(
                path,
                format!(
                    "line {line}: column '{}' is named twice in the header (columns: {}): which one to read cannot be told; rename one",
                    crate::echo::echo(name.as_bytes()),
                    crate::echo::echo(header.join(",").as_bytes())
                ),
            ));
        }
    }
    Ok(())
}

fn find_column(header: &[String], name: &str) -> Option<usize> {
    let n = name.trim().to_ascii_lowercase();
    header.iter().position(|h| *h == n)
}

/// The most lines of a preamble looked through for the header after it.
const PREAMBLE_LINES_MAX: usize = 64;

/// True for a line that holds something: not blank, not a `#` comment.
fn is_content(line: &[u8]) -> bool {
    let t = line.trim_ascii();
    !t.is_empty() && !t.starts_with(b"#")
}

/// A header line found after a preamble: its 0-based index, byte offset and text, and the
/// content lines skipped before it.
struct HeaderLine<'a> {
    index: usize,
    offset: usize,
    line: &'a [u8],
    skipped: usize,
    /// The rate a skipped line stated (`Fs,50.00`), Hz.
    rate_hz: Option<f64>,
}

/// The header a preamble hides: when the first line with content is neither numbers nor a
/// header with the wanted columns, the first of the next lines that is one (within
/// [`PREAMBLE_LINES_MAX`] lines), with the number of content lines skipped before it.
fn header_after_preamble<'a>(bytes: &'a [u8], options: &ReadOptions) -> Option<HeaderLine<'a>> {
    let mut skipped = 0;
    let mut rate_hz = None;
    for (idx, (offset, line)) in lines_with_offsets(bytes)
        .enumerate()
        .take(PREAMBLE_LINES_MAX)
    {
        if !is_content(line) {
            continue;
        }
        let fields = split_fields(line, detect_separator(line));
        let header = header_names(&fields);
        if field_names_in(&header, options).is_some() {
            return Some(HeaderLine {
                index: idx,
                offset,
                line,
                skipped,
                rate_hz,
            });
        }
        rate_hz = rate_hz.or_else(|| preamble_rate_hz(&fields));
        skipped += 1;
    }
    None
}

/// True when a line's fields are all numbers: a data row, not a header.
fn is_numeric_row(line: &[u8]) -> bool {
    split_fields(line, detect_separator(line))
        .iter()
        .all(|f| parse_number(f, false).is_some())
}

pub(super) fn csv_layout(
    bytes: &[u8],
    options: &ReadOptions,
    path: &str,
) -> Result<Layout, ReadError> {
    let (mut line_idx, (mut offset, mut first)) = lines_with_offsets(bytes)
        .enumerate()
        .find(|(_, (_, l))| is_content(l))
        .ok_or_else(|| nothing_to_read(bytes, path))?;
    let mut preamble_lines = 0;
    let mut preamble_rate_hz = None;
    if !is_numeric_row(first)
        && let Some(h) = header_after_preamble(bytes, options)
        && h.skipped > 0
    {
        (line_idx, offset, first, preamble_lines) = (h.index, h.offset, h.line, h.skipped);
        preamble_rate_hz = h.rate_hz;
    }
    let separator = detect_separator(first);
    let fields = split_fields(first, separator);
    let numeric = fields.iter().all(|f| parse_number(f, false).is_some());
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
            names: wanted_names(options),
            delta_x_s: None,
            preamble_lines: 0,
            columns: Some(fields.len()),
        });
    }
    let header = header_names(&fields);
    let names = field_names_in(&header, options).unwrap_or_else(|| wanted_names(options));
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
    let marker = find_column(&header, "marker");
    refuse_repeated_columns(
        &header,
        time.iter().chain(&xyz).chain(&marker),
        path,
        line_idx + 1,
    )?;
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
        marker,
        names,
        delta_x_s: preamble_rate_hz.map(|r| 1.0 / r),
        preamble_lines,
        columns: Some(fields.len()),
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
        preamble_lines: 0,
        columns: None,
    })
}
