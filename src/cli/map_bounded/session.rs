//! `map SESSION_DIR` / `grid SESSION_DIR` in bounded memory: the session's walk streamed from
//! its `samples.csv` (parsed on a thread of its own) into the same two passes as a recording
//! file ([`super::two_passes`]), instead of the kept strips' samples collected whole (an 8 h
//! session at 3 kHz is 86 M samples, ≈ 2.8 GB held).
//!
//! What is mapped is what the in-memory session map maps
//! ([`crate::cli::session_input::session_survey`]): the walk's samples (from its start event
//! on) inside the kept strips' windows, with `strip_start` / `strip_end` markers at each kept
//! strip's ends, and the session's plan, calibration and segmentation filling what the command
//! line left out. The markers' indices are counted as the samples go by (the in-memory path
//! finds them by a binary search of the collected times: the same for times in order).

use super::{BOUNDED_FROM_BYTES, Inputs, Source, two_passes};
use crate::cli::map::Args;
use crate::cli::session_input::{SessionSurvey, fill_map_args, is_session_dir, strip_window};
use crate::io::readers::pass_check::{ChangedBetweenPasses, ReadDigest};
use crate::io::readers::{SampleBlock, StreamSummary};
use crate::io::session::{RowAt, SAMPLES_FILE, SampleRows, SessionError, read_walk_events};
use crate::sample::{Marker, Sample};
use crate::survey::segment::SegmentMethod;
use std::path::PathBuf;
use std::sync::mpsc::{SyncSender, sync_channel};

/// Samples in a block handed from the reading thread.
const BLOCK_SAMPLES: usize = 1 << 16;

/// A session's walk as the bounded map reads it.
pub struct BoundedSession {
    dir: PathBuf,
    /// The walk's start, s: earlier samples are another walk's.
    start_t: f64,
    /// The kept strips' windows, merged where they touch, in order of time.
    windows: Vec<(f64, f64)>,
    /// The kept strips, start and end, s, in walk order.
    strips: Vec<(f64, f64)>,
    /// Half a sample at the plan's rate, s (the markers' tolerance).
    half_dt_s: f64,
    /// The stretch of `samples.csv` the first pass read, and its rows' digest: a second pass
    /// (no room for the copy) reads that stretch again (rows a recording still going appended
    /// since are not the map's) and must find the same rows.
    first: std::sync::OnceLock<WalkRead>,
}

/// Where a pass over the walk's rows began and ended, and what it read.
#[derive(Clone, Copy, Debug)]
struct WalkRead {
    from: RowAt,
    end: RowAt,
    digest: ReadDigest,
}

/// The session in `args.file` to map in bounded memory, with `args` filled from it as the
/// in-memory session map fills them; `None` when it is to be mapped in memory: `--in-memory`,
/// a `samples.csv` under [`BOUNDED_FROM_BYTES`] without `--bounded`, or a session without a
/// walk's events (the in-memory path says what is wrong, or maps it its own way). A session
/// with positions (its own `positions.csv`, or `--gnss`) is placed by them after the two
/// passes, as held ([`super::gnss`]).
pub fn prepare(args: &mut Args) -> anyhow::Result<Option<BoundedSession>> {
    if args.in_memory || !is_session_dir(&args.file) {
        return Ok(None);
    }
    let large = std::fs::metadata(args.file.join(SAMPLES_FILE))
        .is_ok_and(|m| m.len() >= BOUNDED_FROM_BYTES);
    if !(args.bounded || large) {
        return Ok(None);
    }
    let Ok(w) = read_walk_events(&args.file) else {
        return Ok(None);
    };
    if w.strips.is_empty() {
        return Ok(None);
    }
    let survey = SessionSurvey {
        plan: w.plan.clone(),
        segmentation: if w.strips_exact {
            SegmentMethod::Markers
        } else {
            w.segmentation
        },
        calibration: w.calibration.clone().map(PathBuf::from),
        samples: Vec::new(),
        markers: Vec::new(),
    };
    fill_map_args(args, &survey);
    let windows = merged(
        w.strips
            .iter()
            .map(|&(a, b)| strip_window(a, b, &w.strip_times))
            .collect(),
    );
    let rate_hz = w.plan.rate_hz;
    Ok(Some(BoundedSession {
        dir: args.file.clone(),
        start_t: w.start_t,
        windows,
        strips: w.strips,
        half_dt_s: if rate_hz > 0.0 { 0.5 / rate_hz } else { 0.0 },
        first: std::sync::OnceLock::new(),
    }))
}

