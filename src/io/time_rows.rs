//! A recording's times settled by line: the pure check ([`crate::survey::times`]) says which
//! samples are off the track and where the track breaks; here, where the file's lines are
//! known, those become rows left out (named by line, like any refused row) and breaks closed
//! (named by line too), so every command that positions by time sees the same samples.

use super::readers::{BadRow, Recording};
use crate::echo::Num;
use crate::sample::Marker;
use crate::survey::times::{
    TimeBreak, TimeCheck, TimeFault, check_times, check_times_by, check_times_keeping_gaps,
};

/// What settling did that the caller should tell the user (rows left out are in `bad_rows`).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct SettledTimes {
    pub left_out: usize,
    /// One line per break closed, naming its line.
    pub breaks: Vec<String>,
}

/// What to do with a break the rows keep (a forward jump in time the rows after it follow).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Breaks {
    /// Closed: the times after it shifted so the walk goes on one typical step after the
    /// track. For a survey placed by pace (position from time walked), where a gap in time
    /// would be a gap walked.
    Close,
    /// A break forward kept as recorded, and said (a break back is closed): for a survey placed
    /// by GNSS, whose times are the link to the fixes (closing a dropout's gap would place every
    /// sample after it at the fix of the gap's length before).
    Keep,
}

/// Leaves out the rows whose time is off the track and closes the breaks the rows keep (later
/// times shifted so the walk goes on one typical step after the track). Files without a time
/// column (times made from the rate) are left as they are.
pub fn settle_times(rec: &mut Recording) -> SettledTimes {
    settle_times_with(rec, Breaks::Close)
}

/// [`settle_times`], with the breaks closed or kept as `breaks` says.
pub fn settle_times_with(rec: &mut Recording, breaks_are: Breaks) -> SettledTimes {
    if !rec.has_time {
        return SettledTimes::default();
    }
    let times: Vec<f64> = rec.samples.iter().map(|s| s.t).collect();
    let check = match breaks_are {
        Breaks::Close => check_times(&times),
        Breaks::Keep => check_times_keeping_gaps(&times),
    };
    drop(times);
    if check.is_clean() {
        return SettledTimes::default();
    }
    let file = rec.path.display().to_string();
    let line_of = |rec: &Recording, i: usize| rec.lines.line_of(i);
    let breaks = check
        .breaks
        .iter()
        .map(|b| break_note(&file, line_of(rec, b.index), b, breaks_are))
        .collect();
    let mut drop_at = vec![false; rec.samples.len()];
    for o in &check.outliers {
        drop_at[o.index] = true;
        if let Some(line) = line_of(rec, o.index) {
            rec.bad_rows.push(BadRow {
                line,
                reason: outlier_reason(o.t_s, o.fault),
            });
        }
    }
    rec.bad_rows.sort_by_key(|b| b.line);
    shift_after_breaks(rec, &check.breaks);
    remove_samples(rec, &drop_at);
    SettledTimes {
        left_out: check.outliers.len(),
        breaks,
    }
}

/// The shift of sample `index`: that of the last break at or before it.
fn shift_at(breaks: &[TimeBreak], index: usize) -> f64 {
    let k = breaks.partition_point(|b| b.index <= index);
    k.checked_sub(1).map_or(0.0, |k| breaks[k].shift_s)
}

fn shift_after_breaks(rec: &mut Recording, breaks: &[TimeBreak]) {
    if breaks.is_empty() {
        return;
    }
    for (i, s) in rec.samples.iter_mut().enumerate() {
        s.t += shift_at(breaks, i);
    }
    for m in &mut rec.markers {
        m.t += shift_at(breaks, m.index);
    }
}

/// Removes the samples marked in `drop_at`, keeping markers (moved to the next kept sample)
/// and lines in step.
fn remove_samples(rec: &mut Recording, drop_at: &[bool]) {
    let kept: Vec<usize> = (0..rec.samples.len()).filter(|&i| !drop_at[i]).collect();
    rec.lines = rec.lines.retained(|i| !drop_at[i]);
    rec.samples = kept.iter().map(|&i| rec.samples[i]).collect();
    let markers = std::mem::take(&mut rec.markers);
    rec.markers = markers
        .into_iter()
        .map(|m| Marker {
            index: kept.partition_point(|&k| k < m.index),
            ..m
        })
        .collect();
}

/// The rows whose time is off the track and the steps the rows after keep, named by line,
/// without changing the recording: for the commands that do not position by time (calibrate,
/// evaluate, apply), which say so rather than stay silent. Empty for a clean file or one
/// without a time column.
pub fn time_faults(rec: &Recording) -> Vec<String> {
    time_faults_from(rec, 0)
}

/// As [`time_faults`], only the faults at sample `first` and after: a streamed file is checked
/// step by step, each step after a few rows of the one before (so a jump at the seam is seen),
/// its faults told once.
pub fn time_faults_from(rec: &Recording, first: usize) -> Vec<String> {
    if !rec.has_time {
        return Vec::new();
    }
    let times: Vec<f64> = rec.samples.iter().map(|s| s.t).collect();
    let file = rec.path.display().to_string();
    time_faults_in(&times, first, |i| {
        rec.lines
            .line_of(i)
            .map_or(file.clone(), |l| format!("{file}:{l}"))
    })
}

/// As [`time_faults_from`], of the times alone: `at` names where sample `i` is (file:line).
/// For a stream's checks, which keep a window of times rather than a recording.
pub fn time_faults_in(times: &[f64], first: usize, at: impl Fn(usize) -> String) -> Vec<String> {
    time_faults_within(times, first..times.len(), at)
}

