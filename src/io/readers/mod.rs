//! Readers for recordings: CSV (header `t,x,y,z`, extra columns ignored, optional `marker`;
//! or headerless with 3 or 4 numeric columns) and LabVIEW `.lvm` text files.
//!
//! - `layout`: where the rows are and which column holds what;
//! - `rows`: what a chunk of lines becomes (a quick path for plain rows, the shared row
//!   parser for the rest);
//! - `block`: the one parallel strategy, blocks read and parsed by several threads;
//! - the numbers themselves: [`crate::io::decimal`].

mod block;
pub(crate) use block::shrank_reason;
mod layout;
pub mod order;
pub mod pass_check;
mod recording;
mod rows;
mod stream;
mod stream_blocks;

pub use crate::io::decimal::parse_f64;
pub use order::TimeOrder;
pub use recording::{BadRow, RateFrom, ReadError, ReadOptions, Recording};
pub use stream::{RowStream, STREAM_STEP_BYTES, StreamError, StreamInfo, open_stream};
pub use stream_blocks::{SampleBlock, StreamSummary, can_stream, stream_recording};

use block::{BlockError, LINE_LIMIT_BYTES, parse_threads, read_rows_blocked};
use block::{ByteSource, HEAD_BYTES, PARALLEL_BYTES, READ_BLOCK_BYTES, first_row_is_whole};
use layout::{Layout, layout_of, unit_factor};
use std::path::Path;

/// The layout of a regular file of `len` bytes and its unit factor, judged from its head: a
/// binary file is refused from the head, not read whole first. `None` when the head does not
/// hold the header and the first data row whole (the layout may have looked at it): such a
/// file is read whole. The one place both the blocked reader and the stream start from.
fn head_layout(
    file: &std::fs::File,
    len: u64,
    path: &Path,
    options: &ReadOptions,
) -> Result<Option<(Layout, f64)>, ReadError> {
    let name = path.display().to_string();
    let mut head = vec![0u8; HEAD_BYTES.min(len as usize)];
    let got = file
        .read_at_most(&mut head, 0)
        .map_err(|source| ReadError::Io {
            path: name.clone(),
            source,
        })?;
    head.truncate(got);
    layout::refuse_binary(crate::echo::strip_bom(&head), &name)?;
    let factor = unit_factor(options, &name)?;
    Ok(match layout_of(&head, path, options, &name) {
        Ok(l) if first_row_is_whole(&head[l.data_start.min(head.len())..]) => Some((l, factor)),
        _ => None,
    })
}

