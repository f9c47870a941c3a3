//! A session's counts as its files hold them. `session.toml` is rewritten now and then (every
//! few seconds for the line counts), so after a kill it lags the CSV files, and a `[counts]`
//! table deleted by hand reads as zeros. On resume (and in the resume offer) the files win:
//! `samples.csv`'s and `events.csv`'s rows, `rejects.csv`'s rows by kind; every count
//! `session.toml` had otherwise is said, never silently replaced.
//!
//! The kinds come from the reasons the sources write (`io::source`'s decoder, pinned by the
//! test below); dropped samples and the header lines a source began with are in no file, so
//! those counts stay `session.toml`'s.

use super::error::SessionError;
use super::meta::{REJECTS_FILE, SAMPLES_FILE, SessionCounts};
use std::io::Read;
use std::path::Path;

/// The lines a source sent that are no sample, by kind, as its counters give them and
/// `session.toml` keeps them: `record` (from `io::source::SourceStats`) and the TUI (from its
/// `SourceStatus`) both set the session's counts through [`SessionCounts::set_source_lines`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SourceLines {
    pub malformed: u64,
    pub partial: u64,
    pub non_finite: u64,
    pub saturated: u64,
    /// Good samples the consumer had no room for.
    pub dropped: u64,
    /// Header lines the stream began with (its layout, no reject).
    pub headers: u64,
}

impl From<&crate::io::source::SourceStats> for SourceLines {
    fn from(s: &crate::io::source::SourceStats) -> SourceLines {
        SourceLines {
            malformed: s.malformed,
            partial: s.partial,
            non_finite: s.non_finite,
            saturated: s.saturated,
            dropped: s.dropped,
            headers: s.headers,
        }
    }
}

impl SessionCounts {
    /// The line counts of this run's source (`run`) added to those the session held when it
    /// was opened (`base`: a resumed session's, taken from its files).
    pub fn set_source_lines(&mut self, base: &SessionCounts, run: &SourceLines) {
        self.malformed = base.malformed + run.malformed;
        self.partial = base.partial + run.partial;
        self.non_finite = base.non_finite + run.non_finite;
        self.saturated = base.saturated + run.saturated;
        self.dropped = base.dropped + run.dropped;
        self.headers = base.headers + run.headers;
    }
}

/// The kind of source line a `rejects.csv` reason names, for the count it belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum LineKind {
    Malformed,
    Partial,
    NonFinite,
    Saturated,
}

/// The count a reject of `reason` is in (None: a line no count holds — a comment, a header
/// after the data began, a torn line a resume cut off, a GNSS line).
fn kind_of(reason: &str) -> Option<LineKind> {
    const KINDS: [(&str, LineKind); 9] = [
        ("malformed line", LineKind::Malformed),
        ("stray line", LineKind::Malformed),
        ("overlong line", LineKind::Malformed),
        ("partial line", LineKind::Partial),
        ("torn line", LineKind::Partial),
        ("fragment:", LineKind::Partial),
        ("unfinished line", LineKind::Partial),
        ("not finite once scaled", LineKind::NonFinite),
        ("saturated", LineKind::Saturated),
    ];
    if let Some(&(_, k)) = KINDS.iter().find(|(p, _)| reason.starts_with(p)) {
        return Some(k);
    }
    // `field 2 is not a finite number`
    (reason.starts_with("field ") && reason.ends_with("is not a finite number"))
        .then_some(LineKind::NonFinite)
}

/// What a session's files hold, counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FileCounts {
    /// Rows of `samples.csv` (a torn last line is none).
    pub samples: u64,
    /// Rows of `events.csv`, when counted (the offer does not).
    pub events: Option<u64>,
    /// Rows of `rejects.csv`, and of those the source lines of each kind.
    pub rejects: u64,
    pub malformed: u64,
    pub partial: u64,
    pub non_finite: u64,
    pub saturated: u64,
}

/// The reason field of a `rejects.csv` row (`arrival_s,reason,line`, the reason quoted when it
/// holds a comma or a quote).
fn reason_of(row: &str) -> Option<std::borrow::Cow<'_, str>> {
    let (_, rest) = row.split_once(',')?;
    match rest.strip_prefix('"') {
        Some(quoted) => {
            let mut out = String::new();
            let mut chars = quoted.chars().peekable();
            while let Some(c) = chars.next() {
                match (c, chars.peek()) {
                    ('"', Some('"')) => {
                        out.push('"');
                        chars.next();
                    }
                    ('"', _) => break,
                    _ => out.push(c),
                }
            }
            Some(out.into())
        }
        None => Some(rest.split(',').next().unwrap_or("").into()),
    }
}

