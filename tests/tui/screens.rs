//! Snapshot tests of every screen, driven by injected keys, samples and time (no sleeps).

use crate::support::fixtures;
use crate::support::tui::*;
use crossterm::event::KeyCode;
use fluxmap::calib::{Calibration, Correction};
use fluxmap::io::profiles::shipped;
use fluxmap::tui::app::{App, Config, Step};
use fluxmap::tui::plug::adapters;
use fluxmap::tui::theme::Theme;

fn new_app() -> App {
    let profile = shipped("mag649").expect("shipped profile");
    let mut cfg = Config::new(profile, std::path::PathBuf::from("/data"), adapters());
    cfg.theme = Theme::COLOR;
    let (rec, _log) = MemoryRecorder::new();
    App::new(cfg, Box::new(rec))
}

fn identity_calibration() -> Calibration {
    Calibration {
        samples_used: 1000,
        coverage_pct: 95.0,
        condition_number: 2.0,
        fluxmap_version: "test".into(),
        ..fixtures::calibration(
            "T1",
            "2026-12-13T07:00:00Z",
            &Correction::IDENTITY,
            48_000.0,
        )
    }
}

#[test]
fn warmup_measuring_then_drifting() {
    let mut app = new_app();
    samples(&mut app, still(0.0, 5.0, 3000.0, 0.5), 0.0);
    tick(&mut app, 0.05);
    insta::assert_snapshot!("warmup_measuring_80x24", draw(&app, 80, 24));
    samples(&mut app, still(5.0, 55.0, 3000.0, 0.5), 1.0);
    tick(&mut app, 1.05);
    assert!(!app.drift_stable());
    insta::assert_snapshot!("warmup_drifting_120x40", draw(&app, 120, 40));
    insta::assert_snapshot!("warmup_drifting_80x24", draw(&app, 80, 24));
}

#[test]
fn warmup_stable_and_enter_is_refused_while_drifting() {
    let mut app = new_app();
    samples(&mut app, still(0.0, 30.0, 3000.0, 0.5), 0.0);
    key(&mut app, KeyCode::Enter, 0.1);
    assert_eq!(app.step, Step::Warmup, "Enter must wait while drifting");
    assert!(app.notice.is_some());
    let mut app = new_app();
    samples(&mut app, still(0.0, 70.0, 3000.0, 0.0), 0.0);
    assert!(app.drift_stable());
    insta::assert_snapshot!("warmup_stable_120x40", draw(&app, 120, 40));
}

#[test]
fn help_overlay_comes_from_the_key_table() {
    let mut app = new_app();
    ch(&mut app, '?', 0.0);
    assert!(app.help_open);
    let screen = draw(&app, 80, 24);
    for b in fluxmap::tui::keys::bindings_for(Step::Warmup).filter(|b| !b.help.is_empty()) {
        assert!(screen.contains(b.help), "help lacks '{}'", b.help);
    }
    insta::assert_snapshot!("help_warmup_80x24", screen);
    ch(&mut app, 'x', 0.1);
    assert!(!app.help_open);
}

#[test]
fn quit_asks_for_y() {
    let mut app = new_app();
    ch(&mut app, 'q', 0.0);
    assert!(app.dialog.is_some() && !app.should_quit);
    for (snap, screen) in app_renders(&mut app, "quit_confirm") {
        assert!(
            screen.contains("/data/sessions/"),
            "names the session: {screen}"
        );
        insta::assert_snapshot!(snap, screen);
    }
    ch(&mut app, 'n', 0.1);
    assert!(app.dialog.is_none() && !app.should_quit);
    ch(&mut app, 'q', 0.2);
    ch(&mut app, 'y', 0.3);
    assert!(app.should_quit);
}

#[test]
fn small_terminal_shows_a_notice() {
    let app = new_app();
    let screen = draw(&app, 60, 20);
    assert!(screen.contains("Terminal too small"));
    insta::assert_snapshot!("too_small_60x20", screen);
}

