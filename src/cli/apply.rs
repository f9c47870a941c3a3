//! `fluxmap apply`: corrected `t,x,y,z,total` (nT) of a recording, with `total_avg` when asked.
//!
//! The rows stream through: a large file is read step by step (`io::readers::open_stream`,
//! the next step read ahead on a thread of its own), each step's rows corrected, checked and
//! formatted on the cores and written on by the output's own writer thread in large chunks
//! that bypass the page cache (`io::output::write_large_output`), so memory
//! does not grow with the file (a small file or a pipe is read whole, as before, and takes the
//! same path as one step). Numbers are written as `f64`'s `Display` writes them, the shortest
//! text that reads back to the same number (`io::decimal::push_shortest`), so the output is
//! what it always was, only faster.
//!
//! Rows are screened as `calibrate` and `evaluate` screen them (`calib::plausible`, through
//! `cli::judged`): a reading no sensor could give (saturated, a sentinel far from the rest) is
//! left out of the corrected file and named on stderr by its line, with the count; a reading
//! whose correction overflows refuses the run as before.
//!
//! A run refused part-way (a corrected value that is not finite, readings in the wrong units)
//! leaves nothing: a regular file is renamed into place only at the end (`io::output`); a
//! FIFO, a device or `-`, which cannot be taken back, is written only after a first pass over
//! the input found the whole run good.

use super::common::{InputArgs, read_calibration, read_checked};
use super::judged::LeftOutRows;
use super::streamed::{StreamChecks, info_only, read_ahead};
use crate::calib::Calibration;
use crate::calib::parallel::map_ranges;
use crate::calib::plausible::{CheckPicks, ReadingCheck};
use crate::calib::quality::window_len;
use crate::io::decimal::push_shortest;
use crate::io::readers::{ReadOptions, Recording, open_stream};
use anyhow::{anyhow, bail};
use std::collections::VecDeque;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Debug, Default, clap::Args)]
pub struct Args {
    /// The calibration profile to apply.
    #[arg(long, value_name = "CAL.toml")]
    pub calibration: PathBuf,
    /// The recording (CSV or .lvm) to correct.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Where to write the corrected CSV.
    #[arg(short, long, value_name = "OUT.csv")]
    pub output: PathBuf,
    /// Also write `total_avg`, the centred moving average of |B| over this window, s.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub window: Option<f64>,
    /// Sensor profile for units and rate of the input (default: generic).
    #[arg(long, default_value = "generic", value_name = "NAME|PATH")]
    pub sensor: String,
    #[command(flatten)]
    pub input: InputArgs,
}

/// Files at least this large are streamed; smaller ones are read whole (a few megabytes).
const STREAM_MIN_BYTES: u64 = 4 << 20;

/// The longest half-window `--window` may ask of a streamed file, rows (the rows waiting for
/// their average are held: 1 Mi rows are ~70 MB).
const MAX_HALF_WINDOW_ROWS: usize = 1 << 20;

/// Rows per core below which formatting stays on one thread.
const ROWS_PER_THREAD: usize = 16_384;

pub fn run(args: Args) -> anyhow::Result<()> {
    let sensor_file = super::common::sensor_profile_file(None, &args.sensor);
    let mut inputs: Vec<&std::path::Path> = vec![&args.file, &args.calibration];
    inputs.extend(sensor_file.as_deref());
    super::common::check_outputs(&[Some(args.output.as_path())], &inputs)?;
    if let Some(w) = args.window
        && !(w.is_finite() && w > 0.0)
    {
        bail!(
            "--window must be a positive number of seconds, got {}",
            crate::echo::Num(w)
        );
    }
    let cal = read_calibration(&args.calibration)?;
    let data = crate::io::store::DataDir::resolve(None).ok();
    let profile = super::common::sensor_profile(data.as_ref(), &args.sensor)?;
    let read = args
        .input
        .read_options_for(&profile, Some(&args.calibration))?;
    let plan = Plan {
        cal: &cal,
        window_s: args.window,
        read: &read,
        file: &args.file,
        range_nt: profile.range_nt,
    };
    let input = load(&plan)?;
    // What reaches a FIFO, a device or stdout cannot be taken back: the whole run is checked
    // first, writing nothing.
    let in_place = crate::io::output::streams_in_place(&args.output)?;
    if in_place {
        pass(&plan, &input, None, true)?;
    }
    let mut refused = None;
    let mut count = (0, 0);
    let written = crate::io::output::write_large_output(&args.output, |w| {
        match pass(&plan, &input, Some(w), !in_place) {
            Ok(n) => {
                count = n;
                Ok(())
            }
            Err(e) => match e.downcast::<std::io::Error>() {
                Ok(io) => Err(io),
                Err(e) => {
                    refused = Some(e);
                    Err(std::io::Error::other("refused"))
                }
            },
        }
    });
    if let Some(e) = refused {
        return Err(e);
    }
    written?;
    let (count, left_out) = count;
    let left = if left_out > 0 {
        format!("; {left_out} left out, no sensor gives them (named above)")
    } else {
        String::new()
    };
    eprintln!(
        "corrected {count} samples of {} into {}{left}",
        args.file.display(),
        args.output.display()
    );
    Ok(())
}

