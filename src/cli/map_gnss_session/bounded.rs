//! `map SESSION_DIR` / `grid SESSION_DIR` on a headless GNSS session too long to hold: the
//! session's samples placed by its fixes and streamed into the positioned survey's bounded
//! passes ([`crate::survey::positioned::bounded`]), so memory follows the map's area and the
//! fixes, not the recording's length (an hour at 3 kHz held is ≈ 1 GB).
//!
//! What is held: the fixes (10 Hz × 8 h is 288 k of them) and their legs — the lines come from
//! the track's turns, which the fixes alone decide ([`WalkTally`]) — one line's positions at a
//! time, and per line a few hundred of its points.
//!
//! - Pass 1 reads `samples.csv` (on a thread of its own) and walks it with [`WalkTally`]: every
//!   count the report gives (samples left out and why, dropouts, each line's cover, σ, kept
//!   and length) is **exact**, the same code as the held walk. From **bounded sketches**
//!   ([`Decimated`]: every k-th value, k doubling): the median σ of the kept samples, the
//!   lines' spacing (each line's median across the walk from its points thinned, its ends
//!   exact), the track's figures ([`TrackSketch`]: an absolute field or an anomaly, the
//!   median, the despiking's noise floor) and the samples the calibration's check looks at.
//! - Pass 2 reads the samples again (up to where pass 1 ended: a session still being written
//!   is mapped as it was) and hands the kept ones, a line at a time, to [`LinePass`]:
//!   despiked and levelled on the line held (exact per line), folded into sub-cells of half
//!   the grid's cell; the grid, targets and hull are made from the sub-cells'
//!   representatives, each target's σ from the fix at the representative nearest it.

use super::{Processed, Setup, Walked, cell_of, refuse_too_little, torn_warning};
use crate::cli::map::Args;
use crate::cli::map_bounded::BOUNDED_FROM_BYTES;
use crate::io::readers::Recording;
use crate::io::readers::pass_check::{ChangedBetweenPasses, ReadDigest};
use crate::io::session::{RowAt, SampleRows, SessionError};
use crate::sample::Sample;
use crate::survey::gnss_track::Placer;
use crate::survey::gnss_walk::{
    Kept, WalkTally, across_of, line_spacing_m, spacing_of_lines, upper_median,
};
use crate::survey::positioned::Track;
use crate::survey::positioned::bounded::{
    Decimated, LinePass, SKETCH_VALUES, TrackFigures, TrackSketch,
};
use crate::survey::process::{BaseStation, median};
use std::path::Path;
use std::sync::mpsc::sync_channel;

/// Samples in a block handed from the reading thread.
const BLOCK_SAMPLES: usize = 1 << 16;

/// Samples kept (evenly spread over the walk) for the check that the calibration fits.
const CHECK_SAMPLES: usize = 40_000;

/// Points a line's sketch keeps for the spacing (twice this at most).
const LINE_SKETCH_POINTS: usize = 256;

/// True when the session's walk is mapped in two passes: `--bounded`, or a `samples.csv` of
/// [`BOUNDED_FROM_BYTES`] or more without `--in-memory` (as a planned session chooses).
pub(super) fn wants_bounded(args: &Args) -> bool {
    if args.in_memory {
        return false;
    }
    args.bounded
        || std::fs::metadata(args.file.join(crate::io::session::SAMPLES_FILE))
            .is_ok_and(|m| m.is_file() && m.len() >= BOUNDED_FROM_BYTES)
}

