//! The text layer of a positioned file: its separator and fields, its numbers and times,
//! what each line is (a comment, a `Line n` block header, the header row, a data row) and
//! where its header is. Shared by the whole read and the streamed one.

/// How a positioned file's fields are separated, as its header line shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Separator {
    /// `;`: a European locale's CSV, whose decimals then carry commas (`512345,12;…`).
    Semicolon,
    Comma,
    /// Tabs or spaces (an XYZ export).
    Whitespace,
}

impl Separator {
    /// The separator of a header (or first) line: a semicolon wins over a comma, which a
    /// semicolon-separated file's decimals hold; else whitespace.
    pub(super) fn of(line: &str) -> Separator {
        if line.contains(';') {
            Separator::Semicolon
        } else if line.contains(',') {
            Separator::Comma
        } else {
            Separator::Whitespace
        }
    }

    fn byte(self) -> Option<u8> {
        match self {
            Separator::Semicolon => Some(b';'),
            Separator::Comma => Some(b','),
            Separator::Whitespace => None,
        }
    }
}

/// Splits a row at `sep` (whitespace: tabs, spaces). A separator inside double quotes is the
/// field's own (`"512345,12"`: a European locale's decimal comma in a comma-separated export);
/// each field is kept as written, quotes and all ([`unquote`]).
pub(super) fn split(line: &str, sep: Separator) -> Vec<&str> {
    let Some(sep) = sep.byte() else {
        return line.split_whitespace().collect();
    };
    let mut fields = Vec::new();
    let (mut start, mut quoted) = (0, false);
    for (i, b) in line.bytes().enumerate() {
        match b {
            // A doubled quote inside quotes (`""`) toggles twice: it stays inside.
            b'"' => quoted = !quoted,
            b if b == sep && !quoted => {
                fields.push(line[start..i].trim());
                start = i + 1;
            }
            _ => {}
        }
    }
    fields.push(line[start..].trim());
    fields
}

/// A field's text without its double quotes, and whether it was quoted (a field that opens a
/// quote it never closes is quoted, and kept whole: it is no number).
pub(super) fn unquote(field: &str) -> (&str, bool) {
    match field.strip_prefix('"') {
        Some(inner) => (inner.strip_suffix('"').unwrap_or(field), true),
        None => (field, false),
    }
}

/// `Line 10`, `LINE L10`, `Tie 3`: a block header of Geosoft or Geometrics XYZ, its label.
pub(super) fn block_header(line: &str) -> Option<String> {
    let mut it = line.split_whitespace();
    let first = it.next()?.to_lowercase();
    let label = it.next()?;
    if it.next().is_some() || !matches!(first.as_str(), "line" | "tie" | "trend") {
        return None;
    }
    Some(format!("{first} {label}"))
}

/// What one trimmed line of a positioned file is, for both readers (whole and streamed).
pub(super) enum LineKind<'a> {
    /// Blank, a comment, or the header row (line `k` 0-based).
    Skip,
    /// A `Line 12` / `Tie 3` block header: the rows under it belong to that line.
    Block(String),
    /// A data row.
    Data(&'a str),
}

pub(super) fn line_kind(trimmed: &str, k: usize, header_line: Option<usize>) -> LineKind<'_> {
    if trimmed.is_empty() || is_comment(trimmed) {
        return LineKind::Skip;
    }
    if let Some(label) = block_header(trimmed) {
        return LineKind::Block(label);
    }
    if Some(k) == header_line {
        return LineKind::Skip;
    }
    LineKind::Data(trimmed)
}

pub(super) fn is_comment(line: &str) -> bool {
    line.starts_with('/') || line.starts_with('#') || line.starts_with('%')
}

pub(super) fn is_number(s: &str) -> bool {
    number(unquote(s).0).is_some()
}

/// The first row left out, for a refusal: `; line 2: no finite position`, or empty.
pub(super) fn first_bad(bad: &[(usize, String)]) -> String {
    bad.first()
        .map(|(line, why)| format!("; line {line}: {why}"))
        .unwrap_or_default()
}

/// A field's number: `45460.8`, or with a decimal comma (`45460,8`, a European locale's
/// export, whitespace-separated so the comma cannot be the separator).
pub(super) fn number(s: &str) -> Option<f64> {
    if let Ok(v) = s.parse::<f64>() {
        return Some(v);
    }
    let (a, b) = s.split_once(',')?;
    if b.contains(',') || s.contains('.') || b.is_empty() || !b.bytes().all(|c| c.is_ascii_digit())
    {
        return None;
    }
    format!("{a}.{b}").parse().ok()
}

/// Seconds from `hh:mm:ss(.s)` or a plain number.
pub(super) fn parse_time(s: &str) -> Option<f64> {
    if let Some(v) = number(s) {
        return v.is_finite().then_some(v);
    }
    let parts: Vec<&str> = s.split(':').collect();
    if parts.len() != 3 {
        return None;
    }
    let h: f64 = parts[0].parse().ok()?;
    let m: f64 = parts[1].parse().ok()?;
    let sec: f64 = number(parts[2])?;
    Some(h * 3600.0 + m * 60.0 + sec)
}

/// The header and where the data start: the first non-comment line with a name in it, or the
/// last comment line before the data when it has as many names as the rows have fields (a
/// Geosoft `/ X Y MAG`).
pub(super) fn header_of(lines: &[&str]) -> Option<(Vec<String>, Separator, Option<usize>)> {
    let mut last_comment: Option<&str> = None;
    for (k, l) in lines.iter().enumerate() {
        let t = l.trim();
        if t.is_empty() {
            continue;
        }
        if is_comment(t) {
            last_comment = Some(t.trim_start_matches(['/', '#', '%']).trim());
            continue;
        }
        if block_header(t).is_some() {
            continue;
        }
        let sep = Separator::of(t);
        let fields = split(t, sep);
        if fields.iter().any(|f| !is_number(f) && !f.contains(':')) {
            return Some((
                fields.iter().map(|s| unquote(s).0.to_string()).collect(),
                sep,
                Some(k),
            ));
        }
        let c = last_comment?;
        let names: Vec<String> = split(c, Separator::of(c))
            .iter()
            .map(|s| unquote(s).0.to_string())
            .collect();
        return (names.len() == fields.len()).then_some((names, sep, None));
    }
    None
}