/// What a run applies, to what.
struct Plan<'a> {
    cal: &'a Calibration,
    window_s: Option<f64>,
    read: &'a ReadOptions,
    file: &'a Path,
    /// The sensor's full-scale range, nT, for the screening.
    range_nt: Option<f64>,
}

/// The input: read whole and checked (small files, pipes), or a file streamed on each pass.
enum Input {
    Whole(Recording, ReadingCheck),
    Stream(ReadingCheck),
}

/// Reads a small file (or a pipe) whole and checks it as `apply` always did; a large file is
/// only opened, to stream.
fn load(plan: &Plan) -> anyhow::Result<Input> {
    if open_stream(plan.file, plan.read, STREAM_MIN_BYTES)?.is_some() {
        return Ok(Input::Stream(streamed_check(plan)?));
    }
    let rec = read_checked(plan.file, plan.read, None)?;
    for w in super::common::calibration_fits(plan.cal, &rec)? {
        eprintln!("warning: {w}");
    }
    let finite: Vec<_> = rec
        .samples
        .iter()
        .copied()
        .filter(|s| s.is_finite())
        .collect();
    let check = ReadingCheck::of(&finite, plan.range_nt);
    Ok(Input::Whole(rec, check))
}

/// The screening of a streamed file, taken from the same thinned readings a whole read takes
/// it from: two passes (the finite readings counted, then picked).
fn streamed_check(plan: &Plan) -> anyhow::Result<ReadingCheck> {
    let mut n = 0usize;
    each_part(plan, |part| {
        n += part.samples.iter().filter(|s| s.is_finite()).count();
    })?;
    let mut picks = CheckPicks::new(n);
    each_part(plan, |part| part.samples.iter().for_each(|s| picks.push(s)))?;
    Ok(picks.finish(plan.range_nt))
}

/// `f` for each step of the streamed file, in order.
fn each_part(plan: &Plan, mut f: impl FnMut(&Recording)) -> anyhow::Result<()> {
    let stream = open_stream(plan.file, plan.read, STREAM_MIN_BYTES)?
        .ok_or_else(|| anyhow!("{}: changed while it was read", plan.file.display()))?;
    stream
        .for_each_part(|part| -> anyhow::Result<()> {
            f(&part);
            Ok(())
        })
        .map_err(|e| match e {
            crate::io::readers::StreamError::Read(r) => anyhow::Error::new(r),
            crate::io::readers::StreamError::Stopped(e) => e,
        })?;
    Ok(())
}

/// One pass over the input: every row corrected and checked, and written to `out` when given;
/// `report` prints what the reading found and the rows left out. Returns the rows written and
/// the rows left out.
fn pass(
    plan: &Plan,
    input: &Input,
    out: Option<&mut dyn Write>,
    report: bool,
) -> anyhow::Result<(usize, usize)> {
    let (run_rows, left) = match input {
        Input::Whole(rec, check) => {
            // Known before a row is written: a window the stamps cannot count is refused
            // with nothing written (one scan of the held rows, each pass: cheaper than
            // keeping it beside them).
            told_order(plan, &crate::io::readers::TimeOrder::of(rec), report)?;
            let times: Vec<f64> = rec.samples.iter().map(|s| s.t).collect();
            let len = plan.window_s.map(|w| window_len(&times, w));
            let mut run = Run::new(plan, check, out, len);
            run.part(rec)?;
            run.finish()?;
            (run.rows, run.left)
        }
        Input::Stream(check) => {
            let stream = open_stream(plan.file, plan.read, STREAM_MIN_BYTES)?
                .ok_or_else(|| anyhow!("{}: changed while it was read", plan.file.display()))?;
            if report {
                super::common::report_reading_notes(&info_only(stream.info()), plan.read);
            }
            let mut run = Run::new(plan, check, out, None);
            let mut checks = StreamChecks::new(stream.info());
            let info = read_ahead(stream, |part| {
                checks.add(part);
                run.part(part)
            })?;
            run.finish()?;
            // What a whole read would have said before correcting: the rows left out, the
            // time faults, the units and how the calibration fits.
            checks.conclude_for(plan.read, plan.cal, &info, report)?;
            // Known at the end: a refusal here leaves nothing, as the units' does.
            told_order(plan, checks.order(), report)?;
            (run.rows, run.left)
        }
    };
    if report {
        left.warn();
    }
    Ok((run_rows - left.total(), left.total()))
}

