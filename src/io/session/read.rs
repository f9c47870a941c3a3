//! Reading a session's `samples.csv` back: row by row from a file position ([`SampleRows`],
//! memory independent of the session's length: a day at 3 kHz is 86 M rows), or whole.

use super::error::SessionError;
use super::meta::{SAMPLES_FILE, SAMPLES_HEADER};
use crate::io::readers::pass_check::{ReadDigest, RowsDigest};
use crate::io::row::{RowFormat, parse_row};
use crate::sample::Sample;
use std::fs::File;
use std::io::{BufRead, BufReader, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// What a `samples.csv` holds when read back.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct SessionSamples {
    pub samples: Vec<Sample>,
    /// The file ended in a torn line (left out).
    pub torn_tail: bool,
}

/// Reads a session's `samples.csv` whole (a torn last line is left out and reported; any other
/// bad row is an error naming its line). For short sessions and tests: a long one is read with
/// [`SampleRows`].
pub fn read_session_samples(dir: &Path) -> Result<SessionSamples, SessionError> {
    let mut rows = SampleRows::open(dir)?;
    let mut out = SessionSamples::default();
    for s in rows.by_ref() {
        out.samples.push(s?);
    }
    out.torn_tail = rows.torn_tail();
    Ok(out)
}

/// Where a row of `samples.csv` starts: its byte offset and its line number (1-based), so a
/// later read starts there and still names its lines.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct RowAt {
    pub offset: u64,
    pub line: u64,
}

/// The rows of a session's `samples.csv`, read in order, one buffer's worth at a time. A last
/// line without its newline (torn) ends them and is left out ([`SampleRows::torn_tail`]); any
/// other bad row is an error naming its line, after which nothing more is read.
pub struct SampleRows {
    path: PathBuf,
    reader: BufReader<File>,
    line: Vec<u8>,
    next: RowAt,
    /// Rows from here on are not read (the file as it was when a pass measured it).
    end_offset: u64,
    /// The file's length when it was opened: it ends before that only if cut under the reader.
    opened_len: u64,
    /// The rows read so far, as bytes: a later pass over the same rows compares it.
    digest: RowsDigest,
    torn: bool,
    done: bool,
}

/// Why `samples.csv` must be a regular file: every reader of a session's walk reads it more
/// than once (finds the walk, then maps it), from byte offsets.
pub(crate) const SAMPLES_MUST_BE_A_FILE: &str =
    "a session's samples must be a regular file to be mapped in two passes";

/// Read buffer: large enough that the parse, not the reads, sets the pace.
const READ_BUFFER_BYTES: usize = 1 << 20;

impl SampleRows {
    /// Every row of the session in `dir`, after its header (checked).
    pub fn open(dir: &Path) -> Result<SampleRows, SessionError> {
        let mut rows = SampleRows::at(dir, RowAt::default(), u64::MAX)?;
        let mut header = Vec::new();
        let whole = rows
            .reader
            .read_until(b'\n', &mut header)
            .map_err(|e| SessionError::io(&rows.path, "read", &e))?;
        if !(header.ends_with(b"\n") && super::header::is_header(&header, SAMPLES_HEADER)) {
            return Err(SessionError::Invalid {
                path: rows.path,
                reason: format!("line 1: expected the header '{SAMPLES_HEADER}'"),
            });
        }
        rows.next = RowAt {
            offset: whole as u64,
            line: 2,
        };
        Ok(rows)
    }

    /// The rows of the session in `dir` from `from` (a position an earlier pass gave) up to
    /// the byte `end_offset` (exclusive; rows written after that pass are not read).
    pub fn at(dir: &Path, from: RowAt, end_offset: u64) -> Result<SampleRows, SessionError> {
        let path = dir.join(SAMPLES_FILE);
        SessionError::unless_regular(&path, SAMPLES_MUST_BE_A_FILE)?;
        let mut file = File::open(&path).map_err(|e| SessionError::io(&path, "open", &e))?;
        file.seek(SeekFrom::Start(from.offset))
            .map_err(|e| SessionError::io(&path, "seek in", &e))?;
        let opened_len = file
            .metadata()
            .map_err(|e| SessionError::io(&path, "stat", &e))?
            .len();
        Ok(SampleRows {
            reader: BufReader::with_capacity(READ_BUFFER_BYTES, file),
            path,
            line: Vec::with_capacity(128),
            next: RowAt {
                line: from.line.max(2),
                ..from
            },
            end_offset,
            opened_len,
            digest: RowsDigest::default(),
            torn: false,
            done: false,
        })
    }

