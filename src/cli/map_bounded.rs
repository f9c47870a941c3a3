//! `fluxmap map` in bounded memory: the recording is read once, a block at a time
//! ([`crate::io::readers::stream_recording`]), and mapped by [`crate::survey::bounded`]: pass 1
//! segments a 100 Hz sketch of the walk, pass 2 holds one strip's samples at a time. Memory
//! follows the map's area and one strip, not the recording's length.
//!
//! Pass 2 goes over a compact copy pass 1 wrote of what it needs (a sample's time and corrected
//! |B|, 16 bytes against the CSV's ≈ 70, in an unnamed temporary file the system removes
//! however the run ends: in `$TMPDIR`, or beside the recording when `$TMPDIR` is in memory),
//! not over the CSV again: parsing the text was two thirds of the
//! time. Where that copy cannot be made (no room in the temporary directory), pass 2 reads
//! the recording again, as before; the map is the same either way.
//!
//! A recording whose times need settling (a wild stamp, a clock step: see
//! [`crate::io::time_rows`]) is handed back to the in-memory path, which settles them by line.

use super::map::{Args, UNCALIBRATED_WARNING, emit, map_options, plan_from};
use crate::calib::{Calibration, Correction};
use crate::io::readers::pass_check::{ChangedBetweenPasses, FileStamp, PassStamps, ReadDigest};
use crate::io::readers::{
    ReadOptions, Recording, SampleBlock, StreamSummary, can_stream, stream_recording,
};
use crate::sample::Sample;
use crate::survey::bounded::{SegmentSketch, StripPass};
use crate::survey::segment::Segmentation;
use crate::survey::targets::TargetOptions;
use spill::{Spill, replay};
use stages::Stages;

mod gnss;
pub mod session;
mod spill;
mod stages;

/// Files from this size on are mapped in bounded memory unless `--in-memory` (below it the
/// whole recording takes less than ≈ 100 MB).
pub const BOUNDED_FROM_BYTES: u64 = 64 << 20;

/// Samples kept (evenly spread over the walk) for the checks that look at the field's size:
/// the units and whether the calibration fits.
const CHECK_SAMPLES: usize = 40_000;

/// What the bounded path takes from the command beside its arguments.
pub struct Inputs<'a> {
    pub read: &'a ReadOptions,
    pub correction: &'a Correction,
    pub calibration: Option<&'a Calibration>,
    pub base: Option<&'a super::map_base::Base>,
    pub default_rate_hz: Option<f64>,
    pub targets: TargetOptions,
}

/// True when `map` should take the bounded path for this input.
pub fn wants_bounded(args: &Args) -> bool {
    if args.in_memory || !can_stream(&args.file) {
        return false;
    }
    args.bounded || std::fs::metadata(&args.file).is_ok_and(|m| m.len() >= BOUNDED_FROM_BYTES)
}

/// Maps `args.file` in two passes. `Ok(false)`: the times need settling; map it in memory.
pub fn run(args: &Args, i: &Inputs<'_>) -> anyhow::Result<bool> {
    let source = FileSource {
        args,
        read: i.read,
        first: std::cell::Cell::new(None),
    };
    two_passes(args, i, &source)
}

