//! The block reader: a large file read in blocks by several threads at once, each parsing
//! its own stretch of lines as it reads, so the file is never held whole and the copying out
//! of the page cache is shared among the cores like the parsing. Bytes already in memory take
//! the same path, so both read alike.

use super::layout::Layout;
use super::recording::Recording;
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

/// Threads that parse a large file (more do not help: the readers share the memory bus).
pub(super) fn parse_threads(bytes: usize) -> usize {
    if bytes > PARALLEL_BYTES {
        std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .min(8)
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
fn read_stretch<S: ByteSource + ?Sized>(
    file: &S,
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
    for (p, n) in parts {
        let base = out.samples.len();
        out.samples.extend(p.samples);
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
