//! The streaming reader: a large file read from start to end in steps of a few megabytes, each
//! step's whole lines parsed by the cores and handed to the caller, each core's share as a [`Recording`] of its
//! own (samples numbered, lines and bad rows placed in the file), then dropped. Memory stays
//! a few steps' worth, whatever the file's length: for the commands that need each sample
//! once and in order (`apply`).
//!
//! The rows read exactly as [`super::read_recording`] reads them (the same layout, the same
//! row parser, the same handling of an unended last line); only whole-file limits that exist
//! because the samples are held ([`super::block::MAX_SAMPLES`]) do not apply.

use super::block::{ByteSource, UnendedLine, parse_threads, take_unended_line};
use super::layout::Layout;
use super::pass_check::ReadDigest;
use super::recording::{RateFrom, ReadError, ReadOptions, Recording};
use super::rows::parse_chunk;
use crate::calib::parallel::map_ranges;
use crate::sample::Sample;
use std::path::Path;

/// Bytes read per step: a few megabytes per core, so each core parses a stretch of its own.
pub const STREAM_STEP_BYTES: usize = 8 << 20;

/// What is known of a streamed file before its rows: how its rows are stamped and what was
/// skipped, for the notes a command prints.
#[derive(Clone, Debug, PartialEq)]
pub struct StreamInfo {
    pub path: std::path::PathBuf,
    /// False when times are made up from the rate (no time column).
    pub has_time: bool,
    /// The rate rows are stamped at when there is no time column, Hz, and whose word it is.
    pub assumed_rate_hz: Option<f64>,
    pub assumed_rate_from: RateFrom,
    pub preamble_lines: usize,
}

/// Why a stream stopped: the file could not be read, or the caller stopped it.
#[derive(Debug)]
pub enum StreamError<E> {
    Read(ReadError),
    Stopped(E),
}

impl<E> From<ReadError> for StreamError<E> {
    fn from(e: ReadError) -> Self {
        StreamError::Read(e)
    }
}

/// A file opened for streaming, its layout read from its head.
pub struct RowStream {
    file: std::fs::File,
    len: u64,
    layout: Layout,
    factor: f64,
    info: StreamInfo,
    name: String,
    /// Samples buffers the caller is done with, to parse into again (see
    /// [`RowStream::reusing`]).
    spares: Option<std::sync::Mutex<std::sync::mpsc::Receiver<Vec<Sample>>>>,
}

/// Opens `path` for streaming when it is a regular file of at least `min_bytes` whose head
/// holds its layout and first row; `None` for any other input (a pipe, a small file, a
/// layout only the whole file shows), which the caller reads whole with
/// [`super::read_recording`].
pub fn open_stream(
    path: &Path,
    options: &ReadOptions,
    min_bytes: u64,
) -> Result<Option<RowStream>, ReadError> {
    let io_err = |source| ReadError::Io {
        path: path.display().to_string(),
        source,
    };
    // Looked at before it is opened: a FIFO or a pipe opened here and closed again (it is read
    // whole, by the caller) would lose what its writer wrote meanwhile, or see its writer gone
    // when it is opened again, and wait for ever.
    if !super::can_stream(path) {
        return Ok(None);
    }
    let file = std::fs::File::open(path).map_err(io_err)?;
    let meta = file.metadata().map_err(io_err)?;
    if !meta.is_file() || meta.len() < min_bytes.max(1) {
        return Ok(None);
    }
    let len = meta.len();
    let name = path.display().to_string();
    let Some((layout, factor)) = super::head_layout(&file, len, path, options)? else {
        return Ok(None);
    };
    let (assumed_rate_hz, assumed_rate_from) = match layout.time {
        Some(_) => (None, RateFrom::default()),
        None => {
            let (rate, from) = stamping_rate(&layout, options);
            (Some(rate), from)
        }
    };
    let info = StreamInfo {
        path: path.to_path_buf(),
        has_time: layout.time.is_some(),
        assumed_rate_hz,
        assumed_rate_from,
        preamble_lines: layout.preamble_lines,
    };
    Ok(Some(RowStream {
        file,
        len,
        layout,
        factor,
        info,
        name,
        spares: None,
    }))
}