/// Complete lines of the file at `path` after its header, each handed to `row` (the file
/// is streamed; a torn last line is left out). A missing file has none.
fn for_each_row(path: &Path, mut row: impl FnMut(&[u8])) -> Result<u64, SessionError> {
    let mut f = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(0),
        Err(e) => return Err(SessionError::io(path, "open", &e)),
    };
    let mut buf = vec![0u8; 1 << 20];
    let mut line: Vec<u8> = Vec::new();
    let (mut lines, mut header_seen) = (0u64, false);
    loop {
        let n = match f.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(SessionError::io(path, "read", &e)),
        };
        for piece in buf[..n].split_inclusive(|&b| b == b'\n') {
            line.extend_from_slice(piece);
            if line.last() != Some(&b'\n') {
                continue;
            }
            if header_seen {
                lines += 1;
                row(super::read::without_cr(&line[..line.len() - 1]));
            } else {
                // Its text is checked where the file is opened to be written.
                header_seen = true;
            }
            line.clear();
        }
    }
    Ok(lines)
}

/// Newlines in `bytes`, by memchr's vectorised search (a byte-by-byte count is 4× slower: a
/// day's 3.6 GB `samples.csv` would keep the resume offer waiting seconds).
fn count_newlines(bytes: &[u8]) -> u64 {
    memchr::memchr_iter(b'\n', bytes).count() as u64
}

/// Rows of `samples.csv` in `dir`: newlines counted, nothing parsed (measured: 1.2 GB in
/// 0.10 s of CPU, 0.34 s wall on the shared 2-core machine, page cache warm), for the
/// resume offer.
pub fn count_sample_rows(dir: &Path) -> Result<u64, SessionError> {
    let path = dir.join(SAMPLES_FILE);
    SessionError::unless_regular(&path, super::read::SAMPLES_MUST_BE_A_FILE)?;
    let mut f = std::fs::File::open(&path).map_err(|e| SessionError::io(&path, "open", &e))?;
    let mut buf = vec![0u8; 1 << 20];
    let mut newlines = 0u64;
    loop {
        let n = match f.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(SessionError::io(&path, "read", &e)),
        };
        newlines += count_newlines(&buf[..n]);
    }
    // The header's newline is no row.
    Ok(newlines.saturating_sub(1))
}

/// `rejects.csv`'s rows in `dir`, and of those the source lines of each kind (the other
/// fields left at zero).
pub(super) fn count_rejects(dir: &Path) -> Result<FileCounts, SessionError> {
    let mut c = FileCounts::default();
    c.rejects = for_each_row(&dir.join(REJECTS_FILE), |row| {
        let text = String::from_utf8_lossy(row);
        match reason_of(&text).as_deref().and_then(kind_of) {
            Some(LineKind::Malformed) => c.malformed += 1,
            Some(LineKind::Partial) => c.partial += 1,
            Some(LineKind::NonFinite) => c.non_finite += 1,
            Some(LineKind::Saturated) => c.saturated += 1,
            None => {}
        }
    })?;
    Ok(c)
}

/// What the files of the session in `dir` hold (its samples' rows counted, its rejects' by
/// kind; events are not counted), for the resume offer.
pub fn file_counts(dir: &Path) -> Result<FileCounts, SessionError> {
    Ok(FileCounts {
        samples: count_sample_rows(dir)?,
        ..count_rejects(dir)?
    })
}

/// What a resume says before the counts it took from the files instead of `session.toml`'s.
pub const COUNTS_NOTE: &str = "counts from the files, not session.toml";

