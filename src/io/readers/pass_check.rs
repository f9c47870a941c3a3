//! The evidence that a file read twice (the bounded map's two passes) held the same rows both
//! times, and the one refusal when it did not.
//!
//! - [`FileStamp`]: which file a name is (device, inode), its length, and when it was last
//!   written (mtime) and changed (ctime, which no tool can set back): for a file nothing should
//!   write while it is mapped (a recording, a positioned export). A write in place between the
//!   passes moves the change time even when it keeps the length and the mtime.
//! - [`ReadDigest`]: a digest of the bytes a pass read, compared with the next pass's over
//!   the same stretch: for a session still being recorded (its file grows, so its stamp moves;
//!   the rows up to where the first pass ended must not), and on file systems whose times are
//!   coarse (FAT keeps 2 s). Not cryptographic: it tells an accident, not an adversary.

use std::path::{Path, PathBuf};

/// A file as the system describes it (see the module's notes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FileStamp {
    dev: u64,
    ino: u64,
    len: u64,
    mtime_ns: i128,
    ctime_ns: i128,
}

impl FileStamp {
    /// The stamp of the file `path` names now (links followed).
    pub fn of(path: &Path) -> std::io::Result<FileStamp> {
        use std::os::unix::fs::MetadataExt;
        let m = std::fs::metadata(path)?;
        let ns = |s: i64, n: i64| i128::from(s) * 1_000_000_000 + i128::from(n);
        Ok(FileStamp {
            dev: m.dev(),
            ino: m.ino(),
            len: m.len(),
            mtime_ns: ns(m.mtime(), m.mtime_nsec()),
            ctime_ns: ns(m.ctime(), m.ctime_nsec()),
        })
    }

    /// True when both name the same file (whatever was written to it).
    pub fn same_file(&self, other: &FileStamp) -> bool {
        (self.dev, self.ino) == (other.dev, other.ino)
    }

    /// What differs from `before` (None: nothing), in words for [`ChangedBetweenPasses`].
    pub fn moved_from(&self, before: &FileStamp) -> Option<String> {
        if !self.same_file(before) {
            Some("another file was renamed over it".into())
        } else if self.len != before.len {
            Some(format!(
                "its length went from {} to {} bytes",
                before.len, self.len
            ))
        } else if self != before {
            // A chmod or a hard link moves it too: rare while a map runs, and refused the same.
            Some(
                "it was written to in place, or its attributes changed: its change time moved"
                    .into(),
            )
        } else {
            None
        }
    }
}

/// A running digest of bytes read in order: four lanes of 64-bit words mixed by multiplication
/// (measured: 14–20 GB/s over 8 MiB steps, against the ≈ 0.25 GB/s a pass parses rows at),
/// and the count of bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReadDigest {
    lanes: [u64; 4],
    /// Bytes not yet mixed (fewer than a whole 32-byte block), kept so the digest does not
    /// depend on how the bytes were cut into calls.
    tail: [u8; 32],
    tail_len: usize,
    bytes: u64,
}

impl Default for ReadDigest {
    fn default() -> Self {
        ReadDigest {
            lanes: SEEDS,
            tail: [0; 32],
            tail_len: 0,
            bytes: 0,
        }
    }
}

const SEEDS: [u64; 4] = [
    0x243f_6a88_85a3_08d3,
    0x1319_8a2e_0370_7344,
    0xa409_3822_299f_31d0,
    0x082e_fa98_ec4e_6c89,
];
const MIX: u64 = 0x9e37_79b9_7f4a_7c15;

fn mix(lane: u64, word: u64) -> u64 {
    (lane ^ word).wrapping_mul(MIX).rotate_left(31)
}

fn word(b: &[u8]) -> u64 {
    let mut w = [0u8; 8];
    w.copy_from_slice(&b[..8]);
    u64::from_le_bytes(w)
}

impl ReadDigest {
    /// Mixes `bytes` in, after everything before.
    pub fn update(&mut self, mut bytes: &[u8]) {
        self.bytes += bytes.len() as u64;
        if self.tail_len > 0 {
            let take = (32 - self.tail_len).min(bytes.len());
            self.tail[self.tail_len..self.tail_len + take].copy_from_slice(&bytes[..take]);
            self.tail_len += take;
            bytes = &bytes[take..];
            if self.tail_len < 32 {
                return;
            }
            let block = self.tail;
            self.block(&block);
            self.tail_len = 0;
        }
        let mut blocks = bytes.chunks_exact(32);
        for b in blocks.by_ref() {
            self.block(b);
        }
        let rest = blocks.remainder();
        self.tail[..rest.len()].copy_from_slice(rest);
        self.tail_len = rest.len();
    }

    fn block(&mut self, b: &[u8]) {
        for (k, lane) in self.lanes.iter_mut().enumerate() {
            *lane = mix(*lane, word(&b[8 * k..]));
        }
    }