/// As [`time_faults_in`], only the faults at the samples in `judged`: a stream's window
/// judges its last rows only once the rows after them (the check's look-ahead) have come.
/// The faults come in the order of their rows (rows off the track and steps kept mixed), so a
/// file told step by step tells them as the whole file does.
pub fn time_faults_within(
    times: &[f64],
    judged: std::ops::Range<usize>,
    at: impl Fn(usize) -> String,
) -> Vec<String> {
    faults_told(&check_times(times), judged, at)
}

/// As [`time_faults_within`], judged by the typical step `step_s` (a streamed file's window
/// judged by the whole file's step: [`crate::survey::times::StepPicks`]).
pub fn time_faults_by(
    times: &[f64],
    judged: std::ops::Range<usize>,
    step_s: f64,
    at: impl Fn(usize) -> String,
) -> Vec<String> {
    faults_told(&check_times_by(times, step_s), judged, at)
}

/// The faults of `check` at the samples in `judged`, told in the order of their rows.
fn faults_told(
    check: &TimeCheck,
    judged: std::ops::Range<usize>,
    at: impl Fn(usize) -> String,
) -> Vec<String> {
    let mut notes: Vec<(usize, String)> = check
        .outliers
        .iter()
        .filter(|o| judged.contains(&o.index))
        .map(|o| {
            let note = format!("{}: {}", at(o.index), outlier_reason(o.t_s, o.fault));
            (o.index, note)
        })
        .collect();
    notes.extend(check.breaks.iter().filter(|b| judged.contains(&b.index)).map(|b| {
        let note = format!(
            "{}: time steps from {} s to {} s and the rows after keep it (a pause, a clock reset or two recordings joined?)",
            at(b.index),
            Num(b.from_s),
            Num(b.to_s)
        );
        (b.index, note)
    }));
    // Stable: a row is either off the track or a step, never both.
    notes.sort_by_key(|(i, _)| *i);
    notes.into_iter().map(|(_, n)| n).collect()
}

fn outlier_reason(t_s: f64, fault: TimeFault) -> String {
    match fault {
        TimeFault::NotFinite => format!("time {} s is not a number", Num(t_s)),
        TimeFault::Ahead { track_s } => {
            format!(
                "time {} s jumps ahead of the rows around it ({} s)",
                Num(t_s),
                Num(track_s)
            )
        }
        TimeFault::Behind { track_s } => {
            format!(
                "time {} s is behind the rows before it ({} s)",
                Num(t_s),
                Num(track_s)
            )
        }
    }
}

fn break_note(file: &str, line: Option<usize>, b: &TimeBreak, breaks_are: Breaks) -> String {
    let at = line.map_or(file.to_string(), |l| format!("{file}:{l}"));
    // Kept: a break forward, when gaps are kept (a break back is closed either way).
    let kept = breaks_are == Breaks::Keep && b.to_s > b.from_s;
    if kept {
        format!(
            "{at}: time steps from {} s to {} s and the rows after keep it (a dropout, a clock reset or two recordings joined?): placed by GNSS, the times are kept as recorded, so a dropout is a gap on the map; had the recording's clock jumped there instead, the samples after it are placed where the walk was {:.3} s later",
            Num(b.from_s),
            Num(b.to_s),
            Num(b.to_s - b.from_s)
        )
    } else {
        format!(
            "{at}: time steps from {} s to {} s and the rows after keep it (a pause, a clock reset or two recordings joined?): the recording is split there, the times after it shifted by {:+} s so the gap is not walked",
            Num(b.from_s),
            Num(b.to_s),
            Num(b.shift_s)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::readers::{ReadOptions, parse_recording};
    use std::path::Path;

    fn recording(times: &[&str]) -> Recording {
        let mut text = String::from("t,x,y,z,marker\n");
        for (k, t) in times.iter().enumerate() {
            let marker = if k == 6 { "strip_start" } else { "" };
            text.push_str(&format!("{t},1,2,3,{marker}\n"));
        }
        parse_recording(text.as_bytes(), Path::new("s.csv"), &ReadOptions::default()).unwrap()
    }

    #[test]
    fn a_wild_row_is_left_out_by_line_and_markers_follow() {
        let times: Vec<String> = (0..20).map(|i| format!("{}", i as f64 * 0.1)).collect();
        let mut t: Vec<&str> = times.iter().map(String::as_str).collect();
        t[4] = "1e15";
        let mut rec = recording(&t);
        let settled = settle_times(&mut rec);
        assert_eq!(settled.left_out, 1);
        assert_eq!(rec.samples.len(), 19);
        assert_eq!(rec.bad_rows.len(), 1);
        assert_eq!(rec.bad_rows[0].line, 6, "header on line 1, row 4 on line 6");
        assert!(
            rec.bad_rows[0].reason.contains("time 1e15 s"),
            "{}",
            rec.bad_rows[0].reason
        );
        assert_eq!(rec.markers[0].index, 5);
        assert_eq!(rec.lines.line_of(4), Some(7));
    }

    #[test]
    fn a_kept_jump_is_closed_and_named() {
        let times: Vec<String> = (0..20)
            .map(|i| format!("{}", i as f64 * 0.1 + if i >= 10 { 1e6 } else { 0.0 }))
            .collect();
        let t: Vec<&str> = times.iter().map(String::as_str).collect();
        let mut rec = recording(&t);
        let settled = settle_times(&mut rec);
        assert_eq!(settled.breaks.len(), 1);
        assert!(settled.breaks[0].starts_with("s.csv:12:"), "{settled:?}");
        assert!((rec.samples[10].t - 1.0).abs() < 1e-6);
        assert!(rec.samples.windows(2).all(|w| w[1].t > w[0].t));
    }
}
