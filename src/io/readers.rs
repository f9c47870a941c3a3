//! Readers for recordings: CSV (header `t,x,y,z`, extra columns ignored, optional `marker`;
//! or headerless with 3 or 4 numeric columns) and LabVIEW `.lvm` text files.

use crate::calib::parallel::{map_chunks, map_ranges};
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
    /// The file line of each sample (for checks that name the user's line).
    pub lines: super::sample_lines::SampleLines,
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
///
/// A large file is read in blocks by several threads at once, each parsing its own stretch of
/// lines as it reads: the file is never held whole in memory, and the reading (a copy out of
/// the page cache) is shared among the cores like the parsing.
pub fn read_recording(path: &Path, options: &ReadOptions) -> Result<Recording, ReadError> {
    let io_err = |source| ReadError::Io {
        path: path.display().to_string(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io_err)?;
    let len = file.metadata().map_err(io_err)?.len();
    if len <= PARALLEL_BYTES as u64 {
        return read_whole(path, options);
    }
    let mut head = vec![0u8; HEAD_BYTES.min(len as usize)];
    let got = read_at_most(&file, &mut head, 0).map_err(io_err)?;
    head.truncate(got);
    let name = path.display().to_string();
    let factor = unit_factor(options, &name)?;
    let layout = match layout_of(&head, path, options, &name) {
        // The head must hold the header and the first data row whole (the layout may have
        // looked at it); else read all of it.
        Ok(l) if first_row_is_whole(&head[l.data_start.min(head.len())..]) => l,
        _ => return read_whole(path, options),
    };
    let threads = parse_threads((len as usize).saturating_sub(layout.data_start));
    let rec = read_rows_blocked(&file, len, &layout, factor, threads, READ_BLOCK_BYTES)
        .map_err(io_err)?;
    finish_recording(rec, path, &layout, options)
}

/// True when `rows` holds a whole line that is not blank.
fn first_row_is_whole(rows: &[u8]) -> bool {
    rows.split_inclusive(|&b| b == b'\n')
        .find(|line| !line.trim_ascii().is_empty())
        .is_some_and(|line| line.ends_with(b"\n"))
}

/// The bytes the layout of a large file is taken from.
const HEAD_BYTES: usize = 1 << 20;

/// Bytes each thread reads at a time: a block and its samples stay in the core's cache.
const READ_BLOCK_BYTES: usize = 1 << 20;

fn read_whole(path: &Path, options: &ReadOptions) -> Result<Recording, ReadError> {
    let bytes = std::fs::read(path).map_err(|source| ReadError::Io {
        path: path.display().to_string(),
        source,
    })?;
    parse_recording(&bytes, path, options)
}

/// Reads into `buf` from `offset` until it is full or the file ends; returns the bytes read.
fn read_at_most(file: &std::fs::File, buf: &mut [u8], offset: u64) -> std::io::Result<usize> {
    use std::os::unix::fs::FileExt;
    let mut got = 0;
    while got < buf.len() {
        match file.read_at(&mut buf[got..], offset + got as u64) {
            Ok(0) => break,
            Ok(k) => got += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

/// Parses the rows of a file of `len` bytes from `layout.data_start` on, `threads` threads
/// each reading its own stretch in blocks of `block` bytes.
fn read_rows_blocked(
    file: &std::fs::File,
    len: u64,
    layout: &Layout,
    factor: f64,
    threads: usize,
    block: usize,
) -> std::io::Result<Recording> {
    let start = layout.data_start as u64;
    let span = len.saturating_sub(start);
    let threads = threads.max(1) as u64;
    let bounds: Vec<u64> = (0..=threads).map(|k| start + span * k / threads).collect();
    // One stretch per core (more stretches than cores are read in turn).
    let parts: Vec<std::io::Result<(Recording, usize)>> =
        map_ranges(bounds.len() - 1, 1, |stretches| {
            stretches
                .map(|k| {
                    let (from, to) = (bounds[k], bounds[k + 1]);
                    read_stretch(file, from, to, k == 0, layout, factor, block)
                })
                .collect::<Vec<_>>()
        })
        .into_iter()
        .flatten()
        .collect();
    let parts = parts.into_iter().collect::<std::io::Result<Vec<_>>>()?;
    Ok(join_parts(parts, layout.first_line))
}

/// Parses the lines that start in `from..to` (a line belongs to the stretch it starts in; the
/// first stretch starts at a line), reading blocks of `block` bytes. Returns the recording,
/// with lines numbered from 0, and the number of lines.
fn read_stretch(
    file: &std::fs::File,
    from: u64,
    to: u64,
    starts_at_line: bool,
    layout: &Layout,
    factor: f64,
    block: usize,
) -> std::io::Result<(Recording, usize)> {
    let mut rec = Recording {
        samples: Vec::with_capacity(((to - from) / 40) as usize),
        ..Recording::default()
    };
    let mut lines = 0;
    let mut buf: Vec<u8> = Vec::with_capacity(2 * block);
    // `buf` holds the file from offset `at`; a stretch that does not start at a line starts
    // one byte early, to see whether the byte before it ends a line.
    let aligned_at_start = starts_at_line || from == 0;
    let mut at = if aligned_at_start { from } else { from - 1 };
    let mut eof = false;
    let mut aligned = aligned_at_start;
    loop {
        if !eof {
            let old = buf.len();
            buf.resize(old + block, 0);
            let got = read_at_most(file, &mut buf[old..], at + old as u64)?;
            buf.truncate(old + got);
            eof = got < block;
        }
        if !aligned {
            match buf.iter().position(|&b| b == b'\n') {
                Some(i) => {
                    buf.drain(..=i);
                    at += i as u64 + 1;
                    aligned = true;
                }
                None if eof => return Ok((rec, 0)),
                None => continue,
            }
        }
        if at >= to {
            break;
        }
        // Lines starting before `to` end at the first newline from `to − 1` on.
        let limit = (to - at) as usize;
        let end = if buf.len() >= limit {
            buf[limit - 1..]
                .iter()
                .position(|&b| b == b'\n')
                .map(|i| limit - 1 + i + 1)
        } else {
            None
        };
        if let Some(end) = end {
            lines += parse_chunk(&buf[..end], layout, factor, lines, &mut rec);
            break;
        }
        if eof {
            lines += parse_chunk(&buf, layout, factor, lines, &mut rec);
            break;
        }
        // Whole lines so far; the partial last one waits for the next block.
        if let Some(i) = buf.iter().rposition(|&b| b == b'\n') {
            lines += parse_chunk(&buf[..=i], layout, factor, lines, &mut rec);
            buf.drain(..=i);
            at += i as u64 + 1;
        }
    }
    Ok((rec, lines))
}

/// Parses the bytes of a recording; `path` names it in errors.
pub fn parse_recording(
    bytes: &[u8],
    path: &Path,
    options: &ReadOptions,
) -> Result<Recording, ReadError> {
    let name = path.display().to_string();
    let factor = unit_factor(options, &name)?;
    let layout = layout_of(bytes, path, options, &name)?;
    let rec = parse_rows(bytes, &layout, factor);
    finish_recording(rec, path, &layout, options)
}

/// The factor from the file's units to nT.
fn unit_factor(options: &ReadOptions, name: &str) -> Result<f64, ReadError> {
    options
        .units
        .to_nt_factor(options.scaling_mv_per_ut)
        .map_err(|e| ReadError::Format {
            path: name.to_string(),
            reason: e.to_string(),
        })
}

/// Where the rows are and what their columns hold, from the start of the file.
fn layout_of(
    bytes: &[u8],
    path: &Path,
    options: &ReadOptions,
    name: &str,
) -> Result<Layout, ReadError> {
    let is_lvm = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("lvm"))
        || bytes.starts_with(b"LabVIEW Measurement");
    if is_lvm {
        lvm_layout(bytes, options, name)
    } else {
        csv_layout(bytes, options, name)
    }
}

/// Stamps rows of a file without time, and refuses a file without a valid row.
fn finish_recording(
    mut rec: Recording,
    path: &Path,
    layout: &Layout,
    options: &ReadOptions,
) -> Result<Recording, ReadError> {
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
            path: path.display().to_string(),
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

/// The powers of ten exact in an f64 (10^22 is the last).
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// The powers of ten a u64 holds.
const POW10_U64: [u64; 20] = {
    let mut p = [1u64; 20];
    let mut k = 1;
    while k < 20 {
        p[k] = p[k - 1] * 10;
        k += 1;
    }
    p
};

/// Appends the decimal digits from `s[*i..]` to `mantissa` (wrapping: the caller checks the
/// count) and returns how many there were.
#[inline]
fn take_digits(s: &[u8], i: &mut usize, mantissa: &mut u64) -> usize {
    let start = *i;
    // Up to eight digits at a time while eight bytes are left.
    while let Some(bytes) = s.get(*i..*i + 8) {
        let (value, count) = leading_digits8(bytes);
        *mantissa = mantissa.wrapping_mul(POW10_U64[count]).wrapping_add(value);
        *i += count;
        if count < 8 {
            return *i - start;
        }
    }
    while *i < s.len() && s[*i].is_ascii_digit() {
        *mantissa = mantissa
            .wrapping_mul(10)
            .wrapping_add(u64::from(s[*i] - b'0'));
        *i += 1;
    }
    *i - start
}

/// The value and count of the decimal digits that lead eight bytes, found and combined in one
/// 64-bit word (byte k of the word is character k): no loop over the characters.
#[inline]
fn leading_digits8(bytes: &[u8]) -> (u64, usize) {
    const ONES: u64 = 0x0101_0101_0101_0101;
    let mut word = [0u8; 8];
    word.copy_from_slice(&bytes[..8]);
    let v = u64::from_le_bytes(word);
    // A byte is a digit when its high nibble is 3 and its low nibble at most 9; `bad` has a
    // non-zero byte wherever that fails (no carry crosses a byte: 15 + 6 < 256).
    let high_not_3 = (v & (0xF0 * ONES)) ^ (0x30 * ONES);
    let low_over_9 = ((v & (0x0F * ONES)) + 0x06 * ONES) & (0xF0 * ONES);
    let bad = high_not_3 | low_over_9;
    let count = (bad.trailing_zeros() / 8) as usize;
    if count == 0 {
        return (0, 0);
    }
    // The digits' values moved to the low end of the number (the last bytes), zeros before.
    let d = (v & (0x0F * ONES)) << (8 * (8 - count));
    // Pairs, then quadruples, then all eight: each step combines neighbouring lanes.
    let pairs = (d * 10 + (d >> 8)) & 0x00FF_00FF_00FF_00FF;
    let quads = (pairs * 100 + (pairs >> 16)) & 0x0000_FFFF_0000_FFFF;
    let all = (quads * 10_000 + (quads >> 32)) & 0xFFFF_FFFF;
    (all, count)
}

/// The common shape of a reading, fewer than eight digits either side of the point and no
/// exponent, in two words of eight bytes (None for anything else, or too near the end of `s`).
#[inline]
fn short_decimal(s: &[u8], start: usize) -> Option<(f64, usize)> {
    let neg = *s.get(start)? == b'-';
    let i = start + usize::from(neg);
    let (int, int_digits) = leading_digits8(s.get(i..i + 8)?);
    if int_digits == 8 {
        return None;
    }
    let mut end = i + int_digits;
    // Through i64 (the values are under 2^53): one instruction where u64 takes several.
    let mut value = int as i64 as f64;
    if s.get(end) == Some(&b'.') {
        let (frac, frac_digits) = leading_digits8(s.get(end + 1..end + 9)?);
        if frac_digits == 8 || int_digits + frac_digits == 0 {
            return None;
        }
        end += 1 + frac_digits;
        // Both parts under 10^7: the mantissa is exact (< 2^53), and so is the power of ten,
        // so the division rounds once, correctly.
        let mantissa = int * POW10_U64[frac_digits] + frac;
        value = mantissa as i64 as f64 / POW10[frac_digits];
    } else if int_digits == 0 {
        return None;
    }
    if matches!(s.get(end), Some(b'e' | b'E')) {
        return None;
    }
    Some((if neg { -value } else { value }, end))
}

fn fast_decimal(s: &[u8]) -> Option<f64> {
    decimal_prefix(s, 0).and_then(|(v, end)| (end == s.len()).then_some(v))
}

/// The plain decimal that starts at `s[start]`, exactly (see [`parse_f64`]), and where it
/// ends; None when there is none or it is not a plain decimal of the fast path (too many
/// digits, an exponent out of range, an `e` without digits).
#[inline]
fn decimal_prefix(s: &[u8], start: usize) -> Option<(f64, usize)> {
    if let Some(short) = short_decimal(s, start) {
        return Some(short);
    }
    let n = s.len();
    let (neg, mut i) = match s.get(start)? {
        b'-' => (true, start + 1),
        b'+' => (false, start + 1),
        _ => (false, start),
    };
    let mut mantissa: u64 = 0;
    let mut digits = take_digits(s, &mut i, &mut mantissa);
    let mut frac_digits = 0usize;
    if i < n && s[i] == b'.' {
        i += 1;
        frac_digits = take_digits(s, &mut i, &mut mantissa);
        digits += frac_digits;
    }
    // 19 digits cannot overflow a u64.
    if digits == 0 || digits > 19 {
        return None;
    }
    let mut exp: i64 = 0;
    if i < n && (s[i] == b'e' || s[i] == b'E') {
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
        let exp_start = i;
        while i < n && s[i].is_ascii_digit() {
            if i - exp_start == 3 {
                return None;
            }
            exp = exp * 10 + i64::from(s[i] - b'0');
            i += 1;
        }
        if i == exp_start {
            return None;
        }
        if eneg {
            exp = -exp;
        }
    }
    let e = exp - frac_digits as i64;
    let v = if mantissa > 1u64 << 53 {
        // Not exact in an f64 (16 to 19 digits, as a lossless writer of f64 leaves them).
        long_decimal(mantissa, e)?
    } else {
        let m = mantissa as i64 as f64; // ≤ 2^53: exact
        if e >= 0 {
            m * *POW10.get(e as usize)?
        } else {
            m / *POW10.get((-e) as usize)?
        }
    };
    Some((if neg { -v } else { v }, i))
}

/// `mantissa / 10^-e` correctly rounded, for a mantissa too long to be exact in an f64 and a
/// power of ten that fits a u64 (None otherwise, and for the rare cases it leaves to std: a
/// tie, a power of two, a quotient too small for the integer test).
///
/// A first quotient of the rounded operands is within an ulp or two of the exact one; whether
/// it is the nearest f64 is then decided exactly, in integers: r = m·2^k is nearest to M / Q
/// when (2m − 1)·Q < M·2^(1−k) < (2m + 1)·Q, i.e. the exact value lies between the midpoints
/// to r's neighbours. Otherwise r steps one ulp towards it and is tested again.
fn long_decimal(mantissa: u64, e: i64) -> Option<f64> {
    if e >= 0 {
        return None;
    }
    let q = *POW10_U64.get((-e) as usize)?;
    let mut r = mantissa as f64 / q as f64;
    for _ in 0..3 {
        let bits = r.to_bits();
        let exp_bits = ((bits >> 52) & 0x7FF) as i64;
        let frac = bits & ((1u64 << 52) - 1);
        // Normal numbers only, and not a power of two (its lower neighbour is nearer).
        if exp_bits == 0 || exp_bits == 0x7FF || frac == 0 {
            return None;
        }
        let m = u128::from(frac | (1u64 << 52));
        let k = exp_bits - 1075; // r = m · 2^k
        let shift = 1 - k;
        if !(0..=63).contains(&shift) {
            return None;
        }
        let scaled = u128::from(mantissa) << shift; // < 2^127
        let (lower, upper) = ((2 * m - 1) * u128::from(q), (2 * m + 1) * u128::from(q));
        if scaled > lower && scaled < upper {
            return Some(r);
        }
        if scaled == lower || scaled == upper {
            return None;
        }
        r = if scaled > upper {
            r.next_up()
        } else {
            r.next_down()
        };
    }
    None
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

/// Files larger than this are parsed by several threads.
const PARALLEL_BYTES: usize = 4 << 20;

/// Threads that parse a large file (more do not help: the readers share the memory bus).
fn parse_threads(bytes: usize) -> usize {
    if bytes > PARALLEL_BYTES {
        std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .min(8)
    } else {
        1
    }
}

/// Parses the data rows, split across threads at line boundaries for large files.
fn parse_rows(bytes: &[u8], layout: &Layout, factor: f64) -> Recording {
    let data = &bytes[layout.data_start.min(bytes.len())..];
    let threads = parse_threads(data.len());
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
    let parse = |c: &[u8]| {
        let mut rec = Recording {
            samples: Vec::with_capacity(c.len() / 40),
            ..Recording::default()
        };
        let lines = parse_chunk(c, layout, factor, 0, &mut rec);
        (rec, lines)
    };
    // Each chunk numbers its lines from 0; the offsets are fixed up once all are done.
    let parts: Vec<(Recording, usize)> = map_chunks(&chunks, 1, |some| {
        some.iter().map(|c| parse(c)).collect::<Vec<_>>()
    })
    .into_iter()
    .flatten()
    .collect();
    join_parts(parts, layout.first_line)
}

/// Joins the recordings of consecutive parts of a file, each with its lines numbered from 0
/// and its line count, into one numbered from `first_line`.
fn join_parts(parts: Vec<(Recording, usize)>, first_line: usize) -> Recording {
    let total: usize = parts.iter().map(|(r, _)| r.samples.len()).sum();
    let mut parts = parts.into_iter();
    let Some((mut out, mut lines)) = parts.next() else {
        return Recording::default();
    };
    out.samples.reserve_exact(total - out.samples.len());
    out.bad_rows.iter_mut().for_each(|b| b.line += first_line);
    out.lines.shift(first_line);
    for (p, n) in parts {
        let base = out.samples.len();
        out.samples.extend(p.samples);
        out.lines.append(&p.lines, first_line + lines);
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

/// Parses one chunk of whole lines into `rec`; bad rows are numbered from `line_base` (0-based
/// within the part of the file the caller is reading). Returns the number of lines.
fn parse_chunk(
    chunk: &[u8],
    layout: &Layout,
    factor: f64,
    line_base: usize,
    rec: &mut Recording,
) -> usize {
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
    let quick = QuickRows::for_layout(layout, needed);
    let mut pos = 0;
    while pos < chunk.len() {
        // Most rows are plain numbers: parsed as the bytes are scanned, once.
        if let Some(plan) = &quick
            && let Some((sample, next)) = plan.row(chunk, pos, factor)
        {
            rec.samples.push(sample);
            rec.lines.push(line_base + lines);
            lines += 1;
            pos = next;
            continue;
        }
        // Anything else (comments, blanks, spaces, bad rows, whitespace-separated files) the
        // careful way; a trailing `\r` is trimmed with the fields.
        let end = chunk[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(chunk.len(), |i| pos + i);
        let line = &chunk[pos..end];
        split_into(line, layout.separator, &mut fields);
        take_row(
            line,
            &fields,
            line_base + lines,
            needed,
            layout,
            factor,
            rec,
        );
        lines += 1;
        pos = end + 1;
    }
    lines
}

/// The quick path for rows of plain decimals: what each of the first `needed` columns holds.
struct QuickRows {
    sep: u8,
    /// Per column: the slot of the value (0 = t, 1..=3 = x, y, z) or None to skip it.
    slots: Vec<Option<usize>>,
}

impl QuickRows {
    /// None when the layout needs the careful path for every row (markers, decimal commas, or
    /// one column read into two values, as `--columns t,y,z` asks).
    fn for_layout(layout: &Layout, needed: usize) -> Option<QuickRows> {
        let Separator::Byte(sep) = layout.separator else {
            return None;
        };
        if layout.marker.is_some() || layout.decimal_comma {
            return None;
        }
        let mut slots = vec![None; needed];
        let targets = layout.time.into_iter().map(|t| (t, 0));
        let targets = targets.chain(layout.xyz.iter().enumerate().map(|(k, &c)| (c, k + 1)));
        for (column, slot) in targets {
            if slots[column].replace(slot).is_some() {
                return None;
            }
        }
        Some(QuickRows { sep, slots })
    }

    /// The sample of the row starting at `chunk[start]` and where the next row starts, when
    /// the row is plain (every field wanted a plain decimal, no spaces); None otherwise, and
    /// the careful path then reads the row (and names what is wrong with it).
    #[inline]
    fn row(&self, chunk: &[u8], start: usize, factor: f64) -> Option<(Sample, usize)> {
        let n = chunk.len();
        let mut values = [0.0f64; 4];
        let mut i = start;
        let last = self.slots.len() - 1;
        for (col, slot) in self.slots.iter().enumerate() {
            match slot {
                Some(k) => {
                    let (v, end) = decimal_prefix(chunk, i)?;
                    values[*k] = v;
                    i = end;
                }
                None => {
                    while i < n && chunk[i] != self.sep && chunk[i] != b'\n' {
                        i += 1;
                    }
                }
            }
            let at_end = i == n
                || chunk[i] == b'\n'
                || (chunk[i] == b'\r' && (i + 1 == n || chunk[i + 1] == b'\n'));
            if col < last {
                if i == n || chunk[i] != self.sep {
                    return None;
                }
                i += 1;
            } else if !at_end && chunk[i] != self.sep {
                return None;
            }
        }
        // Columns beyond the last one wanted are not read.
        let next = chunk[i..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(n, |j| i + j + 1);
        let [t, x, y, z] = values;
        Some((
            Sample {
                t,
                raw: [x * factor, y * factor, z * factor],
            },
            next,
        ))
    }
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
            rec.lines.push(line_no);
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
    fn eight_digit_words_match_a_digit_loop() {
        // Every split of eight bytes into a run of digits and what follows.
        for count in 0..=8 {
            for tail in [b',', b'.', b'\n', b'e', b'/', b':', b' ', b'\r'] {
                let mut bytes = [tail; 8];
                for (k, b) in bytes.iter_mut().take(count).enumerate() {
                    *b = b"90817263"[k];
                }
                let want: u64 = std::str::from_utf8(&bytes[..count])
                    .unwrap()
                    .parse()
                    .unwrap_or(0);
                assert_eq!(leading_digits8(&bytes), (want, count), "{bytes:?}");
            }
        }
        assert_eq!(leading_digits8(b"00000000"), (0, 8));
        assert_eq!(leading_digits8(b"99999999"), (99_999_999, 8));
    }

    #[test]
    fn plain_decimals_of_every_length_are_exact() {
        // Digit runs across the eight-byte words, with a tail to stop at.
        let mut digits = String::new();
        for len in 1..=17 {
            digits.push(char::from(b'0' + (len * 7 % 10) as u8));
            for dot in 0..=len {
                let (a, b) = digits.split_at(dot);
                let text = if b.is_empty() {
                    a.to_string()
                } else {
                    format!("{a}.{b}")
                };
                let line = format!("-{text},1");
                let got = decimal_prefix(line.as_bytes(), 0);
                let want: f64 = format!("-{text}").parse().unwrap();
                if len <= 15 {
                    assert_eq!(got, Some((want, text.len() + 1)), "{line}");
                }
                assert_eq!(
                    parse_f64(format!("-{text}").as_bytes()),
                    Some(want),
                    "{text}"
                );
            }
        }
    }

    #[test]
    fn long_decimals_round_like_std() {
        // What a lossless writer of f64 leaves (up to 17 significant digits), and longer
        // mantissas of up to 19 digits, at every position of the point.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut checked = 0;
        for _ in 0..200_000 {
            let v = f64::from_bits(
                next() % (0x40F8_6A00_0000_0000 - 0x3F00_0000_0000_0000) + 0x3F00_0000_0000_0000,
            );
            let shortest = format!("{v}");
            let digits = 16 + (next() % 4) as usize;
            let long = format!(
                "{v:.prec$}",
                prec = digits.saturating_sub(format!("{}", v.trunc()).len())
            );
            for text in [shortest, long] {
                let want: f64 = text.parse().unwrap();
                assert_eq!(
                    parse_f64(text.as_bytes()).map(f64::to_bits),
                    Some(want.to_bits()),
                    "{text}"
                );
                checked += 1;
            }
        }
        assert_eq!(checked, 400_000);
        // Ties and near-ties go to std, and still agree with it.
        for text in [
            "9007199254740993.0",
            "0.30000000000000004",
            "45000.00000000000364",
            "1.0000000000000001110",
        ] {
            let want: f64 = text.parse().unwrap();
            assert_eq!(
                parse_f64(text.as_bytes()).map(f64::to_bits),
                Some(want.to_bits()),
                "{text}"
            );
        }
    }

    #[test]
    fn one_column_read_into_two_values_fills_both() {
        let o = ReadOptions {
            columns: Some(["t".into(), "y".into(), "z".into()]),
            ..ReadOptions::default()
        };
        let r = parse("t,y,z\n5,6,7\n", "dup.csv", &o).unwrap();
        assert_eq!((r.samples[0].t, r.samples[0].raw), (5.0, [5.0, 6.0, 7.0]));
        let o = ReadOptions {
            columns: Some(["x".into(), "x".into(), "z".into()]),
            ..ReadOptions::default()
        };
        let r = parse("t,x,z\n1,6,7\n", "dup.csv", &o).unwrap();
        assert_eq!((r.samples[0].t, r.samples[0].raw), (1.0, [6.0, 6.0, 7.0]));
    }

    #[test]
    fn a_large_file_whose_first_rows_lie_beyond_the_head_reads_like_the_whole() {
        // A LabVIEW file without time values, its channel line followed by more blank lines
        // than the head holds: the layout must come from the first row, wherever it is.
        let mut text = String::from(
            "LabVIEW Measurement\t\nX_Columns\tNo\n***End_of_Header***\t\n\nX_Value\tBx\tBy\tBz\tComment\n",
        );
        text.push_str(&"\n".repeat(HEAD_BYTES + 10));
        for i in 0..300_000 {
            text.push_str(&format!("\t{i}\t2\t3\n"));
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("late.lvm");
        std::fs::write(&path, &text).unwrap();
        let o = ReadOptions::default();
        let from_disk = read_recording(&path, &o).unwrap();
        assert_eq!(
            from_disk,
            parse_recording(text.as_bytes(), &path, &o).unwrap()
        );
        assert!(!from_disk.has_time);
        assert_eq!(from_disk.samples.len(), 300_000);
        assert!(first_row_is_whole(b"\n\n1,2\n") && !first_row_is_whole(b"\n \n1,2"));
    }

    /// A messy recording: blank lines, comments, CRLF rows, extra columns, spaces, bad rows.
    fn messy_csv(rows: usize) -> String {
        let mut text = String::from("# a comment before the header\nt,x,y,z,extra\n");
        for i in 0..rows {
            let row = match i % 97 {
                0 => "\n".to_string(),
                13 => "# note\n".to_string(),
                29 => format!("{},{},oops,1,a\n", i, i),
                41 => format!(" {}, {} ,{},{},b\r\n", i, i as f64 * 0.25, -2.5, 7),
                53 => format!("{},{},{}\n", i, 1, 2),
                61 => format!("{},1e3,2.5E-1,{}\n", i, -0.0),
                _ => format!(
                    "{},{:.4},{:.4},{},x\n",
                    i as f64 / 3000.0,
                    i as f64 * 0.37,
                    45000.125 - i as f64,
                    i % 11
                ),
            };
            text.push_str(&row);
        }
        text.push_str("9,9,9,9"); // a last line without its newline
        text
    }

    #[test]
    fn blocked_reads_parse_like_the_whole_file() {
        let text = messy_csv(20_000);
        let whole = parse(&text, "m.csv", &ReadOptions::default()).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.csv");
        std::fs::write(&path, &text).unwrap();
        let file = std::fs::File::open(&path).unwrap();
        let layout = csv_layout(text.as_bytes(), &ReadOptions::default(), "m.csv").unwrap();
        for (threads, block) in [(1, 64), (2, 1000), (3, 4096), (7, 333), (2, 1 << 20)] {
            let rec =
                read_rows_blocked(&file, text.len() as u64, &layout, 1.0, threads, block).unwrap();
            assert_eq!(
                rec.samples, whole.samples,
                "{threads} threads, {block} B blocks"
            );
            assert_eq!(
                rec.bad_rows, whole.bad_rows,
                "{threads} threads, {block} B blocks"
            );
        }
        assert!(whole.bad_rows.iter().any(|b| b.reason.contains("'y'")));
        assert_eq!(whole.samples.last().map(|s| s.raw), Some([9.0, 9.0, 9.0]));
    }

    #[test]
    fn large_files_read_from_disk_like_from_memory() {
        let text = messy_csv(150_000);
        assert!(text.len() > PARALLEL_BYTES);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("big.csv");
        std::fs::write(&path, &text).unwrap();
        let o = ReadOptions::default();
        let from_disk = read_recording(&path, &o).unwrap();
        let from_memory = parse_recording(text.as_bytes(), &path, &o).unwrap();
        assert_eq!(from_disk, from_memory);
        assert!(from_disk.bad_rows.len() > 1000);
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