    /// The digest of everything mixed in so far.
    pub fn value(&self) -> u64 {
        let mut h = self.bytes.wrapping_mul(MIX);
        for lane in self.lanes {
            h = mix(h, lane);
        }
        for (k, &b) in self.tail[..self.tail_len].iter().enumerate() {
            h = mix(h, u64::from(b) << (8 * (k % 8)));
        }
        h
    }

    /// Bytes mixed in so far.
    pub fn bytes(&self) -> u64 {
        self.bytes
    }

    /// True when both read the same bytes.
    pub fn agrees(&self, other: &ReadDigest) -> bool {
        (self.bytes, self.value()) == (other.bytes, other.value())
    }
}

/// A [`ReadDigest`] of many short pieces (a row at a time): gathered into a buffer and mixed
/// in a long stretch at a time, which costs a copy a row (measured ≈ 5 ns) where mixing each
/// row alone cost ≈ 14 ns (7.2 M rows: 36 ms against 0.10 s, of a pass's 1.9 s CPU).
#[derive(Clone, Debug, Default)]
pub struct RowsDigest {
    mixed: ReadDigest,
    pending: Vec<u8>,
}

/// Bytes gathered before they are mixed.
const GATHER_BYTES: usize = 64 << 10;

impl RowsDigest {
    pub fn push(&mut self, row: &[u8]) {
        self.pending.extend_from_slice(row);
        if self.pending.len() >= GATHER_BYTES {
            self.mixed.update(&self.pending);
            self.pending.clear();
        }
    }

    /// The digest of every row pushed so far.
    pub fn digest(&self) -> ReadDigest {
        let mut d = self.mixed;
        d.update(&self.pending);
        d
    }
}

/// The refusal of a file that changed between a map's two passes: the second would bin
/// another file's (or another version's) samples into what the first found, a map of
/// neither. One wording for every bounded reader.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "{path}: the file changed between the map's two reads ({evidence}): map a copy, or map it once nothing writes it"
)]
pub struct ChangedBetweenPasses {
    pub path: PathBuf,
    /// What showed it: a stamp that moved, rows that read differently, counts that differ.
    pub evidence: String,
}

impl ChangedBetweenPasses {
    pub fn new(path: &Path, evidence: impl Into<String>) -> Self {
        ChangedBetweenPasses {
            path: path.to_path_buf(),
            evidence: evidence.into(),
        }
    }

    /// The refusal when two digests of the same stretch differ (None when they agree).
    pub fn unless_agree(path: &Path, first: &ReadDigest, second: &ReadDigest) -> Option<Self> {
        (!first.agrees(second)).then(|| {
            let evidence = if first.bytes() == second.bytes() {
                format!(
                    "the same {} bytes of rows read differently the second time",
                    first.bytes()
                )
            } else {
                PassCount::from(first.bytes()).against("bytes of rows", second.bytes().into())
            };
            ChangedBetweenPasses::new(path, evidence)
        })
    }

    /// The refusal when the second pass counted other than the first ("N samples on the first
    /// read, M on the second"; None when the counts agree). `noun` names what was counted.
    pub fn unless_counts_agree(
        path: &Path,
        noun: &str,
        first: PassCount,
        second: PassCount,
    ) -> Option<Self> {
        (first != second).then(|| ChangedBetweenPasses::new(path, first.against(noun, second)))
    }
}

/// What a pass counted: how many, and of those how many were left out where the reader says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PassCount {
    pub count: u64,
    pub left_out: Option<u64>,
}

impl PassCount {
    pub fn with_left_out(count: usize, left_out: usize) -> Self {
        PassCount {
            count: count as u64,
            left_out: Some(left_out as u64),
        }
    }

    /// "N noun (L left out) on the first read, M (K) on the second".
    fn against(self, noun: &str, second: PassCount) -> String {
        let left_out = |c: PassCount, said: &str| {
            c.left_out
                .map_or(String::new(), |l| format!(" ({l}{said})"))
        };
        format!(
            "{} {noun}{} on the first read, {}{} on the second",
            self.count,
            left_out(self, " left out"),
            second.count,
            left_out(second, "")
        )
    }
}

impl From<u64> for PassCount {
    fn from(count: u64) -> Self {
        PassCount {
            count,
            left_out: None,
        }
    }
}

impl From<usize> for PassCount {
    fn from(count: usize) -> Self {
        PassCount::from(count as u64)
    }
}

/// A file's stamps across two passes: taken before and after the first (a file that moved
/// during it was read as it moved) and compared before and after the second.
#[derive(Clone, Copy, Debug)]
pub struct PassStamps {
    before: FileStamp,
    after: FileStamp,
}

impl PassStamps {
    /// The stamp before the first pass (`before`) and now, after it. A file renamed over
    /// during the first pass is refused at once; one written to is noted, and refused if a
    /// second pass reads it again.
    pub fn first(path: &Path, before: FileStamp) -> Result<PassStamps, PassCheckError> {
        let after = FileStamp::of(path).map_err(|e| PassCheckError::io(path, e))?;
        if !after.same_file(&before) {
            return Err(ChangedBetweenPasses::new(path, "another file was renamed over it").into());
        }
        Ok(PassStamps { before, after })
    }

