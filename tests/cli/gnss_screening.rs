//! Positions from a receiver or a positioned file that must not give a silent wrong answer or
//! a misleading error (the attack on the program found each on main): one fix 10 km from the
//! rest of a walk, fixes out of time order, a log across midnight, a positioned file with one
//! point 5 km away. Each is screened and said (the count, the first by its line), or refused
//! saying why; a walk with one injected jump maps to the targets of the walk without it.

use crate::support::cmd::{assert_fails_saying, json, run_no_color as run, targets_xy, text};
use crate::support::gnss::{
    log_fixes, map_survey, moved, nmea_text, nmea_text_dated, plan_xy_of,
    simulate_survey_with_gnss, write_positions,
};
use crate::support::gnss_walk::{WalkSpec, headless_walk, map_walk, write_headless_session};
use crate::support::positioned::{THREE, simulate_args};
use crate::support::tmp::{arg, tmp};
use fluxmap::survey::gnss_track::Fix;
use serde_json::Value;
use std::path::Path;

/// The targets of a GNSS-positioned map report in the plan's metres.
fn placed_targets(r: &Value) -> Vec<(f64, f64)> {
    r["gnss"]["targets"]
        .as_array()
        .expect("gnss.targets")
        .iter()
        .map(|t| {
            plan_xy_of(
                t["easting_m"].as_f64().unwrap(),
                t["northing_m"].as_f64().unwrap(),
            )
        })
        .collect()
}

/// As many targets in `a` as in `b`, each within 0.05 m of its nearest; the worst, m.
fn same_targets(a: &[(f64, f64)], b: &[(f64, f64)], what: &str) -> f64 {
    assert_eq!(a.len(), b.len(), "{what}: {a:?} vs {b:?}");
    let mut worst: f64 = 0.0;
    for p in a {
        let d = b
            .iter()
            .map(|q| (q.0 - p.0).hypot(q.1 - p.1))
            .fold(f64::INFINITY, f64::min);
        worst = worst.max(d);
    }
    assert!(
        worst <= 0.05,
        "{what}: a target moved {worst:.3} m: {a:?} vs {b:?}"
    );
    worst
}

/// The walk's fixes with one moved `dx, dy` m: the fix at `at` of them.
fn with_jump(fixes: &[Fix], at: usize, dx: f64, dy: f64) -> Vec<Fix> {
    let mut f = fixes.to_vec();
    f[at] = moved(&f[at], dx, dy);
    f
}

/// Seen on main: a loose positions.csv with one fix 10 km off refused "grid too large"; an NMEA
/// log whose first fix was the glitch refused the ten good fixes after it as glitches and
/// framed the map about the glitch.
#[test]
fn one_fix_ten_km_away_is_screened_counted_and_the_targets_stay() {
    let d = tmp();
    let (survey, log) = simulate_survey_with_gnss(d.path(), "rtk", 11);
    let fixes = log_fixes(&log);
    let clean = json(&map_survey(&survey, &log));
    let truth = placed_targets(&clean);
    assert_eq!(clean["gnss"]["screened"]["jumps"], 0, "{}", clean["gnss"]);
    let mid = fixes.len() / 2;
    for (name, at) in [("mid", mid), ("first", 0), ("last", fixes.len() - 1)] {
        let jumped = with_jump(&fixes, at, 7_000.0, 7_000.0);
        let csv = write_positions(&d.path().join(name), &jumped);
        let nmea = d.path().join(format!("{name}.nmea"));
        std::fs::write(&nmea, nmea_text(&jumped)).unwrap();
        for positions in [&csv, &nmea] {
            let o = map_survey(&survey, positions);
            assert!(
                o.status.success(),
                "{name} {}: {}",
                positions.display(),
                text(&o)
            );
            let r = json(&o);
            let s = &r["gnss"]["screened"];
            assert_eq!(s["jumps"], 1, "{name}: {s}");
            assert_eq!(s["out_of_order"], 0, "{name}: {s}");
            assert_eq!(r["gnss"]["strips"], clean["gnss"]["strips"], "{name}");
            let worst = same_targets(&placed_targets(&r), &truth, name);
            let said = r["warnings"].to_string();
            assert!(
                said.contains("1 fix screened as a jump (> 100 m/s from its neighbours)"),
                "{name}: {said}"
            );
            // Named by its line: a positions.csv's row is line at + 2 (the header first); a
            // log's fix its GGA, three sentences an epoch.
            let line = if positions == &csv {
                at + 2
            } else {
                3 * at + 1
            };
            assert!(
                said.contains(&format!("first at line {line}: 9"))
                    && said.contains(" m from the fix at line "),
                "{name}: {said}"
            );
            eprintln!(
                "{name} jump in {}: 1 screened, targets within {worst:.4} m",
                positions.display()
            );
        }
    }
}

