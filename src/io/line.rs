//! The line parser of live streams: `x,y,z` or `t,x,y,z`, fields separated by commas, spaces or
//! tabs (a comma with spaces around it is one separator).
//!
//! The fields go through the one row parser ([`crate::io::row`]), whose numbers are correctly
//! rounded, so every digit the sensor sent survives. A line that is not a reading says which
//! kind of trouble it is, so that a source can count malformed, partial and non-finite lines
//! separately.

use crate::io::row::{RowError, RowFormat, parse_number, parse_row};

/// One reading as it stood on the line, in the stream's own units: the shared row type.
pub use crate::io::row::Row as ParsedLine;

/// Why a line is not a reading.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum LineError {
    /// Nothing but white space: not counted as an error.
    #[error("blank line")]
    Blank,
    /// A comment (`#`, `%`, `;`): not counted as an error.
    #[error("comment line")]
    Comment,
    /// A header of column names (`t,x,y,z`, `time Bx By Bz`): not counted as an error. Its
    /// field count tells the stream's layout (4: with a time column, 3: without).
    #[error("header line ({fields} columns)")]
    Header { fields: usize },
    /// Fewer than three fields: the line was cut short.
    #[error("partial line: {fields} field(s), 3 (x,y,z) or 4 (t,x,y,z) expected")]
    Partial { fields: usize },
    /// More fields than a reading has.
    /// Its reason begins "malformed line" as the others of its count do (`rejects.csv` is
    /// recounted by it).
    #[error("malformed line: {fields} fields, 3 (x,y,z) or 4 (t,x,y,z) expected")]
    TooManyFields { fields: usize },
    /// Something that is not a reading at all.
    #[error("malformed line: field {field}: {reason}")]
    Malformed { field: usize, reason: &'static str },
    /// A number that is NaN or infinite (or overflows f64).
    #[error("field {field} is not a finite number")]
    NonFinite { field: usize },
}

impl LineError {
    /// True for lines that are no reading but no trouble either (blank, comment, header).
    pub fn is_ignorable(&self) -> bool {
        matches!(
            self,
            LineError::Blank | LineError::Comment | LineError::Header { .. }
        )
    }
}

/// A line a source sent that is not a sample, kept as it came (the session's `rejects.csv`), so
/// nothing the sensor sent is ever gone.
#[derive(Clone, Debug, PartialEq)]
pub struct RejectedLine {
    /// When it arrived, s on the session's clock (time since the source started, plus the offset
    /// of a resumed session).
    pub arrival_s: f64,
    /// Why it is not a sample, in words.
    pub reason: String,
    /// Its bytes without the newline; an overlong line keeps its first
    /// [`crate::io::source::MAX_LINE_BYTES`].
    pub line: Vec<u8>,
}

/// Where a source puts the lines it rejects (a session's `rejects.csv`). Called on the source's
/// reader thread, so it must not wait long.
pub trait RejectSink: Send {
    fn reject(&mut self, lines: &[RejectedLine]);
}

/// How a number stood on its line: what a torn line changes (a field cut short loses its last
/// digits), for the decoder to compare with the lines before it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FieldShape {
    /// Digits after the decimal point (0 for a whole number); `None` for a number in exponent
    /// form, whose digits say nothing of where it was cut.
    pub decimals: Option<u8>,
    /// Digits before the decimal point (the sign not counted).
    pub int_digits: u8,
}

impl FieldShape {
    fn of(field: &[u8]) -> FieldShape {
        let digits = field
            .strip_prefix(b"-")
            .or_else(|| field.strip_prefix(b"+"));
        let digits = digits.unwrap_or(field);
        if digits.iter().any(|b| matches!(b, b'e' | b'E')) {
            return FieldShape {
                decimals: None,
                int_digits: 0,
            };
        }
        let count = |s: &[u8]| s.iter().filter(|b| b.is_ascii_digit()).count().min(255) as u8;
        match digits.iter().position(|&b| b == b'.') {
            Some(dot) => FieldShape {
                decimals: Some(count(&digits[dot + 1..])),
                int_digits: count(&digits[..dot]),
            },
            None => FieldShape {
                decimals: Some(0),
                int_digits: count(digits),
            },
        }
    }
}

