//! Resumes of the walk: after a quit, after a kill, and the long session's resume run off the loop.

use super::*;

/// Quit mid-walk at strip 4 (q, y); a resume on the same session goes on at strip 5 with the
/// map of strips 1–4; the finished map has the simulated targets; `events.csv` has the quit
/// and the resume.
#[test]
fn quit_mid_walk_then_resume_goes_on_at_the_next_strip() {
    quit_and_resume_after(4, false);
}

/// Killed halfway along strip 5 (only what the session had written kept) and resumed: the
/// finished day re-mapped by `map SESSION_DIR` gives the TUI's targets (it once found strip 7
/// cut short and a false pair of targets).
#[test]
fn killed_mid_walk_then_resumed_remaps_as_the_tui_mapped() {
    quit_and_resume_after(4, true);
}

/// Seen after a kill during strip 3: the resumed walk mapped every target 2 m off (the replay
/// had not yet told strip 1 from the idle turns, so the walk began again at strip 1).
#[test]
fn quit_early_in_the_walk_then_resume_goes_on_at_the_next_strip() {
    quit_and_resume_after(2, false);
    quit_and_resume_after(2, true);
}

/// What a walk's map shows: strips kept, the grid's size and painted cells, and the targets.
type WalkShown = (usize, Option<(usize, usize)>, usize, Vec<(f64, f64, f64)>);

fn walk_shown(app: &App) -> WalkShown {
    let survey = app.walk.survey.as_ref().expect("a survey");
    let size = survey.grid_size();
    let (cols, rows) = size.unwrap_or((0, 0));
    let painted = (0..rows)
        .flat_map(|r| (0..cols).map(move |c| (c, r)))
        .filter(|&(c, r)| survey.reading(c, r).is_some_and(|x| x.value_nt.is_some()))
        .count();
    let targets = survey
        .targets()
        .iter()
        .map(|t| (t.x_m, t.y_m, t.amplitude_nt))
        .collect();
    (app.walk.progress.strips_done, size, painted, targets)
}

/// A long session's resume is a job: the walk screen says "Resuming the walk … N %" while the
/// loop goes on drawing and recording (what arrives meanwhile is held for the rebuilt walk), and
/// the rebuilt walk shows what the straight run showed (it once replayed on the loop, the screen
/// frozen for as long as the session was long).
#[test]
fn a_resume_rebuilds_the_walk_off_the_loop_as_the_straight_run_had_it() {
    use fluxmap::tui::event::Job;
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path();
    let (mut d, session) = recorded_day(data);
    calibrate_and_walk(&mut d, None);
    d.run_until(300.0, |a| a.walk.progress.strips_done >= 3);
    d.read(4.0);
    let straight = walk_shown(&d.app);
    d.key(KeyCode::Char('q'));
    d.key(KeyCode::Char('y'));
    d.app.recorder.close().unwrap();
    drop(d);

    let mut d = resumed_queued(data, &session, fluxmap::cli::tui::RESUME_GAP_S);
    assert_eq!(d.app.step, Step::Walk);
    assert!(
        matches!(d.app.jobs[..], [Job::Resume(_)]),
        "{:?}",
        d.app.jobs
    );
    let screen = draw(&d.app, 120, 40);
    assert!(screen.contains("Resuming the walk … 0 %"), "{screen}");
    // The worker is busy: the loop draws, records and holds what arrives.
    let recorded = d.app.recorder.samples_written();
    for _ in 0..20 {
        d.frame_keeping_jobs();
    }
    assert!(d.app.recorder.samples_written() > recorded);
    assert_eq!(d.app.operator_task(), OperatorTask::Rest);
    let screen = draw(&d.app, 120, 40);
    assert!(screen.contains("Resuming the walk"), "{screen}");
    assert!(d.app.walk.survey.is_none());
    // The replay streams the walk from the file as it was at the resume: what the loop
    // recorded since (held, fed after) is not read again.
    let (fed, total) = {
        let r = d.app.walk.resuming.as_ref().unwrap();
        (std::sync::Arc::clone(&r.fed), r.total)
    };
    run_jobs(&mut d.app, d.now);
    assert!(d.app.walk.resuming.is_none());
    let fed = fed.load(std::sync::atomic::Ordering::Relaxed);
    assert!(fed > 0 && fed <= total, "fed {fed} of {total}");
    let again = walk_shown(&d.app);
    assert_eq!(
        (again.0, again.1, again.2, again.3.len()),
        (straight.0, straight.1, straight.2, straight.3.len()),
        "resumed {again:?}, straight {straight:?}"
    );
    for (a, b) in again.3.iter().zip(&straight.3) {
        assert!(
            (a.0 - b.0).hypot(a.1 - b.1) < 0.05 && (a.2 - b.2).abs() < 0.5,
            "resumed {again:?}, straight {straight:?}"
        );
    }
    let screen = draw(&d.app, 120, 40);
    assert!(screen.contains("strips 1-3"), "{screen}");
    // The walk goes on at strip 4.
    d.run_until(200.0, |a| a.walk.progress.strips_done >= 4);
}

