//! What a new user's field day in tmux at 80×24 found: a quit from the map screen mid-walk, the
//! walk screen during a resume's rebuild, the plan's clock, the map's ticks.

use super::*;

/// A real session on the simulator, calibrated by a spin and walking a plan of `strips`.
fn session_walking(data: &std::path::Path, strips: usize) -> (Day, std::path::PathBuf) {
    let (mut d, session) = recorded_day(data);
    calibrate_and_walk(&mut d, Some(strips));
    (d, session)
}

/// Whether `session.toml` says the session is finished.
fn finished(session: &std::path::Path) -> bool {
    let meta = fluxmap::io::session::SessionMeta::read(session).unwrap();
    meta.stage.as_ref().is_some_and(|s| s.finished)
}

/// Seen: 4 of 6 strips walked, Enter (the map), q, y — session.toml said `finished = true`, so
/// no resume was offered and `--resume` refused. A look at the map mid-day then a quit for
/// lunch leaves the walk resumable, and the quit dialog says where it goes on.
#[test]
fn a_quit_from_the_map_with_strips_left_stays_resumable() {
    let dir = tempfile::tempdir().unwrap();
    let (mut d, session) = session_walking(dir.path(), 6);
    d.run_until(300.0, |a| a.walk.progress.strips_done >= 4);
    d.read(2.0);
    d.key(KeyCode::Enter);
    assert_eq!(d.app.step, Step::Map);
    d.read(1.0);
    assert!(
        !finished(&session),
        "the map of 4 of 6 strips finishes nothing"
    );
    d.key(KeyCode::Char('q'));
    let screen = draw(&d.app, 80, 24);
    assert!(
        screen.contains("goes on at strip 5") && screen.contains("4 of 6"),
        "{screen}"
    );
    d.key(KeyCode::Char('y'));
    assert!(d.app.should_quit);
    d.app.recorder.close().unwrap();
    drop(d);
    assert!(!finished(&session));
    let d = resumed_day(dir.path(), &session, fluxmap::cli::tui::RESUME_GAP_S);
    assert_eq!(d.app.step, Step::Walk);
    assert_eq!(d.app.walk.progress.strips_done, 4);
}

/// The rows of a drawn screen but its last two (the key bar and the status bar).
fn main_area(screen: &str) -> String {
    let rows: Vec<&str> = screen.lines().filter(|l| l.starts_with('"')).collect();
    rows[..rows.len().saturating_sub(2)].join("\n")
}

/// The walk screen's status row (strips, sensor, schedule).
fn strips_row(screen: &str) -> String {
    screen
        .lines()
        .find(|l| l.contains(" Strips "))
        .unwrap_or("")
        .to_string()
}

/// A real session walked to 3 of 10 strips, quit (q, y), closed a minute and resumed: the
/// walk's rebuild left queued in `app.jobs`, ten frames in.
fn resumed_after_three(data: &std::path::Path) -> Day {
    let (mut d, session) = session_walking(data, 10);
    d.run_until(300.0, |a| a.walk.progress.strips_done >= 3);
    d.read(4.0);
    d.key(KeyCode::Char('q'));
    d.key(KeyCode::Char('y'));
    d.app.recorder.close().unwrap();
    drop(d);
    let mut d = resumed_queued(data, &session, 60.0);
    for _ in 0..10 {
        d.frame_keeping_jobs();
    }
    assert!(d.app.walk.resuming.is_some());
    d
}

/// Seen: during a resume's rebuild (about 3 s) the walk screen said "Strip 1/10: at the
/// corner … press Space" and "Strips 0/10", only the bottom line "Resuming the walk … 66 %".
/// The main area says the walk is being resumed and where it goes on; Space (a marker, which
/// starts a strip when strips are marked) does nothing meanwhile.
#[test]
fn a_resume_says_so_until_the_walk_is_rebuilt() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = resumed_after_three(dir.path());
    let screen = draw(&d.app, 80, 24);
    let main = main_area(&screen);
    assert!(
        main.contains("Resuming the walk") && main.contains("strip 4"),
        "{screen}"
    );
    for stale in ["Strip 1/10", "press Space", "Strips 0/10"] {
        assert!(!main.contains(stale), "{stale:?} while resuming:\n{screen}");
    }
    // The status bar names the session (a new temporary directory each run): left out.
    insta::assert_snapshot!("walk_resuming_80x24", main);
    let marks = d.app.walk.marks;
    // Pressed while the worker is still busy (`Day::key` would let it finish first).
    let space =
        crossterm::event::KeyEvent::new(KeyCode::Char(' '), crossterm::event::KeyModifiers::NONE);
    send_keeping_jobs(&mut d.app, Event::Key(space).into(), d.now);
    assert!(d.app.walk.resuming.is_some());
    assert_eq!(
        d.app.walk.marks, marks,
        "Space acted while the walk was rebuilt"
    );
    let said = d.app.notice.clone().unwrap_or_default();
    assert!(
        said.contains("Resuming") && said.contains("strip 4"),
        "{said}"
    );
    run_jobs(&mut d.app, d.now);
    assert!(d.app.walk.resuming.is_none());
    assert_eq!(d.app.walk.progress.strips_done, 3);
}

