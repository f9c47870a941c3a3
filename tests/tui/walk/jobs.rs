//! The map's last build and the exports off the loop, and a walk with an RTK receiver.

use super::*;

/// The map's last build and the export run off the loop (issue 15): while the worker holds
/// either, frames are drawn saying so and every sample is recorded; one job however often
/// Enter is pressed; the map and the files arrive and the screen moves on; a failed export is
/// shown and logged, not lost.
#[test]
fn the_map_build_and_the_export_run_off_the_loop_while_the_screen_draws_and_records() {
    let dir = tempfile::tempdir().unwrap();
    // A session directory that cannot be made (its parent is a file): the export fails.
    let blocker = dir.path().join("a-file");
    std::fs::write(&blocker, "x").unwrap();
    let (mut rec, log) = MemoryRecorder::new();
    rec.dir = blocker.join("session");
    let mut d = Day::on(dir.path(), Box::new(rec), sim_config(), None);
    d.log = log;
    let mut d = identity_walk(d, 3);
    // No re-gridding on the walk: the whole map is left for the walk's end.
    d.app.walk.last_regrid_at = Some(f64::INFINITY);
    d.run_until(200.0, |a| a.walk.progress.strips_done >= 3);
    let enter = Event::Key(crossterm::event::KeyEvent::new(
        KeyCode::Enter,
        crossterm::event::KeyModifiers::NONE,
    ));
    send_keeping_jobs(&mut d.app, enter.clone().into(), d.now);
    assert_eq!(d.app.step, Step::Map);
    assert_eq!(
        d.app.jobs.len(),
        1,
        "the map's build is queued for the worker"
    );
    assert!(d.app.walk.survey.as_ref().unwrap().grid_size().is_none());
    for _ in 0..40 {
        d.frame_keeping_jobs();
        send_keeping_jobs(&mut d.app, enter.clone().into(), d.now);
        let screen = draw(&d.app, 120, 40);
        assert!(screen.contains("Building the map"), "{screen}");
    }
    assert_eq!(
        d.app.jobs.len(),
        1,
        "one build, however often Enter is pressed"
    );
    assert!(draw(&d.app, 120, 40).contains("Building the map, 2 s"));
    assert_eq!(
        d.log.borrow().samples.len(),
        d.produced,
        "recorded while building"
    );
    let job = d.app.jobs.pop().unwrap();
    send(&mut d.app, Event::JobDone(job.run()).into(), d.now);
    let survey = d.app.walk.survey.as_ref().unwrap();
    assert!(survey.grid_size().is_some(), "the map arrived");
    assert!(!survey.targets().is_empty());
    assert_eq!(
        d.app.map.target_index,
        Some(0),
        "the cursor on the strongest target"
    );
    assert!(!draw(&d.app, 120, 40).contains("Building the map"));

    // The export fails: shown and logged once the worker is done.
    send_keeping_jobs(&mut d.app, enter.clone().into(), d.now);
    assert_eq!(d.app.jobs.len(), 1, "the export is queued for the worker");
    for _ in 0..10 {
        d.frame_keeping_jobs();
        send_keeping_jobs(&mut d.app, enter.clone().into(), d.now);
        assert!(draw(&d.app, 120, 40).contains("Exporting the map"));
    }
    assert_eq!(d.app.jobs.len(), 1, "one export at a time");
    let job = d.app.jobs.pop().unwrap();
    send(&mut d.app, Event::JobDone(job.run()).into(), d.now);
    assert!(
        matches!(d.app.map.exported, Some(Err(_))),
        "the failure is kept: {:?}",
        d.app.map.exported
    );
    let screen = draw(&d.app, 120, 40);
    assert!(screen.contains("a-file"), "the failure is shown: {screen}");
    assert!(
        d.log
            .borrow()
            .events
            .iter()
            .any(|e| e.2.contains("export") && e.2.contains("a-file")),
        "and logged"
    );
    assert_eq!(d.log.borrow().samples.len(), d.produced);
}

/// A new user's walk with an RTK receiver (`fluxmap tui --gnss sim`): from the first fix on the
/// walk screen the GNSS row says where the operator is against the plan (before the plan is
/// laid on the ground, against strip 1's start and line as far as they are known, and that the
/// plan is not laid yet), the live map shows the position, and the plan is laid within a few
/// metres of strip 1 (it once waited for the tracker to name strip 1 or 2: nothing showed for
/// two strips).
#[test]
fn an_rtk_walk_shows_the_position_from_the_first_fix() {
    use fluxmap::sim::gnss::{GnssSim, GnssSimOptions};
    use fluxmap::survey::geo::LocalFrame;
    let dir = tempfile::tempdir().unwrap();
    let mut d = walking_identity(dir.path(), 3);
    assert_eq!(d.app.step, Step::Walk);
    let options = GnssSimOptions {
        dropout_every_s: 0.0,
        ..GnssSimOptions::default()
    };
    d.gnss = Some(GnssSim::new(
        LocalFrame::about(59.8586, 17.6389).unwrap(),
        options,
    ));
    let mut rows: Vec<(usize, f64, String, bool)> = Vec::new();
    let mut laid_after_m = None;
    let start = d.sim.truth().map(|(_, x, y)| (x, y)).unwrap();
    while d.app.walk.progress.strips_done < 2 {
        d.frame();
        assert!(d.now < 400.0, "strips 1-2 not walked");
        if !d.app.gnss.active() {
            continue;
        }
        let (_, x, y) = d.sim.truth().unwrap();
        let walked_m = (x - start.0).hypot(y - start.1);
        if laid_after_m.is_none() && d.app.walk.frame.placement.is_some() {
            laid_after_m = Some((d.app.walk.progress.strips_done, walked_m));
        }
        let screen = draw(&d.app, 80, 24);
        let row = screen
            .lines()
            .find(|l| l.contains(" GNSS  "))
            .unwrap_or_default()
            .to_string();
        let shown = fluxmap::tui::gnss_view::map_position(&d.app).is_some();
        rows.push((d.app.walk.progress.strips_done, walked_m, row, shown));
    }
    assert!(!rows.is_empty(), "no fix reached the walk");
    let blind: Vec<_> = rows.iter().filter(|r| !r.3).take(3).collect();
    assert!(blind.is_empty(), "no position on the map: {blind:?}");
    let no_where: Vec<_> = rows
        .iter()
        .filter(|r| {
            !(r.2.contains("strip 1") || r.2.contains("strip 2") || r.2.contains("strip 3"))
        })
        .take(3)
        .collect();
    assert!(
        no_where.is_empty(),
        "the GNSS row says no position: {no_where:?}"
    );
    let (strip, m) = laid_after_m.expect("the plan is never laid");
    assert!(
        strip == 0 && m < 5.0,
        "the plan laid on strip {} after {m:.1} m",
        strip + 1
    );
    let unlaid: Vec<_> = rows.iter().filter(|r| r.2.contains("not laid")).collect();
    assert!(unlaid.iter().all(|r| r.0 == 0 && r.1 < 5.0), "{unlaid:?}");
}