fn quit_and_resume_after(k: usize, killed_mid_strip: bool) {
    use fluxmap::io::session::{EventKind, read_session_events};
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path();
    let (mut d, session) = recorded_day(data);
    calibrate_and_walk(&mut d, None);
    d.run_until(300.0, |a| a.walk.progress.strips_done >= k);
    if killed_mid_strip {
        // Killed halfway along strip k + 1: no quit, only what the session had written.
        d.run_until(60.0, |a| a.walk.progress.strip_started_t.is_some());
        d.read(8.0);
    } else {
        d.read(4.0); // on the way to strip k + 1
        d.key(KeyCode::Char('q'));
        let screen = draw(&d.app, 80, 24);
        assert!(
            screen.contains(&format!("goes on at strip {}", k + 1)),
            "{screen}"
        );
        d.key(KeyCode::Char('y'));
        assert!(d.app.should_quit);
    }
    d.app.recorder.close().unwrap();
    let before = d.app.last_t.unwrap();
    drop(d);

    let resumed = fluxmap::cli::tui::read_resume(&session).unwrap();
    assert_eq!(resumed.resume.step, Step::Walk);
    assert_eq!(
        resumed.resume.last_t.unwrap(),
        before,
        "every sample given was recorded"
    );
    let mut d = resumed_day(data, &session, fluxmap::cli::tui::RESUME_GAP_S);
    assert_eq!(d.app.step, Step::Walk);
    assert_eq!(d.app.walk.progress.strips_done, k);
    assert_eq!(
        d.app.operator_task(),
        OperatorTask::Walk {
            plan: d.app.setup.plan.clone(),
            first_strip: k
        }
    );
    let screen = draw(&d.app, 120, 40);
    assert!(screen.contains(&format!("Strips {k}/10")), "{screen}");
    assert!(screen.contains(&format!("strips 1-{k}")), "{screen}");
    d.run_until(400.0, |a| a.walk.progress.strips_done >= 10);
    d.read(2.0);
    d.key(KeyCode::Enter);
    assert_eq!(d.app.step, Step::Map);
    assert_eq!(d.app.operator_task(), OperatorTask::Rest);
    let m = misses(&d);
    eprintln!("resumed walk: targets missed by {m:?} m");
    assert!(m.iter().all(|m| *m < 0.25), "{m:?}");
    d.key(KeyCode::Enter);
    d.app.recorder.close().unwrap();
    let events = read_session_events(&session).unwrap();
    let has = |k: EventKind| events.iter().any(|e| e.kind == Some(k));
    assert!(has(EventKind::Resumed) && has(EventKind::WalkContinued));
    // The day re-mapped with one command (the session's plan, calibration and kept strips)
    // gives the targets the TUI showed: the same count, each within 0.25 m.
    let tui: Vec<(f64, f64)> = {
        let survey = d.app.walk.survey.as_ref().unwrap();
        survey.targets().iter().map(|t| (t.x_m, t.y_m)).collect()
    };
    for command in ["map", "grid"] {
        let (report, found) = remapped(command, &session);
        assert_eq!(report["strips_found"], 10, "{command}: {report}");
        let wrong = target_disagreements(&tui, &found);
        eprintln!(
            "{command} SESSION_DIR after strip {k} (killed: {killed_mid_strip}): {found:.2?}, TUI {tui:.2?}"
        );
        assert!(
            wrong.is_empty(),
            "{command} SESSION_DIR after strip {k} (killed: {killed_mid_strip}): {}",
            wrong.join("; ")
        );
    }
    // Streamed in bounded memory (as a day's session is) it maps as it does held in memory:
    // the same samples and strips, the same targets within 0.05 m.
    for command in ["map", "grid"] {
        let (held_r, held) = remapped_with(command, &session, &["--in-memory"]);
        let (bounded_r, bounded) = remapped_with(command, &session, &["--bounded"]);
        assert_eq!(bounded_r["samples"], held_r["samples"], "{command}");
        assert_eq!(
            bounded_r["strips_found"], held_r["strips_found"],
            "{command}"
        );
        assert_eq!(bounded.len(), held.len(), "{command}: {bounded:?} {held:?}");
        for (x, y) in &held {
            let d = bounded
                .iter()
                .map(|(u, v)| (u - x).hypot(v - y))
                .fold(f64::INFINITY, f64::min);
            assert!(
                d <= 0.05,
                "{command} --bounded: a target {d:.3} m off ({x:.2}, {y:.2})"
            );
        }
    }
    if killed_mid_strip {
        return;
    }
    assert!(has(EventKind::Quit));
    let quit = events
        .iter()
        .find(|e| e.kind == Some(EventKind::Quit))
        .unwrap();
    assert!(
        quit.detail.contains(&format!("{k} strips kept")),
        "{}",
        quit.detail
    );
    let summary = fluxmap::cli::tui::exit_summary(&session);
    assert!(summary.contains("map.png"), "{summary}");
    assert!(!summary.contains("Unfinished"), "{summary}");
}