/// The shapes of the fields of a line [`parse_line`] took (split the same way), in order;
/// returns how many fields there are (at most 4).
pub fn field_shapes(line: &[u8], out: &mut [FieldShape; MAX_FIELDS]) -> usize {
    let mut fields: [&[u8]; MAX_FIELDS] = [&[]; MAX_FIELDS];
    let Ok(count) = split_fields(trim_ascii_space(line), &mut fields) else {
        return 0;
    };
    for (shape, field) in out.iter_mut().zip(&fields[..count]) {
        *shape = FieldShape::of(field);
    }
    count
}

/// Most fields a line may have before it is taken as malformed.
pub const MAX_FIELDS: usize = 4;

/// Parses one line (without or with its `\n` / `\r\n`).
pub fn parse_line(line: &[u8]) -> Result<ParsedLine, LineError> {
    let line = trim_ascii_space(line);
    if line.is_empty() {
        return Err(LineError::Blank);
    }
    if matches!(line[0], b'#' | b'%' | b';') {
        return Err(LineError::Comment);
    }
    let mut fields: [&[u8]; MAX_FIELDS] = [&[]; MAX_FIELDS];
    let count = split_fields(line, &mut fields)?;
    let fields = &fields[..count];
    if looks_like_header(fields) {
        return Err(LineError::Header { fields: count });
    }

    if count < 3 {
        return Err(short_line(fields));
    }
    let format = if count == 4 {
        RowFormat::T_XYZ
    } else {
        RowFormat::XYZ
    };
    // Every field must be a number before any is judged finite: a line with a word in it is
    // malformed, whatever else it holds.
    let row = parse_row(fields, &format)
        .and_then(|row| row.require_finite(&format))
        .map_err(|e| match e {
            RowError::NotANumber { field, reason, .. } => LineError::Malformed {
                field: field + 1,
                reason,
            },
            RowError::NonFinite { field, .. } => LineError::NonFinite { field: field + 1 },
            RowError::TooFewFields { found, .. } => LineError::Partial { fields: found },
        })?;
    Ok(row)
}

/// What a line of one or two fields is: partial (cut short), unless a field is no number, the
/// last one excepted when it is what is left of a number cut there.
fn short_line(fields: &[&[u8]]) -> LineError {
    let count = fields.len();
    for (i, field) in fields.iter().enumerate() {
        if let Err(reason) = parse_number(field, false)
            && !(i + 1 == count && is_number_prefix(field))
        {
            return LineError::Malformed {
                field: i + 1,
                reason,
            };
        }
    }
    LineError::Partial { fields: count }
}

fn is_blank(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\r' | b'\n')
}

fn trim_ascii_space(mut s: &[u8]) -> &[u8] {
    while let [first, rest @ ..] = s {
        if !is_blank(*first) {
            break;
        }
        s = rest;
    }
    while let [rest @ .., last] = s {
        if !is_blank(*last) {
            break;
        }
        s = rest;
    }
    s
}

/// Splits on commas when the line has any (fields trimmed), else on runs of spaces and tabs.
fn split_fields<'a>(line: &'a [u8], out: &mut [&'a [u8]; MAX_FIELDS]) -> Result<usize, LineError> {
    let mut count = 0;
    let commas = line.contains(&b',');
    // The whole line's fields, said in the reason (seen: a logger of 6 columns).
    let too_many = || LineError::TooManyFields {
        fields: if commas {
            line.split(|&b| b == b',').count()
        } else {
            line.split(|&b| b == b' ' || b == b'\t')
                .filter(|f| !f.is_empty())
                .count()
        },
    };
    let mut push = |field: &'a [u8], count: &mut usize| -> Result<(), LineError> {
        if *count == MAX_FIELDS {
            return Err(too_many());
        }
        out[*count] = field;
        *count += 1;
        Ok(())
    };
    if commas {
        for field in line.split(|&b| b == b',') {
            let field = trim_ascii_space(field);
            if field.is_empty() {
                return Err(LineError::Malformed {
                    field: count + 1,
                    reason: "empty field",
                });
            }
            push(field, &mut count)?;
        }
    } else {
        for field in line.split(|&b| b == b' ' || b == b'\t') {
            if !field.is_empty() {
                push(field, &mut count)?;
            }
        }
    }
    Ok(count)
}