#[test]
fn setup_with_a_calibration_from_the_command_line() {
    let profile = shipped("mag649").unwrap();
    let mut cfg = Config::new(profile, std::path::PathBuf::from("/data"), adapters());
    cfg.calibration = Some(identity_calibration());
    let (rec, log) = MemoryRecorder::new();
    let mut app = App::new(cfg, Box::new(rec));
    samples(&mut app, still(0.0, 2.0, 3000.0, 0.0), 0.0);
    ch(&mut app, 's', 0.1);
    assert_eq!(app.step, Step::SurveySetup);
    assert!(
        log.borrow()
            .events
            .iter()
            .any(|e| e.1 == "warm-up" && e.2.starts_with("skipped"))
    );
    // strips 10 → 12, then spacing 1.0 → 1.25
    key(&mut app, KeyCode::Right, 0.2);
    key(&mut app, KeyCode::Right, 0.3);
    key(&mut app, KeyCode::Down, 0.4);
    key(&mut app, KeyCode::Right, 0.5);
    assert_eq!(app.setup.plan.strips, 12);
    assert!((app.setup.plan.spacing_m - 1.25).abs() < 1e-12);
    insta::assert_snapshot!("setup_80x24", draw(&app, 80, 24));
    insta::assert_snapshot!("setup_120x40", draw(&app, 120, 40));
}

/// Seen at 80×24: a long calibration path ran off the screen's edge, its file name cut away.
/// The setup screen names the file with its start elided (…/end/of/path.toml), at any width.
#[test]
fn setup_names_a_long_calibration_path_by_its_end() {
    let profile = shipped("mag649").unwrap();
    let mut cfg = Config::new(profile, std::path::PathBuf::from("/data"), adapters());
    cfg.calibration = Some(identity_calibration());
    let file = "2026-12-25T07-02-10Z.toml";
    cfg.calibration_path = Some(
        format!(
            "/home/surveyor/field-work/2026/site-7-north-corner/calibrations/MAG649-SN-0012345/{file}"
        )
        .into(),
    );
    let (rec, _log) = MemoryRecorder::new();
    let mut app = App::new(cfg, Box::new(rec));
    samples(&mut app, still(0.0, 2.0, 3000.0, 0.0), 0.0);
    ch(&mut app, 's', 0.1);
    assert_eq!(app.step, Step::SurveySetup);
    for (w, h) in [(80, 24), (120, 40)] {
        let screen = draw(&app, w, h);
        assert!(
            screen.contains('…') && screen.contains(&format!("MAG649-SN-0012345/{file}")),
            "{w}×{h}: {screen}"
        );
    }
    insta::assert_snapshot!("setup_long_calibration_path_80x24", draw(&app, 80, 24));
    app.cfg.theme.ascii = true;
    let screen = draw(&app, 80, 24);
    assert!(screen.contains("...") && screen.contains(file), "{screen}");
}

fn app_at_spin(data_dir: &std::path::Path) -> App {
    let profile = shipped("mag649").unwrap();
    let cfg = Config::new(profile, data_dir.to_path_buf(), adapters());
    let (rec, _log) = MemoryRecorder::new();
    let mut app = App::new(cfg, Box::new(rec));
    samples(&mut app, still(0.0, 1.0, 1000.0, 0.0), 0.0);
    ch(&mut app, 's', 0.5);
    assert_eq!(app.step, Step::Spin);
    app
}

#[test]
fn spin_partial_then_ready() {
    let dir = tempfile::tempdir().unwrap();
    let mut app = app_at_spin(dir.path());
    let now = feed_spin(&mut app, 1.0, 20.0, 1000.0, 60.0);
    let cov = app.spin.calibrator.coverage().fraction();
    assert!(cov > 0.1 && cov < 0.9, "partial coverage {cov}");
    assert!(!app.spin_ready());
    // A cap of directions: the live fit's missing turn is asked for.
    assert!(draw(&app, 80, 24).contains("turn it about its x or y"));
    insta::assert_snapshot!("spin_partial_80x24", draw(&app, 80, 24));
    insta::assert_snapshot!("spin_partial_120x40", draw(&app, 120, 40));
    feed_spin(&mut app, now, 70.0, 1000.0, 60.0);
    assert!(
        app.spin_ready(),
        "coverage {} residuals {:?}",
        app.spin.calibrator.coverage().fraction(),
        app.spin.residuals
    );
    insta::assert_snapshot!("spin_ready_120x40", draw(&app, 120, 40));
    insta::assert_snapshot!("spin_ready_80x24", draw(&app, 80, 24));
    app.cfg.theme = Theme::MONO;
    insta::assert_snapshot!("spin_ready_mono_80x24", draw(&app, 80, 24));
    assert!(
        colourless(&app, 80, 24),
        "a colour on the NO_COLOR spin screen"
    );
}

