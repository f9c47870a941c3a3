//! The epochs that give no fix: each is a kept reject with its reason (the attacker's log).

use super::*;
use crate::survey::gnss_track::FixQuality;

/// A GGA at `utc_s` at (`lat`, `lon`) of `quality`, with its checksum.
fn gga(utc_s: f64, lat: f64, lon: f64, quality: u8) -> String {
    gga_hdop(utc_s, lat, lon, quality, Some(0.8))
}

/// [`gga`] with its HDOP.
fn gga_hdop(utc_s: f64, lat: f64, lon: f64, quality: u8, hdop: Option<f64>) -> String {
    nmea::format_gga(&nmea::Gga {
        talker: "GP".into(),
        utc_s: Some(utc_s),
        lat_deg: Some(lat),
        lon_deg: Some(lon),
        quality,
        satellites: Some(12),
        hdop,
        altitude_m: Some(20.0),
    })
}

/// Walking east at 1 m/s from (59°, 18°) for `n` seconds from `t0`.
fn walk(t0: f64, n: usize) -> Vec<String> {
    (0..n)
        .map(|k| gga(t0 + k as f64, 59.0, 18.0 + k as f64 / 57_300.0, 4))
        .collect()
}

fn assemble(lines: &[String]) -> (Vec<Fix>, Vec<NmeaReject>) {
    let mut a = FixAssembler::new(FixClock::Utc, None);
    let mut fixes: Vec<Fix> = lines.iter().flat_map(|l| a.push_line(l, 0.0)).collect();
    fixes.extend(a.finish());
    (fixes, a.take_rejects())
}

fn reasons(rejects: &[NmeaReject]) -> Vec<String> {
    rejects.iter().map(|r| r.error.to_string()).collect()
}

/// Seen: one GGA with an old UTC took ten strips off GNSS, with no reject and no word.
#[test]
fn a_fix_whose_utc_goes_back_is_a_reject_not_a_fix() {
    let mut lines = walk(36_000.0, 20);
    lines.insert(10, gga(20.0, 59.0, 18.0, 4));
    let (fixes, rejects) = assemble(&lines);
    assert_eq!(fixes.len(), 20);
    assert!(fixes.windows(2).all(|w| w[1].t > w[0].t));
    assert_eq!(rejects.len(), 1, "{:?}", reasons(&rejects));
    assert_eq!(rejects[0].line_no, 11);
    assert!(
        reasons(&rejects)[0].contains("not after"),
        "{:?}",
        reasons(&rejects)
    );
}

/// Seen: one RTK fix at longitude 180° made the grid 78,502,366 cells wide.
#[test]
fn a_glitch_far_from_the_walk_is_a_reject_and_the_walk_goes_on() {
    let mut lines = walk(36_000.0, 20);
    lines[8] = gga(36_008.0, 59.0, 180.0, 4);
    lines[12] = gga(36_012.0, -1.0, 18.0, 4);
    let (fixes, rejects) = assemble(&lines);
    assert_eq!(fixes.len(), 18, "{:?}", reasons(&rejects));
    assert!(
        fixes
            .iter()
            .all(|f| f.x_m.abs() < 100.0 && f.y_m.abs() < 100.0)
    );
    assert_eq!(rejects.len(), 2);
    assert!(
        reasons(&rejects).iter().all(|r| r.contains("a glitch")),
        "{:?}",
        reasons(&rejects)
    );
}

/// A receiver carried far away (many fixes in a row agreeing) is followed, not refused forever.
#[test]
fn many_fixes_in_a_row_at_a_new_place_are_taken_as_a_move() {
    let mut lines = walk(36_000.0, 5);
    lines.extend((0..30).map(|k| gga(36_005.0 + k as f64, 59.1, 18.0, 4)));
    let (fixes, rejects) = assemble(&lines);
    assert_eq!(
        rejects.len() as u32,
        JUMPS_TO_MOVE - 1,
        "{:?}",
        reasons(&rejects)
    );
    assert_eq!(fixes.len(), 35 - rejects.len());
}