/// Both passes: the walk's report figures and its points processed, thinned to sub-cells.
pub(super) fn walk(args: &Args, s: &Setup) -> anyhow::Result<Processed> {
    let value = ValueOf::new(s);
    let mut warnings = Vec::new();
    let mut first = FirstPass::new(s);
    let read = stream(&s.dir, None, &mut |block| {
        for x in block {
            first.push(x, &value);
        }
    })?;
    if read.torn {
        warnings.push(torn_warning(&s.samples_path));
    }
    if read.samples == 0 {
        anyhow::bail!("{}: no samples", s.samples_path.display());
    }
    let checks = first.checks.take();
    crate::cli::map_spin::refuse_a_spin(&s.samples_path, &checks, &s.correction, s.allow_spin)?;
    if let Some(c) = &s.cal {
        let check = Recording {
            path: s.samples_path.clone(),
            samples: checks,
            has_time: true,
            ..Recording::default()
        };
        warnings.extend(crate::cli::common::calibration_fits(c, &check)?);
    }
    let figures = first.sketch.figures();
    let diurnal = first.diurnal;
    let sigma = upper_median(first.sigma.values());
    let rough_spacing_m = first.spacing_m();
    let axis = first.axis();
    let totals = first.tally.finish();
    let mut walked = Walked {
        samples: read.samples,
        lines: totals.lines,
        left_out: totals.left_out,
        dropouts: totals.dropouts,
        mapped: totals.kept,
        median_sigma_m: sigma,
        spacing_m: rough_spacing_m,
    };
    refuse_too_little(s, &walked)?;
    let second = |cell_m: f64| -> anyhow::Result<SecondPass> {
        let mut p = SecondPass::new(s, figures, cell_m, axis);
        let again = stream(&s.dir, Some((read.start, read.end)), &mut |block| {
            for x in block {
                p.push(x, &value);
            }
        })?;
        read.agrees_with(&again, &s.samples_path)?;
        if let Some(e) = ChangedBetweenPasses::unless_counts_agree(
            &s.samples_path,
            "samples kept",
            walked.mapped.into(),
            p.kept.into(),
        ) {
            return Err(e.into());
        }
        Ok(p)
    };
    // The cell from the spacing of the lines' sketches; pass 2 measures it exactly, and in
    // the rare case the exact one makes another cell, pass 2 is made again with that.
    let rough_cell_m = cell_of(args, rough_spacing_m);
    let mut pass = second(rough_cell_m)?;
    walked.spacing_m = pass.spacing.finish();
    if cell_of(args, walked.spacing_m) != rough_cell_m {
        pass = second(cell_of(args, walked.spacing_m))?;
    }
    let b = pass.lines.finish();
    // The σ of the fix at each representative (its first point's time).
    let placer = Placer::new(&s.fixes, &s.walk.track);
    let point_sigma_m = b
        .points
        .iter()
        .map(|p| placer.at(p.t).map_or(f64::NAN, |a| a.sigma_m))
        .collect();
    let diurnal_range_nt = value.base.is_some().then_some(diurnal.1 - diurnal.0);
    let track = b.into_track(diurnal_range_nt, Vec::new());
    Ok(Processed {
        walked,
        track,
        point_sigma_m,
        warnings,
    })
}

/// A sample's time and value as the held path makes them: the corrected |B|, and the base
/// station's variation at its time (which `process_track` removes).
struct ValueOf<'a> {
    correction: crate::calib::Correction,
    base: Option<(&'a BaseStation, f64)>,
}

impl<'a> ValueOf<'a> {
    fn new(s: &'a Setup) -> Self {
        ValueOf {
            correction: s.correction,
            base: s
                .base
                .as_ref()
                .filter(|b| !b.is_empty())
                .map(|b| (b, median(&b.total_nt))),
        }
    }

    /// The time, the value the walk is placed with (the corrected |B|) and the variation.
    fn of(&self, s: &Sample) -> (f64, f64, f64) {
        let v = crate::sample::norm3(self.correction.apply(s.raw));
        let d = self.base.map_or(0.0, |(b, med)| b.variation_at(s.t, med));
        (s.t, v, d)
    }
}

/// Pass 1: the walk tallied, and the sketches of what needs the whole of it.
struct FirstPass<'a> {
    tally: WalkTally<'a>,
    sketch: TrackSketch,
    sigma: Decimated,
    /// The base station's variation at the kept samples, least and most, nT.
    diurnal: (f64, f64),
    lines: Vec<LineSketch>,
    /// Every k-th sample of the walk for the calibration's check, k doubling past twice
    /// [`CHECK_SAMPLES`], so the kept ones span the whole walk.
    checks: crate::numeric::EvenSketch<Sample>,
    origin: (f64, f64),
}

/// A kept line's points for its spacing: its ends exact, its points between thinned.
struct LineSketch {
    xs: Decimated,
    ys: Decimated,
    last: (f64, f64),
    count: usize,
}