#[test]
fn spin_too_fast_says_slower() {
    let dir = tempfile::tempdir().unwrap();
    let profile = shipped("mag648").unwrap();
    let cfg = Config::new(profile, dir.path().to_path_buf(), adapters());
    let mut app = App::new(cfg, Box::new(fluxmap::tui::ports::NoRecorder));
    ch(&mut app, 's', 0.0);
    feed_spin(&mut app, 0.0, 5.0, 1000.0, 1500.0);
    let screen = draw(&app, 80, 24);
    assert!(
        app.spin.calibrator.angular_rate_deg_s() > app.spin.calibrator.rate_limit_deg_s(),
        "{} vs {}",
        app.spin.calibrator.angular_rate_deg_s(),
        app.spin.calibrator.rate_limit_deg_s()
    );
    assert!(screen.contains("SLOWER"), "{screen}");
}

#[test]
fn review_accept_saves_a_profile_and_opens_the_setup() {
    let dir = tempfile::tempdir().unwrap();
    let mut app = app_at_spin(dir.path());
    let now = feed_spin(&mut app, 1.0, 90.0, 1000.0, 60.0);
    key(&mut app, KeyCode::Enter, now);
    assert_eq!(app.step, Step::Review);
    let report = app
        .review
        .as_ref()
        .unwrap()
        .result
        .as_ref()
        .expect("the fit");
    assert!(report.quality_after.ptp_nt < report.quality_before.ptp_nt / 10.0);
    insta::assert_snapshot!("review_80x24", draw(&app, 80, 24));
    app.cfg.theme = Theme::MONO;
    assert!(
        colourless(&app, 120, 40),
        "a colour on the NO_COLOR review screen"
    );
    app.cfg.theme = Theme::COLOR;
    insta::assert_snapshot!("review_120x40", draw(&app, 120, 40));
    // A validation spin, checked on held-out data.
    ch(&mut app, 'v', now + 1.0);
    assert_eq!(app.step, Step::Spin);
    let now = feed_spin(&mut app, 100.0, 60.0, 1000.0, 60.0);
    key(&mut app, KeyCode::Enter, now);
    assert_eq!(app.step, Step::Review);
    let q = app
        .review
        .as_ref()
        .unwrap()
        .validation
        .clone()
        .unwrap()
        .expect("validation");
    assert!(q.ptp_nt < 20.0, "held-out p-p {}", q.ptp_nt);
    insta::assert_snapshot!("review_validated_120x40", draw(&app, 120, 40));
    key(&mut app, KeyCode::Enter, now + 1.0);
    assert_eq!(app.step, Step::SurveySetup);
    let saved = saved_profile(&app);
    let text = std::fs::read_to_string(&saved).unwrap();
    let cal = Calibration::from_toml_str(&text, "saved").unwrap();
    assert_eq!(cal.sensor_model, "Bartington Mag-649");
    assert!(app.calibration.is_some());
}

#[test]
fn a_static_spin_is_refused_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let mut app = app_at_spin(dir.path());
    samples(&mut app, still(1.0, 20.0, 1000.0, 0.0), 1.0);
    tick(&mut app, 2.0);
    key(&mut app, KeyCode::Enter, 3.0);
    assert_eq!(app.step, Step::Review);
    assert!(app.review.as_ref().unwrap().result.is_err());
    let screen = draw(&app, 80, 24);
    assert!(screen.contains("refused"), "{screen}");
    insta::assert_snapshot!("review_refused_80x24", screen);
    key(&mut app, KeyCode::Enter, 4.0);
    assert_eq!(app.step, Step::Review, "a refused fit cannot be accepted");
    ch(&mut app, 'r', 5.0);
    assert_eq!(app.step, Step::Spin);
}

