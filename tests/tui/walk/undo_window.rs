//! An undo in the second the tracker takes to confirm the strip just walked.

use super::*;

/// Seen: `u`, `y` just after strip 6's scan ended, before the tracker confirmed it (it waits a
/// second past the turn): the dialog said "Undo strip 5?", strip 5 left the map and strip 6,
/// confirmed a moment later, took its place (its end logged as strip 5), the operator sent back
/// to walk strip 5 again onto strip 6's line. The strip just walked is the last one: the
/// dialog names it, `y` undoes it, and the walk goes on at strip 6 with strip 5 kept.
#[test]
fn an_undo_while_the_strip_just_walked_is_confirmed_takes_that_strip() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = walking_identity(dir.path(), 8);
    d.run_until(300.0, |a| a.walk.progress.strips_done >= 5);
    d.run_until(60.0, |a| a.walk.progress.strip_started_t.is_some());
    // Strip 6's scan ends; the tracker has yet to confirm it.
    d.run_until(60.0, |a| a.walk.progress.strip_started_t.is_none());
    d.frame();
    assert_eq!(d.app.walk.progress.strips_done, 5, "confirmed already");
    d.key(KeyCode::Char('u'));
    let screen = draw(&d.app, 80, 24);
    assert!(screen.contains("Undo strip 6?"), "{screen}");
    d.key(KeyCode::Char('y'));
    let notice = d.app.notice.clone().unwrap_or_default();
    assert!(
        notice.contains("Strip 6 undone") && notice.contains("walk strip 6 again"),
        "{notice}"
    );
    d.read(3.0);
    assert_eq!(d.app.walk.progress.strips_done, 5, "strip 5 kept");
    let events = d.log.borrow().events.clone();
    let ends = |n: &str| {
        events
            .iter()
            .filter(|e| e.1 == "strip-end" && e.2.split_whitespace().next() == Some(n))
            .count()
    };
    assert_eq!(ends("5"), 1, "strip 5 ended once: {events:?}");
    assert!(
        events.iter().any(|e| e.1 == "strip-undone" && e.2 == "6"),
        "{events:?}"
    );
    d.run_until(400.0, |a| a.walk.progress.strips_done >= 8);
    let events = d.log.borrow().events.clone();
    let ends: Vec<String> = events
        .iter()
        .filter(|e| e.1 == "strip-end")
        .filter_map(|e| e.2.split_whitespace().next().map(str::to_string))
        .collect();
    assert_eq!(ends, ["1", "2", "3", "4", "5", "6", "7", "8"], "{events:?}");
}