/// The rows' time order judged (`cli::time_order`): a refusal, or the warning printed when
/// `report`.
fn told_order(
    plan: &Plan,
    order: &crate::io::readers::TimeOrder,
    report: bool,
) -> anyhow::Result<()> {
    let note = super::time_order::judge_apply(order, plan.file, plan.window_s)?;
    if report && let Some(n) = note {
        eprintln!("warning: {n}");
    }
    Ok(())
}

/// One corrected row.
#[derive(Clone, Copy, Debug)]
struct Row {
    t: f64,
    corrected: [f64; 3],
    total: f64,
    /// The reading and its place, for a refusal to name.
    raw: [f64; 3],
    line: Option<usize>,
    index: usize,
}

impl Row {
    fn is_finite(&self) -> bool {
        self.corrected.iter().all(|v| v.is_finite()) && self.total.is_finite()
    }
}

/// A pass's rows going through: corrected, averaged, checked, formatted and written in order.
struct Run<'p, 'w> {
    plan: &'p Plan<'p>,
    check: &'p ReadingCheck,
    /// The rows the screening left out, by line.
    left: LeftOutRows,
    out: Option<&'w mut dyn Write>,
    /// The window's length in rows: known at the start for a whole file, from the first step
    /// of a streamed one.
    window_len: Option<usize>,
    average: Option<CentredAverage>,
    header_written: bool,
    rows: usize,
    ready: Vec<(Row, f64)>,
}

impl<'p, 'w> Run<'p, 'w> {
    fn new(
        plan: &'p Plan<'p>,
        check: &'p ReadingCheck,
        out: Option<&'w mut dyn Write>,
        len: Option<usize>,
    ) -> Self {
        Run {
            plan,
            check,
            left: LeftOutRows::new(plan.file),
            out,
            window_len: len,
            average: None,
            header_written: false,
            rows: 0,
            ready: Vec::new(),
        }
    }

    /// Corrects a step's samples on the cores, refusing the first that is not finite, and
    /// sends on the rows whose average is known.
    fn part(&mut self, part: &Recording) -> anyhow::Result<()> {
        if self.plan.window_s.is_none() {
            return self.part_direct(part);
        }
        let cal = self.plan.cal;
        let base = self.rows;
        let rows: Vec<Row> = map_ranges(part.samples.len(), ROWS_PER_THREAD, |r| {
            r.map(|i| corrected_row(cal, part, i, base))
                .collect::<Vec<_>>()
        })
        .into_iter()
        .flatten()
        .collect();
        self.rows += rows.len();
        if let Some(bad) = rows.iter().find(|r| !r.is_finite()) {
            return Err(self.not_finite(bad));
        }
        self.screen(part);
        let check = self.check;
        let rows: Vec<Row> = rows
            .into_iter()
            .zip(&part.samples)
            .filter(|(_, s)| check.verdict(s).is_none())
            .map(|(r, _)| r)
            .collect();
        if self.average.is_none()
            && let Some(w) = self.plan.window_s
        {
            // A streamed file's window is set by its first step's spacing (a bounded sketch: a
            // recording's rate is set from its first seconds), a whole file's by all of it.
            let len = self.window_len.unwrap_or_else(|| {
                let times: Vec<f64> = part.samples.iter().map(|s| s.t).collect();
                window_len(&times, w)
            });
            if len / 2 > MAX_HALF_WINDOW_ROWS {
                bail!(
                    "--window {} s is {len} rows: more than {} rows a side cannot be streamed; give a shorter window",
                    crate::echo::Num(w),
                    MAX_HALF_WINDOW_ROWS
                );
            }
            self.average = Some(CentredAverage::new(len));
        }
        let mut ready = std::mem::take(&mut self.ready);
        match &mut self.average {
            Some(avg) => avg.push(rows, &mut ready),
            None => ready.extend(rows.into_iter().map(|r| (r, r.total))),
        }
        self.write_ready(&mut ready)?;
        self.ready = ready;
        Ok(())
    }