// ---------------------------------------------------------------------------------------------
// Honest screens (issue 13, the guide helper): every screen at 80×24 and 120×40 wraps its text
// instead of cutting a sentence at the edge; the walk's prompts for heading and markers mode.
// ---------------------------------------------------------------------------------------------
mod honest_screens;

// ---------------------------------------------------------------------------------------------
// The walk with GNSS (issue 14, item 5): the position on the live map, the cross-track
// distance to the strip and the progress along it, the fix in the status bar, the warning when
// it degrades. Driven by markers and synthetic fixes along the plan's strips.
// ---------------------------------------------------------------------------------------------
mod gnss_walk;

// The source lost mid-strip by markers, the operator keeping still: the pace leaves it out.
mod outage;

// The validation spin at 80×24 (a new user's field day): aligned, its result judged.
mod validation_spin;

// What a new user saw at 80×24 in tmux (review columns, lost source, plan state, rejects).
mod new_user_80x24;

/// A long source path, as udev names a USB serial sensor.
const LONG_SOURCE: &str = "serial:/dev/serial/by-id/usb-Bartington_Instruments_Mag649_Digital_MS2-00017-if00-port0?baud=115200";

/// A serial Mag-649 at 500 Hz (its profile says 3,000 Hz) on a long device path, warmed up
/// for 5 s, the source's status in; `disk` is the room the recorder reports.
fn serial_app(
    theme: Theme,
    disk: Option<fluxmap::tui::ports::DiskRoom>,
) -> (App, std::rc::Rc<std::cell::RefCell<Log>>) {
    let profile = shipped("mag649").unwrap();
    let mut cfg = Config::new(profile, std::path::PathBuf::from("/data"), adapters());
    cfg.source_name = LONG_SOURCE.into();
    cfg.is_sim = false;
    cfg.theme = theme;
    let (mut rec, log) = MemoryRecorder::new();
    rec.disk = disk;
    let mut app = App::new(cfg, Box::new(rec));
    let status = |rate_hz: f64| {
        fluxmap::tui::event::Event::Status(fluxmap::tui::event::SourceStatus {
            rate_hz: Some(rate_hz),
            rate_measured: true,
            ..Default::default()
        })
    };
    for k in 0..50 {
        let t0 = k as f64 * 0.1;
        samples(&mut app, still(t0, 0.1, 500.0, 0.0), t0);
        tick(&mut app, t0 + 0.05);
        // The backlog a port held before it was opened comes as one burst: its rate is not
        // the sensor's, and is not warned about.
        match k {
            5 => send(&mut app, status(1750.0).into(), t0 + 0.06),
            10 => send(&mut app, status(500.2).into(), t0 + 0.06),
            _ => {}
        }
    }
    send(&mut app, status(500.2).into(), 5.0);
    (app, log)
}

/// The last row of a drawn screen (the status bar).
fn status_row(screen: &str) -> String {
    screen.lines().last().unwrap_or_default().to_string()
}

#[test]
fn a_rate_off_the_profile_is_warned_and_noted() {
    let (mut app, log) = serial_app(Theme::COLOR, None);
    let events = &log.borrow().events;
    let warnings: Vec<_> = events
        .iter()
        .filter(|e| e.2.starts_with("warning: the sensor sends 500 Hz"))
        .collect();
    assert_eq!(warnings.len(), 1, "{events:?}");
    assert!(warnings[0].2.contains("3000 Hz"));
    assert!(
        !events.iter().any(|e| e.2.contains("1750 Hz")),
        "the burst's rate was warned: {events:?}"
    );
    assert_eq!(log.borrow().rates, [(1750.0, true), (500.2, true)]);
    for w in [80, 120] {
        let screen = draw(&app, w, if w == 80 { 24 } else { 40 });
        let bar = status_row(&screen);
        assert!(
            bar.contains("500 Hz ≠ profile 3000") && bar.contains("● REC"),
            "{bar}"
        );
    }
    for (snap, screen) in app_renders(&mut app, "serial_rate_off_profile") {
        let profile = if snap.contains("_ascii_") {
            "!= profile 3000"
        } else {
            "≠ profile 3000"
        };
        assert!(status_row(&screen).contains(profile), "{screen}");
        insta::assert_snapshot!(snap, screen);
    }
}