/// `counts` made to agree with `files` (the files win); the counts that changed, said as
/// `samples 100 → 150 (samples.csv)`. A kind's count may exceed what `rejects.csv` holds only
/// when the file reached its cap (`rejects_cut`): the lines past it are in no file.
pub fn agree_with_files(counts: &mut SessionCounts, files: &FileCounts) -> Vec<String> {
    let capped = counts.rejects_cut > 0;
    let mut said = Vec::new();
    let mut take = |name: &str, count: &mut u64, on_disk: u64, file: &str, floor: bool| {
        let wins = if floor { on_disk.max(*count) } else { on_disk };
        if wins != *count {
            said.push(format!("{name} {} → {wins} ({file})", *count));
            *count = wins;
        }
    };
    take(
        "samples",
        &mut counts.samples,
        files.samples,
        SAMPLES_FILE,
        false,
    );
    if let Some(events) = files.events {
        take(
            "events",
            &mut counts.events,
            events,
            super::EVENTS_FILE,
            false,
        );
    }
    take(
        "rejects",
        &mut counts.rejects,
        files.rejects,
        REJECTS_FILE,
        false,
    );
    let kinds = [
        ("malformed", &mut counts.malformed, files.malformed),
        ("partial", &mut counts.partial, files.partial),
        ("non-finite", &mut counts.non_finite, files.non_finite),
        ("saturated", &mut counts.saturated, files.saturated),
    ];
    for (name, count, on_disk) in kinds {
        take(name, count, on_disk, REJECTS_FILE, capped);
    }
    said
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::source::LineDecoder;

    /// The reasons the sources write are read back as the kinds they counted: a stream with
    /// one line of every kind, decoded as a live source decodes it, gives the decoder's own
    /// counts when its rejects are classified (a reason reworded there fails here).
    #[test]
    fn the_decoders_reasons_read_back_as_its_counts() {
        let mut d = LineDecoder::new(1.0, Some(100_000.0), None, 0.0);
        let mut out = Vec::new();
        d.skip_to_next_line();
        let mut stream = b"tail of a line\nt,x,y,z\n0,1,2,3\n0.1,1,2,3\n".to_vec();
        stream.extend_from_slice(b"oops\n1.5,2\n0.2,nan,1,1\n0.3,1,2,x\n0.4,1e9,1,1\n");
        stream.extend_from_slice(b"# comment\n0.5,1,2\n0.6,1,2,3,4,5\n");
        stream.extend_from_slice(&[b'7'; 2000]);
        stream.extend_from_slice(b"\nt,x,y,z\n0.7,1,2,3\n0.8,1,2,3\n0.9,1,");
        d.push(&stream, 0.0, &mut out);
        d.end_of_stream(1.0, &mut out);
        let counts = d.counts();
        let mut got = [0u64; 4];
        let rejected = d.take_rejected();
        for r in &rejected {
            let reason = r.reason.as_str();
            match kind_of(reason) {
                Some(LineKind::Malformed) => got[0] += 1,
                Some(LineKind::Partial) => got[1] += 1,
                Some(LineKind::NonFinite) => got[2] += 1,
                Some(LineKind::Saturated) => got[3] += 1,
                None => {}
            }
        }
        let want = [
            counts.malformed,
            counts.partial,
            counts.non_finite,
            counts.saturated,
        ];
        assert_eq!(got, want, "{rejected:#?}");
        assert!(want.iter().all(|&n| n > 0), "every kind seen: {want:?}");
        for other in [
            "comment line",
            "header after the data began (4 columns): the layout from here on",
            "torn last line of samples.csv, cut off on resume (the program stopped mid-write)",
            "gnss line 3: bad checksum",
        ] {
            assert_eq!(kind_of(other), None, "{other}");
        }
    }

    #[test]
    fn newlines_are_counted_as_bytes_one_by_one_count_them() {
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let bytes: Vec<u8> = (0..10_003)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                // Every byte value, '\n' often.
                if x.is_multiple_of(5) {
                    b'\n'
                } else {
                    (x >> 24) as u8
                }
            })
            .collect();
        for len in [0, 1, 7, 8, 9, 63, 64, 65, 10_003] {
            let b = &bytes[..len];
            let one_by_one = b.iter().filter(|&&c| c == b'\n').count() as u64;
            assert_eq!(count_newlines(b), one_by_one, "{len}");
        }
        assert_eq!(count_newlines(&[b'\n'; 17]), 17);
        assert_eq!(count_newlines(&[0x8a; 17]), 0);
    }

    #[test]
    fn a_reason_is_read_quoted_or_not() {
        assert_eq!(
            reason_of("0.25,torn line: 3 fields,\"3.2,1\"").as_deref(),
            Some("torn line: 3 fields")
        );
        assert_eq!(
            reason_of("1,\"gnss line 2: a, \"\"b\"\"\",x").as_deref(),
            Some("gnss line 2: a, \"b\"")
        );
    }

    #[test]
    fn the_files_win_and_each_change_is_said() {
        let mut c = SessionCounts {
            samples: 100,
            malformed: 5,
            ..SessionCounts::default()
        };
        let files = FileCounts {
            samples: 150,
            rejects: 3,
            malformed: 2,
            partial: 1,
            ..FileCounts::default()
        };
        let said = agree_with_files(&mut c, &files);
        assert_eq!(
            said,
            [
                "samples 100 → 150 (samples.csv)",
                "rejects 0 → 3 (rejects.csv)",
                "malformed 5 → 2 (rejects.csv)",
                "partial 0 → 1 (rejects.csv)"
            ]
        );
        assert_eq!((c.samples, c.malformed, c.partial), (150, 2, 1));
        assert!(agree_with_files(&mut c, &files).is_empty());
        // Past the cap the file holds fewer than were counted: the count stays.
        c.rejects_cut = 4;
        c.malformed = 9;
        assert!(agree_with_files(&mut c, &files).is_empty());
        assert_eq!(c.malformed, 9);
    }
}
