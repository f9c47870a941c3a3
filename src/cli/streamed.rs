//! What the streamed commands (`apply`, `calibrate`, `evaluate`) share: the read-ahead that
//! parses the next step on a thread of its own while the caller works on this one, and the
//! checks a whole read makes (rows left out, time faults, units, the calibration's fit),
//! kept bounded as the parts go by.

use crate::calib::Calibration;
use crate::io::readers::{BadRow, ReadOptions, Recording, RowStream, StreamError, StreamInfo};
use crate::sample::Sample;
use anyhow::anyhow;

mod times;

/// Samples the bounded sketch of a streamed file keeps for the checks that look at the whole
/// (the typical |B| for the units, the corrected |B| against the calibration's field): evenly
/// spaced, every sample of a file of up to this many.
const SKETCH_SAMPLES: usize = 1 << 18;

/// Streams the file's steps to `on_part` with the next step read and parsed on a thread of
/// its own meanwhile, so reading, correcting, formatting and writing overlap on the cores
/// (one step in hand, one waiting: memory stays a few steps'). Stops at the first refusal.
/// Each part's samples buffer goes back to the reader once `on_part` is done with the part
/// (what it wants of the part it takes out or copies), to be parsed into again.
pub(crate) fn read_ahead(
    stream: RowStream,
    mut on_part: impl FnMut(&mut Recording) -> anyhow::Result<()>,
) -> anyhow::Result<StreamInfo> {
    std::thread::scope(|scope| {
        let (to_main, parts) = std::sync::mpsc::sync_channel::<Recording>(1);
        let (give_back, spares) = std::sync::mpsc::channel::<Vec<crate::sample::Sample>>();
        let stream = stream.reusing(spares);
        let reader = std::thread::Builder::new()
            .name("apply-reader".into())
            .spawn_scoped(scope, move || {
                stream.for_each_part(|part| to_main.send(part).map_err(|_| ()))
            })?;
        let mut refused = None;
        for mut part in parts.iter() {
            if let Err(e) = on_part(&mut part) {
                refused = Some(e);
                break;
            }
            // The reader may have finished: then the buffer is simply dropped.
            let _ = give_back.send(std::mem::take(&mut part.samples));
        }
        // The reader, told nothing more is wanted (its next send fails), stops.
        drop(parts);
        let read = match reader.join() {
            Ok(r) => r,
            Err(panic) => std::panic::resume_unwind(panic),
        };
        if let Some(e) = refused {
            return Err(e);
        }
        match read {
            Ok(info) => Ok(info),
            Err(StreamError::Read(r)) => Err(anyhow::Error::new(r)),
            Err(StreamError::Stopped(_)) => Err(anyhow!("the reading stopped early")),
        }
    })
}

/// A recording holding only what the reading notes tell (for `report_reading_notes`).
pub(crate) fn info_only(info: &StreamInfo) -> Recording {
    Recording {
        path: info.path.clone(),
        has_time: info.has_time,
        assumed_rate_hz: info.assumed_rate_hz,
        assumed_rate_from: info.assumed_rate_from,
        preamble_lines: info.preamble_lines,
        ..Recording::default()
    }
}

/// What a streamed file's checks keep as it goes by: bounded whatever its length (`evaluate`'s
/// streamed files take the same checks).
pub(crate) struct StreamChecks {
    /// An evenly spaced sketch of the samples, for the checks of the whole.
    sketch: crate::numeric::EvenSketch<Sample>,
    /// The times kept for the time check at the end (None: no time column, or the caller
    /// judges the times itself, on the samples it holds).
    times: Option<times::StreamTimes>,
    /// The rows' time order, counted as they go by (the same count a whole read makes with
    /// `TimeOrder::of`); nothing for a file without a time column.
    order: crate::io::readers::TimeOrder,
    has_time: bool,
    bad_shown: Vec<BadRow>,
    bad_total: usize,
    faults_shown: Vec<String>,
    faults_total: usize,
}

impl StreamChecks {
    pub(crate) fn new(info: &StreamInfo) -> StreamChecks {
        StreamChecks {
            sketch: crate::numeric::EvenSketch::new(SKETCH_SAMPLES),
            times: info
                .has_time
                .then(|| times::StreamTimes::new(info.path.clone())),
            order: Default::default(),
            has_time: info.has_time,
            bad_shown: Vec::new(),
            bad_total: 0,
            faults_shown: Vec::new(),
            faults_total: 0,
        }
    }

    /// As [`StreamChecks::new`], for a caller that holds every sample and its line (the
    /// joined read of `calibrate`): it judges the times on them, as a whole read does, and
    /// nothing of them is spooled here.
    pub(crate) fn times_judged_apart(info: &StreamInfo) -> StreamChecks {
        StreamChecks {
            times: None,
            ..StreamChecks::new(&StreamInfo {
                has_time: false,
                ..info.clone()
            })
        }
    }

