//! The walk's keys and its starts: a new walk, one going on, one left, a strip undone.

use super::{
    Action, App, Dialog, EventKind, MapState, Step, WalkState, log_strip_changes, map_action,
    map_job_notice,
};

/// Enter on the setup: the walk in progress goes on when its plan is unchanged; another plan
/// asks before the strips walked leave the map; else a new walk starts.
pub(super) fn enter_walk(app: &mut App) {
    let in_progress = app.walk.survey.is_some() && app.walk.form.is_some();
    if !in_progress {
        return start_walk(app);
    }
    if app.walk.form.as_ref() == Some(&app.setup) {
        return continue_walk(app);
    }
    let strips_done = app.walk.progress.strips_done;
    if strips_done == 0 {
        app.log_event(EventKind::WalkRestarted, "0");
        start_walk(app);
    } else {
        app.dialog = Some(Dialog::NewWalk { strips_done });
    }
}

/// Back into the walk in progress: the operator goes on at the next strip.
pub(super) fn continue_walk(app: &mut App) {
    if let Some(s) = app.walk.survey.as_mut() {
        // The walk screen steers by the plan's frame.
        s.plan_frame();
    }
    app.walk.walk_from = app.walk.progress.strips_done;
    let next = app.walk.progress.strips_done + 1;
    app.log_event(EventKind::WalkContinued, &next.to_string());
    app.notice = Some(if app.walk_complete() {
        "Every strip of the plan is walked: Enter shows the map".into()
    } else {
        format!("The walk goes on at strip {next}")
    });
    app.go(Step::Walk);
}

pub(super) fn start_walk(app: &mut App) {
    let Some(cal) = app.calibration.as_ref() else {
        app.notice = Some("No calibration yet: spin first (Esc)".into());
        return;
    };
    let rate = app.rate_hz().unwrap_or(0.0);
    let made = (app.cfg.adapters.survey)(&app.setup, cal, rate);
    let p = &app.setup;
    let plan = format!(
        "strips={} spacing_m={} length_m={} speed_m_s={} pattern={:?} segmentation={:?}",
        p.plan.strips,
        p.plan.spacing_m,
        p.length_m(),
        p.plan.speed_m_s,
        p.plan.pattern,
        p.segmentation
    );
    app.walk = WalkState::new();
    match made {
        Ok(s) => {
            app.walk.progress = s.progress();
            app.walk.survey = Some(s);
            app.walk.started_t = app.last_t;
            app.walk.form = Some(app.setup.clone());
            app.log_event(EventKind::SurveyStart, &plan);
            let plan = app.setup.survey_plan(rate);
            app.recorder.describe(None, Some(&plan));
        }
        Err(e) => app.walk.error = Some(e),
    }
    app.map = MapState::default();
    app.go(Step::Walk);
}

pub(super) fn walk_action(app: &mut App, action: Action, now: f64) {
    // The walk is being rebuilt: no key of the walk acts on it until it is.
    if let Some(wait) = crate::tui::resume::wait_notice(app) {
        app.notice = Some(wait);
        return;
    }
    match action {
        Action::Mark => {
            let t = app.event_t();
            app.walk.marks += 1;
            // A simulated operator walks off (or on to the next start): ready again when it says.
            if app.walk.operator_ready.is_some() {
                app.walk.operator_ready = Some(false);
            }
            let n = app.walk.marks.to_string();
            // Said first: what the strip it ends has to say (cut short, held still) goes over it.
            app.notice = Some(format!("Mark {n} at t = {t:.1} s"));
            if let Some(s) = app.walk.survey.as_mut() {
                let changes = s.mark(t);
                app.walk.progress = s.progress();
                log_strip_changes(app, &changes);
            }
            app.log_event(EventKind::Marker, &n);
        }
        Action::UndoStrip => {
            // The strip just walked counts though the tracker is still confirming it.
            let done = app.walk.progress.last_strip();
            if app.walk.survey.is_some() && done > 0 {
                app.dialog = Some(Dialog::UndoStrip);
            } else {
                app.notice = Some("No strip to undo yet".into());
            }
        }
        Action::Main => {
            let session = app.recorder.path().map(|p| p.to_path_buf());
            if let Some(s) = app.walk.survey.as_mut() {
                // The map's last build runs off the loop (after an undo it is a whole
                // rebuild): the screen keeps drawing and the session recording. A session
                // with positions: the build also places the map by them, in the frame and
                // with the targets `fluxmap map SESSION` gives.
                let job = s.take_map_job(session.as_deref());
                app.walk.last_regrid_at = Some(now);
                let done = app.walk.progress.strips_done.to_string();
                app.log_event(EventKind::SurveyEnd, &done);
                app.map.target_index = None;
                app.go(Step::Map);
                match job {
                    Some(job) if app.map.building_since.is_none() => {
                        app.jobs
                            .push(crate::tui::event::Job::BuildMap(Box::new(job)));
                        app.map.building_since = Some(now);
                        app.notice = map_job_notice(app, now);
                    }
                    Some(job) => {
                        // One build is already out: this one is put back at once.
                        let built = job.run();
                        if let Some(s) = app.walk.survey.as_mut() {
                            s.install_map(built);
                        }
                        map_action(app, Action::NextTarget);
                    }
                    // Start with the cursor on the strongest target.
                    None => map_action(app, Action::NextTarget),
                }
            } else {
                app.notice = Some("Nothing to map".into());
            }
        }
        Action::Back => leave_walk(app),
        _ => {}
    }
}

/// Esc on the walk: to the setup, the walk kept (Enter there goes on with it).
fn leave_walk(app: &mut App) {
    let done = app.walk.progress.strips_done;
    if app.walk.survey.is_some() {
        app.log_event(EventKind::WalkLeft, &done.to_string());
        app.notice = Some(format!(
            "Walk paused with {done} strip(s) kept: Enter goes on with it; a changed plan asks first"
        ));
    }
    app.go(Step::SurveySetup);
}

/// The last strip leaves the map; the operator walks it again.
pub(super) fn undo_strip(app: &mut App) {
    // The strip under way (if one is) is dropped with the undone one (see the tracker's
    // `undo_last_strip`): said on screen and in the session.
    let under_way = app.walk.progress.strip_started_t.is_some();
    let undone = app
        .walk
        .survey
        .as_mut()
        .map(|s| s.undo_last_strip())
        .unwrap_or(false);
    if !undone {
        app.notice = Some("No strip to undo yet".into());
        return;
    }
    if let Some(p) = app.walk.survey.as_ref().map(|s| s.progress()) {
        app.walk.progress = p;
    }
    let n = app.walk.progress.strips_done + 1;
    app.walk.walk_from = n - 1;
    app.log_event(EventKind::StripUndone, &n.to_string());
    let dropped = if under_way {
        let next = n + 1;
        let note = format!("strip {next}, under way, dropped with the undo of strip {n}");
        app.log_event(EventKind::Note, &note);
        format!("; strip {next}, under way, is dropped too")
    } else {
        String::new()
    };
    app.notice = Some(format!(
        "Strip {n} undone (its samples stay in the session){dropped}: walk strip {n} again"
    ));
}
