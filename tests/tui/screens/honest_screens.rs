use super::*;
use fluxmap::tui::ports::SegmentMethod;

/// An app on the survey setup with a calibration given, the walk not yet started.
pub(super) fn app_at_setup() -> App {
    app_at_setup_logged().0
}

/// [`app_at_setup`] and its session log.
pub(super) fn app_at_setup_logged() -> (App, std::rc::Rc<std::cell::RefCell<Log>>) {
    let profile = shipped("mag649").unwrap();
    let mut cfg = Config::new(profile, std::path::PathBuf::from("/data"), adapters());
    cfg.calibration = Some(identity_calibration());
    cfg.theme = Theme::COLOR;
    let (rec, log) = MemoryRecorder::new();
    let mut app = App::new(cfg, Box::new(rec));
    samples(&mut app, still(0.0, 2.0, 3000.0, 0.0), 0.0);
    ch(&mut app, 's', 0.1);
    assert_eq!(app.step, Step::SurveySetup);
    (app, log)
}

#[test]
fn the_calibration_screens_cut_no_sentence() {
    let mut app = new_app();
    samples(&mut app, still(0.0, 5.0, 3000.0, 0.5), 0.0);
    tick(&mut app, 0.05);
    assert_no_cut_words(&app, "warm-up measuring");
    samples(&mut app, still(5.0, 55.0, 3000.0, 0.5), 1.0);
    tick(&mut app, 1.05);
    assert_no_cut_words(&app, "warm-up drifting");
    ch(&mut app, '?', 1.1);
    assert_no_cut_words(&app, "help");
    ch(&mut app, 'x', 1.2);
    ch(&mut app, 'q', 1.3);
    assert_no_cut_words(&app, "quit");
    ch(&mut app, 'n', 1.4);

    let dir = tempfile::tempdir().unwrap();
    let mut app = app_at_spin(dir.path());
    let now = feed_spin(&mut app, 1.0, 20.0, 1000.0, 60.0);
    assert_no_cut_words(&app, "spin partial");
    let now = feed_spin(&mut app, now, 70.0, 1000.0, 60.0);
    assert_no_cut_words(&app, "spin ready");
    key(&mut app, KeyCode::Enter, now);
    assert_eq!(app.step, Step::Review);
    assert_no_cut_words(&app, "review");
    ch(&mut app, 'v', now + 1.0);
    let now = feed_spin(&mut app, 100.0, 60.0, 1000.0, 60.0);
    key(&mut app, KeyCode::Enter, now);
    assert_no_cut_words(&app, "review validated");
    key(&mut app, KeyCode::Enter, now + 1.0);
    assert_eq!(app.step, Step::SurveySetup);
    assert_no_cut_words(&app, "setup after saving");

    let mut app = app_at_spin(dir.path());
    samples(&mut app, still(1.0, 20.0, 1000.0, 0.0), 1.0);
    tick(&mut app, 2.0);
    key(&mut app, KeyCode::Enter, 3.0);
    assert_no_cut_words(&app, "review refused");
}

#[test]
fn heading_mode_waits_for_the_scan_orientation_before_strip_1() {
    let mut app = app_at_setup();
    assert_no_cut_words(&app, "setup");
    key(&mut app, KeyCode::Enter, 2.1);
    assert_eq!(app.step, Step::Walk);
    samples(&mut app, still(2.0, 3.0, 3000.0, 0.0), 2.2);
    tick(&mut app, 3.0);
    let screen = draw(&app, 80, 24);
    assert!(screen.contains("press Space"), "{screen}");
    assert_no_cut_words(&app, "walk before strip 1");
    for (snap, screen) in app_renders(&mut app, "walk_heading_before_strip1") {
        assert!(screen.contains("press Space"), "{screen}");
        insta::assert_snapshot!(snap, screen);
    }
    // Space: the orientation held now is the scan reference; the heading prompt reads it.
    ch(&mut app, ' ', 3.1);
    samples(&mut app, still(3.0, 4.0, 3000.0, 0.0), 3.2);
    tick(&mut app, 4.0);
    assert!(app.walk.progress.scan_reference);
    let screen = draw(&app, 120, 40);
    assert!(screen.contains("turn the sensor to idle"), "{screen}");
    assert!(screen.contains("on heading"), "{screen}");
    assert_no_cut_words(&app, "walk, scan noted");
    for (snap, screen) in app_renders(&mut app, "walk_heading_reference") {
        assert!(screen.contains("on heading"), "{screen}");
        insta::assert_snapshot!(snap, screen);
    }
}