    /// Where the next row starts (after the last one read: the file's whole length once every
    /// row is read).
    pub fn position(&self) -> RowAt {
        self.next
    }

    /// A digest of the rows read so far (their bytes as the file holds them): two passes over
    /// the same stretch ([`SampleRows::at`] with the first's start and end) read the same rows
    /// exactly when their digests agree.
    pub fn digest(&self) -> ReadDigest {
        self.digest.digest()
    }

    /// True when the rows ended in a torn line (one without its newline), left out.
    pub fn torn_tail(&self) -> bool {
        self.torn
    }

    /// The file ended at `at`: refused when it was longer when opened, or than the earlier
    /// pass that gave `end_offset` found it (a copy over it, a truncation): the rows left would
    /// pass for the whole walk. A session being recorded only grows.
    fn shrank(&self, at: u64) -> Option<SessionError> {
        let expected = if self.end_offset == u64::MAX {
            self.opened_len
        } else {
            self.end_offset
        };
        (at < expected).then(|| {
            // Its length now: the reader's buffer may hold bytes read before the cut.
            let now = std::fs::metadata(&self.path).map_or(at, |m| m.len().min(at));
            SessionError::Invalid {
                path: self.path.clone(),
                reason: format!(
                    "line {}: {}",
                    self.next.line,
                    crate::io::readers::shrank_reason(now, expected)
                ),
            }
        })
    }

    fn bad_row(&self, line: &[u8]) -> SessionError {
        SessionError::Invalid {
            path: self.path.clone(),
            reason: format!(
                "line {}: not t,x,y,z: '{}'",
                self.next.line,
                // Escaped and cut: a lone `\r` inside would move the cursor and hide the fault.
                crate::echo::echo(line)
            ),
        }
    }
}

impl Iterator for SampleRows {
    type Item = Result<Sample, SessionError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done || self.next.offset >= self.end_offset {
            return None;
        }
        self.line.clear();
        let read = match self.reader.read_until(b'\n', &mut self.line) {
            Ok(n) => n,
            Err(e) => {
                self.done = true;
                return Some(Err(SessionError::io(&self.path, "read", &e)));
            }
        };
        if read == 0 {
            self.done = true;
            return self.shrank(self.next.offset).map(Err);
        }
        let Some(row) = self.line.strip_suffix(b"\n") else {
            // A last line the writer had not finished: not a row (yet), unless the file was
            // cut there.
            self.torn = true;
            self.done = true;
            return self.shrank(self.next.offset + read as u64).map(Err);
        };
        let row = without_cr(row);
        let parsed = std::str::from_utf8(row).ok().and_then(sample_of_row);
        match parsed {
            Some(s) => {
                self.digest.push(&self.line);
                self.next.offset += read as u64;
                self.next.line += 1;
                Some(Ok(s))
            }
            None => {
                self.done = true;
                Some(Err(self.bad_row(row)))
            }
        }
    }
}

/// A line without the `\r` before its `\n`: a file opened and saved on Windows ends every
/// line in CRLF, and reads as the LF file did (the plain CSV readers take it so too).
pub(crate) fn without_cr(line: &[u8]) -> &[u8] {
    line.strip_suffix(b"\r").unwrap_or(line)
}

