//! A positioned file of any length read a row at a time (for `map`/`grid`'s bounded path):
//! the header found in its head as the whole read finds it, then each data row parsed by the
//! same row rule ([`super::parse_row`]) and handed on, nothing kept. The file is read this way
//! as often as the caller asks (the bounded map reads it twice).

use super::{
    Chosen, ColumnArgs, ColumnChoice, LineKind, PositionedError, Separator, choose, column_choice,
    header_of, label_of, line_kind, parse_row, split,
};
use crate::survey::geo::UtmZone;
use std::io::BufRead;
use std::path::{Path, PathBuf};

/// Rows left out that are kept by line for the report; past them only counted.
pub const BAD_ROWS_KEPT: usize = 1000;

/// Bytes of the head the header is looked for in (as [`super::is_positioned_file`] peeks).
const HEAD_BYTES: usize = 256 * 1024;

/// One kept row, positions projected when the file gives latitude/longitude.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionedRow<'a> {
    pub x_m: f64,
    pub y_m: f64,
    /// The value, or NaN where a vector is given instead.
    pub value: f64,
    pub vector: Option<[f64; 3]>,
    /// The line column's text or the block header's ("" when neither).
    pub label: &'a str,
    pub t_s: Option<f64>,
    /// Its 1-based line in the file.
    pub line_no: usize,
}

/// What a pass over the rows found besides them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StreamedRows {
    pub rows: usize,
    /// The first [`BAD_ROWS_KEPT`] rows left out: (1-based line, reason).
    pub bad_rows: Vec<(usize, String)>,
    pub bad_rows_total: usize,
    /// `Line n` block headers were seen.
    pub blocks: bool,
    pub projected_to: Option<UtmZone>,
}

/// A positioned file opened for streaming: its header and chosen columns.
pub struct PositionedStream {
    path: PathBuf,
    name: String,
    headers: Vec<String>,
    sep: Separator,
    header_line: Option<usize>,
    chosen: Chosen,
}

/// Opens `path`: its header from its head, the columns chosen as the whole read chooses them.
pub fn open_positioned_stream(
    path: &Path,
    args: &ColumnArgs,
) -> Result<PositionedStream, PositionedError> {
    use std::io::Read;
    let name = path.display().to_string();
    let io = |source| PositionedError::Io {
        path: name.clone(),
        source,
    };
    let mut head = Vec::with_capacity(HEAD_BYTES);
    std::fs::File::open(path)
        .map_err(io)?
        .take(HEAD_BYTES as u64)
        .read_to_end(&mut head)
        .map_err(io)?;
    let text = String::from_utf8_lossy(&head);
    let text = text.trim_start_matches('\u{feff}');
    // The head's last line may be cut: only whole lines are looked at.
    let whole = text.rfind('\n').map_or(text, |i| &text[..i]);
    let lines: Vec<&str> = whole.lines().collect();
    if text.trim().is_empty() {
        return Err(PositionedError::Empty { path: name });
    }
    let (headers, sep, header_line) =
        header_of(&lines).ok_or_else(|| PositionedError::NoHeader { path: name.clone() })?;
    let chosen = choose(&headers, args, &name)?;
    Ok(PositionedStream {
        path: path.to_path_buf(),
        name,
        headers,
        sep,
        header_line,
        chosen,
    })
}

impl PositionedStream {
    /// True when each row gives a raw vector (its |B| is calibrated by the caller).
    pub fn has_vector(&self) -> bool {
        self.chosen.vector.is_some()
    }

    /// True when each row carries a time.
    pub fn has_time(&self) -> bool {
        self.chosen.time.is_some()
    }

    /// True when the lines come from a line column.
    pub fn has_line_column(&self) -> bool {
        self.chosen.line.is_some()
    }

    /// The columns used, as the report says them (`rows`: what a pass found).
    pub fn columns(&self, rows: &StreamedRows) -> ColumnChoice {
        column_choice(&self.headers, &self.chosen, rows.projected_to, rows.blocks)
    }