/// A console without UTF-8 (or `--ascii`): every cell plain ASCII, the sphere, sparklines
/// and borders included; the Linux console's theme also uses only the 8 basic colours.
#[test]
fn ascii_and_console_renderings() {
    use ratatui::style::Color;
    let dir = tempfile::tempdir().unwrap();
    let mut app = app_at_spin(dir.path());
    feed_spin(&mut app, 1.0, 20.0, 1000.0, 60.0);
    app.cfg.theme = Theme {
        ascii: true,
        ..Theme::MONO
    };
    for (w, h) in [(80, 24), (120, 40)] {
        let screen = draw(&app, w, h);
        assert!(screen.is_ascii(), "a non-ASCII cell:\n{screen}");
        insta::assert_snapshot!(format!("spin_ascii_{w}x{h}"), screen);
    }
    app.cfg.theme = Theme::CONSOLE;
    let mut t = ratatui::Terminal::new(ratatui::backend::TestBackend::new(80, 24)).unwrap();
    t.draw(|f| f.render_widget(&app, f.area())).unwrap();
    let bright = [
        Color::LightRed,
        Color::LightBlue,
        Color::LightGreen,
        Color::LightYellow,
        Color::LightCyan,
        Color::LightMagenta,
        Color::DarkGray,
        Color::Gray,
    ];
    for c in t.backend().buffer().content() {
        assert!(!bright.contains(&c.fg) && !bright.contains(&c.bg), "{c:?}");
        assert!(
            matches!(
                c.fg,
                Color::Reset
                    | Color::Black
                    | Color::Red
                    | Color::Green
                    | Color::Yellow
                    | Color::Blue
                    | Color::Magenta
                    | Color::Cyan
                    | Color::White
            ),
            "{c:?}"
        );
    }
    insta::assert_snapshot!("spin_console_80x24", format!("{}", t.backend()));
}

#[test]
fn markers_mode_says_press_space() {
    let mut app = app_at_setup();
    app.setup.segmentation = SegmentMethod::Markers;
    key(&mut app, KeyCode::Enter, 2.1);
    assert_eq!(app.step, Step::Walk);
    samples(&mut app, still(2.0, 3.0, 3000.0, 0.0), 2.2);
    tick(&mut app, 3.0);
    let screen = draw(&app, 80, 24);
    assert!(
        screen.contains("press Space to start the strip"),
        "{screen}"
    );
    assert!(
        !screen.contains("Heading"),
        "no heading prompt by markers: {screen}"
    );
    assert_no_cut_words(&app, "markers before strip 1");
    for (snap, screen) in app_renders(&mut app, "walk_markers_before_strip1") {
        assert!(
            screen.contains("press Space to start the strip"),
            "{screen}"
        );
        insta::assert_snapshot!(snap, screen);
    }
    ch(&mut app, ' ', 3.1);
    samples(&mut app, still(3.0, 4.0, 3000.0, 0.0), 3.2);
    tick(&mut app, 4.0);
    let screen = draw(&app, 120, 40);
    assert!(
        screen.contains("press Space at the strip's end"),
        "{screen}"
    );
    assert!(screen.contains("● you: strip 1"), "{screen}");
    assert!(screen.contains("▲ plan: strip 1"), "{screen}");
    assert_no_cut_words(&app, "markers on strip 1");
    for (snap, screen) in app_renders(&mut app, "walk_markers_strip1") {
        assert!(
            screen.contains("press Space at the strip's end"),
            "{screen}"
        );
        insta::assert_snapshot!(snap, screen);
    }
}

/// Seen with a saved calibration taken at the start (`y` on the offer): the warm-up said
/// "press Enter to start the spin", and Enter went to the survey setup. With a calibration in
/// use the prompt says where Enter goes.
#[test]
fn the_warm_up_with_a_calibration_does_not_promise_a_spin() {
    let profile = shipped("generic").unwrap();
    let mut cfg = Config::new(profile, std::path::PathBuf::from("/data"), adapters());
    cfg.calibration = Some(identity_calibration());
    let (rec, _log) = MemoryRecorder::new();
    let mut app = App::new(cfg, Box::new(rec));
    samples(&mut app, still(0.0, 2.0, 200.0, 0.0), 0.0);
    tick(&mut app, 0.05);
    assert_eq!(app.step, Step::Warmup);
    let screen = draw(&app, 80, 24);
    assert!(!screen.contains("start the spin"), "{screen}");
    assert!(
        screen.contains("press Enter to plan the survey"),
        "{screen}"
    );
    key(&mut app, KeyCode::Enter, 0.1);
    assert_eq!(app.step, Step::SurveySetup);
}