/// Seen in the field: killed mid-strip and resumed, the surveyor walked on to the strip's end,
/// and that 4.4 m stretch was taken for a whole strip ("Strips 5/4"), mapped from the strip's
/// start, without a word. The resumed walk leaves the unfinished strip out (it is walked
/// again); a stretch so short of the plan is kept (u undoes it) but said: on the walk screen
/// and in the map's list of what to heed.
#[test]
fn a_short_stretch_walked_after_a_resume_is_said_not_taken_silently() {
    use fluxmap::event_kind::StripEndDetail;
    use fluxmap::io::session::{EventKind, read_session_events};
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path();
    let (mut d, session) = recorded_day(data);
    calibrate_and_walk(&mut d, None);
    d.run_until(300.0, |a| a.walk.progress.strips_done >= 3);
    // Killed some metres along strip 4: only what the session had written is kept.
    d.run_until(60.0, |a| a.walk.progress.strip_started_t.is_some());
    d.read(8.0);
    d.app.recorder.close().unwrap();
    drop(d);

    // What the surveyor walks after the resume: on from where the kill found them to the
    // strip's end (the last 4.4 s at 1 m/s of the recorded scan), then the turn to idle and
    // idle, as after strip 3 (its end and the 2.4 s after it).
    let recorded = fluxmap::io::session::read_session_samples(&session)
        .unwrap()
        .samples;
    let last_t = recorded.last().unwrap().t;
    let end_3 = read_session_events(&session)
        .unwrap()
        .iter()
        .filter(|e| e.kind == Some(EventKind::StripEnd))
        .filter_map(|e| StripEndDetail::parse(&e.detail).map(|s| (s.strip, e.t)))
        .find(|(strip, _)| *strip == 3)
        .map(|(_, t)| t)
        .unwrap();
    let within = |a: f64, b: f64| recorded.iter().filter(move |s| s.t > a && s.t <= b);
    let idle: Vec<_> = within(end_3 + 1.6, end_3 + 2.4).collect();
    let stretch: Vec<fluxmap::Sample> = within(last_t - 4.4, last_t)
        .chain(within(end_3, end_3 + 2.4))
        .chain(idle.iter().copied().cycle().take(3 * idle.len()))
        .copied()
        .collect();
    let stretch_from_t = last_t + fluxmap::cli::tui::RESUME_GAP_S;
    let stretch_s = stretch.len() as f64 / RATE_HZ;

    // The simulated operator comes in after the stretch fed by hand.
    let operator_after_s = stretch_from_t + stretch_s + 1.0 - last_t;
    let mut d = resumed_day(data, &session, operator_after_s);
    assert_eq!(d.app.walk.progress.strips_done, 3);
    for (i, chunk) in stretch.chunks(150).enumerate() {
        let batch: Vec<fluxmap::Sample> = chunk
            .iter()
            .enumerate()
            .map(|(j, s)| {
                let k = (i * 150 + j) as f64;
                fluxmap::Sample::new(stretch_from_t + k / RATE_HZ, s.raw)
            })
            .collect();
        send(&mut d.app, Event::Samples(batch).into(), d.now);
        send(&mut d.app, Event::Tick.into(), d.now);
    }
    let p = &d.app.walk.progress;
    assert_eq!(p.strips_done, 4, "{p:?}");
    let screen = draw(&d.app, 80, 24);
    assert!(screen.contains("Strip 4 is cut short"), "{screen}");
    let survey = d.app.walk.survey.as_mut().unwrap();
    survey.refresh_map();
    let heed = survey.heed().join("\n");
    assert!(
        heed.contains("strip 4 is cut short") && heed.contains("of 20.0 m planned"),
        "{heed}"
    );
}