/// Where the two passes read the samples: a recording file, or a session's walk.
pub(super) trait Source {
    /// One pass over the samples, in order, a block at a time (the same samples each pass).
    fn pass(&self, visit: &mut dyn FnMut(SampleBlock<'_>)) -> anyhow::Result<StreamSummary>;
    /// True for a recording read with the readers' checks: its units are checked, its times
    /// must run as the bounded path needs (else it is settled in memory). A session's samples
    /// are raw nT and mapped as their times stand, as the in-memory session map maps them.
    fn is_recording(&self) -> bool;
    /// The file the passes read (named when it changed between them).
    fn file(&self) -> std::path::PathBuf;
}

/// A recording file, read with [`stream_recording`].
struct FileSource<'a> {
    args: &'a Args,
    read: &'a ReadOptions,
    /// What the first pass saw of the file: a second one (no room for the copy) must read
    /// the same file, unchanged.
    first: std::cell::Cell<Option<FirstRead>>,
}

/// The file as the first pass found it: its stamps about the pass, and its rows' digest
/// (a file the readers take whole has none: its stamps alone tell).
#[derive(Clone, Copy, Debug)]
struct FirstRead {
    stamps: PassStamps,
    digest: Option<ReadDigest>,
}

impl Source for FileSource<'_> {
    fn pass(&self, visit: &mut dyn FnMut(SampleBlock<'_>)) -> anyhow::Result<StreamSummary> {
        let path = &self.args.file;
        let Some(first) = self.first.get() else {
            let before = FileStamp::of(path)
                .map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", path.display()))?;
            let summary = stream_recording(path, self.read, visit)?;
            self.first.set(Some(FirstRead {
                stamps: PassStamps::first(path, before)?,
                digest: summary.digest,
            }));
            return Ok(summary);
        };
        first.stamps.check(path)?;
        let summary = stream_recording(path, self.read, visit)?;
        first.stamps.check(path)?;
        if let (Some(a), Some(b)) = (&first.digest, &summary.digest)
            && let Some(e) = ChangedBetweenPasses::unless_agree(path, a, b)
        {
            return Err(e.into());
        }
        Ok(summary)
    }
    fn is_recording(&self) -> bool {
        true
    }
    fn file(&self) -> std::path::PathBuf {
        self.args.file.clone()
    }
}

/// Both passes over `source`. `Ok(false)`: the times need settling; map it in memory.
pub(super) fn two_passes(args: &Args, i: &Inputs<'_>, source: &dyn Source) -> anyhow::Result<bool> {
    let mut stages = Stages::from_env();
    let mut first = FirstPass::new(args.input.rate, i.default_rate_hz, *i.correction);
    first.checks_times = source.is_recording();
    let mut spill = Spill::create(*i.correction, &args.file);
    let mut coverage = i
        .base
        .map(|b| crate::survey::base_check::BaseCoverage::new(&b.station));
    let summary = source.pass(&mut |b| {
        first.push(b);
        if let Some(c) = &mut coverage {
            b.samples.iter().for_each(|s| c.push(s.t));
        }
        if let Some(s) = &mut spill {
            s.push(b.samples);
        }
    })?;
    stages.end("pass 1 (read, sketch, copy)");
    let mut unsettled = first.judge.as_ref().and_then(|j| j.unsettled.clone());
    let copy = spill.and_then(Spill::finish);
    if first.checks_times
        && unsettled.is_none()
        && let Some(judge) = first.judge.as_ref().filter(|j| j.may_be_too_lenient())
    {
        unsettled = match &copy {
            Some(file) => judged_by_the_whole_step(file, summary.samples, judge),
            // No copy to read the times back from: the in-memory path judges them.
            None => Some(
                "its time step changes after its first block (no room for the copy that would judge it)"
                    .into(),
            ),
        };
        stages.end("times judged by the whole file's step");
    }
    if let Some(why) = &unsettled {
        eprintln!(
            "note: {}: {why}: the times need settling, so the recording is read whole",
            args.file.display()
        );
        return Ok(false);
    }
    let check = Recording {
        path: args.file.clone(),
        samples: first.kept.take(),
        bad_rows: summary.bad_rows.clone(),
        has_time: summary.has_time,
        assumed_rate_hz: summary.assumed_rate_hz,
        assumed_rate_from: summary.assumed_rate_from,
        preamble_lines: summary.preamble_lines,
        ..Recording::default()
    };
    if source.is_recording() {
        super::common::report_reading_notes(&check, i.read);
        super::common::report_bad_rows(&check);
        super::common::check_units(&check, i.read, None)?;
    }
    super::map_spin::refuse_a_spin(&args.file, &check.samples, i.correction, args.allow_spin)?;
    let mut warnings = Vec::new();
    if args.input.rate.is_none() {
        let dt_s = first.step_s.unwrap_or(f64::NAN);
        warnings.extend(super::map_checks::slow_samples(
            &args.file, dt_s, args.speed,
        ));
    }
    if let (Some(b), Some(c)) = (i.base, &coverage) {
        warnings.extend(b.notes.iter().cloned());
        warnings.extend(b.verdict(c)?);
    }
    if let Some(c) = i.calibration {
        warnings.extend(super::common::calibration_fits(c, &check)?);
    }
    if args.uncalibrated {
        warnings.push(UNCALIBRATED_WARNING.into());
    }
    let rate_hz = args.input.rate.unwrap_or(first.rate_hz());
    let plan = plan_from(args, rate_hz)?;
    plan.validate().map_err(|e| anyhow::anyhow!("{e}"))?;
    let options = map_options(args, plan, i.targets);
    let seg: Segmentation = first
        .sketch
        .take()
        .unwrap_or_else(|| SegmentSketch::new(*i.correction, rate_hz))
        .segment(&options);
    stages.end("segment the sketch");
    let mut pass = StripPass::new(&options, *i.correction, i.base.map(|b| &b.station), &seg);
    match copy {
        Some(file) => replay(&file, &mut pass).map_err(|e| {
            anyhow::anyhow!("reading back the samples' copy in the temporary directory: {e}")
        })?,
        None => {
            // The samples again, as pass 1 counted them: a file cut short or grown between
            // the passes would be binned into strips found on other samples.
            let again = source.pass(&mut |b| pass.push(b.samples))?;
            if let Some(e) = ChangedBetweenPasses::unless_counts_agree(
                &source.file(),
                "samples",
                summary.samples.into(),
                again.samples.into(),
            ) {
                return Err(e.into());
            }
        }
    }
    stages.end("pass 2 (strips binned)");
    let (map, gnss) = gnss::finish(args, pass, seg, &options)?;
    stages.end("level, grid, targets");
    emit(
        args,
        &map,
        summary.samples,
        summary.bad_rows_total,
        warnings,
        gnss,
    )?;
    stages.end("exports and report");
    Ok(true)
}

/// Pass 1: the sketch for segmentation, the samples kept for the checks, and whether the times
/// run as the bounded path needs (finite, forward, no jumps).
struct FirstPass {
    flag_rate_hz: Option<f64>,
    default_rate_hz: Option<f64>,
    correction: Correction,
    sketch: Option<SegmentSketch>,
    /// The typical step, from the first block, s.
    step_s: Option<f64>,
    /// The times judged as they go by, by the first block's step (see [`TimeJudge`]).
    judge: Option<TimeJudge>,
    /// Whether the times are judged (a recording's, not a session's).
    checks_times: bool,
    /// Samples kept for the checks, evenly over the walk.
    kept: crate::numeric::EvenSketch<Sample>,
}

impl FirstPass {
    fn new(
        flag_rate_hz: Option<f64>,
        default_rate_hz: Option<f64>,
        correction: Correction,
    ) -> Self {
        FirstPass {
            flag_rate_hz,
            default_rate_hz,
            correction,
            sketch: None,
            step_s: None,
            judge: None,
            checks_times: true,
            kept: crate::numeric::EvenSketch::new(2 * CHECK_SAMPLES),
        }
    }

