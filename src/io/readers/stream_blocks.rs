//! Sample blocks for `map`'s bounded path, read through the one streaming reader
//! ([`super::stream`]): each step's samples handed on with their index in the whole file, the
//! refused rows kept by line up to [`BAD_ROWS_KEPT`] and counted past it. A file the stream
//! cannot take from its head (a layout only the whole file shows) is read whole and handed on
//! as one block, so a caller never has two readers to keep apart.

use super::recording::{BadRow, RateFrom, ReadError, ReadOptions, Recording};
use super::stream::{StreamError, open_stream};
use crate::sample::{Marker, Sample};
use std::path::Path;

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
    /// A digest of the rows' bytes, when they were streamed (not for a file read whole):
    /// what a second read compares to know it read the same rows.
    pub digest: Option<super::pass_check::ReadDigest>,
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
    let Some(stream) = open_stream(path, options, 1)? else {
        let whole = super::read_recording(path, options)?;
        let mut summary = summary_of(&whole);
        hand_on(&mut summary, whole, visit);
        return Ok(summary);
    };
    let info = stream.info().clone();
    let mut summary = StreamSummary {
        has_time: info.has_time,
        assumed_rate_hz: info.assumed_rate_hz,
        assumed_rate_from: info.assumed_rate_from,
        preamble_lines: info.preamble_lines,
        ..StreamSummary::default()
    };
    let done = stream.for_each_part_digested(|part| {
        hand_on(&mut summary, part, visit);
        Ok::<(), std::convert::Infallible>(())
    });
    match done {
        Ok((_, digest)) => Ok(StreamSummary {
            digest: Some(digest),
            ..summary
        }),
        Err(StreamError::Read(e)) => Err(e),
        Err(StreamError::Stopped(never)) => match never {},
    }
}

fn summary_of(whole: &Recording) -> StreamSummary {
    StreamSummary {
        has_time: whole.has_time,
        assumed_rate_hz: whole.assumed_rate_hz,
        assumed_rate_from: whole.assumed_rate_from,
        preamble_lines: whole.preamble_lines,
        ..StreamSummary::default()
    }
}

/// Hands one part on: the stream numbers its samples, markers and lines as the file's own.
fn hand_on(summary: &mut StreamSummary, part: Recording, visit: &mut dyn FnMut(SampleBlock<'_>)) {
    let first_index = summary.samples;
    summary.bad_rows_total += part.bad_rows.len();
    let room = BAD_ROWS_KEPT.saturating_sub(summary.bad_rows.len());
    summary
        .bad_rows
        .extend(part.bad_rows.iter().take(room).cloned());
    summary.samples += part.samples.len();
    if !part.samples.is_empty() || !part.markers.is_empty() {
        visit(SampleBlock {
            first_index,
            samples: &part.samples,
            markers: &part.markers,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gathered(text: &str) -> (Recording, StreamSummary) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("r.csv");
        std::fs::write(&path, text).unwrap();
        let mut rec = Recording::default();
        let summary = stream_recording(&path, &ReadOptions::default(), &mut |b| {
            assert_eq!(b.first_index, rec.samples.len());
            rec.samples.extend_from_slice(b.samples);
            rec.markers.extend_from_slice(b.markers);
        })
        .unwrap();
        (rec, summary)
    }

    #[test]
    fn blocks_give_what_the_whole_read_gives() {
        let mut text = String::from("t,x,y,z,marker\n");
        for i in 0..500 {
            let marker = if i % 100 == 0 { "strip_start" } else { "" };
            text.push_str(&format!("{},{}.5,2,3,{marker}\n", i as f64 * 0.01, i));
            if i == 250 {
                text.push_str("oops,1,2\n");
            }
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("whole.csv");
        std::fs::write(&path, &text).unwrap();
        let whole = super::super::read_recording(&path, &ReadOptions::default()).unwrap();
        let (rec, summary) = gathered(&text);
        assert_eq!(rec.samples, whole.samples);
        assert_eq!(rec.markers, whole.markers);
        assert_eq!(summary.samples, whole.samples.len());
        assert_eq!(summary.bad_rows, whole.bad_rows);
        assert_eq!(summary.bad_rows_total, 1);
    }
}
