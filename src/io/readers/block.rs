//! The block reader: a large file read in blocks by several threads at once, each parsing
//! its own stretch of lines as it reads, so the file is never held whole and the copying out
//! of the page cache is shared among the cores like the parsing. Bytes already in memory take
//! the same path, so both read alike.

use super::layout::{Layout, split_into};
use super::recording::{BadRow, Recording};
use super::rows::parse_chunk;
use crate::calib::parallel::map_ranges;

/// True when `rows` holds a whole line that is not blank.
pub(super) fn first_row_is_whole(rows: &[u8]) -> bool {
    rows.split_inclusive(|&b| b == b'\n')
        .find(|line| !line.trim_ascii().is_empty())
        .is_some_and(|line| line.ends_with(b"\n"))
}

/// The bytes the layout of a large file is taken from.
pub(super) const HEAD_BYTES: usize = 1 << 20;

/// Bytes each thread reads at a time: a block and its samples stay in the core's cache.
pub(super) const READ_BLOCK_BYTES: usize = 1 << 20;

/// Files (and bytes) larger than this are parsed by several threads.
pub(super) const PARALLEL_BYTES: usize = 4 << 20;

/// The longest line a recording may have. A row is ~40 bytes and a header a few hundred: a
/// line that has not ended within 1 MB is not a recording's (`/dev/zero`, a binary file, a
/// CR-only file read as one line) and is refused by its number rather than held. Checked
/// once a block, on the line the reader waits for (never in the rows loop): a line of up to
/// two blocks that arrives whole in a stretch's last block is read (as a bad row); memory
/// stays bounded either way.
pub const LINE_LIMIT_BYTES: usize = 1 << 20;

/// The most samples one recording may hold: 64 Mi samples of 32 bytes are 2 GiB, which is
/// 6 h at 3 kHz or a week at 100 Hz, more than any spin or a day's survey, and about what a
/// field laptop can give one command (the calibration and the map copy the samples again).
/// Past it reading stops with a message rather than growing until the machine swaps.
pub const MAX_SAMPLES: usize = 64 << 20;

/// Why the rows of a file could not be read.
#[derive(Debug)]
pub(super) enum BlockError {
    Io(std::io::Error),
    /// The line (1-based in the file) did not end within [`LINE_LIMIT_BYTES`].
    LineTooLong {
        line: usize,
    },
    /// More than [`MAX_SAMPLES`] samples.
    TooManySamples,
    /// The file ends at `now` bytes, before the `opened` it had when its length was taken.
    Shrank {
        now: u64,
        opened: u64,
    },
}

/// What a read says of a file cut short under it (a copy over it, a logger's rotation): a
/// profile or a map of the part left would pass for the whole recording. `now` is where a
/// read met the end, not the file's size: the threads read apart, and one far on meets an
/// end the file was cut well before (seen: "to 58720027 bytes" of a file cut to 20,000,000).
pub(crate) fn shrank_reason(now: u64, opened: u64) -> String {
    format!(
        "the file shrank while it was read (its end met by byte {now}, of the {opened} it had when it was opened): something else is writing it; read a copy"
    )
}

impl From<std::io::Error> for BlockError {
    fn from(e: std::io::Error) -> Self {
        BlockError::Io(e)
    }
}

impl BlockError {
    /// The reader's error for the file `path`.
    pub(super) fn for_file(self, path: &str) -> super::ReadError {
        let format = |reason: String| super::ReadError::Format {
            path: path.to_string(),
            reason,
        };
        match self {
            BlockError::Io(source) => super::ReadError::Io {
                path: path.to_string(),
                source,
            },
            BlockError::LineTooLong { line } => format(format!(
                "line {line}: no line end within {} MB: not a text recording",
                LINE_LIMIT_BYTES >> 20
            )),
            BlockError::TooManySamples => format(format!(
                "more than {} M samples ({} GiB of memory): split the recording",
                MAX_SAMPLES >> 20,
                (MAX_SAMPLES * std::mem::size_of::<crate::sample::Sample>()) >> 30
            )),
            BlockError::Shrank { now, opened } => format(shrank_reason(now, opened)),
        }
    }
}

/// Threads that parse a large file (more do not help: the readers share the memory bus).
pub(super) fn parse_threads(bytes: usize) -> usize {
    if bytes > PARALLEL_BYTES {
        crate::calib::parallel::cores().min(8)
    } else {
        1
    }
}