    pub(crate) fn add(&mut self, part: &Recording) {
        self.bad_total += part.bad_rows.len();
        let room = super::common::SHOWN_BAD_ROWS.saturating_sub(self.bad_shown.len());
        self.bad_shown
            .extend(part.bad_rows.iter().take(room).cloned());
        self.sketch.offer_all(&part.samples);
        if self.has_time {
            for (k, s) in part.samples.iter().enumerate() {
                self.order.push(s.t, s.raw, part.lines.line_of(k));
            }
        }
        if let Some(t) = self.times.as_mut() {
            t.add(part);
        }
    }

    /// The time order of the rows added so far.
    pub(crate) fn order(&self) -> &crate::io::readers::TimeOrder {
        &self.order
    }

    /// Judges the times kept, by the whole file's typical step: the file has ended.
    fn finish_times(&mut self) -> anyhow::Result<()> {
        let Some(mut times) = self.times.take() else {
            return Ok(());
        };
        let (shown, total) = (&mut self.faults_shown, &mut self.faults_total);
        times.judge(|faults| {
            *total += faults.len();
            let room = super::common::SHOWN_TIME_FAULTS.saturating_sub(shown.len());
            shown.extend(faults.into_iter().take(room));
        })
    }

    /// Prints the rows left out and the time faults, as a whole read prints them.
    pub(crate) fn report(&mut self, info: &StreamInfo) -> anyhow::Result<()> {
        self.finish_times()?;
        super::common::report_bad_rows_of(&info.path, &self.bad_shown, self.bad_total);
        super::common::report_time_faults_of(&info.path, &self.faults_shown, self.faults_total);
        Ok(())
    }

    /// What a whole read would have said: the rows left out and the time faults (told when
    /// `report`), the units, and how the calibration `cal` fits; the last two judged on the
    /// sketch (a median of evenly spaced samples: exact for files of up to [`SKETCH_SAMPLES`]).
    pub(crate) fn conclude_for(
        &mut self,
        read: &ReadOptions,
        cal: &Calibration,
        info: &StreamInfo,
        report: bool,
    ) -> anyhow::Result<()> {
        if report {
            self.report(info)?;
        } else {
            // Nothing is told, but a file whose times cannot be kept is not passed over.
            self.finish_times()?;
        }
        let sketch = Recording {
            samples: self.sketch.kept().to_vec(),
            ..info_only(info)
        };
        super::common::check_units(&sketch, read, None)?;
        let warnings = super::common::calibration_fits(cal, &sketch)?;
        if report {
            for w in warnings {
                eprintln!("warning: {w}");
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info() -> StreamInfo {
        StreamInfo {
            path: "spin.csv".into(),
            has_time: true,
            assumed_rate_hz: None,
            assumed_rate_from: Default::default(),
            preamble_lines: 0,
        }
    }

    #[test]
    fn a_time_fault_at_a_seam_is_told_once_with_its_line() {
        let mut checks = StreamChecks::new(&info());
        let part = |from: usize, n: usize, jump_at: Option<usize>| {
            let mut rec = Recording::default();
            for i in from..from + n {
                let t = if Some(i) == jump_at {
                    9_999.0
                } else {
                    i as f64 * 0.01
                };
                rec.samples.push(Sample::new(t, [1.0; 3]));
                rec.lines.push(i + 2);
            }
            rec
        };
        checks.add(&part(0, 1000, None));
        // The first row of the second part jumps ahead: seen only with the rows before it.
        checks.add(&part(1000, 1000, Some(1000)));
        checks.add(&part(2000, 1000, None));
        checks.finish_times().unwrap();
        assert_eq!(checks.faults_total, 1, "{:?}", checks.faults_shown);
        assert!(
            checks.faults_shown[0].starts_with("spin.csv:1002: time 9999 s jumps ahead"),
            "{:?}",
            checks.faults_shown
        );
    }

    /// Faults on a part's last rows, or the file's, judged with the rows after them: what the
    /// whole file's check says, in the order of the lines, for every place of a kept step.
    #[test]
    fn faults_at_the_end_of_a_part_are_told_as_the_whole_check_tells_them() {
        for step_at in [990, 995, 999, 1000, 1001, 2992, 2999] {
            let times: Vec<f64> = (0..3000)
                .map(|i| i as f64 * 0.01 - if i >= step_at { 7.0 } else { 0.0 })
                .map(|t| if t > 29.9 { f64::NAN } else { t })
                .collect();
            let whole =
                crate::io::time_rows::time_faults_in(&times, 0, |i| format!("spin.csv:{}", i + 2));
            let mut checks = StreamChecks::new(&info());
            for from in (0..3000).step_by(1000) {
                let mut rec = Recording::default();
                for (i, &t) in times.iter().enumerate().skip(from).take(1000) {
                    rec.samples.push(Sample::new(t, [1.0; 3]));
                    rec.lines.push(i + 2);
                }
                checks.add(&rec);
            }
            checks.finish_times().unwrap();
            assert_eq!(checks.faults_shown, whole, "a step at {step_at}");
            assert_eq!(checks.faults_total, whole.len());
        }
    }
}
