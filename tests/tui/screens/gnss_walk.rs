use super::*;
use fluxmap::survey::gnss_track::FixQuality;
use fluxmap::tui::event::Event;
use fluxmap::tui::ports::SegmentMethod;
use std::cell::RefCell;
use std::rc::Rc;

/// The walk by markers on the example site (10 strips of 20 m, 1 m apart): strips 1–6
/// walked with the receiver `before` (None: no receiver), then `along_m` of strip 7 with
/// `on7`; the app, its log and the time.
fn at_strip7(
    before: Option<&FixWalk>,
    on7: Option<&FixWalk>,
    along_m: f64,
) -> (App, Rc<RefCell<Log>>, f64) {
    let (mut app, log) = honest_screens::app_at_setup_logged();
    app.setup.segmentation = SegmentMethod::Markers;
    key(&mut app, KeyCode::Enter, 2.1);
    assert_eq!(app.step, Step::Walk);
    let t = stand(&mut app, 2.0, 2.0, 0, 0.0, before);
    let t = walk_by_markers(&mut app, t, 0..6, before);
    assert_eq!(app.walk.progress.strips_done, 6);
    let t = walk_into_strip(&mut app, t, 6, along_m, on7);
    (app, log, t)
}

fn rtk_right(right_m: f64) -> FixWalk {
    FixWalk {
        right_m,
        ..FixWalk::rtk()
    }
}

fn autonomous() -> FixWalk {
    FixWalk {
        quality: FixQuality::Autonomous,
        hdop: 1.9,
        ..FixWalk::rtk()
    }
}

/// The last row of a drawn screen.
fn status_row(screen: &str) -> String {
    screen.lines().last().unwrap_or_default().to_string()
}

#[test]
fn fixes_right_of_strip_7_say_exactly_that() {
    let (mut app, _log, t) = at_strip7(Some(&FixWalk::rtk()), Some(&rtk_right(0.4)), 12.5);
    for (w, h) in [(80, 24), (120, 40)] {
        let screen = draw(&app, w, h);
        assert!(
            screen.contains("GNSS  0.4 m right of strip 7 · 12.5 of 20 m"),
            "{screen}"
        );
        assert!(
            status_row(&screen).contains("RTK fixed · HDOP 0.7"),
            "{screen}"
        );
        assert!(
            screen.contains("by GNSS") && screen.contains("● you"),
            "{screen}"
        );
    }
    assert_no_cut_words(&app, "walk with RTK");
    for (snap, screen) in app_renders(&mut app, "walk_gnss_rtk") {
        let dot = if snap.contains("_ascii_") { "." } else { "·" };
        assert!(
            screen.contains(&format!("0.4 m right of strip 7 {dot} 12.5 of 20 m")),
            "{screen}"
        );
        insta::assert_snapshot!(snap, screen);
    }
    // Standing still, the pace would walk on: the position says where the operator is.
    let t = stand(&mut app, t, 5.0, 6, 12.5, Some(&rtk_right(-0.4)));
    let screen = draw(&app, 80, 24);
    assert!(
        screen.contains("0.4 m left of strip 7 · 12.5 of 20 m"),
        "{screen}"
    );
    assert!(screen.contains("by GNSS"), "{screen}");
    assert!(
        !screen.contains("strip 7, 17 m"),
        "the pace's estimate: {screen}"
    );
    // 7.5 m to go by the fix (7 or 8 as it rounds), 2.5 by the pace.
    assert!(!screen.contains("about 2 m to go"), "{screen}");
    assert!(!screen.contains("about 3 m to go"), "{screen}");
    // Within the tolerance of the line: on it.
    stand(&mut app, t, 1.0, 6, 12.5, Some(&rtk_right(0.1)));
    assert!(draw(&app, 80, 24).contains("on strip 7 · 12.5 of 20 m"));
}