#[test]
fn no_data_for_a_while_is_a_banner_and_the_bar_says_so() {
    let (mut app, _log) = serial_app(Theme::COLOR, None);
    tick(&mut app, 6.5);
    assert!(
        !draw(&app, 80, 24).contains("NO DATA"),
        "1.5 s is no silence yet"
    );
    tick(&mut app, 13.0);
    for (snap, screen) in app_renders(&mut app, "banner_no_data") {
        assert!(screen.contains("NO DATA for 8 s"), "{screen}");
        let bar = status_row(&screen);
        let rec = if snap.contains("_ascii_") {
            "* REC"
        } else {
            "● REC"
        };
        assert!(bar.contains("no data 8 s") && bar.contains(rec), "{bar}");
        insta::assert_snapshot!(snap, screen);
    }
    // Data again: the banner goes.
    samples(&mut app, still(13.0, 0.1, 500.0, 0.0), 13.0);
    tick(&mut app, 13.05);
    assert!(!draw(&app, 80, 24).contains("NO DATA"));
}

#[test]
fn a_lost_source_is_a_banner_with_its_reason() {
    use fluxmap::tui::event::Event;
    let (mut app, log) = serial_app(Theme::COLOR, None);
    let why = "serial /dev/serial/by-id/usb-Bartington_Instruments_Mag649_Digital_MS2-00017-if00-port0: Broken pipe (os error 32)";
    send(&mut app, Event::SourceLost(why.into()).into(), 5.5);
    tick(&mut app, 17.5);
    for (snap, screen) in app_renders(&mut app, "banner_source_lost") {
        // The banner names the reason, not only the loss.
        assert!(
            screen.contains("SOURCE LOST for 12 s") && screen.contains("Broken"),
            "{screen}"
        );
        let bar = status_row(&screen);
        assert!(
            bar.contains("! SOURCE LOST") && bar.contains("500 Hz"),
            "{bar}"
        );
        insta::assert_snapshot!(snap, screen);
    }
    assert!(
        log.borrow()
            .events
            .iter()
            .any(|e| e.1 == "source-lost" && e.2 == why)
    );
    send(&mut app, Event::SourceBack.into(), 18.0);
    samples(&mut app, still(18.0, 0.1, 500.0, 0.0), 18.0);
    tick(&mut app, 18.05);
    assert!(!draw(&app, 80, 24).contains("SOURCE LOST"));
}

#[test]
fn the_status_bar_keeps_its_flag_and_rate_at_every_width() {
    use fluxmap::tui::event::Event;
    use fluxmap::tui::ports::DiskRoom;
    // 40 MB at 500 Hz × 48 bytes: 27 min left, a warning.
    let low = DiskRoom {
        free_bytes: 40_000_000,
        bytes_per_sample: 48.0,
    };
    let (mut app, _log) = serial_app(Theme::COLOR, Some(low));
    send(
        &mut app,
        Event::SourceLost("serial: Broken pipe".into()).into(),
        5.5,
    );
    for w in 80..=160u16 {
        let screen = draw(&app, w, 24);
        let bar = status_row(&screen);
        assert!(bar.contains("! SOURCE LOST"), "{w}: {bar}");
        assert!(bar.contains("500 Hz"), "{w}: {bar}");
        assert!(bar.contains("! disk 40 MB 27 min"), "{w}: {bar}");
    }
    insta::assert_snapshot!(
        "status_lost_disk_low_80x24",
        status_row(&draw(&app, 80, 24))
    );
    insta::assert_snapshot!(
        "status_lost_disk_low_120x40",
        status_row(&draw(&app, 120, 40))
    );
}