/// Maps the session in two passes (its times are mapped as they stand: never handed back).
pub fn run(args: &Args, i: &Inputs<'_>, s: &BoundedSession) -> anyhow::Result<()> {
    two_passes(args, i, s)?;
    Ok(())
}

/// Closed intervals merged where they overlap or touch, sorted: a time is in one of them
/// exactly when it is in one of the originals.
fn merged(mut w: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    w.retain(|(a, b)| a <= b);
    w.sort_by(|p, q| p.0.total_cmp(&q.0));
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(w.len());
    for (a, b) in w {
        match out.last_mut() {
            Some(last) if a <= last.1 => last.1 = last.1.max(b),
            _ => out.push((a, b)),
        }
    }
    out
}

impl BoundedSession {
    fn in_window(&self, t: f64) -> bool {
        let k = self.windows.partition_point(|w| w.0 <= t);
        k > 0 && t <= self.windows[k - 1].1
    }

    /// The reading thread: the walk's samples in the windows, in blocks; the markers at the
    /// end, and what the pass read (the whole file for the first, the first's stretch after).
    fn read_walk(
        &self,
        to: &SyncSender<Vec<Sample>>,
    ) -> Result<(Vec<Marker>, WalkRead), SessionError> {
        let mut marks = MarkerCount::new(&self.strips, self.half_dt_s);
        let mut block = Vec::with_capacity(BLOCK_SAMPLES);
        let mut rows = match self.first.get() {
            None => SampleRows::open(&self.dir)?,
            Some(first) => SampleRows::at(&self.dir, first.from, first.end.offset)?,
        };
        let from = rows.position();
        for s in rows.by_ref() {
            let s = s?;
            if !(s.t >= self.start_t && self.in_window(s.t)) {
                continue;
            }
            marks.see(s.t);
            block.push(s);
            if block.len() == BLOCK_SAMPLES {
                let full = std::mem::replace(&mut block, Vec::with_capacity(BLOCK_SAMPLES));
                if to.send(full).is_err() {
                    break;
                }
            }
        }
        if !block.is_empty() {
            let _ = to.send(block);
        }
        let read = WalkRead {
            from,
            end: rows.position(),
            digest: rows.digest(),
        };
        Ok((marks.finish(&self.strips), read))
    }
}

impl Source for BoundedSession {
    fn pass(&self, visit: &mut dyn FnMut(SampleBlock<'_>)) -> anyhow::Result<StreamSummary> {
        std::thread::scope(|scope| {
            let (to, blocks) = sync_channel::<Vec<Sample>>(2);
            let reader = scope.spawn(move || self.read_walk(&to));
            let mut at = 0;
            for b in blocks {
                visit(SampleBlock {
                    first_index: at,
                    samples: &b,
                    markers: &[],
                });
                at += b.len();
            }
            let (markers, read) = reader.join().map_err(|_| {
                anyhow::anyhow!("the thread reading the session's samples failed")
            })??;
            match self.first.get() {
                None => {
                    let _ = self.first.set(read);
                }
                Some(first) => {
                    let path = self.file();
                    if let Some(e) =
                        ChangedBetweenPasses::unless_agree(&path, &first.digest, &read.digest)
                    {
                        return Err(e.into());
                    }
                }
            }
            visit(SampleBlock {
                first_index: at,
                samples: &[],
                markers: &markers,
            });
            Ok(StreamSummary {
                samples: at,
                has_time: true,
                ..StreamSummary::default()
            })
        })
    }

    fn is_recording(&self) -> bool {
        false
    }
    fn file(&self) -> PathBuf {
        self.dir.join(SAMPLES_FILE)
    }
}

/// Counts, as the samples go by in time order, how many came before each kept strip's start
/// (less half a sample) and how many up to its end (plus half a sample): the indices the
/// in-memory path's `strip_start` / `strip_end` markers get.
struct MarkerCount {
    /// (threshold, strip) sorted by threshold: a start is passed by a time at or after it.
    starts: Vec<(f64, usize)>,
    /// An end is passed by a time after it.
    ends: Vec<(f64, usize)>,
    next_start: usize,
    next_end: usize,
    first: Vec<Option<usize>>,
    past_last: Vec<Option<usize>>,
    seen: usize,
}

impl MarkerCount {
    fn new(strips: &[(f64, f64)], half_dt_s: f64) -> Self {
        let sorted = |f: &dyn Fn(&(f64, f64)) -> f64| {
            let mut v: Vec<(f64, usize)> = strips.iter().map(f).zip(0..).collect();
            v.sort_by(|p, q| p.0.total_cmp(&q.0));
            v
        };
        MarkerCount {
            starts: sorted(&|s| s.0 - half_dt_s),
            ends: sorted(&|s| s.1 + half_dt_s),
            next_start: 0,
            next_end: 0,
            first: vec![None; strips.len()],
            past_last: vec![None; strips.len()],
            seen: 0,
        }
    }