/// A header names its columns: at least three fields, every one a name (starting with a letter,
/// not a number: `nan` and `inf` count as non-finite numbers), and they name the axes (an `x`,
/// then a `y`, then a `z` in three fields, as in `t,x,y,z` or `time Bx By Bz`). A device's status
/// text such as `ERR adc overrun` is therefore malformed, not a header.
fn looks_like_header(fields: &[&[u8]]) -> bool {
    // Most lines are numbers: they fail on their first byte.
    let names = fields.len() >= 3
        && fields.iter().all(|f| {
            f.first().is_some_and(|b| b.is_ascii_alphabetic())
                && f.iter()
                    .all(|b| b.is_ascii_alphanumeric() || b"_-()[]/".contains(b))
                && parse_number(f, false).is_err()
        });
    if !names {
        return false;
    }
    // Each axis named, in whatever order (`t,z,y,x` is a header too: its order is applied).
    [b'x', b'y', b'z']
        .iter()
        .all(|axis| fields.iter().any(|f| f.to_ascii_lowercase().contains(axis)))
}

/// Where a header puts the time and the axes: the fields (0-based) of `t`, if any, and of x, y, z.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ColumnOrder {
    pub time: Option<usize>,
    pub xyz: [usize; 3],
}

impl ColumnOrder {
    /// The order a line of `fields` fields has without a header: `x,y,z` or `t,x,y,z`.
    pub fn plain(fields: usize) -> ColumnOrder {
        if fields == 4 {
            ColumnOrder {
                time: Some(0),
                xyz: [1, 2, 3],
            }
        } else {
            ColumnOrder {
                time: None,
                xyz: [0, 1, 2],
            }
        }
    }

    /// A line [`parse_line`] read in the plain order, in this order instead.
    pub fn apply(&self, plain: ParsedLine) -> ParsedLine {
        let mut fields = [0.0; MAX_FIELDS];
        let n = plain
            .t
            .into_iter()
            .chain(plain.values)
            .zip(&mut fields)
            .map(|(v, f)| *f = v)
            .count();
        let at = |i: usize| fields[i.min(n.saturating_sub(1))];
        ParsedLine {
            t: self.time.map(at),
            values: self.xyz.map(at),
        }
    }
}

/// The order of the columns a header line names (`t,x,y,z`, `x,y,z,t`, `time Bz By Bx`), by
/// name: a field with one of the letters x, y, z in it is that axis, a field named `t` or
/// `time…` is the time. A header that names another column, or an axis twice, cannot be
/// applied: the reason, naming the field.
pub fn header_order(line: &[u8]) -> Result<ColumnOrder, String> {
    let mut fields: [&[u8]; MAX_FIELDS] = [&[]; MAX_FIELDS];
    let count = split_fields(trim_ascii_space(line), &mut fields).map_err(|e| e.to_string())?;
    let mut time = None;
    let mut xyz: [Option<usize>; 3] = [None; 3];
    for (i, field) in fields[..count].iter().enumerate() {
        let name = String::from_utf8_lossy(field).to_ascii_lowercase();
        let axes: Vec<usize> = ['x', 'y', 'z']
            .iter()
            .enumerate()
            .filter(|(_, a)| name.contains(**a))
            .map(|(k, _)| k)
            .collect();
        let is_time = name == "t"
            || ["time", "t_", "t(", "t["]
                .iter()
                .any(|p| name.starts_with(p));
        let slot = match (axes.as_slice(), is_time) {
            ([k], false) => &mut xyz[*k],
            ([], true) => &mut time,
            _ => {
                return Err(format!(
                    "column {} '{name}' is neither the time (t) nor one axis (x, y or z)",
                    i + 1
                ));
            }
        };
        if slot.replace(i).is_some() {
            return Err(format!("column {} '{name}' names a column again", i + 1));
        }
    }
    match xyz {
        [Some(x), Some(y), Some(z)] => Ok(ColumnOrder {
            time,
            xyz: [x, y, z],
        }),
        _ => Err("it does not name each of x, y and z".into()),
    }
}

