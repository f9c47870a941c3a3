//! The one parser of a `t,x,y,z` row of text: the fields of a row, already split, read into an
//! optional time and x, y, z, with one error type.
//!
//! Three places read such rows, each splitting its lines its own way and wording the trouble
//! for its own reader: the recording readers (`io::readers`, their careful path; their quick
//! path for plain rows is a specialised byte loop, measurably faster), the line parser of live
//! streams (`io::line`) and the session reader (`io::session`). The numbers themselves all go
//! through [`crate::io::decimal::parse_f64`], which is correctly rounded.

use crate::io::decimal::parse_f64;

/// One reading as it stood in a row, in the row's own units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row {
    /// Seconds, when the row has a time column.
    pub t: Option<f64>,
    /// x, y, z.
    pub values: [f64; 3],
}

/// Which of a row's values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    T,
    X,
    Y,
    Z,
}

/// Which fields hold which value, and how the numbers are written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RowFormat {
    /// Field (0-based) of the time, when the rows have one.
    pub time: Option<usize>,
    /// Fields of x, y and z (one field may be read into two values).
    pub xyz: [usize; 3],
    /// Numbers written with a decimal comma (`1,5`), as some LabVIEW files are.
    pub decimal_comma: bool,
    /// Refuse a NaN or infinite value as soon as it is read, so that the first bad value in
    /// the order t, x, y, z is the one named. Else the row keeps it and [`Row::require_finite`]
    /// may refuse it after every field has been read as a number.
    pub finite_only: bool,
}

impl RowFormat {
    /// `x,y,z`, non-finite values kept.
    pub const XYZ: RowFormat = RowFormat {
        time: None,
        xyz: [0, 1, 2],
        decimal_comma: false,
        finite_only: false,
    };

    /// `t,x,y,z`, non-finite values kept.
    pub const T_XYZ: RowFormat = RowFormat {
        time: Some(0),
        xyz: [1, 2, 3],
        decimal_comma: false,
        finite_only: false,
    };

    /// How many fields a row needs: one past the last field read.
    pub fn fields_needed(&self) -> usize {
        self.xyz.iter().copied().chain(self.time).max().unwrap_or(0) + 1
    }
}

/// Why a row is not a reading.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum RowError {
    /// Fewer fields than the format reads.
    #[error("expected at least {needed} columns, found {found}")]
    TooFewFields { found: usize, needed: usize },
    /// A field that is not a number (`field` is 0-based).
    #[error("field {} is {reason}", field + 1)]
    NotANumber {
        slot: Slot,
        field: usize,
        reason: &'static str,
    },
    /// A number that is NaN or infinite, or overflows an f64 (`field` is 0-based).
    #[error("field {} is not a finite number", field + 1)]
    NonFinite { slot: Slot, field: usize },
}

/// Reads the row whose fields are `fields` (each as it stands: nothing is trimmed here).
/// Checks the field count first, then each value in the order t, x, y, z.
pub fn parse_row(fields: &[&[u8]], format: &RowFormat) -> Result<Row, RowError> {
    let needed = format.fields_needed();
    if fields.len() < needed {
        return Err(RowError::TooFewFields {
            found: fields.len(),
            needed,
        });
    }
    let value = |slot: Slot, field: usize| -> Result<f64, RowError> {
        let v = parse_number(fields[field], format.decimal_comma).map_err(|reason| {
            RowError::NotANumber {
                slot,
                field,
                reason,
            }
        })?;
        if format.finite_only && !v.is_finite() {
            return Err(RowError::NonFinite { slot, field });
        }
        Ok(v)
    };
    let t = match format.time {
        Some(field) => Some(value(Slot::T, field)?),
        None => None,
    };
    let [x, y, z] = format.xyz;
    Ok(Row {
        t,
        values: [value(Slot::X, x)?, value(Slot::Y, y)?, value(Slot::Z, z)?],
    })
}

impl Row {
    /// The row, unless one of its values is NaN or infinite (the first in the order t, x, y,
    /// z is named, by its field in `format`).
    pub fn require_finite(self, format: &RowFormat) -> Result<Row, RowError> {
        let slots = [Slot::X, Slot::Y, Slot::Z];
        let timed = self
            .t
            .zip(format.time)
            .map(|(t, field)| (Slot::T, field, t));
        let values = slots
            .into_iter()
            .zip(format.xyz)
            .zip(self.values)
            .map(|((slot, field), v)| (slot, field, v));
        match timed
            .into_iter()
            .chain(values)
            .find(|(_, _, v)| !v.is_finite())
        {
            Some((slot, field, _)) => Err(RowError::NonFinite { slot, field }),
            None => Ok(self),
        }
    }
}