    /// The rate: `--rate`, else the first block's median spacing, else the profile's, else 1 Hz.
    fn rate_hz(&self) -> f64 {
        self.flag_rate_hz
            .or(self.step_s.filter(|s| *s > 0.0).map(|s| 1.0 / s))
            .or(self.default_rate_hz)
            .unwrap_or(1.0)
    }

    fn push(&mut self, b: SampleBlock<'_>) {
        if b.samples.is_empty() {
            // Markers alone (a session's, handed on at its end).
            if let Some(s) = &mut self.sketch {
                s.push(&[], b.markers);
            }
            return;
        }
        if self.step_s.is_none() {
            let times: Vec<f64> = b.samples.iter().map(|s| s.t).collect();
            let dt = crate::calib::quality::median_spacing_s(&times);
            let step_s = if dt.is_finite() && dt > 0.0 { dt } else { 0.0 };
            self.step_s = Some(step_s);
            self.judge = Some(TimeJudge::new(step_s));
            self.sketch = Some(SegmentSketch::new(self.correction, self.rate_hz()));
        }
        if self.checks_times
            && let Some(judge) = &mut self.judge
        {
            judge.judge(b.samples.iter().map(|s| s.t));
        }
        self.keep_for_checks(b.samples);
        if let Some(s) = &mut self.sketch {
            s.push(b.samples, b.markers);
        }
    }