/// Reads a CSV or `.lvm` recording (by extension, or by its first line).
///
/// A large file is read in blocks by several threads at once, each parsing its own stretch of
/// lines as it reads (see `block`): the file is never held whole in memory, and the reading
/// (a copy out of the page cache) is shared among the cores like the parsing. A small one is
/// read whole and parsed as bytes.
pub fn read_recording(path: &Path, options: &ReadOptions) -> Result<Recording, ReadError> {
    let io_err = |source| ReadError::Io {
        path: path.display().to_string(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io_err)?;
    let meta = file.metadata().map_err(io_err)?;
    if meta.is_dir() {
        // A session's directory, most likely (`record` and the TUI write one).
        return Err(ReadError::Format {
            path: path.display().to_string(),
            reason: format!(
                "a directory, not a recording (a session's samples are {})",
                path.join(crate::io::session::SAMPLES_FILE).display()
            ),
        });
    }
    if !meta.is_file() {
        // A pipe, FIFO or device has no size to plan blocks by, and may never end.
        let bytes = read_stream(file, &path.display().to_string())?;
        return parse_recording(&bytes, path, options);
    }
    let len = meta.len();
    if len <= PARALLEL_BYTES as u64 {
        return read_whole(&file, len, path, options);
    }
    let name = path.display().to_string();
    let Some((layout, factor)) = head_layout(&file, len, path, options)? else {
        return read_whole(&file, len, path, options);
    };
    let threads = parse_threads((len as usize).saturating_sub(layout.data_start));
    let rec = read_rows_blocked(&file, len, &layout, factor, threads, READ_BLOCK_BYTES)
        .map_err(|e| e.for_file(&name))?;
    finish_recording(rec, path, &layout, options)
}

/// The opened file read whole to the `len` bytes it had when it was opened, as a blocked or
/// streamed read takes it: the rows a logger adds meanwhile are not taken, and a file cut
/// short meanwhile is refused (a fit of the part left would pass for the whole).
fn read_whole(
    file: &std::fs::File,
    len: u64,
    path: &Path,
    options: &ReadOptions,
) -> Result<Recording, ReadError> {
    let name = path.display().to_string();
    let mut bytes = vec![0u8; usize::try_from(len).unwrap_or(usize::MAX)];
    let got = file
        .read_at_most(&mut bytes, 0)
        .map_err(|source| ReadError::Io {
            path: name.clone(),
            source,
        })?;
    if got < bytes.len() {
        return Err(BlockError::Shrank {
            now: got as u64,
            opened: len,
        }
        .for_file(&name));
    }
    parse_recording(&bytes, path, options)
}

/// The most bytes of a pipe, FIFO or device held for one recording: 1 GiB is ~25 M rows of
/// `t,x,y,z` (2 h at 3 kHz), which with their samples (~0.8 GiB) stays within what a field
/// laptop gives one command. Past it reading stops: such a recording belongs in a file.
pub const STREAM_BYTES_BUDGET: usize = 1 << 30;

/// Reads a non-regular input as it comes, in blocks, until it ends; refused by line number
/// when a line does not end within [`LINE_LIMIT_BYTES`] (`/dev/zero` is refused after 1 MB)
/// and past [`STREAM_BYTES_BUDGET`].
fn read_stream(mut input: impl std::io::Read, name: &str) -> Result<Vec<u8>, ReadError> {
    let mut bytes: Vec<u8> = Vec::new();
    let mut lines_ended = 0;
    let mut line_start = 0;
    loop {
        let old = bytes.len();
        bytes.resize(old + READ_BLOCK_BYTES, 0);
        let read = input.read(&mut bytes[old..]);
        let got = *read.as_ref().unwrap_or(&0);
        bytes.truncate(old + got);
        match read {
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(source) => {
                return Err(ReadError::Io {
                    path: name.to_string(),
                    source,
                });
            }
            Ok(_) => {}
        }
        for (i, &b) in bytes[old..].iter().enumerate() {
            if b == b'\n' {
                lines_ended += 1;
                line_start = old + i + 1;
            }
        }
        if bytes.len() - line_start > LINE_LIMIT_BYTES {
            return Err(BlockError::LineTooLong {
                line: lines_ended + 1,
            }
            .for_file(name));
        }
        if bytes.len() > STREAM_BYTES_BUDGET {
            return Err(ReadError::Format {
                path: name.to_string(),
                reason: format!(
                    "more than {} GiB from a pipe or device: save it to a file and read that",
                    STREAM_BYTES_BUDGET >> 30
                ),
            });
        }
        if got == 0 {
            return Ok(bytes);
        }
    }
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
    let rec = parse_rows(bytes, &layout, factor).map_err(|e| e.for_file(&name))?;
    finish_recording(rec, path, &layout, options)
}

/// Parses the data rows of bytes in memory, the same way as a large file's: by the block
/// reader, over as many threads as the size asks for.
fn parse_rows(bytes: &[u8], layout: &Layout, factor: f64) -> Result<Recording, BlockError> {
    let threads = parse_threads(bytes.len().saturating_sub(layout.data_start));
    // No block larger than the bytes (a short file is not copied into a megabyte).
    let block = READ_BLOCK_BYTES.min(bytes.len().max(1));
    read_rows_blocked(bytes, bytes.len() as u64, layout, factor, threads, block)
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
        let (rate, from) = stream::stamping_rate(layout, options);
        rec.assumed_rate_hz = Some(rate);
        rec.assumed_rate_from = from;
        for (i, s) in rec.samples.iter_mut().enumerate() {
            s.t = i as f64 / rate;
        }
        for m in &mut rec.markers {
            m.t = m.index as f64 / rate;
        }
    }
    rec.has_time = layout.time.is_some();
    rec.preamble_lines = layout.preamble_lines;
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

#[cfg(test)]
mod tests {
    use super::layout::csv_layout;
    use super::*;
    use crate::profile::Units;
    use crate::sample::Sample;

    /// A small file cut short between its opening and its reading was parsed to where it
    /// ended; one that grew was read past its length when opened. Now read to that length,
    /// and refused when it is shorter.
    #[test]
    fn a_small_file_is_read_to_its_opened_length_and_refused_when_cut_short() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("small.csv");
        let rows: String = (0..1000).map(|i| format!("{i},1.5,2,45000\n")).collect();
        std::fs::write(&path, format!("t,x,y,z\n{rows}")).unwrap();
        let opened = std::fs::metadata(&path).unwrap().len();
        let file = std::fs::File::open(&path).unwrap();
        let options = ReadOptions::default();
        {
            use std::io::Write;
            let mut more = std::fs::OpenOptions::new()
                .append(true)
                .open(&path)
                .unwrap();
            more.write_all(b"1000,1.5,2,45000\n1001,1.5").unwrap();
        }
        let grown = read_whole(&file, opened, &path, &options).unwrap();
        assert_eq!(grown.samples.len(), 1000);
        let writer = std::fs::OpenOptions::new().write(true).open(&path).unwrap();
        writer.set_len(opened / 2).unwrap();
        let e = read_whole(&file, opened, &path, &options)
            .unwrap_err()
            .to_string();
        assert!(e.contains("small.csv") && e.contains("shrank"), "{e}");
    }

    fn parse(text: &str, name: &str, o: &ReadOptions) -> Result<Recording, ReadError> {
        parse_recording(text.as_bytes(), Path::new(name), o)
    }

    /// Options that read x, y, z from the columns named.
    fn columns(names: [&str; 3]) -> ReadOptions {
        ReadOptions {
            columns: Some(names.map(String::from)),
            ..ReadOptions::default()
        }
    }

    /// A file of comments only was "empty": its failure counted no line read. It names the
    /// comment lines read (and that none was a sample or a reject).
    #[test]
    fn a_file_of_comments_only_counts_the_lines_read() {
        for o in [ReadOptions::default(), columns(["a", "b", "c"])] {
            let e = parse("# logger v2\n\n# probe 7\r\n  # end\n", "c.csv", &o)
                .unwrap_err()
                .to_string();
            assert_eq!(
                e,
                "c.csv: no rows: the file holds only comments (3 comment lines read; 0 samples, 0 rejects)"
            );
        }
        let e = parse("\n\n", "e.csv", &ReadOptions::default()).unwrap_err();
        assert_eq!(e.to_string(), "e.csv: the file is empty");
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
        let o = columns(["mx", "my", "mz"]);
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
    fn one_column_read_into_two_values_fills_both() {
        let o = columns(["t", "y", "z"]);
        let r = parse("t,y,z\n5,6,7\n", "dup.csv", &o).unwrap();
        assert_eq!((r.samples[0].t, r.samples[0].raw), (5.0, [5.0, 6.0, 7.0]));
        let o = columns(["x", "x", "z"]);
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
        // A last line without its newline, whole: as many fields as the row before it.
        text.push_str("9,9,9,9,x");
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
    fn an_unended_last_line_is_taken_only_whole() {
        let o = ReadOptions::default();
        let rows = "t,x,y,z\n0,1,2,3\n1,4,5,6\n";
        // Whole: taken, as if it ended.
        let r = parse(&format!("{rows}2,7,8,9"), "a.csv", &o).unwrap();
        assert_eq!((r.samples.len(), r.bad_rows.len()), (3, 0));
        // Cut before its last field, or in a trailing column: left out, by its line.
        for torn in ["2,7,8", "2,7,8,", "2,7,8,9,1"] {
            let r = parse(&format!("{rows}{torn}"), "a.csv", &o).unwrap();
            assert_eq!(r.samples.len(), 2, "{torn}");
            assert_eq!(r.bad_rows.len(), 1, "{torn}");
            assert_eq!(r.bad_rows[0].line, 4, "{torn}");
            assert_eq!(r.bad_rows[0].reason, "incomplete last line", "{torn}");
        }
        // A trailing marker column cut: the field count tells.
        let marked = "t,x,y,z,marker\n0,1,2,3,a\n";
        let r = parse(&format!("{marked}1,4,5,6"), "m.csv", &o).unwrap();
        assert_eq!((r.samples.len(), r.bad_rows.len()), (1, 1));
        let r = parse(&format!("{marked}1,4,5,6,b"), "m.csv", &o).unwrap();
        assert_eq!((r.samples.len(), r.markers.len()), (2, 2));
        assert_eq!(r.markers[1].index, 1);
        // The only row, unended: taken when it parses.
        let r = parse("t,x,y,z\n0,1,2,3", "a.csv", &o).unwrap();
        assert_eq!(r.samples.len(), 1);
    }

    #[test]
    fn a_bom_changes_nothing() {
        let o = ReadOptions::default();
        let text = "t,x,y,z\n0.5,1,2,3\n";
        let plain = parse(text, "a.csv", &o).unwrap();
        let bom = parse(&format!("\u{feff}{text}"), "a.csv", &o).unwrap();
        assert_eq!(plain.samples, bom.samples);
        assert!(bom.has_time);
        let headerless = parse("\u{feff}0.5,1,2,3\n", "a.csv", &o).unwrap();
        assert_eq!(headerless.samples, plain.samples);
    }

    #[test]
    fn odd_line_ends_and_endless_lines_are_refused_shortly() {
        let o = ReadOptions::default();
        let cr = "t,x,y,z\r0,1,2,3\r".repeat(1000);
        let m = parse(&cr, "cr.csv", &o).unwrap_err().to_string();
        assert!(m.contains("CR only") && m.len() < 200, "{m}");
        let zeros = vec![0u8; 3 << 20];
        let m = parse_recording(&zeros, Path::new("z.csv"), &o)
            .unwrap_err()
            .to_string();
        assert!(m.contains("line 1") && m.len() < 200, "{m}");
        // A long line further in is named by its number.
        let mut text = String::from("t,x,y,z\n0,1,2,3\n");
        // (Checked once a block while the reader waits for the line's end: a line up to
        // two blocks long that arrives whole at the end is read, as a bad row.)
        text.push_str(&"1".repeat(3 * LINE_LIMIT_BYTES));
        text.push_str("\n2,1,2,3\n");
        let m = parse(&text, "long.csv", &o).unwrap_err().to_string();
        assert!(m.contains("line 3") && m.len() < 200, "{m}");
    }

    #[test]
    fn a_stream_is_read_until_it_ends_and_no_further_than_a_line_limit() {
        let bytes = read_stream(&b"t,x,y,z\n0,1,2,3\n"[..], "s").unwrap();
        assert_eq!(bytes, b"t,x,y,z\n0,1,2,3\n");
        let endless = std::io::repeat(b'0');
        let m = read_stream(endless, "/dev/zero").unwrap_err().to_string();
        assert!(m.contains("line 1"), "{m}");
        use std::io::Read as _;
        let lines = std::io::repeat(b'\n').take(10).chain(std::io::repeat(b'1'));
        let m = read_stream(lines, "s").unwrap_err().to_string();
        assert!(m.contains("line 11"), "{m}");
    }

    #[test]
    fn a_delta_x_without_a_rate_is_refused() {
        let lvm = |dx: &str| {
            format!(
                "LabVIEW Measurement\nDelta_X\t{dx}\n***End_of_Header***\nX_Value\tx\ty\tz\n\t1\t2\t3\n"
            )
        };
        for dx in ["1e-320", "inf", "0", "-1", "1e-9", "1e4", "abc"] {
            let e = parse(&lvm(dx), "d.lvm", &ReadOptions::default()).unwrap_err();
            assert!(e.to_string().contains("Delta_X"), "{dx}: {e}");
        }
        let r = parse(&lvm("0.001"), "d.lvm", &ReadOptions::default()).unwrap();
        assert_eq!(r.assumed_rate_hz, Some(1000.0));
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
    fn a_preamble_rate_stamps_the_rows_unless_rate_says_otherwise() {
        let text = "Fs,50.00\nInitialization time,60\nmx,my,mz\n1,2,3\n4,5,6\n7,8,9\n";
        let rec = parse(text, "log.csv", &ReadOptions::default()).unwrap();
        assert_eq!(rec.preamble_lines, 2);
        assert_eq!(rec.assumed_rate_hz, Some(50.0));
        assert_eq!(rec.assumed_rate_from, RateFrom::File);
        assert!((rec.samples[2].t - 0.04).abs() < 1e-12);
        let flagged = ReadOptions {
            rate_hz: Some(10.0),
            ..ReadOptions::default()
        };
        let rec = parse(text, "log.csv", &flagged).unwrap();
        assert_eq!(rec.assumed_rate_hz, Some(10.0));
        assert_eq!(rec.assumed_rate_from, RateFrom::Flag);
        // An implausible stated rate is no rate: the profile's, then 1 Hz, as without one.
        let zero = "Fs,0\nmx,my,mz\n1,2,3\n";
        let rec = parse(zero, "log.csv", &ReadOptions::default()).unwrap();
        assert_eq!(rec.assumed_rate_from, RateFrom::Guess);
    }

    #[test]
    fn common_field_column_names_are_found_without_columns() {
        // An IMU logger's accelerometer beside its magnetometer: the mx,my,mz are the field.
        let text = "ax,ay,az,MX,My,mz\n0.1,0.2,1.0,10,20,30\n";
        let rec = parse(text, "imu.csv", &ReadOptions::default()).unwrap();
        assert_eq!(rec.samples[0].raw, [10.0, 20.0, 30.0]);
        // x,y,z win over the others, and a header with none of them names what it lacks.
        let both = "mx,my,mz,x,y,z\n1,2,3,4,5,6\n";
        let rec = parse(both, "b.csv", &ReadOptions::default()).unwrap();
        assert_eq!(rec.samples[0].raw[0], 4.0);
        let err = parse("a,b,c\n1,2,3\n", "n.csv", &ReadOptions::default()).unwrap_err();
        assert!(err.to_string().contains("no column 'x'"), "{err}");
    }

    #[test]
    fn a_large_file_with_a_preamble_reads_like_the_whole() {
        let mut text = String::from("Fs,50.00\nInitialization time,60\n\nmx,my,mz\n");
        for i in 0..300_000 {
            text.push_str(&format!(
                "{}.25,{}.5,{}\n",
                1000 + i % 1000,
                -(i % 777),
                1100
            ));
        }
        text.push_str("1,x,3\n");
        assert!(text.len() > PARALLEL_BYTES);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("LOG.CSV");
        std::fs::write(&path, &text).unwrap();
        let o = columns(["mx", "my", "mz"]);
        let from_disk = read_recording(&path, &o).unwrap();
        assert_eq!(
            from_disk,
            parse_recording(text.as_bytes(), &path, &o).unwrap()
        );
        assert_eq!(from_disk.preamble_lines, 2);
        assert_eq!(from_disk.samples.len(), 300_000);
        // Lines count from the file's first: 4 before the data, the bad row last.
        assert_eq!(from_disk.bad_rows[0].line, 300_005);
    }

    #[test]
    fn binary_files_are_told_by_their_signatures() {
        let o = ReadOptions::default();
        for (bytes, what) in [
            (&b"PK\x03\x04\x14\0\x06\0"[..], "zip archive"),
            (&b"\x1f\x8b\x08\0\0\0"[..], "gzip"),
            (&b"\xD0\xCF\x11\xE0\xA1\xB1\x1A\xE1"[..], ".xls"),
            (&b"TDSm\x0e\0\0\0"[..], "TDMS"),
            (&b"MATLAB 7.3 MAT-file, Platform: x\0\0"[..], "MATLAB"),
        ] {
            let m = parse_recording(bytes, Path::new("f.dat"), &o)
                .unwrap_err()
                .to_string();
            assert!(
                m.starts_with("f.dat: not a text recording") && m.contains(what),
                "{m}"
            );
        }
        // A text file that merely starts with the word is read as text.
        let m = parse("MATLAB,x,y,z\n1,2,3,4\n", "m.csv", &o).unwrap();
        assert_eq!(m.samples.len(), 1);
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