/// One number as it stands in a field (a decimal comma read as a point when `decimal_comma`);
/// the error says why it is none: `"not text"` (not UTF-8) or `"not a number"`.
pub fn parse_number(field: &[u8], decimal_comma: bool) -> Result<f64, &'static str> {
    let parsed = if decimal_comma && field.contains(&b',') {
        let pointed: Vec<u8> = field
            .iter()
            .map(|&c| if c == b',' { b'.' } else { c })
            .collect();
        parse_f64(&pointed)
    } else {
        parse_f64(field)
    };
    parsed.ok_or_else(|| {
        if std::str::from_utf8(field).is_err() {
            "not text"
        } else {
            "not a number"
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fields(text: &str) -> Vec<&[u8]> {
        text.as_bytes().split(|&b| b == b',').collect()
    }

    #[test]
    fn rows_with_and_without_time() {
        let row = parse_row(&fields("0.5,1,-2.25,3e3"), &RowFormat::T_XYZ);
        assert_eq!(
            row,
            Ok(Row {
                t: Some(0.5),
                values: [1.0, -2.25, 3000.0]
            })
        );
        let row = parse_row(&fields("1,2,3,extra"), &RowFormat::XYZ);
        assert_eq!(
            row,
            Ok(Row {
                t: None,
                values: [1.0, 2.0, 3.0]
            })
        );
        // One field read into two values, in any order.
        let format = RowFormat {
            time: Some(2),
            xyz: [2, 0, 0],
            ..RowFormat::XYZ
        };
        assert_eq!(
            parse_row(&fields("7,8,9"), &format).map(|r| (r.t, r.values)),
            Ok((Some(9.0), [9.0, 7.0, 7.0]))
        );
        assert_eq!(format.fields_needed(), 3);
        assert_eq!(RowFormat::T_XYZ.fields_needed(), 4);
    }

    #[test]
    fn the_count_is_checked_first_then_each_value_in_order() {
        assert_eq!(
            parse_row(&fields("x,1"), &RowFormat::T_XYZ),
            Err(RowError::TooFewFields {
                found: 2,
                needed: 4
            })
        );
        let not_a_number = RowError::NotANumber {
            slot: Slot::Y,
            field: 2,
            reason: "not a number",
        };
        assert_eq!(
            parse_row(&fields("1,NaN,x,3"), &RowFormat::T_XYZ),
            Err(not_a_number)
        );
        // Refused as soon as read: the NaN comes first.
        let finite_only = RowFormat {
            finite_only: true,
            ..RowFormat::T_XYZ
        };
        assert_eq!(
            parse_row(&fields("1,NaN,x,3"), &finite_only),
            Err(RowError::NonFinite {
                slot: Slot::X,
                field: 1
            })
        );
        assert_eq!(
            parse_row(&fields("1,\u{e9},2,3"), &RowFormat::T_XYZ).map_err(|e| e.to_string()),
            Err("field 2 is not a number".to_string())
        );
        let not_text = parse_row(&[b"1", b"\xff", b"2", b"3"], &RowFormat::T_XYZ);
        assert_eq!(
            not_text.map_err(|e| e.to_string()),
            Err("field 2 is not text".into())
        );
    }

    #[test]
    fn non_finite_values_are_kept_until_required_finite() {
        let row = parse_row(&fields("inf,1,2,NaN"), &RowFormat::T_XYZ).unwrap();
        assert!(row.t == Some(f64::INFINITY) && row.values[2].is_nan());
        assert_eq!(
            row.require_finite(&RowFormat::T_XYZ),
            Err(RowError::NonFinite {
                slot: Slot::T,
                field: 0
            })
        );
        let row = parse_row(&fields("1,2,1e999"), &RowFormat::XYZ).unwrap();
        assert_eq!(
            row.require_finite(&RowFormat::XYZ),
            Err(RowError::NonFinite {
                slot: Slot::Z,
                field: 2
            })
        );
    }

    #[test]
    fn numbers_with_a_decimal_comma_and_nothing_trimmed() {
        assert_eq!(parse_number(b"1,5", true), Ok(1.5));
        assert_eq!(parse_number(b"1,5", false), Err("not a number"));
        assert_eq!(parse_number(b" 1", false), Err("not a number"));
        assert_eq!(parse_number(b"-27164.37888023", false), Ok(-27164.37888023));
        assert_eq!(parse_number(b"\xfe", false), Err("not text"));
    }
}