impl<'a> FirstPass<'a> {
    fn new(s: &'a Setup) -> Self {
        FirstPass {
            tally: WalkTally::new(&s.fixes, &s.walk),
            sketch: TrackSketch::default(),
            sigma: Decimated::new(SKETCH_VALUES),
            diurnal: (f64::INFINITY, f64::NEG_INFINITY),
            lines: Vec::new(),
            checks: crate::numeric::EvenSketch::new(2 * CHECK_SAMPLES),
            origin: (s.frame.origin_e_m, s.frame.origin_n_m),
        }
    }

    fn push(&mut self, x: &Sample, value: &ValueOf<'_>) {
        self.checks.offer(*x);
        // The walk is placed by the value before the base station's variation, as the held
        // walk is; the figures are of the value after it, as `process_track` takes them.
        let (t, v, d) = value.of(x);
        let Some(k) = self.tally.push(t, v) else {
            return;
        };
        self.sigma.push(k.sigma_m);
        self.diurnal = (self.diurnal.0.min(d), self.diurnal.1.max(d));
        self.sketch
            .push(k.x_m + self.origin.0, k.y_m + self.origin.1, v - d);
        if self.lines.len() <= k.line as usize {
            self.lines.push(LineSketch {
                xs: Decimated::new(LINE_SKETCH_POINTS),
                ys: Decimated::new(LINE_SKETCH_POINTS),
                last: (k.x_m, k.y_m),
                count: 0,
            });
        }
        if let Some(l) = self.lines.last_mut() {
            l.xs.push(k.x_m);
            l.ys.push(k.y_m);
            l.last = (k.x_m, k.y_m);
            l.count += 1;
        }
    }

    /// The walk's main axis, exactly as [`line_spacing_m`] finds it from the kept lines' ends
    /// (a line of one point has none).
    fn axis(&self) -> [f64; 2] {
        let (mut xs, mut ys, mut spans) = (Vec::new(), Vec::new(), Vec::new());
        for l in &self.lines {
            let a = xs.len();
            let first = (l.xs.values()[0], l.ys.values()[0]);
            xs.push(first.0);
            ys.push(first.1);
            if l.count > 1 {
                xs.push(l.last.0);
                ys.push(l.last.1);
            }
            spans.push((a, xs.len()));
        }
        crate::survey::lines::main_axis(&xs, &ys, &spans)
    }

    /// The lines' spacing from their sketches (each line's first point, its thinned points and
    /// its last: the main axis from the exact ends, each line's median across from the rest).
    fn spacing_m(&self) -> f64 {
        let mut t = Track::default();
        for (k, l) in self.lines.iter().enumerate() {
            let xs = l.xs.values().iter().chain([&l.last.0]);
            let ys = l.ys.values().iter().chain([&l.last.1]);
            for (&x, &y) in xs.zip(ys) {
                t.x_m.push(x);
                t.y_m.push(y);
                t.line.push(k as u32);
            }
        }
        line_spacing_m(&t)
    }
}

/// Pass 2: the kept samples, a line at a time, into the positioned survey's line pass, and
/// each line's position across the walk measured exactly on the line held.
struct SecondPass<'a> {
    tally: WalkTally<'a>,
    lines: LinePass,
    spacing: SpacingPass,
    origin: (f64, f64),
    kept: usize,
}

impl<'a> SecondPass<'a> {
    fn new(s: &'a Setup, figures: TrackFigures, cell_m: f64, axis: [f64; 2]) -> Self {
        SecondPass {
            tally: WalkTally::new(&s.fixes, &s.walk),
            lines: LinePass::new(
                s.processing,
                figures,
                true,
                crate::survey::positioned::grid_sub_cell_m(cell_m),
            ),
            spacing: SpacingPass {
                axis,
                line: None,
                across: Vec::new(),
                medians: Vec::new(),
            },
            origin: (s.frame.origin_e_m, s.frame.origin_n_m),
            kept: 0,
        }
    }

    fn push(&mut self, x: &Sample, value: &ValueOf<'_>) {
        let (t, v, d) = value.of(x);
        let Some(k) = self.tally.push(t, v) else {
            return;
        };
        self.kept += 1;
        self.spacing.push(&k);
        let (e0, n0) = self.origin;
        self.lines
            .push_on_line(k.x_m + e0, k.y_m + n0, v - d, t, k.line);
    }
}