/// Seen by a new user: `u`, `y` three metres into strip 6 undid strip 5 and silently took the
/// strip under way for strip 5 (mapped on strip 5's line, its end logged as strip 5 with no
/// start), so the resume and `map SESSION` kept 4 strips where the walk had 8 and the quit
/// said 8. The undo drops the strip under way too and says so; the walk, the quit, the
/// resume and the re-map then agree on every strip walked after it.
#[test]
fn an_undo_while_the_next_strip_is_under_way_drops_it_and_keeps_the_later_strips() {
    use fluxmap::io::session::{EventKind, read_session_events};
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path();
    let (mut d, session) = recorded_day(data);
    calibrate_and_walk(&mut d, None);
    d.run_until(300.0, |a| a.walk.progress.strips_done >= 5);
    d.run_until(60.0, |a| a.walk.progress.strip_started_t.is_some());
    d.read(3.0);
    assert_eq!(d.app.walk.progress.strips_done, 5);
    d.key(KeyCode::Char('u'));
    let screen = draw(&d.app, 80, 24);
    assert!(screen.contains("Undo strip 5?"), "{screen}");
    d.key(KeyCode::Char('y'));
    let p = d.app.walk.progress.clone();
    assert_eq!((p.strips_done, p.strip_started_t), (4, None), "{p:?}");
    let notice = d.app.notice.clone().unwrap_or_default();
    assert!(
        notice.contains("Strip 5 undone") && notice.contains("strip 6, under way, is dropped"),
        "{notice}"
    );
    d.run_until(400.0, |a| a.walk.progress.strips_done >= 8);
    d.read(4.0);
    d.key(KeyCode::Char('q'));
    let screen = draw(&d.app, 80, 24);
    assert!(screen.contains("goes on at strip 9"), "{screen}");
    d.key(KeyCode::Char('y'));
    d.app.recorder.close().unwrap();
    drop(d);

    let events = read_session_events(&session).unwrap();
    let quit = events.iter().find(|e| e.kind == Some(EventKind::Quit));
    assert!(
        quit.is_some_and(|q| q.detail.contains("8 strips kept")),
        "{events:?}"
    );
    assert!(
        events
            .iter()
            .any(|e| e.kind == Some(EventKind::Note)
                && e.detail.contains("strip 6, under way, dropped")),
        "{events:?}"
    );
    let d = resumed_day(data, &session, fluxmap::cli::tui::RESUME_GAP_S);
    assert_eq!(d.app.walk.progress.strips_done, 8);
    let screen = draw(&d.app, 120, 40);
    assert!(screen.contains("strips 1-8"), "{screen}");
    let (report, _) = remapped("map", &session);
    assert_eq!(report["strips_found"], 8, "{report}");
}

/// Seen (a new user): a session quit after its last strip resumed saying "the walk goes on at
/// strip 9/8", and logged `walk-continued,9`. It says every strip is walked and logs no strip
/// past the plan.
#[test]
fn a_walk_resumed_after_its_last_strip_goes_on_at_no_strip_past_the_plan() {
    use fluxmap::io::session::{EventKind, read_session_events};
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path();
    let (mut d, session) = recorded_day(data);
    calibrate_and_walk(&mut d, None);
    d.run_until(400.0, |a| a.walk.progress.strips_done >= 10);
    d.read(2.0);
    d.key(KeyCode::Char('q'));
    d.key(KeyCode::Char('y'));
    d.app.recorder.close().unwrap();
    drop(d);
    let mut d = resumed_queued(data, &session, fluxmap::cli::tui::RESUME_GAP_S);
    let screen = draw(&d.app, 120, 40);
    assert!(!screen.contains("strip 11/10"), "{screen}");
    assert!(screen.contains("All 10 strips are walked"), "{screen}");
    run_jobs(&mut d.app, d.now);
    let notice = d.app.notice.clone().unwrap_or_default();
    assert!(notice.contains("all 10 strips walked"), "{notice}");
    d.app.recorder.close().unwrap();
    let events = read_session_events(&session).unwrap();
    let past_plan = events
        .iter()
        .filter(|e| e.kind == Some(EventKind::WalkContinued))
        .any(|e| e.detail.trim().parse::<usize>().is_ok_and(|n| n > 10));
    assert!(!past_plan, "a walk-continued past the plan's 10 strips");
}
