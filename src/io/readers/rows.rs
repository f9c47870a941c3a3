//! What a chunk of whole lines becomes: samples, markers and bad rows.

use super::layout::{Layout, Separator, split_into};
use super::recording::{BadRow, Recording};
use crate::io::decimal::decimal_prefix;
use crate::io::row::{RowError, RowFormat, Slot, parse_row};
use crate::sample::{Marker, Sample};

/// Parses one chunk of whole lines into `rec`; bad rows are numbered from `line_base` (0-based
/// within the part of the file the caller is reading). Returns the number of lines.
pub(super) fn parse_chunk(
    chunk: &[u8],
    layout: &Layout,
    factor: f64,
    line_base: usize,
    rec: &mut Recording,
) -> usize {
    let format = layout.row_format();
    let needed = format.fields_needed();
    let mut fields: Vec<&[u8]> = Vec::with_capacity(8);
    let mut lines = 0;
    let quick = QuickRows::for_layout(layout, needed);
    let mut pos = 0;
    while pos < chunk.len() {
        // Most rows are plain numbers: parsed as the bytes are scanned, once (a byte loop of
        // its own, about a third less CPU for a whole calibration than splitting each row
        // and handing it to the shared row parser).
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
        // careful way, through the shared row parser; a trailing `\r` is trimmed with the
        // fields.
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
            layout,
            &format,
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
    /// The columns wanted are t, x, y, z, in that order, first (the usual layout).
    txyz: bool,
    /// The separators a row holds after the last column read (the header's fields less those
    /// read), when its field count is known: any other row goes the careful way.
    after: Option<usize>,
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
        let txyz = slots == [Some(0), Some(1), Some(2), Some(3)];
        let after = layout.columns.map(|n| n.saturating_sub(needed));
        Some(QuickRows {
            sep,
            slots,
            txyz,
            after,
        })
    }

    /// [`QuickRows::row`] of the usual layout (t, x, y, z the first four columns, in order),
    /// unrolled: the same steps, without the per-column plan.
    #[inline(always)]
    fn row_txyz(&self, chunk: &[u8], start: usize, factor: f64) -> Option<(Sample, usize)> {
        let (t, i) = self.field(chunk, start)?;
        let (x, i) = self.field(chunk, i)?;
        let (y, i) = self.field(chunk, i)?;
        let (z, i) = decimal_prefix(chunk, i)?;
        let next = self.row_end(chunk, i)?;
        Some((
            Sample {
                t,
                raw: [x * factor, y * factor, z * factor],
            },
            next,
        ))
    }

    /// The plain decimal at `chunk[i]` and where the next column starts, when a separator
    /// follows it.
    #[inline(always)]
    fn field(&self, chunk: &[u8], i: usize) -> Option<(f64, usize)> {
        let (v, end) = decimal_prefix(chunk, i)?;
        (chunk.get(end) == Some(&self.sep)).then_some((v, end + 1))
    }

    /// Where the next row starts, after the last column wanted ended at `chunk[i]`: the
    /// row's end, or a separator and columns not read; None for anything else there.
    #[inline(always)]
    fn row_end(&self, chunk: &[u8], i: usize) -> Option<usize> {
        let n = chunk.len();
        let at_end = i == n
            || chunk[i] == b'\n'
            || (chunk[i] == b'\r' && (i + 1 == n || chunk[i + 1] == b'\n'));
        if !at_end && chunk[i] != self.sep {
            return None;
        }
        // Columns beyond the last one wanted are not read, only counted: a row of another
        // field count than the header's is left to the careful path, which refuses it.
        let end = chunk[i..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(n, |j| i + j);
        if let Some(after) = self.after {
            let seps = chunk[i..end].iter().filter(|&&b| b == self.sep).count();
            if seps != after {
                return None;
            }
        }
        Some(if end < n { end + 1 } else { n })
    }

    /// The sample of the row starting at `chunk[start]` and where the next row starts, when
    /// the row is plain (every field wanted a plain decimal, no spaces); None otherwise, and
    /// the careful path then reads the row (and names what is wrong with it).
    #[inline]
    fn row(&self, chunk: &[u8], start: usize, factor: f64) -> Option<(Sample, usize)> {
        if self.txyz {
            return self.row_txyz(chunk, start, factor);
        }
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
            if col < last {
                if chunk.get(i) != Some(&self.sep) {
                    return None;
                }
                i += 1;
            }
        }
        let next = self.row_end(chunk, i)?;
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
    layout: &Layout,
    format: &RowFormat,
    factor: f64,
    rec: &mut Recording,
) {
    let t = line.trim_ascii();
    if t.is_empty() || t.starts_with(b"#") || t.starts_with(b"***") {
        return;
    }
    if let Some(reason) = torn(fields, layout, format) {
        rec.bad_rows.push(BadRow {
            line: line_no,
            reason,
        });
        return;
    }
    match parse_row(fields, format) {
        Ok(row) => {
            let s = Sample {
                t: row.t.unwrap_or(0.0),
                raw: row.values.map(|v| v * factor),
            };
            if let Some(mc) = layout.marker
                && let Some(label) = fields.get(mc)
                && !label.is_empty()
            {
                rec.markers.push(Marker {
                    t: s.t,
                    index: rec.samples.len(),
                    label: String::from_utf8_lossy(label).into_owned(),
                });
            }
            rec.samples.push(s);
            rec.lines.push(line_no);
        }
        Err(e) => rec.bad_rows.push(BadRow {
            line: line_no,
            reason: bad_row_reason(&e, fields, layout),
        }),
    }
}

/// Why a row of another field count than the header's is refused, or None when it fits: the
/// header's count, a trailing empty field beyond it (a writer that ends each row with a
/// separator), or no marker field where the marker is the last column (markers are sparse).
/// A row with too few fields to read is left to the row parser, which says so.
fn torn(fields: &[&[u8]], layout: &Layout, format: &RowFormat) -> Option<String> {
    let columns = layout.columns?;
    let found = fields.len();
    let fits = found == columns
        || (found == columns + 1 && fields.last().is_some_and(|f| f.is_empty()))
        || (found + 1 == columns && layout.marker == Some(found));
    if fits || found < format.fields_needed() {
        return None;
    }
    let why = if found > columns {
        "two lines run together?"
    } else {
        "a line cut short?"
    };
    Some(format!("{found} fields, the header has {columns} ({why})"))
}

/// What a refused row is told, naming the column by the name the user knows it by.
fn bad_row_reason(e: &RowError, fields: &[&[u8]], layout: &Layout) -> String {
    let name = |slot: &Slot| match slot {
        Slot::T => "t",
        Slot::X => layout.names[0].as_str(),
        Slot::Y => layout.names[1].as_str(),
        Slot::Z => layout.names[2].as_str(),
    };
    let text = |field: &usize| crate::echo::echo(fields[*field]);
    match e {
        RowError::TooFewFields { .. } => e.to_string(),
        RowError::NotANumber { slot, field, .. } => format!(
            "column '{}' is not a number ('{}')",
            name(slot),
            text(field)
        ),
        RowError::NonFinite { slot, field } => {
            format!("column '{}' is not finite ({})", name(slot), text(field))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::layout::csv_layout;
    use super::super::recording::ReadOptions;
    use super::*;

    /// The recording of `rows` under the header `t,x,y,z`, and its layout.
    fn chunk_of(rows: &str) -> Recording {
        chunk_under("t,x,y,z", rows)
    }

    /// The recording of `rows` under `header`.
    fn chunk_under(header: &str, rows: &str) -> Recording {
        let text = format!("{header}\n{rows}");
        let layout = csv_layout(text.as_bytes(), &ReadOptions::default(), "r.csv").unwrap();
        let mut rec = Recording::default();
        parse_chunk(
            &text.as_bytes()[layout.data_start..],
            &layout,
            2.0,
            0,
            &mut rec,
        );
        rec
    }

    #[test]
    fn quick_and_careful_rows_read_alike() {
        // Plain rows take the quick path; the same numbers spaced out take the careful one.
        let plain = chunk_of("0.5,1,-2.25,3e3\n1,45000.125,0,-7\r\n");
        let spaced = chunk_of(" 0.5 , 1,-2.25 ,3e3\n1, 45000.125,0 ,-7 \r\n");
        assert_eq!(plain.samples, spaced.samples);
        assert_eq!(plain.samples[1], Sample::new(1.0, [90000.25, 0.0, -14.0]));
        assert!(plain.bad_rows.is_empty() && spaced.bad_rows.is_empty());
    }

    #[test]
    fn the_usual_columns_read_as_any_order_of_them() {
        // t, x, y, z first (the unrolled plan) and the same columns in another order (the
        // plan per column), with columns past them, row ends of both kinds, a last row without
        // one, and rows the quick path leaves to the careful one.
        let rows = [
            ["0.000333", "-34327.2619", "25086.0358", "15928.5372"],
            ["666.666333", "12088.6861", "-0.5", "7"],
            ["1", "2.", "-.25", "3e2"],
            ["2", "1234567.1234567", "12345678.5", "-0.000001"],
        ];
        let ends = [",e\n", ",extra\n", ",e\r\n", ",9\r\n"];
        let mut usual = String::new();
        let mut other = String::new();
        for (r, end) in rows.iter().zip(ends) {
            usual.push_str(&format!("{},{},{},{}{end}", r[0], r[1], r[2], r[3]));
            other.push_str(&format!("{},{},{},{}{end}", r[2], r[0], r[3], r[1]));
        }
        usual.push_str("3,4,5,6,e");
        other.push_str("5,3,6,4,e");
        let a = chunk_under("t,x,y,z,e", &usual);
        let b = chunk_under("y,t,z,x,e", &other);
        assert_eq!(a.samples.len(), 5);
        assert_eq!(a.samples, b.samples);
        assert_eq!(a.lines, b.lines);
        assert_eq!(
            a.samples[0],
            Sample::new(0.000333, [-68654.5238, 50172.0716, 31857.0744])
        );
        assert_eq!(a.samples[2], Sample::new(1.0, [4.0, -0.5, 600.0]));
    }

    /// Seen: a row of 5 fields under a 4-column header (two lines a logger ran together) was
    /// read as a sample, on the quick path and the careful one alike.
    #[test]
    fn a_row_of_another_field_count_than_the_header_is_refused() {
        let rows = "0,1,2,3\n0.1,1,2,3,4\n0.2, 4,5,6,7\n0.3,1,2,3,\n0.4,1,2,3\n";
        let rec = chunk_of(rows);
        let reasons: Vec<(usize, &str)> = rec
            .bad_rows
            .iter()
            .map(|b| (b.line, b.reason.as_str()))
            .collect();
        assert_eq!(
            reasons,
            [
                (1, "5 fields, the header has 4 (two lines run together?)"),
                (2, "5 fields, the header has 4 (two lines run together?)"),
            ]
        );
        assert_eq!(rec.samples.len(), 3, "a trailing separator is no torn row");
        let marked = chunk_under("t,x,y,z,marker", "0,1,2,3\n1,1,2,3,m\n2,1,2,3,m,9\n");
        assert_eq!(marked.samples.len(), 2);
        assert_eq!(marked.bad_rows.len(), 1);
        let headerless = chunk_under("0,1,2", "1,2,3,4\n");
        assert_eq!(headerless.bad_rows.len(), 1);
    }

    #[test]
    fn a_bad_row_names_its_first_bad_column() {
        let rec = chunk_of("0,NaN,zz,3\n1,2,zz,inf\n2,1,2\n\n# note\n3, 4 ,5,6\n");
        let reasons: Vec<(usize, &str)> = rec
            .bad_rows
            .iter()
            .map(|b| (b.line, b.reason.as_str()))
            .collect();
        assert_eq!(
            reasons,
            [
                (0, "column 'x' is not finite (NaN)"),
                (1, "column 'y' is not a number ('zz')"),
                (2, "expected at least 4 columns, found 3"),
            ]
        );
        assert_eq!(rec.samples, [Sample::new(3.0, [8.0, 10.0, 12.0])]);
    }
}