/// The rate rows without time are stamped at, and whose word it is: an explicit rate, then the
/// file's own (Delta_X, a preamble's Fs), then the profile's, then 1 Hz.
pub(super) fn stamping_rate(layout: &Layout, options: &ReadOptions) -> (f64, RateFrom) {
    options
        .rate_hz
        .map(|r| (r, RateFrom::Flag))
        .or(layout.delta_x_s.map(|d| (1.0 / d, RateFrom::File)))
        .or(options.default_rate_hz.map(|r| (r, RateFrom::Profile)))
        .unwrap_or((1.0, RateFrom::Guess))
}

/// Where the stream stands between steps.
struct Position {
    /// File offset of the first byte not yet parsed.
    at: u64,
    /// Lines parsed so far, from the layout's first data line.
    lines: usize,
    samples: usize,
    /// The last whole line parsed (for judging an unended last line by its field count).
    last_line: Option<Vec<u8>>,
}

impl RowStream {
    pub fn info(&self) -> &StreamInfo {
        &self.info
    }

    /// Parses into the samples buffers that come back on `spares` (emptied or not) before it
    /// asks for new memory: a part's buffer handed back once its samples are taken is filled
    /// again by a later step, so a long read does not fault in fresh pages and unmap them
    /// for every step (with the copy, that was a fifth of a streamed read's time).
    pub fn reusing(mut self, spares: std::sync::mpsc::Receiver<Vec<Sample>>) -> RowStream {
        self.spares = Some(std::sync::Mutex::new(spares));
        self
    }

    /// A buffer to parse `bytes` of rows into: one handed back, or a new one.
    fn samples_buffer(&self, bytes: usize) -> Vec<Sample> {
        // Room for rows of 32 bytes or more (a reading's row is 40–70): the samples are not
        // moved as they grow, only shorter rows grow the room.
        let room = bytes / 32;
        let spare = self
            .spares
            .as_ref()
            .and_then(|m| m.lock().ok()?.try_recv().ok());
        let mut v = spare.unwrap_or_default();
        v.clear();
        v.reserve(room);
        v
    }

    /// Reads the file to its end, handing each step's rows to `on_part` in order. Sample
    /// indices (markers), lines and bad rows are the file's own, as a whole read numbers them;
    /// times of a file without a time column are stamped from the sample's index in the file.
    /// The file without one valid row is refused as a whole read refuses it.
    pub fn for_each_part<E>(
        self,
        on_part: impl FnMut(Recording) -> Result<(), E>,
    ) -> Result<StreamInfo, StreamError<E>> {
        self.for_each_part_digested(on_part).map(|(info, _)| info)
    }

    /// [`RowStream::for_each_part`], and a digest of the rows' bytes read (from the first
    /// data line to the end): a second read of the file compares it, to know that it read
    /// what the first did ([`super::pass_check`]).
    pub fn for_each_part_digested<E>(
        self,
        mut on_part: impl FnMut(Recording) -> Result<(), E>,
    ) -> Result<(StreamInfo, ReadDigest), StreamError<E>> {
        let mut digest = ReadDigest::default();
        let mut pos = Position {
            at: self.layout.data_start as u64,
            lines: 0,
            samples: 0,
            last_line: None,
        };
        // Zeroed once: each step reads over the last (no clearing of 8 MB a step).
        let mut whole_buf = vec![0u8; STREAM_STEP_BYTES];
        let (mut first_bad, mut bad_count) = (None, 0usize);
        loop {
            let got = self.read_step(&mut whole_buf, pos.at)?;
            let buf = &whole_buf[..got];
            // Every byte is read once, the last step's unended line too.
            digest.update(match buf.iter().rposition(|&b| b == b'\n') {
                Some(nl) => &buf[..=nl],
                None => buf,
            });
            let eof = pos.at + got as u64 >= self.len;
            let parts = match buf.iter().rposition(|&b| b == b'\n') {
                Some(nl) => {
                    // The line count comes from the parsing cores, not a scan of its own.
                    let (parts, lines) = self.parse_step(&buf[..=nl], &pos);
                    pos.last_line = last_line_of(&buf[..=nl]).map(<[u8]>::to_vec);
                    pos.at += nl as u64 + 1;
                    pos.lines += lines;
                    parts
                }
                None if eof => {
                    let part = self.unended(buf, &pos);
                    pos.at = self.len;
                    vec![part]
                }
                None => {
                    return Err(super::block::BlockError::LineTooLong {
                        line: self.layout.first_line + pos.lines,
                    }
                    .for_file(&self.name)
                    .into());
                }
            };
            for part in parts {
                if first_bad.is_none() {
                    first_bad = part.bad_rows.first().cloned();
                }
                bad_count += part.bad_rows.len();
                pos.samples += part.samples.len();
                if !part.samples.is_empty() || !part.bad_rows.is_empty() {
                    on_part(part).map_err(StreamError::Stopped)?;
                }
            }
            if pos.at >= self.len {
                break;
            }
        }
        if pos.samples == 0 {
            return Err(ReadError::NoValidRows {
                path: self.name.clone(),
                bad: bad_count,
                first: first_bad
                    .map(|b| format!("; first at line {}: {}", b.line, b.reason))
                    .unwrap_or_default(),
            }
            .into());
        }
        Ok((self.info, digest))
    }