#[test]
fn free_space_shows_under_a_day_and_warns_under_an_hour() {
    use fluxmap::tui::ports::DiskRoom;
    // 500 Hz × 48 B = 24 kB/s: 3 GB is 34 h (not shown), 1 GB 11 h 34 min (shown), 40 MB a
    // warning with its banner.
    let cases = [
        (3_000_000_000u64, None),
        (1_000_000_000, Some("disk 1.0 GB 11 h 34 min")),
        (40_000_000, Some("! disk 40 MB 27 min")),
    ];
    for (free, shown) in cases {
        let (app, _log) = serial_app(
            Theme::COLOR,
            Some(DiskRoom {
                free_bytes: free,
                bytes_per_sample: 48.0,
            }),
        );
        let screen = draw(&app, 120, 40);
        let bar = status_row(&screen);
        match shown {
            Some(s) => assert!(bar.contains(s), "{free}: {bar}"),
            None => assert!(!bar.contains("disk"), "{free}: {bar}"),
        }
        assert_eq!(
            screen.contains("DISK NEARLY FULL"),
            free < 100_000_000,
            "{screen}"
        );
    }
    let (mut app, _log) = serial_app(
        Theme::MONO,
        Some(DiskRoom {
            free_bytes: 40_000_000,
            bytes_per_sample: 48.0,
        }),
    );
    for (snap, screen) in app_renders(&mut app, "banner_disk_low") {
        // The banner says why: the time left at this rate.
        assert!(
            screen.contains("DISK NEARLY FULL") && screen.contains("27 min"),
            "{screen}"
        );
        insta::assert_snapshot!(snap, screen);
    }
}

/// After 30 s of warm-up the screen said "over the last minute": it says the span its drift and
/// its trace were taken over, and "the last minute" once they span one.
#[test]
fn warmup_says_the_span_its_drift_is_taken_over() {
    let mut app = new_app();
    samples(&mut app, still(0.0, 30.0, 3000.0, 0.5), 0.0);
    tick(&mut app, 0.05);
    let screen = draw(&app, 80, 24);
    assert!(!screen.contains("minute"), "after 30 s:\n{screen}");
    assert_eq!(
        screen.matches("over the last 29 s").count(),
        2,
        "the drift and the trace, over the 29 whole seconds in:\n{screen}"
    );
    samples(&mut app, still(30.0, 40.0, 3000.0, 0.5), 1.0);
    tick(&mut app, 1.05);
    let screen = draw(&app, 80, 24);
    assert_eq!(
        screen.matches("over the last minute").count(),
        2,
        "{screen}"
    );
}

/// The setup screen's "Duration   about 4:47" said neither of what (the walk, not the
/// session) nor in what (4:47 reads as hours and minutes as well): it names the walk's time in
/// minutes and seconds, the strips' share and the rest (turns, steps between strips).
#[test]
fn setup_says_the_walk_time_in_words_at_80x24() {
    let profile = shipped("mag649").unwrap();
    let mut cfg = Config::new(profile, std::path::PathBuf::from("/data"), adapters());
    cfg.calibration = Some(identity_calibration());
    let (rec, _log) = MemoryRecorder::new();
    let mut app = App::new(cfg, Box::new(rec));
    samples(&mut app, still(0.0, 2.0, 3000.0, 0.0), 0.0);
    ch(&mut app, 's', 0.1);
    key(&mut app, KeyCode::Right, 0.2);
    key(&mut app, KeyCode::Right, 0.3);
    key(&mut app, KeyCode::Down, 0.4);
    key(&mut app, KeyCode::Right, 0.5);
    // 12 strips of 20 m at 1 m/s: 240 s on the strips; 11 gaps of two 1.5 s turns and a
    // 1.25 m step: 46.75 s between them; 286.75 s in all.
    let screen = draw(&app, 80, 24);
    let line = screen
        .lines()
        .find(|l| l.contains("Walk time"))
        .unwrap_or_else(|| panic!("no walk time:\n{screen}"));
    assert!(
        line.contains("about 4 min 47 s: 4 min on the strips, 47 s between them"),
        "{line}"
    );
    assert!(!screen.contains("Duration"), "{screen}");
}