    /// A step without `--window`: each core corrects, checks and formats a stretch of the
    /// samples straight into text (no rows held between), written in order; the first sample
    /// that is not finite refuses the run as [`Run::part`] would.
    fn part_direct(&mut self, part: &Recording) -> anyhow::Result<()> {
        let cal = self.plan.cal;
        let base = self.rows;
        let check = self.check;
        let texts = map_ranges(part.samples.len(), ROWS_PER_THREAD, |r| {
            let mut text = Vec::with_capacity(r.len() * 96);
            for i in r {
                let s = &part.samples[i];
                let corrected = cal.apply(s.raw);
                let total = crate::sample::norm3(corrected);
                if !(corrected.iter().all(|v| v.is_finite()) && total.is_finite()) {
                    // Its line looked up only now: a search a row would cost every row.
                    return Err(corrected_row(cal, part, i, base));
                }
                if check.verdict(s).is_some() {
                    continue;
                }
                push_row(&mut text, s.t, corrected, total, None);
            }
            Ok(text)
        });
        self.rows += part.samples.len();
        let header = self.header();
        let mut texts_ok = Vec::with_capacity(texts.len());
        for text in texts {
            texts_ok.push(text.map_err(|bad| self.not_finite(&bad))?);
        }
        self.screen(part);
        for text in texts_ok {
            if let Some(out) = self.out.as_mut() {
                if !self.header_written {
                    out.write_all(header)?;
                    self.header_written = true;
                }
                out.write_all(&text)?;
            }
        }
        Ok(())
    }

    /// The step's readings the screening leaves out, named by line (a scan of the step after
    /// its rows were found finite: an overflow refuses the run first).
    fn screen(&mut self, part: &Recording) {
        for (i, s) in part.samples.iter().enumerate() {
            if let Some(why) = self.check.verdict(s) {
                self.left.add(part.lines.line_of(i), s, why);
            }
        }
    }

    /// The rows still waiting for the end of the file to know their average.
    fn finish(&mut self) -> anyhow::Result<()> {
        let mut ready = std::mem::take(&mut self.ready);
        if let Some(avg) = &mut self.average {
            avg.finish(&mut ready);
        }
        self.write_ready(&mut ready)?;
        let header = self.header();
        if let Some(out) = self.out.as_mut() {
            if !self.header_written {
                out.write_all(header)?;
            }
            out.flush()?;
        }
        Ok(())
    }

    fn header(&self) -> &'static [u8] {
        if self.plan.window_s.is_some() {
            b"t,x,y,z,total,total_avg\n"
        } else {
            b"t,x,y,z,total\n"
        }
    }

    /// Checks the averages of rows ready to go, formats them on the cores and writes them.
    fn write_ready(&mut self, ready: &mut Vec<(Row, f64)>) -> anyhow::Result<()> {
        if let Some((bad, _)) = ready.iter().find(|(_, a)| !a.is_finite()) {
            return Err(self.not_finite(bad));
        }
        let averaged = self.plan.window_s.is_some();
        let header = self.header();
        if let Some(out) = self.out.as_mut() {
            if !self.header_written {
                out.write_all(header)?;
                self.header_written = true;
            }
            let texts = map_ranges(ready.len(), ROWS_PER_THREAD, |r| {
                format_rows(&ready[r], averaged)
            });
            for text in texts {
                out.write_all(&text)?;
            }
        }
        ready.clear();
        Ok(())
    }

    /// The refusal of a row whose corrected value is not finite (a reading near f64's limit
    /// overflows through the matrix), named by its line; nothing is written.
    fn not_finite(&self, row: &Row) -> anyhow::Error {
        let file = self.plan.file.display();
        let at = match row.line {
            Some(line) => format!("{file}:{line}"),
            None => format!("{file} (sample {})", row.index + 1),
        };
        anyhow!(
            "{at}: the corrected value is not a finite number (a reading of {:e}, {:e}, {:e} nT overflows); nothing written",
            row.raw[0],
            row.raw[1],
            row.raw[2]
        )
    }
}

/// Sample `i` of a step corrected (`base`: the rows of the steps before).
fn corrected_row(cal: &Calibration, part: &Recording, i: usize, base: usize) -> Row {
    let s = &part.samples[i];
    let corrected = cal.apply(s.raw);
    Row {
        t: s.t,
        corrected,
        total: crate::sample::norm3(corrected),
        raw: s.raw,
        line: part.lines.line_of(i),
        index: base + i,
    }
}