    /// Reads the file from its start and hands each kept row to `visit`, in order.
    pub fn for_each_row(
        &self,
        visit: &mut dyn FnMut(&PositionedRow<'_>),
    ) -> Result<StreamedRows, PositionedError> {
        let io = |source| PositionedError::Io {
            path: self.name.clone(),
            source,
        };
        let file = std::fs::File::open(&self.path).map_err(io)?;
        let mut reader = std::io::BufReader::with_capacity(1 << 20, file);
        let mut out = StreamedRows::default();
        let mut projection = None;
        let mut block: Option<String> = None;
        let mut bytes = Vec::new();
        for k in 0.. {
            bytes.clear();
            if reader.read_until(b'\n', &mut bytes).map_err(io)? == 0 {
                break;
            }
            let text = String::from_utf8_lossy(&bytes);
            let mut t = text.trim_end_matches(['\n', '\r']);
            if k == 0 {
                t = t.trim_start_matches('\u{feff}');
            }
            let t = match line_kind(t.trim(), k, self.header_line) {
                LineKind::Skip => continue,
                LineKind::Block(label) => {
                    block = Some(label);
                    out.blocks = true;
                    continue;
                }
                LineKind::Data(t) => t,
            };
            let fields = split(t, self.sep);
            let r = match parse_row(&fields, &self.chosen, &self.headers) {
                Ok(r) => r,
                Err(why) if why.is_empty() => continue,
                Err(why) => {
                    out.bad_rows_total += 1;
                    if out.bad_rows.len() < BAD_ROWS_KEPT {
                        out.bad_rows.push((k + 1, why.into_owned()));
                    }
                    continue;
                }
            };
            let (x_m, y_m) = if self.chosen.latlon {
                // Columns x = longitude, y = latitude; the zone is the first row's.
                let (zone, p) = projection.get_or_insert_with(|| {
                    let z = UtmZone::of(r.y, r.x);
                    (z, z.projection())
                });
                out.projected_to = Some(*zone);
                p.forward(r.y, r.x)
            } else {
                (r.x, r.y)
            };
            out.rows += 1;
            visit(&PositionedRow {
                x_m,
                y_m,
                value: r.value,
                vector: r.vector,
                label: label_of(&fields, &self.chosen, block.as_deref()),
                t_s: r.t_s,
                line_no: k + 1,
            });
        }
        if out.rows == 0 {
            return Err(PositionedError::NoRows {
                path: self.name.clone(),
                first: super::first_bad(&out.bad_rows),
            });
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streamed_rows_are_the_whole_reads() {
        let dir = tempfile::tempdir().unwrap();
        for text in [
            "\u{feff}X,Y,TOP_RDG,LINE\r\n0,0,45460.1,1\r\n0,0.1,*,1\r\n1,0.1,45460.3,2\r\n",
            "/ Geosoft XYZ\n/ X Y MAG\nLine 10\n0 0 1.5\n0 1 1.6\nLine 20\n1 1 1.7\n1 0 *\n",
            "lat,lon,mag\n45.0,15.0,45000\n45.0001,15.0,45001\n",
            // A European spreadsheet's CSV: decimal commas inside quotes, a cell of text.
            "\"X\",\"Y\",\"MAG\",LINE\n\"0,5\",\"1,25\",\"45460,7\",1\n\"0,5\",\"1,5 m\",\"45460,8\",1\n\"1,5\",\"1,5\",\"45461\",\"2\"\n",
        ] {
            let path = dir.path().join("p.csv");
            std::fs::write(&path, text).unwrap();
            let args = ColumnArgs::default();
            let whole = super::super::read_positioned(&path, &args).unwrap();
            let s = open_positioned_stream(&path, &args).unwrap();
            let (mut xs, mut ys, mut vs, mut labels) = (vec![], vec![], vec![], vec![]);
            let rows = s
                .for_each_row(&mut |r| {
                    xs.push(r.x_m);
                    ys.push(r.y_m);
                    vs.push(r.value);
                    labels.push(r.label.to_string());
                })
                .unwrap();
            assert_eq!((xs, ys, vs), (whole.x_m, whole.y_m, whole.value), "{text}");
            assert_eq!(rows.bad_rows, whole.bad_rows);
            assert_eq!(s.columns(&rows), whole.columns);
            if let Some(l) = whole.line_label {
                assert_eq!(labels, l);
            }
        }
    }
}