#[test]
fn the_first_metres_lay_the_plan_on_the_ground() {
    let rtk = FixWalk::rtk();
    let (mut app, _log) = honest_screens::app_at_setup_logged();
    app.setup.segmentation = SegmentMethod::Markers;
    key(&mut app, KeyCode::Enter, 2.1);
    let t = stand(&mut app, 2.0, 2.0, 0, 0.0, Some(&rtk));
    // Before the plan is laid, the position from the start of strip 1, and that it is not
    // laid yet (the row once said only that, and the map showed no position).
    let placing = |m: &str| {
        format!("GNSS  {m} m from strip 1's start; plan not laid yet (after 3 m of a strip)")
    };
    let screen = draw(&app, 80, 24);
    assert!(screen.contains(&placing("0.0")), "{screen}");
    let t = walk_into_strip(&mut app, t, 0, 2.0, Some(&rtk));
    let screen = draw(&app, 80, 24);
    assert!(screen.contains(&placing("2.0")), "{screen}");
    let map_rows: Vec<&str> = screen.lines().skip(9).take(10).collect();
    assert!(map_rows.iter().any(|r| r.contains('●')), "{screen}");
    assert_eq!(app.walk.frame.placement, None);
    // Further along, the plan is laid out: the start where Space was pressed, north-east
    // as walked; no map yet, but the position is on the plan's area.
    stand(&mut app, t, 0.2, 0, 2.0, None);
    let (mut app, _log) = honest_screens::app_at_setup_logged();
    app.setup.segmentation = SegmentMethod::Markers;
    key(&mut app, KeyCode::Enter, 2.1);
    let t = stand(&mut app, 2.0, 2.0, 0, 0.0, Some(&rtk));
    walk_into_strip(&mut app, t, 0, 6.0, Some(&rtk));
    let p = app.walk.frame.placement.expect("laid out");
    assert!((p.azimuth_deg - 30.0).abs() < 1e-6, "{p:?}");
    assert!((p.origin_e_m - 212.0).abs() < 1e-6 && (p.origin_n_m - 87.0).abs() < 1e-6);
    let screen = draw(&app, 80, 24);
    assert!(
        screen.contains("GNSS  on strip 1 · 6.0 of 20 m"),
        "{screen}"
    );
    assert!(
        screen.contains("The map fills in here strip by strip."),
        "{screen}"
    );
    let map_rows: Vec<&str> = screen.lines().skip(9).take(10).collect();
    assert!(map_rows.iter().any(|r| r.contains('●')), "{screen}");
    assert_no_cut_words(&app, "strip 1 with RTK");
}

/// The serial sensor of the status bar's tests (a long path, a rate off its profile, the
/// disk nearly full) with a receiver: the flag, the rate and the warnings keep their place
/// at every width, the fix is whole (its type alone when the bar is full) or gives way
/// while it is good, never cut.
#[test]
fn the_fix_fits_the_status_bar_at_every_width() {
    use fluxmap::tui::ports::DiskRoom;
    let low = DiskRoom {
        free_bytes: 40_000_000,
        bytes_per_sample: 48.0,
    };
    let (mut app, _log) = serial_app(Theme::COLOR, Some(low));
    let fix = |q: FixQuality, t: f64| gnss_fix(t, 1.0, 2.0, q, 0.7);
    send(
        &mut app,
        Event::GnssFix(fix(FixQuality::RtkFixed, 5.0)).into(),
        5.0,
    );
    for w in 80..=160u16 {
        let bar = status_row(&draw(&app, w, 24));
        assert!(
            bar.contains("● REC") && bar.contains("500 Hz"),
            "{w}: {bar}"
        );
        assert!(bar.contains("! disk 40 MB 27 min"), "{w}: {bar}");
        assert!(
            bar.contains("RTK fixed · HDOP 0.7") || !bar.contains("RTK"),
            "{w}: {bar}"
        );
    }
    assert!(status_row(&draw(&app, 120, 24)).contains("RTK fixed · HDOP 0.7"));
    send(
        &mut app,
        Event::GnssFix(fix(FixQuality::RtkFloat, 5.1)).into(),
        5.1,
    );
    for w in 80..=160u16 {
        let bar = status_row(&draw(&app, w, 24));
        assert!(
            bar.contains("● REC") && bar.contains("500 Hz"),
            "{w}: {bar}"
        );
        assert!(
            bar.contains("RTK float"),
            "a degraded fix always shows: {w}: {bar}"
        );
        assert!(
            !bar.contains("RTK float ·") || bar.contains("· HDOP 0.7"),
            "{w}: {bar}"
        );
    }
}

#[test]
fn the_walked_back_strip_has_its_own_right() {
    // Strip 8 is walked south: its right is the plan's −x.
    let rtk = FixWalk::rtk();
    let (mut app, _log, t) = at_strip7(Some(&rtk), Some(&rtk), 20.0);
    ch(&mut app, ' ', t);
    let t = stand(&mut app, t, 3.0, 6, 20.0, Some(&rtk));
    let screen = draw(&app, 80, 24);
    // As the prompt says it: a step right from the end of strip 7 (facing north).
    assert!(
        screen.contains("next: step 1.0 m right to strip 8"),
        "{screen}"
    );
    walk_into_strip(&mut app, t, 7, 5.0, Some(&rtk_right(0.6)));
    let screen = draw(&app, 80, 24);
    assert!(
        screen.contains("0.6 m right of strip 8 · 5.0 of 20 m"),
        "{screen}"
    );
}

#[test]
fn an_autonomous_fix_does_not_steer_and_the_pace_counts() {
    let a = autonomous();
    let (mut app, log, _t) = at_strip7(Some(&a), Some(&a), 12.5);
    let screen = draw(&app, 80, 24);
    assert!(
        status_row(&screen).contains("autonomous · HDOP 1.9"),
        "{screen}"
    );
    assert!(screen.contains("too coarse to steer by"), "{screen}");
    assert!(
        screen.contains("by pace") && !screen.contains("by GNSS"),
        "{screen}"
    );
    assert!(
        !screen.contains("DEGRADED"),
        "never better, so not degraded: {screen}"
    );
    assert!(!log.borrow().events.iter().any(|e| e.1.starts_with("gnss-")));
    assert_no_cut_words(&app, "walk with an autonomous fix");
    for (snap, screen) in app_renders(&mut app, "walk_gnss_autonomous") {
        assert!(screen.contains("too coarse to steer by"), "{screen}");
        insta::assert_snapshot!(snap, screen);
    }
}