/// Seen: GGAs of quality 0, RMC status V and latitude 90° vanished without a reject.
#[test]
fn epochs_without_a_usable_fix_are_kept_rejects_with_their_reason() {
    let mut lines = walk(36_000.0, 3);
    lines.push(gga(36_003.0, 59.0, 18.0, 0));
    lines.push(gga(36_004.0, 90.0, 18.0, 4));
    lines.push(nmea::with_checksum("GPRMC,100005.00,V,,,,,,,160126,,,N"));
    lines.extend(walk(36_006.0, 2));
    let (fixes, rejects) = assemble(&lines);
    assert_eq!(fixes.len(), 5);
    let why = reasons(&rejects);
    assert_eq!(why.len(), 3, "{why:?}");
    assert!(why[0].contains("quality 0"), "{why:?}");
    assert!(why[1].contains("latitude"), "{why:?}");
    assert!(why[2].contains("status V"), "{why:?}");
    assert_eq!(
        rejects.iter().map(|r| r.line_no).collect::<Vec<_>>(),
        vec![4, 5, 6]
    );
}

/// A walk across midnight is not a UTC going back.
#[test]
fn midnight_is_not_a_utc_going_back() {
    let lines: Vec<String> = (0..6)
        .map(|k| {
            let utc = (86_397.0 + k as f64) % 86_400.0;
            gga(utc, 59.0, 18.0 + k as f64 / 57_300.0, 4)
        })
        .collect();
    let (fixes, rejects) = assemble(&lines);
    assert_eq!(
        (fixes.len(), rejects.len()),
        (6, 0),
        "{:?}",
        reasons(&rejects)
    );
    let _ = FixQuality::RtkFixed;
}

/// Seen: a GGA with HDOP -1.20 (its checksum good) gave a fix, the HDOP quietly dropped. A
/// dilution of precision below zero is no measurement: the sentence is corrupt, a kept reject
/// with its reason and counted as any other bad field, and its epoch gives no fix from it.
#[test]
fn a_gga_with_a_negative_hdop_is_a_reject_not_a_fix() {
    let mut lines = walk(36_000.0, 6);
    lines[2] = gga_hdop(36_002.0, 59.0, 18.0 + 2.0 / 57_300.0, 4, Some(-1.2));
    let mut a = FixAssembler::new(FixClock::Utc, None);
    let mut fixes: Vec<Fix> = lines.iter().flat_map(|l| a.push_line(l, 0.0)).collect();
    fixes.extend(a.finish());
    let rejects = a.take_rejects();
    assert_eq!(fixes.len(), 5, "{:?}", reasons(&rejects));
    assert!(fixes.iter().all(|f| f.utc_s != Some(36_002.0)));
    assert_eq!(rejects.len(), 1, "{:?}", reasons(&rejects));
    assert_eq!(rejects[0].line_no, 3);
    assert_eq!(
        reasons(&rejects)[0],
        "GGA: field 8 ('-1.20'): a dilution of precision below zero"
    );
    assert_eq!((a.counts.other_rejects, a.counts.good), (1, 5));
    // An HDOP of zero is a (perfect) value, and an empty one no value: both fixes.
    let (fixes, rejects) = assemble(&[
        gga_hdop(36_000.0, 59.0, 18.0, 4, Some(0.0)),
        gga_hdop(36_001.0, 59.0, 18.0, 4, None),
    ]);
    assert_eq!(fixes.len(), 2, "{:?}", reasons(&rejects));
}