    /// Reads the next step into `buf`: a step holds many lines, so one that has no line end
    /// in it is longer than [`LINE_LIMIT_BYTES`]. The file is read to the length it had when
    /// it was opened (the rows a logger adds meanwhile are not taken, as a whole read opened
    /// then would not take them); one that has become shorter is refused, saying so.
    fn read_step(&self, buf: &mut [u8], at: u64) -> Result<usize, ReadError> {
        let want =
            usize::try_from(self.len.saturating_sub(at)).map_or(buf.len(), |w| w.min(buf.len()));
        let got = self
            .file
            .read_at_most(&mut buf[..want], at)
            .map_err(|source| ReadError::Io {
                path: self.name.clone(),
                source,
            })?;
        if got < want {
            return Err(ReadError::Format {
                path: self.name.clone(),
                reason: super::block::shrank_reason(at + got as u64, self.len),
            });
        }
        Ok(got)
    }

    /// Parses whole lines: split among the cores at line ends, each core's rows placed in the
    /// file and handed on in order as a part of their own (not joined into one: that copy, into
    /// fresh memory, was a tenth of a streamed read's time). Returns the step's parts and its
    /// number of lines.
    fn parse_step(&self, bytes: &[u8], pos: &Position) -> (Vec<Recording>, usize) {
        let threads = parse_threads(bytes.len()).max(1);
        let cuts = line_cuts(bytes, threads);
        let parts: Vec<(Recording, usize)> = map_ranges(cuts.len() - 1, 1, |r| {
            r.map(|k| {
                let chunk = &bytes[cuts[k]..cuts[k + 1]];
                let mut rec = Recording {
                    samples: self.samples_buffer(chunk.len()),
                    ..Recording::default()
                };
                let n = parse_chunk(chunk, &self.layout, self.factor, 0, &mut rec);
                (rec, n)
            })
            .collect::<Vec<_>>()
        })
        .into_iter()
        .flatten()
        .collect();
        let mut first_line = self.layout.first_line + pos.lines;
        let mut samples_before = pos.samples;
        let mut placed = Vec::with_capacity(parts.len());
        for (mut rec, lines) in parts {
            rec.bad_rows.iter_mut().for_each(|b| b.line += first_line);
            rec.lines.shift(first_line);
            self.place(&mut rec, samples_before);
            first_line += lines;
            samples_before += rec.samples.len();
            placed.push(rec);
        }
        (placed, first_line - self.layout.first_line - pos.lines)
    }

    /// The file's last line, without its newline: taken when whole, as a whole read takes it.
    fn unended(&self, bytes: &[u8], pos: &Position) -> Recording {
        let mut rec = Recording::default();
        let u = UnendedLine {
            starts_at: pos.at,
            line: bytes.to_vec(),
            before: pos.last_line.clone(),
        };
        let line_no = self.layout.first_line + pos.lines;
        take_unended_line(&u, &self.layout, self.factor, line_no, &mut rec);
        self.place(&mut rec, pos.samples);
        rec
    }

    /// Makes a step's sample indices the file's, and stamps times from them when the file has
    /// none.
    fn place(&self, rec: &mut Recording, samples_before: usize) {
        rec.markers
            .iter_mut()
            .for_each(|m| m.index += samples_before);
        rec.has_time = self.info.has_time;
        if let Some(rate) = self.info.assumed_rate_hz {
            for (i, s) in rec.samples.iter_mut().enumerate() {
                s.t = (samples_before + i) as f64 / rate;
            }
            for m in &mut rec.markers {
                m.t = m.index as f64 / rate;
            }
        }
    }
}

