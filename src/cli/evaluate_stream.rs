//! `evaluate` of a large file in bounded memory: the file is read three times in steps
//! (`io::readers::open_stream`) and never held whole, and the figures are the digits the whole
//! file gives ([`crate::calib::strategies::quality_with`]).
//!
//! - Pass 1: the rows counted; the reading's checks as `apply` takes them (every refused row
//!   told with its line, the first ten printed and the rest counted, as a whole read prints
//!   them; the time faults; the units and the calibration's fit judged on an evenly spaced
//!   bounded sketch, exact for files of up to 2¹⁸ samples).
//! - Pass 2: the thinned readings the calibration's plausibility test is taken from
//!   (`calib::plausible`); pass 3: the readings it leaves out, named by line (`cli::judged`).
//!   The later passes see only the readings it keeps, as a whole read does.
//! - Pass 4 (only with an average): the spacings the median spacing is taken from, picked by
//!   their place ([`SpacingPicks`]): the same thinned set as the whole file's, so the same
//!   window length.
//! - Pass 5: |B| raw and corrected, block by block ([`SeriesQuality`]): the same blocks merged
//!   at the same seams as the pass over all cores.
//!
//! A pipe or a small file is read whole, as before (a pipe cannot be read again; its memory
//! follows its length).

use super::judged::{LeftOutRows, ensure_enough};
use super::streamed::{StreamChecks, info_only};
use crate::calib::CalibOptions;
use crate::calib::plausible::{CheckPicks, ReadingCheck};
use crate::calib::quality::{SeriesQuality, SpacingPicks, window_len_at};
use crate::calib::{Calibration, Correction, Quality};
use crate::io::readers::{ReadOptions, StreamError, open_stream};
use crate::sample::Sample;
use anyhow::{anyhow, bail};
use std::path::Path;

/// Files at least this large are streamed; smaller ones are read whole (a few megabytes).
pub(super) const STREAM_MIN_BYTES: u64 = 4 << 20;

/// One file's figures.
pub(super) struct Evaluated {
    pub samples: usize,
    pub raw: Quality,
    pub corrected: Quality,
    /// The rows' time order, counted as they were read.
    pub order: crate::io::readers::TimeOrder,
    /// The readings left out as implausible, by line (`cli::judged`).
    pub left_out: Vec<String>,
}

/// The figures of a regular file of at least `min_bytes`, streamed; `None` for any other input
/// (a pipe, a small file), which the caller reads whole.
pub(super) fn evaluate_streamed(
    path: &Path,
    read: &ReadOptions,
    cal: &Calibration,
    window_s: f64,
    min_bytes: u64,
    screen: &CalibOptions,
) -> anyhow::Result<Option<Evaluated>> {
    let Some(stream) = open_stream(path, read, min_bytes)? else {
        return Ok(None);
    };
    super::common::report_reading_notes(&info_only(stream.info()), read);
    let mut checks = StreamChecks::new(stream.info());
    let mut n = 0usize;
    let info = stream
        .for_each_part(|part| -> anyhow::Result<()> {
            checks.add(&part);
            n += part.samples.iter().filter(|s| s.is_finite()).count();
            Ok(())
        })
        .map_err(stream_error)?;
    checks.conclude_for(read, cal, &info, true)?;

    let mut picks = CheckPicks::new(n);
    each_sample(path, read, min_bytes, None, |s| picks.push(s))?;
    let check = picks.finish(screen.range_nt);
    let mut left = LeftOutRows::new(path);
    let mut kept = 0usize;
    open_stream(path, read, min_bytes)?
        .ok_or_else(|| anyhow!("{}: changed while it was read", path.display()))?
        .for_each_part(|part| -> anyhow::Result<()> {
            for (i, s) in part.samples.iter().enumerate() {
                if !s.is_finite() {
                    continue;
                }
                match check.verdict(s) {
                    None => kept += 1,
                    Some(why) => left.add(part.lines.line_of(i), s, why),
                }
            }
            Ok(())
        })
        .map_err(stream_error)?;
    left.warn();
    ensure_enough(path, kept, screen.min_samples)?;
    let n = kept;

    let len = if window_s > 0.0 && n >= 2 {
        let mut picks = SpacingPicks::new(n);
        each_sample(path, read, min_bytes, Some(&check), |s| picks.push(s.t))?;
        window_len_at(picks.median_s(), window_s, n)
    } else {
        1
    };

    let correction = cal.correction();
    let identity = Correction::IDENTITY;
    let mut raw = SeriesQuality::new(n, len, window_s);
    let mut corrected = SeriesQuality::new(n, len, window_s);
    each_sample(path, read, min_bytes, Some(&check), |s| {
        raw.push(identity.magnitude_nt(s.raw));
        corrected.push(correction.magnitude_nt(s.raw));
    })?;
    if raw.fed() != n {
        bail!(
            "{}: changed while it was read ({n} samples, then {})",
            path.display(),
            raw.fed()
        );
    }
    Ok(Some(Evaluated {
        samples: n,
        raw: raw.quality(),
        corrected: corrected.quality(),
        order: checks.order().clone(),
        left_out: left.notes(),
    }))
}

/// One more pass over a streamed file: `f` for each finite sample (that `check` keeps, when
/// given), in order.
fn each_sample(
    path: &Path,
    read: &ReadOptions,
    min_bytes: u64,
    check: Option<&ReadingCheck>,
    mut f: impl FnMut(&Sample),
) -> anyhow::Result<()> {
    let stream = open_stream(path, read, min_bytes)?
        .ok_or_else(|| anyhow!("{}: changed while it was read", path.display()))?;
    stream
        .for_each_part(|part| -> anyhow::Result<()> {
            part.samples
                .iter()
                .filter(|s| s.is_finite() && check.is_none_or(|c| c.verdict(s).is_none()))
                .for_each(&mut f);
            Ok(())
        })
        .map_err(stream_error)?;
    Ok(())
}

fn stream_error(e: StreamError<anyhow::Error>) -> anyhow::Error {
    match e {
        StreamError::Read(r) => anyhow::Error::new(r),
        StreamError::Stopped(e) => e,
    }
}