/// A recording whose fixes all lie far away (a real offset, not a glitch) maps as any other,
/// and a true gap (a minute without a fix) is no jump.
#[test]
fn a_walk_far_away_and_a_minute_without_a_fix_are_no_jumps() {
    let d = tmp();
    let (survey, log) = simulate_survey_with_gnss(d.path(), "rtk", 11);
    let fixes: Vec<Fix> = log_fixes(&log)
        .iter()
        .filter(|f| !(100.0..160.0).contains(&f.t))
        .map(|f| moved(f, 40_000.0, -25_000.0))
        .collect();
    let csv = write_positions(&d.path().join("far"), &fixes);
    let o = map_survey(&survey, &csv);
    assert!(o.status.success(), "{}", text(&o));
    let r = json(&o);
    assert_eq!(r["gnss"]["screened"]["jumps"], 0, "{}", r["gnss"]);
    assert!(
        r["gnss"]["strips"].as_str().unwrap().contains('P'),
        "{}",
        r["gnss"]
    );
}

/// Seen on main: a positions.csv whose rows were shuffled refused "no strip has a fix along
/// it"; a few stray rows were taken as they came, the strips about them lost without a word.
#[test]
fn fixes_out_of_time_order_are_named_screened_when_few_and_refused_when_most() {
    let d = tmp();
    let (survey, log) = simulate_survey_with_gnss(d.path(), "rtk", 11);
    let fixes = log_fixes(&log);
    // Two rows moved later in the file (a stray copy, an edit).
    let mut stray = fixes.clone();
    let a = stray.remove(400);
    stray.insert(900, a);
    let b = stray.remove(1000);
    stray.insert(1300, b);
    let csv = write_positions(&d.path().join("stray"), &stray);
    let o = map_survey(&survey, &csv);
    assert!(o.status.success(), "{}", text(&o));
    let r = json(&o);
    assert_eq!(r["gnss"]["screened"]["out_of_order"], 2, "{}", r["gnss"]);
    assert_eq!(r["gnss"]["screened"]["jumps"], 0, "{}", r["gnss"]);
    let said = r["warnings"].to_string();
    assert!(
        said.contains("2 fixes out of time order screened")
            && said.contains("first at line 902: time ")
            && said.contains(" s goes back from "),
        "{said}"
    );
    let clean = json(&map_survey(&survey, &log));
    same_targets(&placed_targets(&r), &placed_targets(&clean), "stray rows");
    // Shuffled: refused, saying so.
    let shuffled: Vec<Fix> = (0..fixes.len())
        .map(|k| fixes[(k * 389) % fixes.len()])
        .collect();
    let csv = write_positions(&d.path().join("shuffled"), &shuffled);
    let o = map_survey(&survey, &csv);
    assert_fails_saying(&o, "positions.csv: not in time order:");
    assert_fails_saying(
        &o,
        "fixes are out of the order of their times (first at line ",
    );
    // The same as a session's own positions.csv (its clock the session's).
    let session = d.path().join("session-shuffled");
    let samples = crate::support::gnss_session::survey_samples(&survey);
    write_headless_session(&session, &samples, &shuffled);
    let o = run(&["map", session.to_str().unwrap(), "--uncalibrated"]);
    assert_fails_saying(&o, "not in time order");
}