/// Where the block reader's bytes come from: a file, read in place (`pread`), or bytes already
/// in memory, copied out block by block like a file's (the one strategy for both).
pub(super) trait ByteSource: Sync {
    /// Reads into `buf` from `offset` until it is full or the source ends; returns the bytes
    /// read.
    fn read_at_most(&self, buf: &mut [u8], offset: u64) -> std::io::Result<usize>;
}

impl ByteSource for std::fs::File {
    fn read_at_most(&self, buf: &mut [u8], offset: u64) -> std::io::Result<usize> {
        use std::os::unix::fs::FileExt;
        let mut got = 0;
        while got < buf.len() {
            match self.read_at(&mut buf[got..], offset + got as u64) {
                Ok(0) => break,
                Ok(k) => got += k,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        Ok(got)
    }
}

impl ByteSource for [u8] {
    fn read_at_most(&self, buf: &mut [u8], offset: u64) -> std::io::Result<usize> {
        let start = usize::try_from(offset).map_or(self.len(), |o| o.min(self.len()));
        let got = buf.len().min(self.len() - start);
        buf[..got].copy_from_slice(&self[start..start + got]);
        Ok(got)
    }
}

/// Parses the rows of a file of `len` bytes from `layout.data_start` on, `threads` threads
/// each reading its own stretch in blocks of `block` bytes.
pub(super) fn read_rows_blocked<S: ByteSource + ?Sized>(
    file: &S,
    len: u64,
    layout: &Layout,
    factor: f64,
    threads: usize,
    block: usize,
) -> Result<Recording, BlockError> {
    let start = layout.data_start as u64;
    let opened = len;
    // A last line without its newline is judged on its own, after the others (see
    // `take_unended_line`); the stretches end at the last newline.
    let unended = unended_last_line(file, start, len)?;
    let len = unended.as_ref().map_or(len, |u| u.starts_at);
    let span = len.saturating_sub(start);
    let threads = threads.max(1) as u64;
    let budget = MAX_SAMPLES / threads as usize;
    let bounds: Vec<u64> = (0..=threads).map(|k| start + span * k / threads).collect();
    // One stretch per core (more stretches than cores are read in turn).
    let parts: Vec<Result<(Recording, usize), StretchError>> =
        map_ranges(bounds.len() - 1, 1, |stretches| {
            stretches
                .map(|k| {
                    let stretch = bounds[k]..bounds[k + 1];
                    read_stretch(file, stretch, k == 0, layout, factor, block, budget)
                })
                .collect::<Vec<_>>()
        })
        .into_iter()
        .flatten()
        .collect();
    let mut ok = Vec::with_capacity(parts.len());
    let mut lines_before = layout.first_line;
    for part in parts {
        match part {
            Ok(p) => {
                lines_before += p.1;
                ok.push(p);
            }
            Err(StretchError::LineTooLong { line }) => {
                return Err(BlockError::LineTooLong {
                    line: lines_before + line,
                });
            }
            Err(StretchError::Block(e)) => return Err(e),
            Err(StretchError::Shrank { now }) => return Err(BlockError::Shrank { now, opened }),
        }
    }
    let mut rec = join_parts(ok, layout.first_line);
    if let Some(u) = unended {
        take_unended_line(&u, layout, factor, lines_before, &mut rec);
    }
    Ok(rec)
}

/// A stretch's trouble: a line too long (numbered from 0 within the stretch), the file ended
/// (at `now` bytes) before the stretch's last line did, or the file's.
enum StretchError {
    LineTooLong { line: usize },
    Shrank { now: u64 },
    Block(BlockError),
}

impl From<std::io::Error> for StretchError {
    fn from(e: std::io::Error) -> Self {
        StretchError::Block(BlockError::Io(e))
    }
}

/// The last line of a file that does not end in a newline (a file still being written, or
/// cut), and the line before it.
pub(super) struct UnendedLine {
    /// Offset of its first byte: the rows before it end here.
    pub(super) starts_at: u64,
    pub(super) line: Vec<u8>,
    /// The whole line before it, when that is a data line.
    pub(super) before: Option<Vec<u8>>,
}

/// The unended last line of the rows in `start..len`, if the file does not end in a newline.
/// Reads only the file's tail: one byte for a file that ends as it should.
pub(super) fn unended_last_line<S: ByteSource + ?Sized>(
    file: &S,
    start: u64,
    len: u64,
) -> Result<Option<UnendedLine>, BlockError> {
    if len <= start {
        return Ok(None);
    }
    let mut last = [0u8; 1];
    match file.read_at_most(&mut last, len - 1)? {
        1 if last[0] == b'\n' => return Ok(None),
        1 => {}
        _ => {
            return Err(BlockError::Shrank {
                now: len - 1,
                opened: len,
            });
        }
    }
    // A small window first (rows are short); two whole lines at the limit at most.
    for window in [64 << 10, 2 * LINE_LIMIT_BYTES + 2] {
        let from = len.saturating_sub(window as u64).max(start);
        let mut tail = vec![0u8; (len - from) as usize];
        let got = file.read_at_most(&mut tail, from)?;
        if got < tail.len() {
            return Err(BlockError::Shrank {
                now: from + got as u64,
                opened: len,
            });
        }
        let at_start = from == start;
        let Some(nl) = tail.iter().rposition(|&b| b == b'\n') else {
            if at_start {
                return Ok(Some(UnendedLine {
                    starts_at: start,
                    line: tail,
                    before: None,
                }));
            }
            continue;
        };
        let before = match tail[..nl].iter().rposition(|&b| b == b'\n') {
            Some(j) => Some(tail[j + 1..nl].to_vec()),
            None if at_start => Some(tail[..nl].to_vec()),
            None => continue,
        };
        return Ok(Some(UnendedLine {
            starts_at: from + nl as u64 + 1,
            line: tail[nl + 1..].to_vec(),
            before,
        }));
    }
    // No room for the two lines in twice the line limit: one of them is too long, and the
    // stretch that reads it refuses it by its number.
    Ok(None)
}

/// Takes the unended last line (line `line_no` of the file) when it parses whole and has as
/// many fields as the row before it; else it is a bad row, "incomplete last line", left out.
///
/// What cannot be caught: a line cut inside its last number that still reads as one
/// (`…,45012.3` cut to `…,450`) with all its fields is taken, being a valid row. A line cut
/// before its last field (`60.01,-12.5,2` of a `t,x,y,z` file) has too few fields; a line
/// cut in a trailing column (a marker, a temperature) is caught by the field count.
pub(super) fn take_unended_line(
    u: &UnendedLine,
    layout: &Layout,
    factor: f64,
    line_no: usize,
    rec: &mut Recording,
) {
    let trimmed = u.line.trim_ascii();
    if trimmed.is_empty() || trimmed.starts_with(b"#") {
        return;
    }
    let mut one = Recording::default();
    parse_chunk(&u.line, layout, factor, line_no, &mut one);
    let count = |l: &[u8]| {
        let mut f = Vec::new();
        split_into(l, layout.separator, &mut f);
        f.len()
    };
    let before_is_row = |l: &&Vec<u8>| {
        let t = l.trim_ascii();
        !t.is_empty() && !t.starts_with(b"#")
    };
    let fields_match = u
        .before
        .as_ref()
        .filter(before_is_row)
        .is_none_or(|b| count(b) == count(&u.line));
    match one.samples.first() {
        Some(&s) if one.bad_rows.is_empty() && fields_match => {
            rec.markers.extend(one.markers.into_iter().map(|mut m| {
                m.index = rec.samples.len();
                m
            }));
            rec.samples.push(s);
            rec.lines.push(line_no);
        }
        _ => rec.bad_rows.push(BadRow {
            line: line_no,
            reason: "incomplete last line".into(),
        }),
    }
}

/// Parses the lines that start in `stretch` (a line belongs to the stretch it starts in; the
/// first stretch starts at a line), reading blocks of `block` bytes. Returns the recording,
/// with lines numbered from 0, and the number of lines; more than `budget` samples is an error.
fn read_stretch<S: ByteSource + ?Sized>(
    file: &S,
    stretch: std::ops::Range<u64>,
    starts_at_line: bool,
    layout: &Layout,
    factor: f64,
    block: usize,
    budget: usize,
) -> Result<(Recording, usize), StretchError> {
    let (from, to) = (stretch.start, stretch.end);
    let mut rec = Recording {
        samples: Vec::with_capacity((((to - from) / 40) as usize).min(budget)),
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
            let got = file.read_at_most(&mut buf[old..], at + old as u64)?;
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
                // A line this long started in an earlier stretch, which refuses it.
                None if buf.len() > LINE_LIMIT_BYTES => return Ok((rec, 0)),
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
            // The stretch's last line ended, when the length was taken, at or after `to` (the
            // byte before the rows' end is a newline): the file is shorter now.
            return Err(StretchError::Shrank {
                now: at + buf.len() as u64,
            });
        }
        // Whole lines so far; the partial last one waits for the next block.
        if let Some(i) = buf.iter().rposition(|&b| b == b'\n') {
            lines += parse_chunk(&buf[..=i], layout, factor, lines, &mut rec);
            buf.drain(..=i);
            at += i as u64 + 1;
        } else if buf.len() > LINE_LIMIT_BYTES {
            // Checked once a block, on the line still waiting: the rows loop is not touched.
            return Err(StretchError::LineTooLong { line: lines });
        }
        if rec.samples.len() > budget {
            return Err(StretchError::Block(BlockError::TooManySamples));
        }
    }
    Ok((rec, lines))
}

/// Joins the recordings of consecutive parts of a file, each with its lines numbered from 0
/// and its line count, into one numbered from `first_line`.
pub(super) fn join_parts(parts: Vec<(Recording, usize)>, first_line: usize) -> Recording {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Up to four bytes of `source` from `offset`.
    fn four_from<S: ByteSource + ?Sized>(source: &S, offset: u64) -> Vec<u8> {
        let mut buf = [0u8; 4];
        let got = source.read_at_most(&mut buf, offset).unwrap();
        buf[..got].to_vec()
    }

    /// `rows` rows of `t,x,y,z` after the header, and the layout the reader finds in them.
    fn rows_and_layout(rows: usize) -> (Vec<u8>, Layout) {
        let mut text = String::from("t,x,y,z\n");
        for i in 0..rows {
            text.push_str(&format!("{},{}.5,-2.25,45000\n", i as f64 * 0.01, i % 977));
        }
        let options = crate::io::readers::ReadOptions::default();
        let path = std::path::Path::new("cut.csv");
        let layout =
            super::super::layout::layout_of(text.as_bytes(), path, &options, "cut.csv").unwrap();
        (text.into_bytes(), layout)
    }

    /// A file cut short after its length was taken (a copy over it, a logger's rotation) was
    /// read whole to where it now ends and fitted as if that were all of it (the streamed read
    /// refuses it): the whole read refuses it too, saying so, at any block and thread count.
    #[test]
    fn a_file_shorter_than_when_it_was_opened_is_refused_saying_it_shrank() {
        let (bytes, layout) = rows_and_layout(60_000);
        let opened = bytes.len() as u64;
        for cut_at in [bytes.len() / 3, bytes.len() - 7, bytes.len() - 1] {
            let now = &bytes[..cut_at];
            for (threads, block) in [(1, 1 << 20), (2, 4096), (3, 64 << 10)] {
                let e = match read_rows_blocked(now, opened, &layout, 1.0, threads, block) {
                    Ok(rec) => panic!("cut at {cut_at}: read {} samples", rec.samples.len()),
                    Err(e) => e.for_file("cut.csv").to_string(),
                };
                assert!(e.contains("cut.csv") && e.contains("shrank"), "{e}");
            }
        }
        // The whole file, as long as it was, reads whole.
        let rec = read_rows_blocked(&bytes[..], opened, &layout, 1.0, 2, 4096).unwrap();
        assert_eq!(rec.samples.len(), 60_000);
    }

    #[test]
    fn bytes_in_memory_read_like_a_file_of_them() {
        let bytes: &[u8] = b"0123456789";
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("digits");
        std::fs::write(&path, bytes).unwrap();
        let file = std::fs::File::open(&path).unwrap();
        for (offset, want) in [
            (0, &b"0123"[..]),
            (3, b"3456"),
            (8, b"89"),
            (10, b""),
            (99, b""),
        ] {
            assert_eq!(four_from(bytes, offset), want, "from {offset}");
            assert_eq!(four_from(&file, offset), want, "file, from {offset}");
        }
        assert_eq!(four_from(bytes, u64::MAX), b"");
    }
}