/// Seen: rejects taken as a live reader takes them (after every line) came out of line order:
/// an epoch's own reject is known only when the next epoch begins, and the bad lines inside it
/// had gone out before it. They come out in the order of their lines.
#[test]
fn rejects_taken_line_by_line_come_out_in_line_order() {
    let mut lines = walk(36_000.0, 4);
    lines.insert(1, gga(36_000.5, 59.0, 18.0, 0));
    lines.insert(2, "junk".into());
    lines.insert(
        3,
        gga(36_000.5, 59.0, 18.0, 0).replacen("GPGGA,", "GPGGA,9", 1),
    );
    lines.push(nmea::with_checksum("GPRMC,100004.00,V,,,,,,,160126,,,N"));
    lines.push("more junk".into());
    let mut a = FixAssembler::new(FixClock::Utc, None);
    let mut rejects = Vec::new();
    for l in &lines {
        a.push_line(l, 0.0);
        rejects.extend(a.take_rejects());
    }
    a.flush();
    rejects.extend(a.take_rejects());
    assert_eq!(
        rejects.iter().map(|r| r.line_no).collect::<Vec<_>>(),
        vec![2, 3, 4, 8, 9],
        "{:?}",
        reasons(&rejects)
    );
    let why = reasons(&rejects);
    assert!(why[0].contains("quality 0"), "{why:?}");
    assert!(why[1].contains("no leading '$'"), "{why:?}");
    assert!(why[2].contains("checksum mismatch"), "{why:?}");
    assert!(why[3].contains("status V"), "{why:?}");
    assert!(why[4].contains("no leading '$'"), "{why:?}");
}

/// The rejects held for an epoch under way are bounded: a stream of junk after a fix's first
/// sentence lets the epoch out (its fix too) rather than hold every line without end.
#[test]
fn a_storm_of_bad_lines_inside_an_epoch_is_not_held_without_end() {
    let mut a = FixAssembler::new(FixClock::Utc, None);
    let (mut fixes, mut rejects, mut most_held) = (0, Vec::new(), 0);
    // Two fixes (the first confirmed by the second), the second's epoch held open by junk.
    let two = [gga(35_999.0, 59.0, 18.0, 4), gga(36_000.0, 59.0, 18.0, 4)];
    for l in two.into_iter().chain((0..250).map(|k| format!("junk {k}"))) {
        fixes += a.push_line(&l, 0.0).len();
        most_held = most_held.max(a.held_rejects());
        rejects.extend(a.take_rejects());
    }
    assert_eq!(fixes, 2);
    assert_eq!(rejects.len(), 250);
    assert!(most_held <= MAX_HELD_REJECTS, "{most_held}");
    assert!(rejects.windows(2).all(|w| w[0].line_no < w[1].line_no));
}

/// A whole log read offline lets every fix out (the screening judges them from both
/// neighbours): a first fix that is the glitch costs no good fix after it, and its UTC runs on
/// past midnight, each fix with the line of its first sentence.
#[test]
fn a_log_read_offline_lets_every_fix_out_on_a_clock_that_runs_past_midnight() {
    let mut lines: Vec<String> = (0..6)
        .map(|k| {
            let utc = (86_397.0 + k as f64) % 86_400.0;
            gga(utc, 59.0, 18.0 + k as f64 / 57_300.0, 4)
        })
        .collect();
    lines[0] = gga(86_397.0, 59.1, 18.0, 4);
    let log = read_nmea_log_offline(&(lines.join("\r\n") + "\r\n"), None);
    assert_eq!(log.fixes.len(), 6, "{:?}", reasons(&log.rejects));
    let ts: Vec<f64> = log.fixes.iter().map(|f| f.t).collect();
    assert_eq!(
        ts,
        vec![86_397.0, 86_398.0, 86_399.0, 86_400.0, 86_401.0, 86_402.0]
    );
    assert_eq!(log.lines, vec![1, 2, 3, 4, 5, 6]);
    let s = crate::survey::gnss_screen::screen_fixes(&log.fixes);
    assert_eq!(s.screened.len(), 1);
    assert_eq!(s.screened[0].index, 0);
    // A stray time stays stray: the day nearest the fix before it.
    assert_eq!(positions::day_nearest(20.0, Some(36_000.0)), 20.0);
    assert_eq!(positions::day_nearest(0.5, Some(86_399.5)), 86_400.5);
    assert_eq!(positions::day_nearest(86_399.0, Some(86_400.5)), 86_399.0);
}