/// A log across midnight (UTC 23:58:20 to 00:04) is no time going back: the clock runs on.
#[test]
fn a_log_across_midnight_maps_as_the_same_walk_by_day() {
    let d = tmp();
    let (survey, log) = simulate_survey_with_gnss(d.path(), "rtk", 11);
    let nmea = across_midnight_log(d.path(), &log, true);
    // The recording on the same clock, run on past midnight.
    let late_survey = d.path().join("midnight.csv");
    shift_survey(&survey, &late_survey, |t| t + MIDNIGHT_SHIFT_S);
    let o = map_survey(&late_survey, &nmea);
    assert!(o.status.success(), "{}", text(&o));
    let r = json(&o);
    assert_eq!(r["gnss"]["screened"]["out_of_order"], 0, "{}", r["gnss"]);
    assert_eq!(r["gnss"]["strips_by_gnss"], 21, "{}", r["gnss"]);
    let clean = json(&map_survey(&survey, &log));
    same_targets(&placed_targets(&r), &placed_targets(&clean), "midnight");
}

/// Seen: a survey whose own clock is the time of day (23:58:20 … 23:59:59.996, then 0.000 …)
/// had no positions after midnight: the fixes ran on past 86,400 s, the samples began again at
/// 0. The samples are matched by their time of day on the fixes' day, so the walk maps as the
/// same walk, whether the log's RMC dates roll over or it sends GGA alone (no date: the day
/// after the fix before).
#[test]
fn a_survey_whose_clock_turns_over_at_midnight_is_positioned_after_it() {
    let d = tmp();
    let (survey, log) = simulate_survey_with_gnss(d.path(), "rtk", 11);
    let clean = json(&map_survey(&survey, &log));
    let wrapped = d.path().join("wrapped.csv");
    shift_survey(&survey, &wrapped, |t| (t + MIDNIGHT_SHIFT_S) % 86_400.0);
    for dated in [true, false] {
        let nmea = across_midnight_log(d.path(), &log, dated);
        let o = map_survey(&wrapped, &nmea);
        assert!(o.status.success(), "dated {dated}: {}", text(&o));
        let r = json(&o);
        assert_eq!(
            r["gnss"]["strips_by_gnss"], 21,
            "dated {dated}: {}",
            r["gnss"]
        );
        same_targets(
            &placed_targets(&r),
            &placed_targets(&clean),
            &format!("wrapped survey, dated {dated}"),
        );
    }
}

/// Seen: a survey begun after midnight (its clock 00:00:10 on) by a log begun before it (the
/// receiver switched on at 23:59:30 and left standing) had no positions at all ("no strip has
/// a fix along it"): the log's clock ran on past 86,400 s from its first day, the survey's is
/// its time of day. The fixes are laid on the survey's day, whether the log's RMC dates say it
/// or it sends GGA alone.
#[test]
fn a_survey_begun_after_midnight_is_positioned_by_a_log_begun_before_it() {
    let d = tmp();
    let (survey, log) = simulate_survey_with_gnss(d.path(), "rtk", 11);
    let clean = json(&map_survey(&survey, &log));
    const START_S: f64 = 10.0;
    let fixes = log_fixes(&log);
    let first = fixes[0];
    // Standing where the walk begins from 23:59:30 to midnight, 5 Hz, then the walk from
    // 00:00:10.
    let standing = (0..150).map(|k| Fix {
        utc_s: Some(86_370.0 + 0.2 * f64::from(k)),
        ..first
    });
    let walk = fixes.iter().map(|f| Fix {
        utc_s: f.utc_s.map(|u| u + START_S),
        ..*f
    });
    let all: Vec<Fix> = standing.chain(walk).collect();
    let dated = all.iter().map(|f| {
        let date = if f.utc_s.is_some_and(|u| u >= 86_000.0) {
            (31, 12, 25)
        } else {
            (1, 1, 26)
        };
        (f, date)
    });
    let text_dated = nmea_text_dated(dated);
    let gga_only: String = text_dated
        .lines()
        .filter(|l| !l.contains("RMC,"))
        .map(|l| format!("{l}\r\n"))
        .collect();
    let late_survey = d.path().join("after-midnight.csv");
    shift_survey(&survey, &late_survey, |t| t + START_S);
    for (name, body) in [("dated", text_dated), ("gga", gga_only)] {
        let nmea = d.path().join(format!("before-midnight-{name}.nmea"));
        std::fs::write(&nmea, body).unwrap();
        let o = map_survey(&late_survey, &nmea);
        assert!(o.status.success(), "{name}: {}", text(&o));
        let r = json(&o);
        assert_eq!(r["gnss"]["strips_by_gnss"], 21, "{name}: {}", r["gnss"]);
        same_targets(&placed_targets(&r), &placed_targets(&clean), name);
    }
}