    /// Every k-th sample of the recording (counted across blocks, so the kept ones do not
    /// depend on where the blocks start); past twice [`CHECK_SAMPLES`] k doubles, so the kept
    /// ones keep spanning the whole walk.
    fn keep_for_checks(&mut self, samples: &[Sample]) {
        self.kept.offer_all(samples);
    }
}

/// A step counts as shorter than another when it is by more than this share of it: far more
/// than the differences of two times leave (a time of 10⁴ s is exact to ≈ 2e-12 s, a step of
/// 1/3000 s then to ≈ 1e-8 of itself), far less than any change of rate.
const SHORTER_STEP: f64 = 1e-6;

/// The times of a recording as the bounded path needs them (finite, forward, no jumps), judged
/// as they go by with a typical step given: it notes the first time the in-memory path would
/// settle (`survey::times`: not finite, behind the one before by more than a step, or ahead by
/// more than its jump). It also counts the steps shorter than the step it judges by: the
/// in-memory path judges by the whole file's typical step, which pass 1 knows only at the end,
/// so where many steps are shorter than the first block's, the file may be judged too
/// leniently and is judged again by the whole file's step ([`judged_by_the_whole_step`]).
#[derive(Clone, Debug)]
struct TimeJudge {
    step_s: f64,
    jump_s: f64,
    prev_t: Option<f64>,
    seen: usize,
    unsettled: Option<String>,
    steps: usize,
    steps_shorter: usize,
}

impl TimeJudge {
    fn new(step_s: f64) -> TimeJudge {
        TimeJudge {
            step_s,
            jump_s: (crate::survey::times::JUMP_STEPS * step_s)
                .max(crate::survey::times::MIN_JUMP_S),
            prev_t: None,
            seen: 0,
            unsettled: None,
            steps: 0,
            steps_shorter: 0,
        }
    }

    fn judge(&mut self, times: impl Iterator<Item = f64>) {
        if self.unsettled.is_some() {
            return;
        }
        let shorter_than_s = self.step_s * (1.0 - SHORTER_STEP);
        for t in times {
            let why = match self.prev_t {
                _ if !t.is_finite() => Some("a time that is not a number"),
                Some(p) if t < p - self.step_s => Some("a time that goes back"),
                Some(p) if t - p > self.jump_s => Some("a jump in time"),
                _ => None,
            };
            if let Some(why) = why {
                self.unsettled = Some(format!("{why} (sample {})", self.seen + 1));
                return;
            }
            if let Some(p) = self.prev_t {
                let dt = t - p;
                if dt > 0.0 {
                    self.steps += 1;
                    self.steps_shorter += usize::from(dt < shorter_than_s);
                }
            }
            self.prev_t = Some(t);
            self.seen += 1;
        }
    }

    /// True when the whole file's typical step may be shorter than the one judged by: a
    /// quarter of the steps or more are shorter. (The typical step is the median of steps taken
    /// evenly over the file, so it can be shorter only when about half of all steps are; a
    /// quarter leaves room for where the picks fall, and a regular file's steps, rounded to
    /// its times' places, are not shorter than its median at all.)
    fn may_be_too_lenient(&self) -> bool {
        4 * self.steps_shorter >= self.steps.max(1)
    }
}

/// Where pass 1 judged the times by its first block's step and the whole file's may be shorter
/// ([`TimeJudge::may_be_too_lenient`]): the copy's times read back for the whole file's typical
/// step (the in-memory path's: [`StepPicks`] over `samples`), and, when it is shorter, judged
/// again by it. `Some(why)` when the in-memory path would settle a time; `None` when the copy
/// cannot be read back (then pass 1's judgement stands, and the error comes with pass 2).
fn judged_by_the_whole_step(
    copy: &std::fs::File,
    samples: usize,
    first: &TimeJudge,
) -> Option<String> {
    let mut picks = crate::survey::times::StepPicks::new(samples);
    spill::replay_times(copy, &mut |times| times.iter().for_each(|&t| picks.push(t))).ok()?;
    let whole_step_s = picks.typical_step_s();
    if !(whole_step_s > 0.0 && whole_step_s < first.step_s * (1.0 - SHORTER_STEP)) {
        return None;
    }
    let mut judge = TimeJudge::new(whole_step_s);
    spill::replay_times(copy, &mut |times| judge.judge(times.iter().copied())).ok()?;
    judge.unsettled
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A regular recording's steps (its times' last bits aside) are not shorter than its first
    /// block's: no second look. One whose rate doubles after its head has most of its steps
    /// shorter: it is looked at again, and a stamp 1.5 short steps back is then seen.
    #[test]
    fn the_times_are_looked_at_again_only_where_the_steps_grow_shorter() {
        let regular: Vec<f64> = (0..100_000).map(|i| 10_000.0 + i as f64 / 3000.0).collect();
        let mut judge = TimeJudge::new(1.0 / 3000.0);
        judge.judge(regular.iter().copied());
        assert!(judge.unsettled.is_none());
        assert!(!judge.may_be_too_lenient(), "{judge:?}");
        let mut doubled: Vec<f64> = (0..40_000).map(|i| i as f64 / 1500.0).collect();
        let from = doubled[doubled.len() - 1];
        doubled.extend((1..=60_000).map(|i| from + i as f64 / 3000.0));
        doubled[80_000] = doubled[79_999] - 1.5 / 3000.0;
        let mut first = TimeJudge::new(1.0 / 1500.0);
        first.judge(doubled.iter().copied());
        assert!(
            first.unsettled.is_none(),
            "judged by the head's step it passes"
        );
        assert!(first.may_be_too_lenient(), "{first:?}");
        let mut whole = TimeJudge::new(crate::survey::times::typical_step_s(&doubled));
        whole.judge(doubled.iter().copied());
        assert_eq!(
            whole.unsettled.as_deref(),
            Some("a time that goes back (sample 80001)")
        );
    }

