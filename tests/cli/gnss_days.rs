//! Positions of more than one day: a positions.csv's rows carry their UTC date, so a file of
//! two days tells them apart (refused, naming the days and their lines, as a log of two days
//! is), a walk across midnight runs on by its dates, and a file written before the date
//! column (ten columns) still reads, its ambiguity said where it matters: two recordings in
//! it refused by their lines, a pause of an hour or more warned of by its lines.

use crate::support::cmd::{assert_fails_saying, json, text};
use crate::support::gnss::{
    log_fixes, map_survey, moved, simulate_survey_with_gnss, write_positions, write_positions_dated,
};
use crate::support::tmp::tmp;
use fluxmap::survey::gnss_track::Fix;
use std::path::Path;

/// 2026-12-24 and 2026-12-25, days since 1970.
const DEC_24: i64 = 20_811;
const DEC_25: i64 = 20_812;

/// The walk's fixes at 10:00 on: another walk's (this one 8 m east) then, the next day at the
/// same times, the first fifth of this one's, as two sessions' files concatenated.
fn two_days(log: &Path) -> (Vec<Fix>, Vec<Fix>) {
    let at_ten = |f: &Fix| Fix {
        utc_s: f.utc_s.map(|u| u + 36_000.0),
        ..*f
    };
    let fixes = log_fixes(log);
    let day1: Vec<Fix> = fixes.iter().map(|f| at_ten(&moved(f, 8.0, 0.0))).collect();
    let day2: Vec<Fix> = fixes[..fixes.len() / 5].iter().map(at_ten).collect();
    (day1, day2)
}

/// The survey CSV `from` written to `to` with `shift_s` added to each row's time.
fn survey_shifted(from: &Path, to: &Path, shift_s: f64) {
    let text_in = std::fs::read_to_string(from).unwrap();
    let mut out = String::new();
    for (k, l) in text_in.lines().enumerate() {
        match l.split_once(',') {
            Some((t, rest)) if k > 0 => {
                let t: f64 = t.parse().unwrap();
                out.push_str(&format!("{},{rest}\n", t + shift_s));
            }
            _ => out.push_str(&format!("{l}\n")),
        }
    }
    std::fs::write(to, out).unwrap();
}

/// Seen: a positions.csv of two days at the same times (two sessions' files concatenated) mapped
/// a survey of the second day by the first day's fixes (another field's, 8 m off), the second
/// day's rows "screened out of time order". Dated, it is refused naming the days, their lines
/// and the line to cut it at; undated (a file written before the date column), naming the two
/// lines where the time of day goes back and stays.
#[test]
fn a_positions_file_of_two_days_is_refused_naming_the_days_and_lines() {
    let d = tmp();
    let (survey, log) = simulate_survey_with_gnss(d.path(), "rtk", 11);
    let at_ten = d.path().join("at-ten.csv");
    survey_shifted(&survey, &at_ten, 36_000.0);
    let (day1, day2) = two_days(&log);
    // The header is line 1: day 2 begins at line n1 + 2.
    let cut = day1.len() + 2;
    let dated = write_positions_dated(
        &d.path().join("dated"),
        day1.iter()
            .map(|f| (f, Some(DEC_24)))
            .chain(day2.iter().map(|f| (f, Some(DEC_25)))),
    );
    let o = map_survey(&at_ten, &dated);
    assert_fails_saying(&o, "positions.csv: the file holds 2 days");
    assert_fails_saying(
        &o,
        &format!("2026-12-24 ({} fixes, lines 2–{})", day1.len(), cut - 1),
    );
    assert_fails_saying(
        &o,
        &format!("2026-12-25 ({} fixes, lines {cut}–the end)", day2.len()),
    );
    assert_fails_saying(&o, &format!("cut it at line {cut}"));
    let both: Vec<Fix> = day1.iter().chain(&day2).copied().collect();
    let undated = write_positions(&d.path().join("undated"), &both);
    let o = map_survey(&at_ten, &undated);
    assert_fails_saying(&o, "the file holds two recordings");
    assert_fails_saying(&o, &format!("from line {} (10:05:", cut - 1));
    assert_fails_saying(&o, &format!("to line {cut} (10:00:00)"));
    assert_fails_saying(&o, &format!("cut it at line {cut}"));
    assert!(!text(&o).contains("screened"), "{}", text(&o));
}

/// A dated positions.csv across midnight (its dates rolling over) maps as the walk does; an
/// undated one whose fixes pause two hours (a morning's fixes, then the walk) maps, warning
/// by its lines that the fixes after the pause are taken as of the same day.
#[test]
fn a_dated_file_runs_on_across_midnight_and_an_undated_pause_is_warned() {
    let d = tmp();
    let (survey, log) = simulate_survey_with_gnss(d.path(), "rtk", 11);
    let fixes = log_fixes(&log);
    let clean = json(&map_survey(&survey, &log));
    const SHIFT_S: f64 = 86_300.0;
    let late: Vec<Fix> = fixes
        .iter()
        .map(|f| Fix {
            utc_s: f.utc_s.map(|u| (u + SHIFT_S) % 86_400.0),
            ..*f
        })
        .collect();
    let dated = write_positions_dated(
        &d.path().join("midnight"),
        late.iter().map(|f| {
            let day = if f.utc_s.is_some_and(|u| u >= SHIFT_S - 1.0) {
                DEC_24
            } else {
                DEC_25
            };
            (f, Some(day))
        }),
    );
    let late_survey = d.path().join("late.csv");
    survey_shifted(&survey, &late_survey, SHIFT_S);
    let o = map_survey(&late_survey, &dated);
    assert!(o.status.success(), "{}", text(&o));
    let r = json(&o);
    assert_eq!(r["gnss"]["strips_by_gnss"], 21, "{}", r["gnss"]);
    assert_eq!(
        r["gnss"]["targets"].as_array().map(Vec::len),
        clean["gnss"]["targets"].as_array().map(Vec::len)
    );
    // A morning's fixes at 08:00, standing where the walk begins, then the walk at 10:00.
    let morning = (0..50).map(|k| Fix {
        utc_s: Some(28_800.0 + 0.2 * f64::from(k)),
        ..fixes[0]
    });
    let walk = fixes.iter().map(|f| Fix {
        utc_s: f.utc_s.map(|u| u + 36_000.0),
        ..*f
    });
    let paused: Vec<Fix> = morning.chain(walk).collect();
    let undated = write_positions(&d.path().join("paused"), &paused);
    let at_ten = d.path().join("at-ten.csv");
    survey_shifted(&survey, &at_ten, 36_000.0);
    let o = map_survey(&at_ten, &undated);
    assert!(o.status.success(), "{}", text(&o));
    let r = json(&o);
    let said = r["warnings"].to_string();
    assert!(
        said.contains("no fix for 2.0 h from line 51 (08:00:09) to line 52 (10:00:00)")
            && said.contains("its rows have no date"),
        "{said}"
    );
    assert_eq!(r["gnss"]["strips_by_gnss"], 21, "{}", r["gnss"]);
}
