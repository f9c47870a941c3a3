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
use crate::io::readers::{SampleBlock, StreamSummary};
use crate::io::session::{SAMPLES_FILE, SampleRows, SessionError, read_walk_events};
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

    /// The reading thread: the walk's samples in the windows, in blocks; the markers at the end.
    fn read_walk(&self, to: &SyncSender<Vec<Sample>>) -> Result<Vec<Marker>, SessionError> {
        let mut marks = MarkerCount::new(&self.strips, self.half_dt_s);
        let mut block = Vec::with_capacity(BLOCK_SAMPLES);
        for s in SampleRows::open(&self.dir)? {
            let s = s?;
            if !(s.t >= self.start_t && self.in_window(s.t)) {
                continue;
            }
            marks.see(s.t);
            block.push(s);
            if block.len() == BLOCK_SAMPLES {
                let full = std::mem::replace(&mut block, Vec::with_capacity(BLOCK_SAMPLES));
                if to.send(full).is_err() {
                    return Ok(Vec::new());
                }
            }
        }
        if !block.is_empty() {
            let _ = to.send(block);
        }
        Ok(marks.finish(&self.strips))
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
            let markers = reader.join().map_err(|_| {
                anyhow::anyhow!("the thread reading the session's samples failed")
            })??;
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
