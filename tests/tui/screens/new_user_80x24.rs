//! What a new user saw at 80×24 in tmux: review columns that ran together, a lost source cut at
//! the edge, a plan "not started" under strips walked, rejected lines with no reason given.

use super::*;
use fluxmap::tui::event::{Event, SourceStatus};
use fluxmap::tui::screens::precise;

/// The cells of a review table row (as drawn): the label and the four figures, split where two
/// or more spaces stand (a figure's thousands are grouped by one).
fn table_cells(screen: &str, label: &str) -> Vec<String> {
    let row = screen
        .lines()
        .find(|l| l.contains(label))
        .unwrap_or_else(|| panic!("no {label} row:\n{screen}"));
    row.trim_matches('"')
        .split("  ")
        .map(str::trim)
        .filter(|c| !c.is_empty())
        .map(str::to_string)
        .collect()
}

/// Seen at 80×24: a sensor far off its calibration (|B| spread of thousands of nT) has raw
/// variances of millions of nT²; their column was cut and ran into the next, so no figure
/// could be read. Each figure stands whole, two spaces or more from its neighbours.
#[test]
fn the_review_columns_stand_apart_at_80_columns() {
    let dir = tempfile::tempdir().unwrap();
    let mut app = app_at_spin(dir.path());
    let now = feed_spin(&mut app, 1.0, 90.0, 1000.0, 60.0);
    key(&mut app, KeyCode::Enter, now);
    assert_eq!(app.step, Step::Review);
    let report = app
        .review
        .as_mut()
        .unwrap()
        .result
        .as_mut()
        .expect("the fit");
    report.quality_before.variance_nt2 = 12_345_678.9;
    report.quality_before.variance_avg_nt2 = 12_345_600.1;
    report.quality_before.ptp_nt = 10_234.5;
    report.quality_before.ptp_avg_nt = 10_230.1;
    let after = report.quality_after;
    for (w, h) in SIZES {
        let screen = draw(&app, w, h);
        for (label, want) in [
            (
                "variance, nT²",
                [
                    "12 345 678.9".to_string(),
                    precise(after.variance_nt2, 1),
                    "12 345 600.1".to_string(),
                    precise(after.variance_avg_nt2, 1),
                ],
            ),
            (
                "p-p, nT",
                [
                    "10 234.5".to_string(),
                    precise(after.ptp_nt, 1),
                    "10 230.1".to_string(),
                    precise(after.ptp_avg_nt, 1),
                ],
            ),
        ] {
            let cells = table_cells(&screen, label);
            assert_eq!(cells[1..], want[..], "{label} at {w}x{h}:\n{screen}");
        }
    }
    insta::assert_snapshot!("review_large_variance_80x24", draw(&app, 80, 24));
}

/// An app walking a plan of `strips` with the identity calibration.
fn app_walking(strips: usize) -> App {
    let mut app = honest_screens::app_at_setup();
    app.setup.plan.strips = strips;
    key(&mut app, KeyCode::Enter, 2.1);
    assert_eq!(app.step, Step::Walk);
    samples(&mut app, still(2.1, 1.0, 3000.0, 0.0), 2.1);
    tick(&mut app, 3.2);
    app
}

/// Seen at 80×24 on the walk: the lost source's line ("keep still; recording resumes when it
/// is back") ran off the edge. The whole sentence shows, wrapped.
#[test]
fn the_source_lost_line_of_the_walk_fits_80_columns() {
    let mut app = app_walking(8);
    let why = "serial /dev/ttyUSB0: device unplugged";
    send(&mut app, Event::SourceLost(why.into()).into(), 3.3);
    tick(&mut app, 3.4);
    for (w, h) in SIZES {
        let words = screen_words(&draw(&app, w, h));
        assert!(
            words.contains("SOURCE LOST (serial /dev/ttyUSB0: device unplugged): keep still; recording resumes when it is back"),
            "{w}x{h}: {words}"
        );
    }
    assert_no_cut_words(&app, "walk with the source lost");
    insta::assert_snapshot!("walk_source_lost_80x24", draw(&app, 80, 24));
}

/// Seen after a resume and after a walk: "you: 8 strips walked ▲ plan: not started". The
/// plan's mark says what the plan's clock does with the strips walked: all of them done, or
/// counted again from the next strip.
#[test]
fn the_plan_agrees_with_the_strips_walked() {
    let mut app = app_walking(8);
    assert!(draw(&app, 80, 24).contains("plan: not started"));
    for (done, said) in [(8, "plan: all 8 strips"), (3, "plan: from strip 4")] {
        app.walk.progress.strips_done = done;
        app.walk.plan_clock = None;
        for (w, h) in SIZES {
            let screen = draw(&app, w, h);
            assert!(
                !screen.contains("not started"),
                "{done} walked, {w}x{h}:\n{screen}"
            );
            assert!(screen.contains(said), "{done} walked, {w}x{h}:\n{screen}");
        }
        assert_no_cut_words(&app, "walk with strips walked and no plan clock");
    }
}

/// Seen with a logger that sends 6 columns: the status bar counted errors, the screen never
/// said why every line was refused. It says how many, why (the session's `rejects.csv` reason)
/// and where they are, while lines are being rejected.
#[test]
fn rejected_lines_are_said_with_their_reason() {
    use fluxmap::io::line::{RejectedLine, parse_line};
    let dir = tempfile::tempdir().unwrap();
    let profile = shipped("mag649").unwrap();
    let mut opened = fluxmap::tui::plug::open_session(
        dir.path(),
        "mag649",
        &profile,
        "sim-1",
        "sim",
        None,
        None,
    )
    .unwrap();
    let why = parse_line(b"0.1,20000,-3000,43000,12.5,7")
        .unwrap_err()
        .to_string();
    let lines: Vec<RejectedLine> = (0..12)
        .map(|k| RejectedLine {
            arrival_s: 0.1 * k as f64,
            reason: why.clone(),
            line: b"0.1,20000,-3000,43000,12.5,7".to_vec(),
        })
        .collect();
    opened.rejects.reject(&lines);
    let mut cfg = Config::new(profile, dir.path().to_path_buf(), adapters());
    cfg.theme = Theme::COLOR;
    let mut app = App::new(cfg, Box::new(opened.recorder));
    let status = SourceStatus {
        parse_errors: 12,
        malformed: 12,
        ..Default::default()
    };
    send(&mut app, Event::Status(status).into(), 1.2);
    tick(&mut app, 1.3);
    for (w, h) in SIZES {
        let words = screen_words(&draw(&app, w, h));
        assert!(
            words.contains("12 lines rejected: malformed line: 6 fields")
                && words.contains("rejects.csv"),
            "{w}x{h}: {words}"
        );
    }
    assert_no_cut_words(&app, "warm-up with lines rejected");
    // Long after the last reject, the counter in the bar is enough.
    tick(&mut app, 60.0);
    assert!(!screen_words(&draw(&app, 80, 24)).contains("lines rejected"));
    app.recorder.close().unwrap();
}