    /// Checks, before or after the second pass, that the file is as the first pass left it.
    pub fn check(&self, path: &Path) -> Result<(), PassCheckError> {
        let now = FileStamp::of(path).map_err(|e| PassCheckError::io(path, e))?;
        let moved = now
            .moved_from(&self.after)
            .or_else(|| self.after.moved_from(&self.before));
        match moved {
            Some(evidence) => Err(ChangedBetweenPasses::new(path, evidence).into()),
            None => Ok(()),
        }
    }
}

/// Why a pass's check failed: the file changed, or could not be looked at.
#[derive(Debug, thiserror::Error)]
pub enum PassCheckError {
    #[error(transparent)]
    Changed(#[from] ChangedBetweenPasses),
    #[error("{path}: cannot read: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

impl PassCheckError {
    fn io(path: &Path, source: std::io::Error) -> Self {
        PassCheckError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Files the map's two-pass tests rewrite between their passes.
#[cfg(test)]
pub(crate) mod fixtures {
    /// A `t,x,y,z` file's text: its header and `n` rows of a still sensor at 100 Hz whose x
    /// is `x` (another `x`, the same length: the same file written over in place).
    pub(crate) fn still_rows(n: u32, x: u32) -> String {
        let mut t = String::from("t,x,y,z\n");
        for i in 0..n {
            t.push_str(&format!("{},{x},0,45000\n", f64::from(i) * 0.01));
        }
        t
    }

    /// Appends `line` to the file at `path`, as a recording still going on does.
    pub(crate) fn append(path: &std::path::Path, line: &[u8]) {
        let mut f = std::fs::OpenOptions::new().append(true).open(path).unwrap();
        std::io::Write::write_all(&mut f, line).unwrap();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_digest_does_not_depend_on_how_the_bytes_were_cut() {
        let bytes: Vec<u8> = (0..10_000u32).map(|i| (i * 7 + i / 13) as u8).collect();
        let mut whole = ReadDigest::default();
        whole.update(&bytes);
        for cut in [1, 3, 31, 32, 33, 64, 999] {
            let mut parts = ReadDigest::default();
            for c in bytes.chunks(cut) {
                parts.update(c);
            }
            assert!(parts.agrees(&whole), "cut every {cut}");
        }
        // One byte changed anywhere, or the bytes moved, is told.
        for at in [0, 17, 5000, 9999] {
            let mut other = bytes.clone();
            other[at] ^= 1;
            let mut d = ReadDigest::default();
            d.update(&other);
            assert!(!d.agrees(&whole), "byte {at}");
        }
        let mut shifted = ReadDigest::default();
        shifted.update(&bytes[1..]);
        shifted.update(&bytes[..1]);
        assert!(!shifted.agrees(&whole));
        // Gathered a row at a time: the same digest.
        let mut rows = RowsDigest::default();
        for row in bytes.chunks(67) {
            rows.push(row);
        }
        assert!(rows.digest().agrees(&whole));
    }

    #[test]
    fn counts_that_differ_between_the_passes_are_said_in_one_wording() {
        let p = Path::new("walk.csv");
        assert_eq!(
            ChangedBetweenPasses::unless_counts_agree(p, "samples", 5usize.into(), 5usize.into()),
            None
        );
        let e =
            ChangedBetweenPasses::unless_counts_agree(p, "samples", 5usize.into(), 4usize.into());
        assert_eq!(
            e.map(|e| e.evidence).as_deref(),
            Some("5 samples on the first read, 4 on the second")
        );
        let (a, b) = (
            PassCount::with_left_out(9, 2),
            PassCount::with_left_out(9, 3),
        );
        assert_eq!(
            ChangedBetweenPasses::unless_counts_agree(p, "rows", a, b).map(|e| e.evidence),
            Some("9 rows (2 left out) on the first read, 9 (3) on the second".to_string())
        );
    }

    #[test]
    fn a_write_in_place_of_the_same_length_moves_the_stamp() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("walk.csv");
        std::fs::write(&path, "t,x,y,z\n0,1,2,3\n").unwrap();
        let before = FileStamp::of(&path).unwrap();
        let stamps = PassStamps::first(&path, before).unwrap();
        stamps.check(&path).unwrap();
        // The change time is the clock's coarse tick: a write within it would not show.
        std::thread::sleep(std::time::Duration::from_millis(30));
        std::fs::write(&path, "t,x,y,z\n0,1,2,4\n").unwrap();
        let e = stamps.check(&path).unwrap_err().to_string();
        assert!(
            e.contains("walk.csv") && e.contains("changed between the map's two reads"),
            "{e}"
        );
        assert!(e.contains("in place"), "{e}");
        let other = dir.path().join("other.csv");
        std::fs::write(&other, "t,x,y,z\n0,1,2,3\n").unwrap();
        std::fs::rename(&other, &path).unwrap();
        let e = stamps.check(&path).unwrap_err().to_string();
        assert!(e.contains("renamed over it"), "{e}");
    }
}