/// Offsets cutting `bytes` (whole lines) into up to `parts` stretches at line ends.
fn line_cuts(bytes: &[u8], parts: usize) -> Vec<usize> {
    let mut cuts = vec![0];
    for k in 1..parts {
        let from = (bytes.len() * k / parts).max(*cuts.last().unwrap_or(&0));
        match bytes[from..].iter().position(|&b| b == b'\n') {
            Some(i) if from + i + 1 < bytes.len() => cuts.push(from + i + 1),
            _ => break,
        }
    }
    cuts.push(bytes.len());
    cuts
}

/// The last line of whole lines, without its newline.
fn last_line_of(bytes: &[u8]) -> Option<&[u8]> {
    let body = bytes.strip_suffix(b"\n")?;
    let start = body.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    Some(&body[start..])
}

#[cfg(test)]
mod tests {
    use super::super::block::LINE_LIMIT_BYTES;
    use super::*;

    /// Streams `text` from a file in steps and joins the parts into one recording.
    fn streamed(text: &str, options: &ReadOptions) -> Result<Recording, ReadError> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.csv");
        std::fs::write(&path, text).unwrap();
        let stream = open_stream(&path, options, 1)?.expect("a file to stream");
        let mut whole = Recording::default();
        let info = stream
            .for_each_part(|p| -> Result<(), ()> {
                let base = whole.samples.len();
                whole.samples.extend(p.samples);
                whole.lines.append(&p.lines, 0);
                whole.bad_rows.extend(p.bad_rows);
                whole.markers.extend(p.markers);
                let _ = base;
                Ok(())
            })
            .map_err(|e| match e {
                StreamError::Read(r) => r,
                StreamError::Stopped(()) => unreachable!(),
            })?;
        whole.path = path.clone();
        whole.has_time = info.has_time;
        Ok(whole)
    }

    fn rows(n: usize) -> String {
        let mut text = String::from("# note\nt,x,y,z,marker\n");
        for i in 0..n {
            let row = match i % 1001 {
                7 => format!("{i},oops,1,2,\n"),
                500 => format!("{},{},2,3,m{i}\n", i as f64 / 3000.0, i),
                _ => format!("{},{}.125,-2.5,{}e1,\n", i as f64 / 3000.0, i, i % 7),
            };
            text.push_str(&row);
        }
        text
    }

    #[test]
    fn a_streamed_file_reads_like_a_whole_read() {
        let o = ReadOptions::default();
        for text in [
            rows(400_000),
            rows(400_000) + "9,1,2,3,x",
            rows(10) + "9,1,2",
        ] {
            let whole =
                super::super::parse_recording(text.as_bytes(), Path::new("s.csv"), &o).unwrap();
            let s = streamed(&text, &o).unwrap();
            assert_eq!(s.samples, whole.samples);
            assert_eq!(s.bad_rows, whole.bad_rows);
            assert_eq!(s.markers, whole.markers);
            assert_eq!(s.lines, whole.lines);
        }
    }

    #[test]
    fn rows_without_time_are_stamped_by_their_place_in_the_file() {
        let mut text = String::from("x,y,z\n");
        for i in 0..300_000 {
            text.push_str(&format!("{i},2,3\n"));
        }
        let o = ReadOptions {
            rate_hz: Some(3000.0),
            ..ReadOptions::default()
        };
        let whole = super::super::parse_recording(text.as_bytes(), Path::new("s.csv"), &o).unwrap();
        assert_eq!(streamed(&text, &o).unwrap().samples, whole.samples);
    }

    #[test]
    fn a_file_without_rows_is_refused_and_an_endless_line_named() {
        let e = streamed("t,x,y,z\n1,a,2,3\n", &ReadOptions::default()).unwrap_err();
        assert!(e.to_string().contains("no valid rows"), "{e}");
        let mut long = String::from("t,x,y,z\n0,1,2,3\n");
        long.push_str(&"1".repeat(STREAM_STEP_BYTES + 2 * LINE_LIMIT_BYTES));
        let e = streamed(&long, &ReadOptions::default()).unwrap_err();
        assert!(e.to_string().contains("line 3"), "{e}");
    }
}