/// Each kept line's median position across the main axis, from the line held (exact: what
/// [`line_spacing_m`] computes over the whole track).
struct SpacingPass {
    axis: [f64; 2],
    line: Option<u32>,
    across: Vec<f64>,
    medians: Vec<f64>,
}

impl SpacingPass {
    fn push(&mut self, k: &Kept) {
        if self.line.is_some_and(|l| l != k.line) {
            self.end_line();
        }
        self.line = Some(k.line);
        self.across.push(across_of(k.x_m, k.y_m, self.axis));
    }

    fn end_line(&mut self) {
        if !self.across.is_empty() {
            self.medians
                .push(crate::numeric::robust::median(&self.across));
        }
        self.across.clear();
    }

    /// The lines' spacing, m.
    fn finish(&mut self) -> f64 {
        self.end_line();
        spacing_of_lines(std::mem::take(&mut self.medians))
    }
}

/// One pass over `samples.csv`: where its rows began and ended, how many, whether its last
/// line was torn, and the rows' digest.
struct Read {
    start: RowAt,
    end: RowAt,
    samples: usize,
    torn: bool,
    digest: ReadDigest,
}

impl Read {
    /// Refuses a second pass over the first's stretch (`self`) that read other rows: the file
    /// was written over between the passes (rows appended since are not read).
    fn agrees_with(&self, again: &Read, path: &Path) -> Result<(), ChangedBetweenPasses> {
        match ChangedBetweenPasses::unless_agree(path, &self.digest, &again.digest) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

/// Reads the session's samples on a thread of its own, in blocks, from its first row (or from
/// `range`'s start up to its end's offset: an earlier pass's) and hands each block to `visit`.
fn stream(
    dir: &Path,
    range: Option<(RowAt, RowAt)>,
    visit: &mut dyn FnMut(&[Sample]),
) -> anyhow::Result<Read> {
    std::thread::scope(|scope| {
        let (to, blocks) = sync_channel::<Vec<Sample>>(2);
        let reader = scope.spawn(move || -> Result<Read, SessionError> {
            let mut rows = match range {
                None => SampleRows::open(dir)?,
                Some((start, end)) => SampleRows::at(dir, start, end.offset)?,
            };
            let start = rows.position();
            let mut block = Vec::with_capacity(BLOCK_SAMPLES);
            let mut samples = 0;
            for s in rows.by_ref() {
                block.push(s?);
                if block.len() == BLOCK_SAMPLES {
                    samples += block.len();
                    let full = std::mem::replace(&mut block, Vec::with_capacity(BLOCK_SAMPLES));
                    if to.send(full).is_err() {
                        break;
                    }
                }
            }
            samples += block.len();
            if !block.is_empty() {
                let _ = to.send(block);
            }
            Ok(Read {
                start,
                end: rows.position(),
                samples,
                torn: rows.torn_tail(),
                digest: rows.digest(),
            })
        });
        for b in blocks {
            visit(&b);
        }
        let read = reader
            .join()
            .map_err(|_| anyhow::anyhow!("the thread reading the session's samples failed"))??;
        Ok(read)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::session::SAMPLES_FILE;

    /// Seen: a `samples.csv` written over in place between the passes (as many rows, as long,
    /// other values) kept as many samples and was mapped from two files. Pass 2 reads pass
    /// 1's stretch and must read the same rows (appended ones are a recording going on).
    #[test]
    fn a_second_pass_over_rows_rewritten_in_place_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        use crate::io::readers::pass_check::fixtures::{append, still_rows};
        let rows = |x: u32| still_rows(100_000, x);
        let path = dir.path().join(SAMPLES_FILE);
        std::fs::write(&path, rows(1)).unwrap();
        let first = stream(dir.path(), None, &mut |_| {}).unwrap();
        assert_eq!(first.samples, 100_000);
        append(&path, b"1000,1,0,45000\n");
        let range = Some((first.start, first.end));
        let again = stream(dir.path(), range, &mut |_| {}).unwrap();
        assert_eq!(again.samples, 100_000);
        first.agrees_with(&again, &path).expect("the same rows");
        std::fs::write(&path, rows(2)).unwrap();
        let again = stream(dir.path(), range, &mut |_| {}).unwrap();
        let e = first.agrees_with(&again, &path).unwrap_err().to_string();
        assert!(
            e.contains("samples.csv: the file changed between the map's two reads"),
            "{e}"
        );
    }
}
