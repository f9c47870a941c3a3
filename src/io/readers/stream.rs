//! A recording read in order, a block at a time, for commands whose memory must not follow the
//! file's length (`map` on a day's survey). The rows are parsed exactly as [`super::read_recording`]
//! parses them (the same layout, row parser, line numbers and unended last line); only the
//! samples are handed to the caller block by block instead of collected.

use super::block::{
    BlockError, HEAD_BYTES, LINE_LIMIT_BYTES, UnendedLine, take_unended_line, unended_last_line,
};
use super::block::{ByteSource, parse_threads};
use super::layout::{Layout, layout_of, refuse_binary, unit_factor};
use super::recording::{BadRow, RateFrom, ReadError, ReadOptions, Recording};
use super::rows::parse_chunk;
use crate::sample::{Marker, Sample};
use std::path::Path;

/// Bytes read per block (parsed by the cores in as many line-aligned pieces): large enough that
/// the threads are worth starting, small enough to be a few MB of samples.
pub const STREAM_BLOCK_BYTES: usize = 8 << 20;

/// Rows refused that are kept by line for the report; past them only counted.
pub const BAD_ROWS_KEPT: usize = 1000;

/// One block of a streamed recording.
#[derive(Clone, Copy, Debug)]
pub struct SampleBlock<'a> {
    /// Index of `samples[0]` in the whole recording.
    pub first_index: usize,
    pub samples: &'a [Sample],
    /// The markers in this block, with indices in the whole recording.
    pub markers: &'a [Marker],
}

/// What a streamed read found besides the samples.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StreamSummary {
    pub samples: usize,
    /// The first [`BAD_ROWS_KEPT`] rows refused.
    pub bad_rows: Vec<BadRow>,
    pub bad_rows_total: usize,
    pub has_time: bool,
    pub assumed_rate_hz: Option<f64>,
    pub assumed_rate_from: RateFrom,
    pub preamble_lines: usize,
}

/// True when `path` is a regular file a streamed read can take (its size known, readable twice).
pub fn can_stream(path: &Path) -> bool {
    std::fs::metadata(path).is_ok_and(|m| m.is_file())
}