/// One `samples.csv` row as the writer leaves it: exactly four comma-separated numbers, read by
/// the shared row parser with nothing trimmed (a NaN is kept as it stands).
fn sample_of_row(line: &str) -> Option<Sample> {
    let mut fields: [&[u8]; 4] = [&[]; 4];
    let mut count = 0;
    for field in line.as_bytes().split(|&b| b == b',') {
        *fields.get_mut(count)? = field;
        count += 1;
    }
    let row = parse_row(&fields[..count], &RowFormat::T_XYZ).ok()?;
    Some(Sample::new(row.t?, row.values))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_row_is_four_numbers_exactly() {
        assert_eq!(
            sample_of_row("0.5,48000.123456789,-0.000123,1e-9"),
            Some(Sample::new(0.5, [48000.123456789, -0.000123, 1e-9]))
        );
        let nan = sample_of_row("1,NaN,2,3").map(|s| s.raw[0]);
        assert!(nan.is_some_and(f64::is_nan));
        for bad in [
            "",
            "1,2,3",
            "1,2,3,4,5",
            "1,2,3,4,",
            " 1,2,3,4",
            "1,2,x,4",
            "1;2;3;4",
        ] {
            assert_eq!(sample_of_row(bad), None, "{bad:?}");
        }
    }

    /// Seen: a `samples.csv` saved on Windows (CRLF) was refused at its header.
    #[test]
    fn crlf_rows_read_as_their_lf_rows() {
        let dir = tempfile::tempdir().unwrap();
        let lf = format!("{SAMPLES_HEADER}\n0,1,2,3\n0.5,-1e-3,2.25,NaN\n1,1,2");
        std::fs::write(dir.path().join(SAMPLES_FILE), &lf).unwrap();
        let a = read_session_samples(dir.path()).unwrap();
        std::fs::write(dir.path().join(SAMPLES_FILE), lf.replace('\n', "\r\n")).unwrap();
        let b = read_session_samples(dir.path()).unwrap();
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
        assert_eq!(b.samples.len(), 2);
        assert!(b.torn_tail);
        // A bad row is named without its CR.
        std::fs::write(
            dir.path().join(SAMPLES_FILE),
            format!("{SAMPLES_HEADER}\r\n0,1,x,3\r\n"),
        )
        .unwrap();
        let e = read_session_samples(dir.path()).unwrap_err().to_string();
        assert!(e.ends_with("'0,1,x,3'"), "{e:?}");
    }

    #[test]
    fn rows_read_on_from_a_position_and_stop_at_an_end() {
        let dir = tempfile::tempdir().unwrap();
        let text = format!("{SAMPLES_HEADER}\n0,1,2,3\n0.5,1,2,3\n1,1,2,3\n1.5,1,2,3\n2,1,2");
        std::fs::write(dir.path().join(SAMPLES_FILE), &text).unwrap();
        let mut all = SampleRows::open(dir.path()).unwrap();
        let first = all.next().unwrap().unwrap();
        assert_eq!(first.t, 0.0);
        let at = all.position();
        assert_eq!(at.line, 3);
        let rest: Vec<f64> = all.by_ref().map(|s| s.unwrap().t).collect();
        assert_eq!(rest, [0.5, 1.0, 1.5]);
        assert!(all.torn_tail());
        let end = all.position().offset;
        // From the second row up to where the first pass ended: the same rows.
        let again: Vec<f64> = SampleRows::at(dir.path(), at, end)
            .unwrap()
            .map(|s| s.unwrap().t)
            .collect();
        assert_eq!(again, [0.5, 1.0, 1.5]);
        // Rows appended after the pass are not read by a replay bounded by it.
        let mut f = std::fs::OpenOptions::new()
            .append(true)
            .open(dir.path().join(SAMPLES_FILE))
            .unwrap();
        std::io::Write::write_all(&mut f, b",3\n2.5,1,2,3\n").unwrap();
        assert_eq!(SampleRows::at(dir.path(), at, end).unwrap().count(), 3);
        // A bad row names its line, and ends the rows.
        std::fs::write(
            dir.path().join(SAMPLES_FILE),
            format!("{SAMPLES_HEADER}\n0,1,2,3\n0.5,1,x,3\n1,1,2,3\n"),
        )
        .unwrap();
        let got: Vec<_> = SampleRows::open(dir.path()).unwrap().collect();
        assert_eq!(got.len(), 2);
        let e = got[1].as_ref().unwrap_err().to_string();
        assert!(e.contains("samples.csv") && e.contains("line 3"), "{e}");
    }
}
