//! The validation spin at 80×24, as a new user saw it: the title wrapped to column 0, "held out:
//! checked at / the end" wrapped so "settling" sat on the status row, the Samples row showed a
//! sparkline instead of a count, and the result (std against the fit's) came with no verdict.

use super::*;

/// The drawn rows, without their quotes.
fn rows(screen: &str) -> Vec<String> {
    screen
        .lines()
        .filter(|l| l.starts_with('"'))
        .map(|l| l.trim_matches('"').to_string())
        .collect()
}

fn assert_aligned(screen: &str) {
    let rows = rows(screen);
    let n = rows.len();
    // Below the step bar, down to the key bar: every row starts with a blank column (the title
    // once went on at column 0).
    for r in &rows[1..n - 2] {
        assert!(r.starts_with(' '), "a row at column 0: {r:?}\n{screen}");
    }
    let status = &rows[n - 1];
    assert!(
        !status.contains("settling") && !status.contains("stable"),
        "the residual's state on the status row:\n{screen}"
    );
    let samples = rows
        .iter()
        .find(|r| r.contains("Samples"))
        .unwrap_or_else(|| panic!("no Samples row:\n{screen}"));
    let after = samples.split("Samples").nth(1).unwrap_or("");
    assert!(
        after.trim_start().starts_with(|c: char| c.is_ascii_digit()) && after.contains(" in "),
        "the Samples row holds no count: {samples:?}\n{screen}"
    );
}

#[test]
fn the_validation_spin_is_aligned_and_its_result_has_a_verdict() {
    let dir = tempfile::tempdir().unwrap();
    let mut app = app_at_spin(dir.path());
    let now = feed_spin(&mut app, 1.0, 90.0, 1000.0, 60.0);
    key(&mut app, KeyCode::Enter, now);
    assert_eq!(app.step, Step::Review);
    ch(&mut app, 'v', now + 1.0);
    let now = feed_spin(&mut app, 100.0, 20.0, 1000.0, 60.0);
    for (w, h) in [(80, 24), (120, 40)] {
        let screen = draw(&app, w, h);
        assert_aligned(&screen);
        assert!(cut_rows(&screen).is_empty(), "{screen}");
        insta::assert_snapshot!(format!("validation_spin_{w}x{h}"), screen);
    }
    let now = feed_spin(&mut app, now, 40.0, 1000.0, 60.0);
    key(&mut app, KeyCode::Enter, now);
    assert_eq!(app.step, Step::Review);
    for (w, h) in [(80, 24), (120, 40)] {
        let screen = draw(&app, w, h);
        assert!(
            screen.contains("agrees with the fit"),
            "no verdict on the validation:\n{screen}"
        );
        assert!(cut_rows(&screen).is_empty(), "{screen}");
        insta::assert_snapshot!(format!("review_validation_verdict_{w}x{h}"), screen);
    }
}