    fn see(&mut self, t: f64) {
        while let Some(&(th, k)) = self.starts.get(self.next_start)
            && t >= th
        {
            self.first[k] = Some(self.seen);
            self.next_start += 1;
        }
        while let Some(&(th, k)) = self.ends.get(self.next_end)
            && t > th
        {
            self.past_last[k] = Some(self.seen);
            self.next_end += 1;
        }
        self.seen += 1;
    }

    fn finish(self, strips: &[(f64, f64)]) -> Vec<Marker> {
        let n = self.seen;
        let mut markers = Vec::with_capacity(2 * strips.len());
        for (k, &(a, b)) in strips.iter().enumerate() {
            let first = self.first[k].unwrap_or(n);
            let past_last = self.past_last[k].unwrap_or(n);
            for (t, index, label) in [(a, first, "strip_start"), (b, past_last, "strip_end")] {
                markers.push(Marker {
                    t,
                    index,
                    label: label.into(),
                });
            }
        }
        markers
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Seen: a `samples.csv` written over in place between the passes (as many rows, as
    /// long, other values) was binned into the strips the first pass found. The second pass
    /// (the fallback when no copy can be made) reads the first's stretch and must read the
    /// same rows; rows appended meanwhile (a recording still going) are not read.
    #[test]
    fn a_second_pass_over_rows_rewritten_in_place_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        use crate::io::readers::pass_check::fixtures::{append, still_rows};
        let rows = |x: u32| still_rows(1000, x);
        let path = dir.path().join(SAMPLES_FILE);
        std::fs::write(&path, rows(1)).unwrap();
        let s = BoundedSession {
            dir: dir.path().to_path_buf(),
            start_t: 0.0,
            windows: vec![(0.0, 100.0)],
            strips: vec![(1.0, 5.0)],
            half_dt_s: 0.005,
            first: std::sync::OnceLock::new(),
        };
        let count = |s: &BoundedSession| s.pass(&mut |_| {}).map(|r| r.samples);
        assert_eq!(count(&s).unwrap(), 1000);
        // Rows appended since the first pass are not the map's.
        append(&path, b"10,1,0,45000\n");
        assert_eq!(count(&s).unwrap(), 1000);
        std::fs::write(&path, rows(2)).unwrap();
        let e = count(&s).unwrap_err().to_string();
        assert!(
            e.contains("samples.csv: the file changed between the map's two reads")
                && e.contains("read differently"),
            "{e}"
        );
    }

    #[test]
    fn windows_merged_hold_the_same_times() {
        let w = vec![(5.0, 7.0), (0.0, 2.0), (2.0, 3.0), (6.0, 6.5), (9.0, 8.0)];
        assert_eq!(merged(w), [(0.0, 3.0), (5.0, 7.0)]);
    }

    #[test]
    fn markers_counted_in_passing_are_the_binary_search_s() {
        let times: Vec<f64> = (0..1000).map(|i| i as f64 * 0.01).collect();
        let strips = [(0.5, 2.0), (3.0, 4.505), (9.0, 20.0), (-1.0, 0.0)];
        let half = 0.005;
        let mut m = MarkerCount::new(&strips, half);
        for &t in &times {
            m.see(t);
        }
        let got = m.finish(&strips);
        for (k, &(a, b)) in strips.iter().enumerate() {
            let first = times.partition_point(|&t| t < a - half);
            let past = times.partition_point(|&t| t <= b + half);
            assert_eq!(got[2 * k].index, first, "strip {k} start");
            assert_eq!(got[2 * k + 1].index, past, "strip {k} end");
        }
    }
}