/// The simulated walk's UTC moved so it crosses midnight (23:58:20 to 00:04).
const MIDNIGHT_SHIFT_S: f64 = 86_300.0;

/// The simulated `log` moved across midnight ([`MIDNIGHT_SHIFT_S`]), in `dir`: with RMC dates
/// that roll over at midnight as a receiver's do (`dated`), or GGA and GST alone (no date).
fn across_midnight_log(dir: &Path, log: &Path, dated: bool) -> std::path::PathBuf {
    let late: Vec<Fix> = log_fixes(log)
        .iter()
        .map(|f| Fix {
            utc_s: f.utc_s.map(|u| (u + MIDNIGHT_SHIFT_S) % 86_400.0),
            ..*f
        })
        .collect();
    let with_dates = late.iter().map(|f| {
        let before_midnight = f.utc_s.is_some_and(|u| u >= MIDNIGHT_SHIFT_S - 1_000.0);
        (
            f,
            if before_midnight {
                (31, 12, 25)
            } else {
                (1, 1, 26)
            },
        )
    });
    let mut text = nmea_text_dated(with_dates);
    let name = if dated {
        "midnight.nmea"
    } else {
        text = text
            .lines()
            .filter(|l| !l.contains("RMC,"))
            .map(|l| format!("{l}\r\n"))
            .collect();
        "midnight-gga.nmea"
    };
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// The survey CSV `from` written to `to` with each row's time `t` made `shift(t)`.
fn shift_survey(from: &Path, to: &Path, shift: impl Fn(f64) -> f64) {
    let text_in = std::fs::read_to_string(from).unwrap();
    let mut shifted = String::new();
    for (k, l) in text_in.lines().enumerate() {
        if k == 0 {
            shifted.push_str(l);
        } else {
            let (t, rest) = l.split_once(',').unwrap();
            let t: f64 = t.parse().unwrap();
            shifted.push_str(&format!("{},{rest}", shift(t)));
        }
        shifted.push('\n');
    }
    std::fs::write(to, shifted).unwrap();
}

/// Seen: a log of two days' walks at the same clock times (its RMC dates saying two days) was
/// refused "were its rows sorted or shuffled?". By date and time it is in order; but the
/// survey's clock is the time of day, which names a moment on each day, so it is refused
/// saying it holds two days, naming them and the line to cut it at. A walk across midnight
/// whose date rolls over at midnight maps as before (the next test).
#[test]
fn a_log_of_two_days_at_the_same_clock_times_is_refused_naming_the_days() {
    let d = tmp();
    let (survey, log) = simulate_survey_with_gnss(d.path(), "rtk", 11);
    let fixes = log_fixes(&log);
    let two_days = fixes
        .iter()
        .map(|f| (f, (24, 12, 26)))
        .chain(fixes.iter().map(|f| (f, (25, 12, 26))));
    let nmea = d.path().join("two-days.nmea");
    std::fs::write(&nmea, nmea_text_dated(two_days)).unwrap();
    let o = map_survey(&survey, &nmea);
    assert_fails_saying(&o, "two-days.nmea: the log holds 2 days");
    assert_fails_saying(&o, "2026-12-24");
    assert_fails_saying(&o, "2026-12-25");
    // Three sentences an epoch: the second day begins at line 3 n + 1.
    assert_fails_saying(&o, &format!("cut it at line {}", 3 * fixes.len() + 1));
    assert!(!text(&o).contains("sorted or shuffled"), "{}", text(&o));
    assert!(text(&o).lines().count() <= 2, "{}", text(&o));
}

/// A headless walk (`record --gnss`, no plan) with one fix 10 km off: the same targets, held
/// and bounded, one fix screened.
#[test]
fn a_headless_walk_with_one_jump_maps_as_without_it_held_and_bounded() {
    let d = tmp();
    let spec = WalkSpec::rtk(8, 5.0);
    let dir = headless_walk(d.path(), &spec);
    let clean = map_walk(&dir, &[]);
    let fixes = fluxmap::io::gnss::positions::read_positions(
        &dir.join("positions.csv"),
        fluxmap::io::gnss::FixClock::Arrival,
        Some(crate::support::gnss::sim_frame()),
    )
    .expect("positions.csv reads")
    .0;
    let jumped = with_jump(&fixes, fixes.len() / 3, 10_000.0, 0.0);
    let samples = fluxmap::io::session::read_session_samples(&dir)
        .unwrap()
        .samples;
    let jdir = d.path().join("jumped");
    write_headless_session(&jdir, &samples, &jumped);
    for how in ["--in-memory", "--bounded"] {
        let w = map_walk(&jdir, &[how]);
        let s = &w.report["screened_fixes"];
        assert_eq!(s["jumps"], 1, "{how}: {s}");
        assert!(
            w.report["warnings"]
                .to_string()
                .contains("screened as a jump"),
            "{how}: {}",
            w.said
        );
        assert_eq!(w.report["strips"], clean.report["strips"], "{how}");
        let worst = same_targets(&targets_xy(&w.report), &targets_xy(&clean.report), how);
        eprintln!("headless walk {how}: 1 screened, targets within {worst:.4} m");
    }
}

/// Seen: a fix repeated at its time and place (an epoch sent twice) is kept, and the headless
/// walk broke its line at the zero-length gap between the two. A zero-length step is no gap:
/// the same lines and targets as without the repeat.
#[test]
fn a_headless_walk_with_one_fix_repeated_maps_as_without_it() {
    let d = tmp();
    let spec = WalkSpec::rtk(8, 5.0);
    let dir = headless_walk(d.path(), &spec);
    let clean = map_walk(&dir, &[]);
    let fixes = fluxmap::io::gnss::positions::read_positions(
        &dir.join("positions.csv"),
        fluxmap::io::gnss::FixClock::Arrival,
        Some(crate::support::gnss::sim_frame()),
    )
    .expect("positions.csv reads")
    .0;
    // A fix along a line (the walker moving), sent twice.
    let at = (fixes.len() / 3..fixes.len())
        .find(|&i| (fixes[i].x_m - fixes[i - 1].x_m).hypot(fixes[i].y_m - fixes[i - 1].y_m) > 0.1)
        .expect("the walker moves");
    let mut twice = fixes.clone();
    twice.insert(at, fixes[at]);
    let samples = fluxmap::io::session::read_session_samples(&dir)
        .unwrap()
        .samples;
    let tdir = d.path().join("twice");
    write_headless_session(&tdir, &samples, &twice);
    for how in ["--in-memory", "--bounded"] {
        let w = map_walk(&tdir, &[how]);
        assert_eq!(w.lines, clean.lines, "{how}: {}", w.report["strips"]);
        assert_eq!(w.report["strips"], clean.report["strips"], "{how}");
        let worst = same_targets(&targets_xy(&w.report), &targets_xy(&clean.report), how);
        eprintln!(
            "headless walk {how}, one fix twice: {} lines, targets within {worst:.4} m",
            w.lines
        );
    }
}

/// Seen on main: a positioned file with one point 5 km from the rest gridded 0 % filled, the
/// only word a line "turning back on itself".
#[test]
fn a_positioned_file_with_one_point_5_km_away_screens_it_by_its_line() {
    let d = tmp();
    let site = arg(&d, "site.dat");
    let o = run(&simulate_args("geometrics", &THREE, 0.0, 4, &site));
    assert!(o.status.success(), "{}", text(&o));
    let body = std::fs::read_to_string(&site).unwrap();
    // Line 1000 of the file (the header first): its X 5 km further east.
    let far: String = body
        .lines()
        .enumerate()
        .map(|(k, l)| {
            if k + 1 == 1000 {
                let (x, rest) = l.split_once('\t').unwrap();
                format!("{}\t{rest}\n", x.parse::<f64>().unwrap() + 5_000.0)
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    let far_path = arg(&d, "far.dat");
    std::fs::write(&far_path, far).unwrap();
    let targets = targets_xy;
    for command in ["grid", "map"] {
        for how in ["--in-memory", "--bounded"] {
            let report = |f: &str| {
                let o = run(&[command, f, "--json", how]);
                assert!(o.status.success(), "{command} {how}: {}", text(&o));
                json(&o)
            };
            let (clean, r) = (report(&site), report(&far_path));
            assert_eq!(r["points_screened"], 1, "{command} {how}");
            assert_eq!(clean["points_screened"], 0, "{command} {how}");
            for key in ["nx", "ny", "x0_m", "y0_m", "filled_pct"] {
                assert_eq!(
                    r["grid"][key], clean["grid"][key],
                    "{command} {how}: grid {key}"
                );
            }
            let said = r["warnings"].to_string();
            assert!(
                said.contains("1 point screened as a jump")
                    && said.contains("first at line 1000: 5000 m from the point at line 999"),
                "{command} {how}: {said}"
            );
            same_targets(&targets(&r), &targets(&clean), command);
        }
    }
    // Two surveys 3 km apart in one file: nothing screened, the empty grid said.
    let two: String = body
        .lines()
        .enumerate()
        .map(|(k, l)| {
            if k >= 3000 {
                let (x, rest) = l.split_once('\t').unwrap();
                format!("{}\t{rest}\n", x.parse::<f64>().unwrap() + 3_000.0)
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    let two_path = arg(&d, "two.dat");
    std::fs::write(&two_path, two).unwrap();
    let o = run(&["grid", &two_path, "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let r = json(&o);
    assert_eq!(r["points_screened"], 0);
    assert!(
        r["warnings"].to_string().contains("% filled"),
        "{}",
        r["warnings"]
    );
}

/// Seen by a surveyor: a positions.csv row whose e_m moved 10 km (an edit, a tool that rewrote
/// the eastings) mapped as if nothing was wrong, without a word: the positions come from
/// lat_deg/lon_deg, and e_m/n_m are only their copy. A row whose copy disagrees is refused by
/// its line, so no one believes the file holds what it does not.
#[test]
fn a_positions_row_whose_easting_disagrees_with_its_lat_lon_is_refused_by_its_line() {
    let d = tmp();
    let (survey, log) = simulate_survey_with_gnss(d.path(), "rtk", 11);
    let fixes = log_fixes(&log);
    let csv = write_positions(&d.path().join("edited"), &fixes);
    let text_of = std::fs::read_to_string(&csv).unwrap();
    let mut lines: Vec<String> = text_of.lines().map(String::from).collect();
    let at = lines.len() / 2;
    let mut f: Vec<String> = lines[at].split(',').map(String::from).collect();
    f[4] = format!("{:.4}", f[4].parse::<f64>().unwrap() + 10_000.0);
    lines[at] = f.join(",");
    std::fs::write(&csv, lines.join("\n") + "\n").unwrap();
    let o = map_survey(&survey, &csv);
    assert_fails_saying(&o, &format!("positions.csv, line {}", at + 1));
    assert_fails_saying(&o, "e_m");
    assert_fails_saying(&o, "lat_deg");
}

/// Seen (the attack on the screening): a receiver stamping whole seconds at 5 Hz (its GGA and
/// RMC times `hhmmss.00`) gave five fixes a second at one time in different places, mapped
/// without a word: 5 targets for the walk's 2, one 0.6 m off. Refused, saying the times
/// repeat, by its first line; a few repeats among many fixes are said, not refused.
#[test]
fn fixes_stamped_in_whole_seconds_are_refused_saying_so() {
    let d = tmp();
    let (survey, log) = simulate_survey_with_gnss(d.path(), "rtk", 11);
    let fixes = log_fixes(&log);
    let whole: Vec<Fix> = fixes
        .iter()
        .map(|f| Fix {
            utc_s: f.utc_s.map(f64::floor),
            ..*f
        })
        .collect();
    let nmea = d.path().join("whole.nmea");
    std::fs::write(&nmea, nmea_text(&whole)).unwrap();
    let o = map_survey(&survey, &nmea);
    assert_fails_saying(&o, "share the time of the fix before them at another place");
    assert_fails_saying(&o, "whole.nmea");
    assert!(text(&o).lines().count() <= 2, "{}", text(&o));
    // Two epochs among a walk's stamped alike: mapped, and said once.
    let mut two = fixes.clone();
    let moving = |from: usize| {
        (from..fixes.len())
            .find(|&i| {
                (fixes[i].x_m - fixes[i - 1].x_m).hypot(fixes[i].y_m - fixes[i - 1].y_m) > 0.15
            })
            .expect("the walker moves")
    };
    for at in [moving(fixes.len() / 3), moving(2 * fixes.len() / 3)] {
        two[at].utc_s = two[at - 1].utc_s;
    }
    let nmea = d.path().join("two.nmea");
    std::fs::write(&nmea, nmea_text(&two)).unwrap();
    let o = map_survey(&survey, &nmea);
    assert!(o.status.success(), "{}", text(&o));
    let r = json(&o);
    assert_eq!(r["gnss"]["screened"]["repeated_times"], 2, "{}", r["gnss"]);
    let said = r["warnings"].to_string();
    assert_eq!(
        said.matches("share the time of the fix before them")
            .count(),
        1,
        "{said}"
    );
}

/// A survey recording positioned by GNSS whose sensor dropped out for 5 s mid-walk: the
/// time check closed the gap (the times after it shifted back 5 s, "so the gap is not
/// walked"), so every sample after it took the fix of 5 s before: the strips after the gap
/// were mapped metres from where they were walked. Positioned by GNSS, the times are the link
/// to the fixes: they are kept as recorded (the gap is a gap on the map), and the report says
/// the jump and what it would mean if the clock stepped instead.
#[test]
fn a_dropout_in_a_gnss_positioned_recording_keeps_its_times() {
    let d = tmp();
    let (survey, log) = simulate_survey_with_gnss(d.path(), "rtk", 12);
    let clean = json(&map_survey(&survey, &log));
    let text_in = std::fs::read_to_string(&survey).unwrap();
    let rows: Vec<&str> = text_in.lines().collect();
    let t_of = |l: &str| -> f64 { l.split(',').next().unwrap().parse().unwrap() };
    let (t0, t1) = (t_of(rows[1]), t_of(rows[rows.len() - 1]));
    // 5 s of rows gone a third of the way through the walk.
    let gap_from = t0 + (t1 - t0) / 3.0;
    let kept: Vec<&str> = rows
        .iter()
        .enumerate()
        .filter(|&(k, l)| k == 0 || !(gap_from..gap_from + 5.0).contains(&t_of(l)))
        .map(|(_, l)| *l)
        .collect();
    let dropped = d.path().join("dropout.csv");
    std::fs::write(&dropped, kept.join("\n") + "\n").unwrap();
    let o = map_survey(&dropped, &log);
    assert!(o.status.success(), "{}", text(&o));
    let r = json(&o);
    let said = r["warnings"].to_string();
    assert!(
        said.contains("dropout.csv:"),
        "the jump named by line: {said}"
    );
    assert!(!said.contains("shifted"), "the times kept: {said}");
    same_targets(&placed_targets(&r), &placed_targets(&clean), "dropout");
}
