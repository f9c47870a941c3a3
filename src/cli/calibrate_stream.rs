//! `calibrate` of a large file in bounded memory: its text is read once, in steps
//! (`io::readers::open_stream`, with every check a whole read makes: refused rows told by
//! line, time faults, units), into a spool of its samples — 32 bytes each, in an unnamed
//! temporary file (`tempfile::tempfile`: in `TMPDIR`, gone when it is closed, even on a crash)
//! — and the fit runs over passes of the spool ([`crate::calib::calibrate_in_passes`], the
//! held fit's digits). Memory holds a block of the spool and the fit's bounded state, whatever
//! the file's length; the disk holds the spool (about half the CSV's size) while it runs.
//!
//! A pipe, a small file or `--in-memory` is read whole as before (a pipe cannot be read twice;
//! its memory follows its length).

use super::streamed::{StreamChecks, info_only};
use crate::calib::SamplePasses;
use crate::io::readers::{ReadOptions, StreamError, open_stream};
use crate::sample::Sample;
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::Path;

/// Bytes a sample takes in the spool: t, x, y, z as little-endian f64.
const SAMPLE_BYTES: usize = 32;
/// Samples read from the spool at a time (2 MB).
const BLOCK_SAMPLES: usize = 1 << 16;

/// The samples of a streamed file, spooled for the fit's passes.
pub(super) struct Spool {
    file: std::fs::File,
    len: usize,
    /// The first read of the spool that failed (told instead of what the fit made of it).
    error: Option<std::io::Error>,
}

impl Spool {
    /// The read of the spool that failed, if one did.
    pub(super) fn take_error(&mut self) -> Option<std::io::Error> {
        self.error.take()
    }

    fn read_pass(&mut self, f: &mut dyn FnMut(&[Sample])) -> std::io::Result<()> {
        self.file.seek(SeekFrom::Start(0))?;
        let mut bytes = vec![0u8; BLOCK_SAMPLES * SAMPLE_BYTES];
        let mut samples = Vec::with_capacity(BLOCK_SAMPLES);
        let mut left = self.len;
        while left > 0 {
            let k = left.min(BLOCK_SAMPLES);
            let buf = &mut bytes[..k * SAMPLE_BYTES];
            self.file.read_exact(buf)?;
            samples.clear();
            samples.extend(buf.chunks_exact(SAMPLE_BYTES).map(decode));
            f(&samples);
            left -= k;
        }
        Ok(())
    }
}

impl SamplePasses for Spool {
    fn len(&self) -> usize {
        self.len
    }

    fn pass(&mut self, f: &mut dyn FnMut(&[Sample])) {
        if self.error.is_some() {
            return;
        }
        if let Err(e) = self.read_pass(f) {
            self.error = Some(e);
        }
    }
}

#[inline]
fn encode(s: &Sample, out: &mut Vec<u8>) {
    for v in [s.t, s.raw[0], s.raw[1], s.raw[2]] {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

#[inline]
fn decode(b: &[u8]) -> Sample {
    let at = |k: usize| {
        let mut w = [0u8; 8];
        w.copy_from_slice(&b[8 * k..8 * k + 8]);
        f64::from_le_bytes(w)
    };
    Sample::new(at(0), [at(1), at(2), at(3)])
}

/// A regular file of at least `min_bytes` read in steps into a spool, with the checks of a
/// whole read (see [`super::common::read_checked`]); `None` for any other input, which the
/// caller reads whole.
pub(super) fn spool_spin(
    path: &Path,
    read: &ReadOptions,
    expected_nt: Option<f64>,
    min_bytes: u64,
) -> anyhow::Result<Option<(Spool, crate::io::readers::TimeOrder)>> {
    let Some(stream) = open_stream(path, read, min_bytes)? else {
        return Ok(None);
    };
    super::common::report_reading_notes(&info_only(stream.info()), read);
    let mut checks = StreamChecks::new(stream.info());
    let spool_error = |e: std::io::Error| {
        anyhow::anyhow!(
            "{}: cannot spool its samples to the temporary directory {} ({e}): set TMPDIR to a disk with room for 32 bytes a sample, or pass --in-memory",
            path.display(),
            std::env::temp_dir().display()
        )
    };
    let file = tempfile::tempfile().map_err(spool_error)?;
    let mut out = std::io::BufWriter::with_capacity(1 << 20, file);
    let mut bytes = Vec::new();
    let mut len = 0usize;
    let info = stream
        .for_each_part(|part| -> std::io::Result<()> {
            checks.add(&part);
            bytes.clear();
            part.samples.iter().for_each(|s| encode(s, &mut bytes));
            len += part.samples.len();
            out.write_all(&bytes)
        })
        .map_err(|e| match e {
            StreamError::Read(r) => anyhow::Error::new(r),
            StreamError::Stopped(e) => spool_error(e),
        })?;
    let file = out.into_inner().map_err(|e| spool_error(e.into_error()))?;
    // The rows left out and the time faults told as the steps went by, as a whole read tells
    // them.
    checks.report(&info)?;
    let mut spool = Spool {
        file,
        len,
        error: None,
    };
    // The units, judged on the thinned readings a whole read judges them on.
    let mut picks = crate::calib::thin::thinned(len, super::common::TYPICAL_POINTS).peekable();
    let mut readings = Vec::new();
    let mut i = 0usize;
    spool.pass(&mut |block| {
        for s in block {
            if picks.peek() == Some(&i) {
                readings.push(s.raw);
                picks.next();
            }
            i += 1;
        }
    });
    if let Some(e) = spool.take_error() {
        return Err(spool_error(e));
    }
    super::common::check_units_on(&readings, path, read, expected_nt)?;
    Ok(Some((spool, checks.order().clone())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spooled_sample_reads_back_to_its_bits() {
        let s = Sample::new(1.0 / 3.0, [-0.0, f64::NAN, 45_000.123456789]);
        let mut b = Vec::new();
        encode(&s, &mut b);
        let back = decode(&b);
        assert_eq!(back.t.to_bits(), s.t.to_bits());
        for k in 0..3 {
            assert_eq!(back.raw[k].to_bits(), s.raw[k].to_bits());
        }
    }
}