#[test]
fn rmc_dates_count_days_from_1970() {
    assert_eq!(days_since_1970((1, 1, 0)), 10_957);
    assert_eq!(days_since_1970((25, 12, 26)), 20_812);
    assert_eq!(
        days_since_1970((1, 3, 24)) - days_since_1970((28, 2, 24)),
        2
    );
    assert_eq!(iso_date((5, 1, 26)), "2026-01-05");
}

/// The same walk on two dates: by date and time in order, one day on from the other; without
/// dates (GGA alone) the second day is the same times again (the midnight rule cannot tell).
#[test]
fn a_dated_log_runs_on_by_its_dates_and_says_its_days() {
    let rmc = |utc_s: f64, date| {
        nmea::format_rmc(&nmea::Rmc {
            talker: "GP".into(),
            utc_s: Some(utc_s),
            valid: true,
            lat_deg: Some(59.0),
            lon_deg: Some(18.0 + utc_s / 57_300.0),
            speed_knots: None,
            course_deg: None,
            date: Some(date),
        })
    };
    let mut text = String::new();
    for date in [(24, 12, 26), (25, 12, 26)] {
        for k in 0..5 {
            text.push_str(&rmc(36_000.0 + f64::from(k), date));
            text.push('\n');
        }
    }
    let log = read_nmea_log_offline(&text, None);
    let t: Vec<f64> = log.fixes.iter().map(|f| f.t).collect();
    assert_eq!(t[4], 36_004.0);
    assert_eq!(t[5], 86_400.0 + 36_000.0);
    let days = log.separate_days().expect("two days");
    assert_eq!(days.len(), 2);
    assert_eq!((days[1].first_line, days[1].fixes), (6, 5));
    // Across midnight, the date rolling over: one stretch, not two days.
    let text: String = [
        (86_398.0, (24, 12, 26)),
        (86_399.0, (24, 12, 26)),
        (0.0, (25, 12, 26)),
    ]
    .iter()
    .map(|&(u, d)| rmc(u, d) + "\n")
    .collect();
    let log = read_nmea_log_offline(&text, None);
    assert_eq!(log.fixes[2].t, 86_400.0);
    assert_eq!(log.separate_days(), None);
}

/// Seen: a live receiver whose first fix was a glitch 10 km off laid the session's frame on
/// it, and refused the nine good fixes after it as jumps. The first fix waits for the one
/// after it: far from it, it is refused (the frame is not laid on it) and the next waits in
/// its place; near it, the frame is laid on the first and both go out.
#[test]
fn a_live_first_fix_that_is_a_glitch_lays_no_frame_and_costs_no_good_fix() {
    let mut lines = walk(36_000.0, 20);
    lines.insert(0, gga(35_999.0, 59.09, 18.0, 4));
    let mut a = FixAssembler::new(FixClock::Arrival, None);
    let mut fixes: Vec<Fix> = lines.iter().flat_map(|l| a.push_line(l, 0.0)).collect();
    fixes.extend(a.finish());
    let rejects = a.take_rejects();
    assert_eq!(fixes.len(), 20, "{:?}", reasons(&rejects));
    assert_eq!(rejects.len(), 1, "{:?}", reasons(&rejects));
    assert_eq!(rejects[0].line_no, 1);
    assert!(
        reasons(&rejects)[0].contains("not confirmed"),
        "{:?}",
        reasons(&rejects)
    );
    let good = LocalFrame::about(59.0, 18.0).unwrap();
    let frame = a.frame().expect("a frame");
    assert!(
        (frame.origin_n_m - good.origin_n_m).abs() < 2.0,
        "{frame:?} vs {good:?}"
    );
    assert!(
        fixes
            .iter()
            .all(|f| f.x_m.abs() < 100.0 && f.y_m.abs() < 100.0)
    );
}

