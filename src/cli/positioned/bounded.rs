//! `map FILE` / `grid FILE` on a positioned file too long to hold: read twice, a row at a time
//! ([`crate::io::positioned::stream`]), processed by [`crate::survey::positioned::bounded`]
//! (pass 1: sketches of the whole track; pass 2: a line at a time, folded into sub-cells), so
//! memory follows the map's area, not the file's length.

use super::{PositionedRun, Reading};
use crate::calib::Correction;
use crate::io::positioned::LinesFrom;
use crate::io::positioned::stream::{PositionedRow, open_positioned_stream};
use crate::io::readers::pass_check::{ChangedBetweenPasses, FileStamp, PassCount, PassStamps};
use crate::survey::gnss_screen::{Limit, MAX_JUMP_SLACK_M, MIN_GROUP, Runs};
use crate::survey::positioned::bounded::{LinePass, TrackSketch};
use crate::survey::process::median;

/// Files from this size on are read in two passes unless `--in-memory` (a positioned export
/// below it is a few hundred thousand points).
pub const BOUNDED_FROM_BYTES: u64 = 64 << 20;

/// True when the positioned run should take the bounded path.
pub fn wants_bounded(r: &PositionedRun<'_>) -> bool {
    r.bounded.unwrap_or_else(|| {
        std::fs::metadata(r.file).is_ok_and(|m| m.is_file() && m.len() >= BOUNDED_FROM_BYTES)
    })
}

/// Both passes; the sub-cells' representatives as the processed track.
pub fn read(r: &PositionedRun<'_>, cell_m: f64) -> anyhow::Result<Reading> {
    let stream = open_positioned_stream(r.file, &r.columns)?;
    let mut warnings = Vec::new();
    if stream.has_vector() && r.correction.is_none() {
        warnings.push(super::RAW_VECTOR_WARNING.to_string());
    }
    let value = ValueOf::new(r, stream.has_time(), &mut warnings);
    let mut sketch = TrackSketch::default();
    let mut diurnal = (f64::INFINITY, f64::NEG_INFINITY);
    let before = FileStamp::of(r.file)
        .map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", r.file.display()))?;
    // The points screened as jumps: the runs of the track kept as pass 1 goes (a few per
    // jump), chosen once it is over; pass 2 leaves those points out, as the whole read does.
    let mut runs = Runs::new(Limit::Distance(MAX_JUMP_SLACK_M));
    let rows = stream.for_each_row(&mut |row| {
        runs.push(row.x_m, row.y_m, None);
        // The sketch's medians take every row: a group of at most `MIN_GROUP` screened
        // points cannot move them.
        let (v, d) = value.of(row);
        diurnal = (diurnal.0.min(d), diurnal.1.max(d));
        sketch.push(row.x_m, row.y_m, v);
    })?;
    let jumps = runs.screen(MIN_GROUP);
    drop(runs);
    // The first screened point and its neighbour, named by their lines in pass 2.
    let first = jumps
        .ranges
        .first()
        .map(|r| (r.start, r.neighbour, r.distance_m));
    let mut first_lines = (0, 0);
    let columns = stream.columns(&rows);
    let figures = sketch.figures();
    let labels = columns.lines_from != LinesFrom::Turns;
    let mut pass = LinePass::new(
        r.processing,
        figures,
        labels,
        crate::survey::positioned::grid_sub_cell_m(cell_m),
    );
    // Pass 2 must read the rows pass 1 did: a file renamed over, written over in place, grown
    // or cut between the passes would be split and levelled by another file's sketch without
    // a word. Its stamps tell (an export nothing should write while it is mapped).
    let stamps = PassStamps::first(r.file, before)?;
    stamps.check(r.file)?;
    let mut i = 0;
    let again = stream.for_each_row(&mut |row| {
        let k = i;
        i += 1;
        if let Some((a, nb, _)) = first {
            if k == a {
                first_lines.0 = row.line_no;
            }
            if k == nb {
                first_lines.1 = row.line_no;
            }
        }
        if jumps.is_screened(k) {
            return;
        }
        let (v, _) = value.of(row);
        pass.push(row.x_m, row.y_m, v, row.label);
    })?;
    stamps.check(r.file)?;
    if let Some(e) = ChangedBetweenPasses::unless_counts_agree(
        r.file,
        "rows",
        PassCount::with_left_out(rows.rows, rows.bad_rows_total),
        PassCount::with_left_out(again.rows, again.bad_rows_total),
    ) {
        return Err(e.into());
    }
    let points_screened = jumps.count();
    warnings.extend(super::screened_points_warning(
        r.file,
        points_screened,
        first.map(|(_, _, d)| (first_lines.0, first_lines.1, d)),
    ));
    let b = pass.finish();
    let diurnal_range_nt = value.base.is_some().then_some(diurnal.1 - diurnal.0);
    let track = b.into_track(diurnal_range_nt, warnings);
    // Its points are the sub-cells already.
    let grid_points = (track.x_m.clone(), track.y_m.clone(), track.value.clone());
    Ok(Reading {
        grid_points,
        track,
        columns,
        samples: rows.rows - points_screened,
        rows_left_out: rows.bad_rows_total,
        bad_rows: rows.bad_rows,
        points_screened,
    })
}

/// A row's value as the whole-file path makes it: the vector's |B| through the calibration,
/// less the base station's variation at its time. Also the variation removed.
struct ValueOf<'a> {
    correction: Correction,
    base: Option<(&'a crate::survey::process::BaseStation, f64)>,
}

impl<'a> ValueOf<'a> {
    fn new(r: &'a PositionedRun<'a>, has_time: bool, warnings: &mut Vec<String>) -> Self {
        let base = r.base.as_ref().filter(|b| !b.is_empty());
        if base.is_some() && !has_time {
            warnings.push(crate::survey::positioned::NO_TIME_FOR_BASE_WARNING.to_string());
        }
        ValueOf {
            correction: r.correction.unwrap_or(Correction::IDENTITY),
            base: base.filter(|_| has_time).map(|b| (b, median(&b.total_nt))),
        }
    }

    fn of(&self, row: &PositionedRow<'_>) -> (f64, f64) {
        let v = match row.vector {
            Some(b) => crate::sample::norm3(self.correction.apply(b)),
            None => row.value,
        };
        match (self.base, row.t_s) {
            (Some((b, med)), Some(t)) => {
                let d = b.variation_at(t, med);
                (v - d, d)
            }
            _ => (v, 0.0),
        }
    }
}
