//! Days: the UTC dates of fixes (an RMC's, a positions.csv row's), a recording of more than one
//! day told by them, and fixes laid on the day of a walk timed by its time of day.

use super::{DAY_S, NmeaLog};
use crate::survey::gnss_track::Fix;

/// Days from 1970-01-01 to an RMC date (day, month, two-digit year: 80–99 the 1900s), by the
/// proleptic Gregorian calendar.
pub fn days_since_1970((d, m, yy): (u32, u32, u32)) -> i64 {
    let y = i64::from(if yy >= 80 { 1900 + yy } else { 2000 + yy });
    let (m, d) = (i64::from(m), i64::from(d));
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let doy = (153 * ((m + 9) % 12) + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// An RMC date as the ISO date (`2026-12-25`).
pub fn iso_date((d, m, yy): (u32, u32, u32)) -> String {
    let y = if yy >= 80 { 1900 + yy } else { 2000 + yy };
    format!("{y:04}-{m:02}-{d:02}")
}

/// A UTC date (days since 1970-01-01) as the ISO date (`2026-12-25`).
pub fn iso_day(day: i64) -> String {
    const UNIX_JULIAN_DAY: i64 = 2_440_588;
    i32::try_from(day + UNIX_JULIAN_DAY)
        .ok()
        .and_then(|j| time::Date::from_julian_day(j).ok())
        .map_or_else(
            || format!("day {day} since 1970"),
            |d| format!("{:04}-{:02}-{:02}", d.year(), u8::from(d.month()), d.day()),
        )
}

/// An ISO date (`2026-12-25`) as days since 1970-01-01; None when it is no date of the
/// calendar (`2026-02-30`, `25.12.2026`).
pub fn day_of_iso(text: &str) -> Option<i64> {
    const UNIX_JULIAN_DAY: i64 = 2_440_588;
    let mut parts = text.trim().splitn(3, '-');
    let (y, m, d) = (parts.next()?, parts.next()?, parts.next()?);
    if y.len() != 4 || m.len() != 2 || d.len() != 2 {
        return None;
    }
    let month = time::Month::try_from(m.parse::<u8>().ok()?).ok()?;
    let date = time::Date::from_calendar_date(y.parse().ok()?, month, d.parse().ok()?).ok()?;
    Some(i64::from(date.to_julian_day()) - UNIX_JULIAN_DAY)
}

/// The part of a log (or of a positions file) on one date: its first line and fix, how many
/// fixes.
#[derive(Clone, Debug, PartialEq)]
pub struct LogDay {
    /// Days since 1970-01-01 ([`iso_day`]).
    pub day: i64,
    pub first_line: u64,
    pub first: usize,
    pub fixes: usize,
}

/// Longest pause between two fixes of one stretch of walking across a midnight, s: a log whose
/// dates change across a longer one holds separate recordings.
pub const MAX_PAUSE_ACROSS_DAYS_S: f64 = 3_600.0;

/// The dates `fixes` (their lines `lines`, their UTC dates `days`) lie on, in order (fixes
/// without a date go with the one before them).
pub fn days_of(lines: &[u64], days: &[Option<i64>]) -> Vec<LogDay> {
    let mut out: Vec<LogDay> = Vec::new();
    for (i, date) in days.iter().enumerate() {
        match (date, out.last_mut()) {
            (Some(d), Some(day)) if day.day == *d => day.fixes += 1,
            (None, Some(day)) => day.fixes += 1,
            (None, None) => {}
            (Some(d), _) => out.push(LogDay {
                day: *d,
                first_line: lines.get(i).copied().unwrap_or(0),
                first: i,
                fixes: 1,
            }),
        }
    }
    out
}

/// The days of fixes that hold more than one day's recording: on two dates or more, spanning
/// 24 h or more (a time of day then names a moment on each) or paused an hour or more across a
/// change of date (each day a recording of its own, its clock the day's). None for one day,
/// or one stretch of walking across midnight. `fixes`' times are on the clock run on by date.
pub fn separate_days_of(fixes: &[Fix], lines: &[u64], days: &[Option<i64>]) -> Option<Vec<LogDay>> {
    let parts = days_of(lines, days);
    if parts.len() < 2 {
        return None;
    }
    let (t0, t1) = fixes
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), f| {
            (a.min(f.t), b.max(f.t))
        });
    let paused = parts.iter().skip(1).any(|day| {
        day.first > 0
            && day.first < fixes.len()
            && fixes[day.first].t - fixes[day.first - 1].t >= MAX_PAUSE_ACROSS_DAYS_S
    });
    (t1 - t0 >= DAY_S || paused).then_some(parts)
}

impl NmeaLog {
    /// The UTC date of each fix, days since 1970 (None when its epoch had no RMC).
    fn fix_days(&self) -> Vec<Option<i64>> {
        self.dates.iter().map(|d| d.map(days_since_1970)).collect()
    }

    /// The dates the log's fixes lie on, in order (fixes without a date go with the one
    /// before them).
    pub fn days(&self) -> Vec<LogDay> {
        days_of(&self.lines, &self.fix_days())
    }

    /// The days of a log that holds more than one day's recording ([`separate_days_of`]).
    pub fn separate_days(&self) -> Option<Vec<LogDay>> {
        separate_days_of(&self.fixes, &self.lines, &self.fix_days())
    }
}

/// Lays fixes on the receiver's UTC clock (run on past midnight from its first day, so
/// 00:00:10 after a log begun at 23:59:30 is 86,410 s) on the day of a walk timed by its time
/// of day (`walk_s`: its first and last time, s): moved by the whole days that make them cover
/// the most of the walk (none when no whole day does better). A log spans less than a day (one
/// that holds two is refused before), so at most one such shift covers any of it. Returns the
/// days the walk's day is after the log's first (the fixes moved back by as many).
pub fn lay_on_walk_days(fixes: &mut [Fix], walk_s: (f64, f64)) -> i64 {
    let (t0, t1) = fixes
        .iter()
        .map(|f| f.t)
        .filter(|t| t.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), t| {
            (a.min(t), b.max(t))
        });
    let (w0, w1) = walk_s;
    if !(t0 <= t1 && w0.is_finite() && w1.is_finite() && w0 <= w1) {
        return 0;
    }
    let cover = |k: i64| {
        let shift = k as f64 * DAY_S;
        ((t1 - shift).min(w1) - (t0 - shift).max(w0)).max(0.0)
    };
    let k0 = ((t0 - w0) / DAY_S).round() as i64;
    let best = [k0 - 1, k0, k0 + 1]
        .into_iter()
        .filter(|&k| k != 0)
        .max_by(|&a, &b| cover(a).total_cmp(&cover(b)))
        .filter(|&k| cover(k) > cover(0))
        .unwrap_or(0);
    if best != 0 {
        let shift = best as f64 * DAY_S;
        for f in fixes.iter_mut() {
            f.t -= shift;
        }
    }
    best
}