#[test]
fn a_degraded_fix_is_a_banner_and_an_event_until_it_recovers() {
    let rtk = FixWalk::rtk();
    let (mut app, log, t) = at_strip7(Some(&rtk), Some(&rtk), 10.0);
    assert!(!draw(&app, 80, 24).contains("GNSS FIX DEGRADED"));
    let float = FixWalk {
        quality: FixQuality::RtkFloat,
        ..rtk
    };
    let t = stand(&mut app, t, 1.0, 6, 10.0, Some(&float));
    let screen = draw(&app, 80, 24);
    assert!(
        screen.contains("GNSS FIX DEGRADED: RTK float (was RTK fixed)"),
        "{screen}"
    );
    assert!(
        status_row(&screen).contains("RTK float · HDOP 0.7"),
        "{screen}"
    );
    assert_no_cut_words(&app, "walk with a degraded fix");
    for (snap, screen) in app_renders(&mut app, "walk_gnss_degraded") {
        assert!(screen.contains("GNSS FIX DEGRADED"), "{screen}");
        insta::assert_snapshot!(snap, screen);
    }
    let t = stand(&mut app, t, 1.0, 6, 10.0, Some(&rtk));
    assert!(!draw(&app, 80, 24).contains("DEGRADED"));
    // HDOP above the limit.
    let poor = FixWalk { hdop: 3.4, ..rtk };
    let t = stand(&mut app, t, 1.0, 6, 10.0, Some(&poor));
    assert!(draw(&app, 80, 24).contains("GNSS: HDOP 3.4 (above 2.0)"));
    let t = stand(&mut app, t, 1.0, 6, 10.0, Some(&rtk));
    // Silence: two seconds is fine, three is a warning, and the bar says "no fix".
    let t = stand(&mut app, t, 2.0, 6, 10.0, None);
    assert!(!draw(&app, 80, 24).contains("NO FIX"));
    let t = stand(&mut app, t, 1.0, 6, 10.0, None);
    let screen = draw(&app, 80, 24);
    assert!(screen.contains("GNSS: NO FIX for 3 s"), "{screen}");
    assert!(status_row(&screen).contains("no fix"), "{screen}");
    assert!(
        screen.contains("GNSS  no fix: progress by pace"),
        "{screen}"
    );
    send(
        &mut app,
        Event::GnssLost("serial /dev/ttyACM0: unplugged".into()).into(),
        t,
    );
    let screen = draw(&app, 80, 24);
    assert!(
        screen.contains("GNSS LOST: serial /dev/ttyACM0: unplugged"),
        "{screen}"
    );
    assert!(status_row(&screen).contains("GNSS lost"), "{screen}");
    assert_no_cut_words(&app, "walk with the receiver lost");
    stand(&mut app, t, 1.0, 6, 10.0, Some(&rtk));
    assert!(!draw(&app, 80, 24).contains("GNSS LOST"));
    let events: Vec<(String, String)> = log
        .borrow()
        .events
        .iter()
        .filter(|e| e.1.starts_with("gnss-"))
        .map(|e| (e.1.clone(), e.2.clone()))
        .collect();
    let want = [
        ("gnss-degraded", "rtk-float (was rtk-fixed)"),
        ("gnss-recovered", "RTK fixed · HDOP 0.7"),
        ("gnss-degraded", "hdop 3.4 above 2.0"),
        ("gnss-recovered", "RTK fixed · HDOP 0.7"),
        ("gnss-degraded", "no fix for more than 2 s"),
        ("gnss-degraded", "lost: serial /dev/ttyACM0: unplugged"),
        ("gnss-recovered", "RTK fixed · HDOP 0.7"),
    ];
    let want: Vec<(String, String)> = want
        .iter()
        .map(|(k, d)| (k.to_string(), d.to_string()))
        .collect();
    assert_eq!(events, want);
}

#[test]
fn without_a_receiver_the_walk_is_as_it_was() {
    let (mut app, log, _t) = at_strip7(None, None, 12.5);
    for (snap, screen) in app_renders(&mut app, "walk_no_gnss") {
        assert!(
            !screen.contains("GNSS") && !screen.contains("by pace"),
            "{screen}"
        );
        assert!(!screen.contains("target   ● you"), "{screen}");
        assert!(!screen.contains("target   * you"), "{screen}");
        insta::assert_snapshot!(snap, screen);
    }
    assert!(!log.borrow().events.iter().any(|e| e.1.starts_with("gnss-")));
}