/// Seen: right after a resume, "behind plan by 0:58" (the time closed and rebuilding
/// counted). The plan's clock starts again with the next strip walked.
#[test]
fn a_resumed_walk_s_plan_clock_skips_the_time_closed() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = resumed_after_three(dir.path());
    run_jobs(&mut d.app, d.now);
    assert_eq!(d.app.walk.progress.strips_done, 3);
    let row = strips_row(&draw(&d.app, 80, 24));
    assert!(
        !row.contains("behind plan") && row.contains("plan starts with strip 4"),
        "{row}"
    );
    // The next strip begun: the plan's clock runs from there.
    d.run_until(120.0, |a| a.walk.progress.strip_started_t.is_some());
    d.read(2.0);
    let row = strips_row(&draw(&d.app, 80, 24));
    assert!(row.contains("on plan"), "{row}");
}

/// Seen: 2 s after Enter on the setup, strip 1 not yet begun, "behind plan by 0:20". The
/// plan's clock starts when the first strip starts; before that no schedule is judged.
#[test]
fn the_plan_clock_starts_with_the_first_strip() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = walking_identity(dir.path(), 10);
    while d.app.walk.plan_clock.is_none() {
        let row = strips_row(&draw(&d.app, 80, 24));
        assert!(
            !row.contains("behind") && !row.contains("ahead") && !row.contains("on plan"),
            "before strip 1 at t = {:.1} s: {row}",
            d.now
        );
        assert!(row.contains("plan starts with strip 1"), "{row}");
        assert!(d.now < 120.0, "strip 1 never began");
        d.frame();
    }
    let (start_t, kept) = d.app.walk.plan_clock.unwrap();
    assert_eq!(kept, 0);
    eprintln!("plan clock from t = {start_t:.1} s, now {:.1} s", d.now);
    d.read(2.0);
    let row = strips_row(&draw(&d.app, 80, 24));
    assert!(!row.contains("behind plan"), "{row}");
}

/// The quit dialog at 80×24 on the user's real session: its counts follow the walk behind it.
#[test]
fn the_quit_dialog_counts_follow_the_walk_at_80x24() {
    let dir = tempfile::tempdir().unwrap();
    let (mut d, _session) = session_walking(dir.path(), 6);
    d.run_until(300.0, |a| a.walk.progress.strips_done >= 1);
    d.key(KeyCode::Char('q'));
    let screen = draw(&d.app, 80, 24);
    assert!(screen.contains("1 of 6 strips"), "{screen}");
    d.run_until(120.0, |a| a.walk.progress.strips_done >= 2);
    assert!(d.app.dialog.is_some());
    let screen = draw(&d.app, 80, 24);
    assert!(
        screen.contains("2 of 6 strips") && screen.contains("strip 3"),
        "{screen}"
    );
}

/// Seen: the map screen at 80×24 for the default plan (10 strips 1 m apart, 20 m long) had a
/// single `0m` tick under the map though a `5m` one had room.
#[test]
fn the_map_screen_s_x_axis_has_two_ticks_at_80x24() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = walking_identity(dir.path(), 10);
    d.run_until(600.0, |a| a.walk.progress.strips_done >= 10);
    d.read(2.0);
    d.key(KeyCode::Enter);
    assert_eq!(d.app.step, Step::Map);
    d.read(1.0);
    let screen = draw(&d.app, 80, 24);
    let rows: Vec<&str> = screen.lines().collect();
    let ticks = rows.iter().position(|l| l.contains('┬')).expect("x ticks");
    let labels = rows[ticks + 1]
        .split_whitespace()
        .filter(|w| w.trim_matches('"').ends_with('m'))
        .count();
    assert!(labels >= 2, "{labels} x tick label(s):\n{screen}");
    insta::assert_snapshot!("map_default_plan_80x24", masked(screen));
}
