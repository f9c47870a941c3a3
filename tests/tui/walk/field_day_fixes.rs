//! What a new user's field day in tmux at 80×24 found: a quit from the map screen mid-walk, the
//! walk screen during a resume's rebuild, the plan's clock, the map's ticks.

use super::*;

/// A real session on the simulator, calibrated by a spin and walking a plan of `strips`.
fn session_walking(data: &std::path::Path, strips: usize) -> (Day, std::path::PathBuf) {
    let profile = shipped("mag649").unwrap();
    let opened =
        fluxmap::tui::plug::open_session(data, "mag649", &profile, "sim-1", "sim", None, None)
            .unwrap();
    let session = fluxmap::tui::ports::Recorder::path(&opened.recorder)
        .unwrap()
        .to_path_buf();
    let mut d = Day::on(data, Box::new(opened.recorder), sim_config(), None);
    d.read(3.0);
    d.key(KeyCode::Char('s'));
    d.run_until(400.0, |a| a.spin_ready());
    d.key(KeyCode::Enter);
    d.read(5.0);
    d.key(KeyCode::Enter);
    d.read(5.0);
    assert_eq!(d.app.step, Step::SurveySetup);
    d.app.setup.plan.strips = strips;
    d.key(KeyCode::Enter);
    assert_eq!(d.app.step, Step::Walk);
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
    assert!(!finished(&session), "the map of 4 of 6 strips finishes nothing");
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
    let resumed = fluxmap::cli::tui::read_resume(&session).unwrap();
    let opened = fluxmap::tui::plug::resume_session(&session).unwrap();
    let config = LiveConfig {
        time_offset_s: resumed.resume.last_t.unwrap() + fluxmap::cli::tui::RESUME_GAP_S,
        cold_start: false,
        ..sim_config()
    };
    let d = Day::on(dir.path(), Box::new(opened.recorder), config, Some(resumed));
    assert_eq!(d.app.step, Step::Walk);
    assert_eq!(d.app.walk.progress.strips_done, 4);
}