/// A log's clock runs on from its first day; a walk timed by its time of day is laid on by
/// whole days, only when that covers more of it.
#[test]
fn fixes_are_laid_on_the_walk_s_day_by_whole_days() {
    let at = |ts: &[f64]| -> Vec<Fix> {
        ts.iter()
            .map(|&t| Fix::test_at(t, 0.0, 0.0, FixQuality::RtkFixed, None, None))
            .collect()
    };
    // Begun at 23:59:30, the walk at 00:00:10–00:05 of the next day.
    let mut f = at(&[86_370.0, 86_410.0, 86_700.0]);
    assert_eq!(lay_on_walk_days(&mut f, (10.0, 300.0)), 1);
    assert_eq!(f[1].t, 10.0);
    // The same day: left as it is (a walk across midnight on a clock run on, too).
    let mut f = at(&[86_370.0, 86_410.0, 86_700.0]);
    assert_eq!(lay_on_walk_days(&mut f, (86_380.0, 86_600.0)), 0);
    assert_eq!(f[0].t, 86_370.0);
    // A log begun after midnight beside a walk timed from before it: a day back.
    let mut f = at(&[5.0, 400.0]);
    assert_eq!(lay_on_walk_days(&mut f, (86_300.0, 86_800.0)), -1);
    assert_eq!(f[0].t, 86_405.0);
    // Nothing covers the walk on any day: left as it is (the refusal names both spans).
    let mut f = at(&[1_000.0, 2_000.0]);
    assert_eq!(lay_on_walk_days(&mut f, (50_000.0, 51_000.0)), 0);
    assert_eq!(lay_on_walk_days(&mut [], (0.0, 1.0)), 0);
}

/// Each fix let out carries its UTC date for positions.csv: its RMC's, else the day the fix
/// before it had run on across midnight (a GGA after 23:59:59 is the next day's); none before
/// any RMC gave one. Live, the first fix (held until the next confirms it) keeps its own.
#[test]
fn each_fix_has_its_date_run_on_across_midnight() {
    let rmc = |utc_s: f64| {
        nmea::format_rmc(&nmea::Rmc {
            talker: "GP".into(),
            utc_s: Some(utc_s),
            valid: true,
            lat_deg: Some(59.0),
            lon_deg: Some(18.0),
            speed_knots: None,
            course_deg: None,
            date: Some((24, 12, 26)),
        })
    };
    for live in [true, false] {
        let mut a = FixAssembler::new(FixClock::Arrival, None);
        if !live {
            a = a.offline();
        }
        let lines = [
            gga(86_397.0, 59.0, 18.0, 4),
            gga(86_398.0, 59.0, 18.0, 4),
            rmc(86_398.0),
            gga(86_399.0, 59.0, 18.0, 4),
            gga(0.0, 59.0, 18.0, 4),
            gga(1.0, 59.0, 18.0, 4),
        ];
        let mut n = 0;
        for l in &lines {
            n += a.push_line(l, 0.0).len();
        }
        n += a.finish().len();
        assert_eq!(n, 5, "live {live}");
        let days = a.take_days();
        let (dec_24, dec_25) = (days_since_1970((24, 12, 26)), days_since_1970((25, 12, 26)));
        assert_eq!(
            days,
            [None, Some(dec_24), Some(dec_24), Some(dec_25), Some(dec_25)],
            "live {live}"
        );
        assert!(a.take_days().is_empty());
    }
    assert_eq!(iso_day(days_since_1970((25, 12, 26))), "2026-12-25");
    assert_eq!(
        day_of_iso("2026-12-25"),
        Some(days_since_1970((25, 12, 26)))
    );
    assert_eq!(day_of_iso("1970-01-01"), Some(0));
    for bad in ["2026-02-30", "25.12.2026", "2026-12-5", "", "2026-13-01"] {
        assert_eq!(day_of_iso(bad), None, "{bad}");
    }
}