/// The CSV text of rows: `t,x,y,z,total[,total_avg]`, each number as `Display` writes it.
fn format_rows(rows: &[(Row, f64)], averaged: bool) -> Vec<u8> {
    let mut out = Vec::with_capacity(rows.len() * 96);
    for (r, avg) in rows {
        push_row(
            &mut out,
            r.t,
            r.corrected,
            r.total,
            averaged.then_some(*avg),
        );
    }
    out
}

/// One row's CSV line: `t,x,y,z,total`, and `,total_avg` when given.
fn push_row(out: &mut Vec<u8>, t: f64, corrected: [f64; 3], total: f64, avg: Option<f64>) {
    push_shortest(out, t);
    for v in corrected {
        out.push(b',');
        push_shortest(out, v);
    }
    out.push(b',');
    push_shortest(out, total);
    if let Some(avg) = avg {
        out.push(b',');
        push_shortest(out, avg);
    }
    out.push(b'\n');
}

/// The centred moving average of the rows' |B| over `len` rows, as
/// [`crate::calib::quality::moving_average_centred`] computes it over the whole series (the
/// same prefix sums from the first value, the same window clipped at the ends), over a stream:
/// a row goes on once the rows half a window after it have come.
struct CentredAverage {
    half: usize,
    plain: bool,
    base: Option<f64>,
    /// Prefix sums `prefix[k]` for `k` from `first_prefix` to the rows seen.
    prefixes: VecDeque<f64>,
    first_prefix: usize,
    pending: VecDeque<Row>,
    /// Index of the first pending row; rows seen so far.
    next_out: usize,
    seen: usize,
}

impl CentredAverage {
    fn new(len: usize) -> CentredAverage {
        CentredAverage {
            half: len / 2,
            plain: len <= 1,
            base: None,
            prefixes: VecDeque::from([0.0]),
            first_prefix: 0,
            pending: VecDeque::new(),
            next_out: 0,
            seen: 0,
        }
    }

    fn push(&mut self, rows: Vec<Row>, ready: &mut Vec<(Row, f64)>) {
        for r in rows {
            let base = *self.base.get_or_insert(r.total);
            let last = self.prefixes.back().copied().unwrap_or(0.0);
            self.prefixes.push_back(last + (r.total - base));
            self.seen += 1;
            self.pending.push_back(r);
            while !self.pending.is_empty() && self.next_out + self.half < self.seen {
                self.emit(self.next_out + self.half + 1, ready);
            }
        }
    }

    /// The last rows, their windows clipped at the end.
    fn finish(&mut self, ready: &mut Vec<(Row, f64)>) {
        while !self.pending.is_empty() {
            self.emit((self.next_out + self.half + 1).min(self.seen), ready);
        }
    }

    fn emit(&mut self, hi: usize, ready: &mut Vec<(Row, f64)>) {
        let Some(row) = self.pending.pop_front() else {
            return;
        };
        let i = self.next_out;
        let lo = i.saturating_sub(self.half);
        let prefix = |k: usize| self.prefixes[k - self.first_prefix];
        let base = self.base.unwrap_or(0.0);
        let avg = if self.plain {
            row.total
        } else {
            base + (prefix(hi) - prefix(lo)) / (hi - lo) as f64
        };
        ready.push((row, avg));
        self.next_out += 1;
        let keep_from = self.next_out.saturating_sub(self.half);
        while self.first_prefix < keep_from {
            self.prefixes.pop_front();
            self.first_prefix += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::quality::moving_average_centred;

    fn rows_of(totals: &[f64]) -> Vec<Row> {
        totals
            .iter()
            .enumerate()
            .map(|(i, &total)| Row {
                t: i as f64,
                corrected: [total, 0.0, 0.0],
                total,
                raw: [0.0; 3],
                line: None,
                index: i,
            })
            .collect()
    }

    #[test]
    fn the_streamed_average_is_the_whole_series_average_bit_for_bit() {
        let totals: Vec<f64> = (0..5000)
            .map(|i| 48000.0 + ((i * 7919) % 1000) as f64 * 0.137 - (i as f64).sqrt())
            .collect();
        for len in [1, 2, 3, 10, 301, 4999, 5000] {
            let want = moving_average_centred(&totals, len);
            for step in [1, 7, 1000, 5000] {
                let mut avg = CentredAverage::new(len);
                let mut got = Vec::new();
                for chunk in totals.chunks(step) {
                    avg.push(rows_of(chunk), &mut got);
                }
                avg.finish(&mut got);
                let got: Vec<u64> = got.iter().map(|(_, a)| a.to_bits()).collect();
                let want: Vec<u64> = want.iter().map(|a| a.to_bits()).collect();
                assert_eq!(got, want, "len {len}, steps of {step}");
            }
        }
    }
}