/// Only characters of a decimal number: what is left of a number cut anywhere.
fn is_number_prefix(field: &[u8]) -> bool {
    field
        .iter()
        .all(|b| b.is_ascii_digit() || matches!(b, b'+' | b'-' | b'.' | b'e' | b'E'))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ok(s: &str) -> ParsedLine {
        parse_line(s.as_bytes()).unwrap_or_else(|e| panic!("{s:?}: {e}"))
    }

    #[test]
    fn three_and_four_columns_with_every_separator() {
        let p = ok("1.5,-2.25,3e3\n");
        assert_eq!(p.t, None);
        assert_eq!(p.values, [1.5, -2.25, 3000.0]);
        let p = ok("0.001\t12345.678901\t-0.000001\t4\r\n");
        assert_eq!(p.t, Some(0.001));
        assert_eq!(p.values, [12345.678901, -0.000001, 4.0]);
        assert_eq!(ok("  1   2 3 ").values, [1.0, 2.0, 3.0]);
        assert_eq!(ok("1 , 2 ,\t3").values, [1.0, 2.0, 3.0]);
    }

    #[test]
    fn digits_are_kept_exactly() {
        // 15 significant digits: the shortest text of the parsed f64 is the text itself.
        let text = "48123.4567890123";
        let p = ok(&format!("{text},{text},{text}"));
        assert_eq!(p.values[0], text.parse::<f64>().unwrap());
        assert_eq!(p.values[0].to_string(), text);
    }

    #[test]
    fn kinds_of_trouble() {
        use LineError::*;
        let exactly: [(&[u8], LineError); 12] = [
            (b"", Blank),
            (b" \r\n", Blank),
            (b"t,x,y,z", Header { fields: 4 }),
            (b"# logger v2", Comment),
            (b"time\tBx\tBy\tBz", Header { fields: 4 }),
            (b"1.0,2.0", Partial { fields: 2 }),
            (b"1.0,2.0e", Partial { fields: 2 }),
            (b"17", Partial { fields: 1 }),
            (
                b"1,2,x3",
                Malformed {
                    field: 3,
                    reason: "not a number",
                },
            ),
            (b"1,NaN,3", NonFinite { field: 2 }),
            (b"nan,nan,nan", NonFinite { field: 1 }),
            (b"0,1,2,inf", NonFinite { field: 4 }),
        ];
        for (line, want) in exactly {
            assert_eq!(parse_line(line), Err(want), "{:?}", line.escape_ascii());
        }
        assert_eq!(parse_line(b"1e999,1,2"), Err(NonFinite { field: 1 }));
        assert_eq!(parse_line(b"1,2,3,4,5"), Err(TooManyFields { fields: 5 }));
        assert_eq!(
            parse_line(b"1 2 3\t4 5 6"),
            Err(TooManyFields { fields: 6 })
        );
        // Malformed, whatever the reason, in this field.
        let malformed: [(&[u8], usize); 5] = [
            (b"ERR adc overrun", 1),
            (b"bad", 1),
            (b"x,y", 1),
            (b"1,,3", 2),
            (b"1,\xff\xfe,3", 2),
        ];
        for (line, field) in malformed {
            let got = parse_line(line);
            assert!(
                matches!(got, Err(Malformed { field: f, .. }) if f == field),
                "{:?}: {got:?}",
                line.escape_ascii()
            );
        }
        // A word anywhere makes a line malformed, even after a NaN.
        assert_eq!(
            parse_line(b"1,NaN,x"),
            Err(Malformed {
                field: 3,
                reason: "not a number"
            })
        );
    }

    #[test]
    fn ignorable_kinds() {
        assert!(LineError::Blank.is_ignorable());
        assert!(LineError::Header { fields: 3 }.is_ignorable());
        assert!(LineError::Comment.is_ignorable());
        assert!(!LineError::Partial { fields: 1 }.is_ignorable());
        assert!(!LineError::NonFinite { field: 1 }.is_ignorable());
    }

    #[test]
    fn field_shapes_count_decimals_and_digits() {
        let mut s = [FieldShape::default(); MAX_FIELDS];
        assert_eq!(
            field_shapes(b" 12.34567,20123.456 , -24,+7.\r\n", &mut s),
            4
        );
        let got: Vec<(Option<u8>, u8)> = s.iter().map(|f| (f.decimals, f.int_digits)).collect();
        assert_eq!(
            got,
            [(Some(5), 2), (Some(3), 5), (Some(0), 2), (Some(0), 1)]
        );
        assert_eq!(field_shapes(b"1e3 -2.5E-1\t.5", &mut s), 3);
        assert_eq!(
            (s[0].decimals, s[1].decimals, s[2]),
            (
                None,
                None,
                FieldShape {
                    decimals: Some(1),
                    int_digits: 0
                }
            )
        );
    }
}