/// Reads the regular file `path` in order and calls `visit` with each block of samples.
/// Refused like [`super::read_recording`]: a binary file, no layout, no valid row.
pub fn stream_recording(
    path: &Path,
    options: &ReadOptions,
    visit: &mut dyn FnMut(SampleBlock<'_>),
) -> Result<StreamSummary, ReadError> {
    stream_in_blocks(path, options, STREAM_BLOCK_BYTES, visit)
}

fn stream_in_blocks(
    path: &Path,
    options: &ReadOptions,
    block_bytes: usize,
    visit: &mut dyn FnMut(SampleBlock<'_>),
) -> Result<StreamSummary, ReadError> {
    let name = path.display().to_string();
    let io_err = |source| ReadError::Io {
        path: name.clone(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io_err)?;
    let len = file.metadata().map_err(io_err)?.len();
    let mut head = vec![0u8; HEAD_BYTES.min(len as usize)];
    let got = file.read_at_most(&mut head, 0).map_err(io_err)?;
    head.truncate(got);
    refuse_binary(crate::echo::strip_bom(&head), &name)?;
    let factor = unit_factor(options, &name)?;
    let layout = layout_of(&head, path, options, &name)?;
    let mut s = Streamer::new(&layout, factor, options, block_bytes.max(1));
    s.run(&file, len, visit).map_err(|e| e.for_file(&name))?;
    if s.summary.samples == 0 {
        let first = s
            .summary
            .bad_rows
            .first()
            .map(|b| format!("; first at line {}: {}", b.line, b.reason))
            .unwrap_or_default();
        return Err(ReadError::NoValidRows {
            path: name,
            bad: s.summary.bad_rows_total,
            first,
        });
    }
    Ok(s.summary)
}

struct Streamer<'l> {
    layout: &'l Layout,
    factor: f64,
    /// Rate stamped on a file without time, Hz.
    stamp_hz: Option<f64>,
    /// Data lines consumed so far.
    lines: usize,
    block_bytes: usize,
    summary: StreamSummary,
}

impl<'l> Streamer<'l> {
    fn new(layout: &'l Layout, factor: f64, options: &ReadOptions, block_bytes: usize) -> Self {
        let mut summary = StreamSummary {
            has_time: layout.time.is_some(),
            preamble_lines: layout.preamble_lines,
            ..StreamSummary::default()
        };
        // As `finish_recording`: an explicit rate, the file's own, the profile's, then 1 Hz.
        let stamp = layout.time.is_none().then(|| {
            options
                .rate_hz
                .map(|r| (r, RateFrom::Flag))
                .or(layout.delta_x_s.map(|d| (1.0 / d, RateFrom::File)))
                .or(options.default_rate_hz.map(|r| (r, RateFrom::Profile)))
                .unwrap_or((1.0, RateFrom::Guess))
        });
        if let Some((r, from)) = stamp {
            summary.assumed_rate_hz = Some(r);
            summary.assumed_rate_from = from;
        }
        Streamer {
            layout,
            factor,
            stamp_hz: stamp.map(|s| s.0),
            lines: 0,
            block_bytes,
            summary,
        }
    }

    fn run<S: ByteSource + ?Sized>(
        &mut self,
        file: &S,
        len: u64,
        visit: &mut dyn FnMut(SampleBlock<'_>),
    ) -> Result<(), BlockError> {
        let start = self.layout.data_start as u64;
        let unended = unended_last_line(file, start, len)?;
        let end = unended.as_ref().map_or(len, |u| u.starts_at);
        let threads = parse_threads(self.block_bytes);
        let mut buf: Vec<u8> = Vec::with_capacity(self.block_bytes + LINE_LIMIT_BYTES);
        let mut at = start;
        while at < end {
            let old = buf.len();
            let want = (self.block_bytes as u64).min(end - at) as usize;
            buf.resize(old + want, 0);
            let got = file.read_at_most(&mut buf[old..], at)?;
            buf.truncate(old + got);
            at += got as u64;
            let last = at >= end || got == 0;
            let cut = if last {
                buf.len()
            } else {
                match buf.iter().rposition(|&b| b == b'\n') {
                    Some(i) => i + 1,
                    None if buf.len() > LINE_LIMIT_BYTES => {
                        return Err(BlockError::LineTooLong {
                            line: self.layout.first_line + self.lines,
                        });
                    }
                    None => continue,
                }
            };
            self.parse_block(&buf[..cut], threads, visit);
            buf.drain(..cut);
            if last {
                break;
            }
        }
        if let Some(u) = unended {
            self.take_last(&u, visit);
        }
        Ok(())
    }

    /// Parses whole lines in `threads` line-aligned pieces at once, then hands them on in order.
    fn parse_block(
        &mut self,
        bytes: &[u8],
        threads: usize,
        visit: &mut dyn FnMut(SampleBlock<'_>),
    ) {
        let pieces = line_aligned_pieces(bytes, threads);
        let (layout, factor) = (self.layout, self.factor);
        let parsed: Vec<(Recording, usize)> = std::thread::scope(|sc| {
            let handles: Vec<_> = pieces
                .iter()
                .map(|p| {
                    sc.spawn(move || {
                        let mut rec = Recording::default();
                        let n = parse_chunk(p, layout, factor, 0, &mut rec);
                        (rec, n)
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().unwrap_or_default())
                .collect()
        });
        for (rec, n) in parsed {
            let first_line = self.layout.first_line + self.lines;
            self.hand_on(rec, first_line, visit);
            self.lines += n;
        }
    }

    /// Stamps times, numbers lines and markers in the whole recording, and visits the block.
    fn hand_on(
        &mut self,
        mut rec: Recording,
        first_line: usize,
        visit: &mut dyn FnMut(SampleBlock<'_>),
    ) {
        let first_index = self.summary.samples;
        if let Some(rate) = self.stamp_hz {
            for (i, s) in rec.samples.iter_mut().enumerate() {
                s.t = (first_index + i) as f64 / rate;
            }
        }
        for m in &mut rec.markers {
            m.index += first_index;
            if let Some(rate) = self.stamp_hz {
                m.t = m.index as f64 / rate;
            }
        }
        self.summary.bad_rows_total += rec.bad_rows.len();
        let room = BAD_ROWS_KEPT.saturating_sub(self.summary.bad_rows.len());
        self.summary
            .bad_rows
            .extend(rec.bad_rows.into_iter().take(room).map(|mut b| {
                b.line += first_line;
                b
            }));
        self.summary.samples += rec.samples.len();
        if !rec.samples.is_empty() || !rec.markers.is_empty() {
            visit(SampleBlock {
                first_index,
                samples: &rec.samples,
                markers: &rec.markers,
            });
        }
    }

    fn take_last(&mut self, u: &UnendedLine, visit: &mut dyn FnMut(SampleBlock<'_>)) {
        let mut one = Recording::default();
        let line_no = self.layout.first_line + self.lines;
        take_unended_line(u, self.layout, self.factor, line_no, &mut one);
        // `take_unended_line` numbers its bad row already: hand it on from line 0.
        self.hand_on(one, 0, visit);
        self.lines += 1;
    }
}

/// `bytes` (whole lines) cut into at most `n` pieces, each ending at a line end.
fn line_aligned_pieces(bytes: &[u8], n: usize) -> Vec<&[u8]> {
    let n = n.max(1);
    let mut out = Vec::with_capacity(n);
    let mut from = 0;
    for k in 1..n {
        let target = (bytes.len() * k / n).max(from);
        let cut = bytes[target..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |i| target + i + 1);
        if cut > from {
            out.push(&bytes[from..cut]);
        }
        from = cut;
    }
    if from < bytes.len() {
        out.push(&bytes[from..]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The samples, markers and bad rows of a streamed read, gathered.
    fn streamed(text: &str, block_bytes: usize) -> (Recording, StreamSummary) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("r.csv");
        std::fs::write(&path, text).unwrap();
        let mut rec = Recording::default();
        let summary = stream_in_blocks(&path, &ReadOptions::default(), block_bytes, &mut |b| {
            assert_eq!(b.first_index, rec.samples.len());
            rec.samples.extend_from_slice(b.samples);
            rec.markers.extend_from_slice(b.markers);
        })
        .unwrap();
        (rec, summary)
    }

    #[test]
    fn a_stream_gives_what_the_whole_read_gives() {
        let mut text = String::from("t,x,y,z,marker\n");
        for i in 0..5000 {
            let mark = if i == 1234 { "strip_start" } else { "" };
            text.push_str(&format!("{},{},2,3,{mark}\n", i as f64 * 0.01, i));
            if i == 3000 {
                text.push_str("oops,1,2,3,\n");
            }
        }
        text.push_str("50.00,1,2"); // cut last line: too few fields
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("r.csv");
        std::fs::write(&path, &text).unwrap();
        let whole = super::super::read_recording(&path, &ReadOptions::default()).unwrap();
        // Blocks of a few bytes (lines cut everywhere), of a few lines, and of the whole file.
        for block in [7, 1000, 1 << 20] {
            let (rec, summary) = streamed(&text, block);
            assert_eq!(rec.samples, whole.samples, "block {block}");
            assert_eq!(rec.markers, whole.markers);
            assert_eq!(summary.bad_rows, whole.bad_rows);
            assert_eq!(summary.samples, whole.samples.len());
        }
    }

    #[test]
    fn pieces_end_at_line_ends_and_cover_the_bytes() {
        let b = b"a\nbb\nccc\ndddd\n";
        for n in 1..6 {
            let p = line_aligned_pieces(b, n);
            assert_eq!(p.concat(), b.to_vec());
            assert!(p.iter().all(|s| s.ends_with(b"\n")));
        }
    }
}