    fn first_pass_kept(samples: &[Sample], block: usize) -> Vec<Sample> {
        let mut first = FirstPass::new(Some(100.0), None, Correction::IDENTITY);
        for b in samples.chunks(block) {
            first.keep_for_checks(b);
        }
        first.kept.take()
    }

    #[test]
    fn the_samples_kept_for_the_checks_do_not_depend_on_the_blocks() {
        let samples: Vec<Sample> = (0..1_000_003)
            .map(|i| Sample::new(i as f64, [i as f64, 0.0, 0.0]))
            .collect();
        let whole = first_pass_kept(&samples, samples.len());
        assert!(whole.len() >= CHECK_SAMPLES && whole.len() < 2 * CHECK_SAMPLES);
        // Evenly spread: one every `keep_every` samples from the first on.
        let step = whole[1].t - whole[0].t;
        assert!(whole.windows(2).all(|w| w[1].t - w[0].t == step));
        for block in [1, 997, 4096, 120_000] {
            assert_eq!(first_pass_kept(&samples, block), whole, "blocks of {block}");
        }
    }

    /// A second read of a recording another file was renamed over after the first (the
    /// fallback when the copy cannot be written) is refused, not binned into the first's
    /// strips: seen as a map of 1,966,032 samples with the other survey's target. So is one
    /// written over in place, as long, with other values (seen: not caught, as it kept its
    /// inode and its row count).
    #[test]
    fn a_recording_replaced_or_rewritten_between_the_passes_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("walk.csv");
        let rows = |x: f64| -> String {
            let mut t = String::from("t,x,y,z\n");
            for i in 0..100 {
                t.push_str(&format!("{},{x},0,45000\n", i as f64 * 0.01));
            }
            t
        };
        let args = Args {
            file: path.clone(),
            ..Args::default()
        };
        let read = ReadOptions::default();
        // What tells the change: a rewrite within the clock's coarse tick of the first write
        // keeps the stamp, and the rows' digest tells it.
        let change: [(&[&str], &dyn Fn()); 2] = [
            (&["renamed over it"], &|| {
                let other = dir.path().join("other.csv");
                std::fs::write(&other, rows(2.0)).unwrap();
                std::fs::rename(&other, &path).unwrap();
            }),
            (&["in place", "read differently"], &|| {
                std::fs::write(&path, rows(2.0)).unwrap()
            }),
        ];
        for (evidence, change) in change {
            std::fs::write(&path, rows(1.0)).unwrap();
            let source = FileSource {
                args: &args,
                read: &read,
                first: std::cell::Cell::new(None),
            };
            let first = source.pass(&mut |_| {}).expect("the first pass");
            assert_eq!(first.samples, 100);
            // The same file read again is fine.
            source.pass(&mut |_| {}).expect("the same file again");
            change();
            let e = source.pass(&mut |_| {}).unwrap_err().to_string();
            assert!(
                e.contains("walk.csv") && e.contains("changed between the map's two reads"),
                "{e}"
            );
            assert!(evidence.iter().any(|w| e.contains(w)), "{e}");
        }
    }
}
