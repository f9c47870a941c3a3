//! The app: one owner of all state, changed only by [`update`].
//!
//! Time comes in as `now` (seconds on the loop's monotonic clock); sensor time comes with the
//! samples. Nothing here reads a clock, draws or sleeps, so tests drive it with keys and time.
//! The state itself is in `tui::state`, the screens' names in `tui::step`.

pub use super::state::*;
pub use super::step::Step;

mod map;
mod setup;
mod walk;

use super::event::Event;
use super::keys::{self, Action};
use super::ports::{EventKind, PlanForm, SegmentMethod, StripChange};
use crate::calib::Quality;
use crate::sample::Sample;
use map::{exported, map_action, map_built, map_job_notice};
pub use setup::Field;
use setup::setup_action;
use walk::{continue_walk, enter_walk, start_walk, undo_strip, walk_action};

/// A message for [`update`]: an outside event, or an action a key (or a previous message) asked.
#[derive(Clone, Debug, PartialEq)]
pub enum Msg {
    Event(Event),
    Act(Action),
    /// Ctrl-C or SIGHUP: flush, close and leave without asking.
    Shutdown(&'static str),
}

impl From<Event> for Msg {
    fn from(e: Event) -> Msg {
        Msg::Event(e)
    }
}

/// Applies one message; returns the follow-up message, if any.
pub fn update(app: &mut App, msg: Msg, now: f64) -> Option<Msg> {
    match msg {
        Msg::Event(e) => on_event(app, e, now),
        Msg::Act(a) => on_action(app, a, now),
        Msg::Shutdown(why) => {
            let detail = quit_detail(app, why);
            app.log_event(EventKind::Quit, &detail);
            app.note_stage();
            if let Err(e) = app.recorder.flush() {
                app.record_error = Some(e);
            }
            app.should_quit = true;
            None
        }
    }
}

fn on_event(app: &mut App, event: Event, now: f64) -> Option<Msg> {
    match event {
        Event::Samples(batch) => {
            if !batch.is_empty() {
                app.link.last_data_at = Some(now);
            }
            if app.link.back_pending
                && let Some(t) = batch.iter().map(|s| s.t).find(|t| t.is_finite())
            {
                app.link.back_pending = false;
                app.log_event_at(t, EventKind::SourceBack, "");
                held_still(app, t);
            }
            on_samples(app, &batch);
            None
        }
        Event::Status(s) => {
            if s.parse_errors > app.link.status.parse_errors {
                app.link.rejects_grew_at = Some(now);
            }
            app.recorder.note_counts(&s);
            app.link.status = s;
            super::stats::note_rate(app);
            None
        }
        Event::SourceLost(why) => {
            if std::mem::take(&mut app.link.back_pending) {
                app.log_event(EventKind::SourceBack, "");
            }
            app.log_event(EventKind::SourceLost, &why);
            app.link.lost = Some((why, now));
            None
        }
        Event::SourceBack => {
            if app.link.lost.take().is_some() {
                app.link.back_pending = true;
            }
            None
        }
        Event::ClockRestarted(c) => {
            app.log_event_at(c.session_t_s, EventKind::ClockRestarted, &c.detail());
            app.notice = Some(c.said());
            None
        }
        Event::SourceEnded => {
            app.link.ended = true;
            app.log_event(EventKind::Note, "source ended");
            None
        }
        Event::Key(k) => {
            if keys::is_interrupt(&k) {
                return Some(Msg::Shutdown("ctrl-c"));
            }
            if let Some(dialog) = app.dialog.take() {
                if matches!(k.code, crossterm::event::KeyCode::Char('y' | 'Y')) {
                    return confirmed(app, dialog);
                }
                app.notice = Some(kept_notice(dialog).into());
                return None;
            }
            let action = keys::action_for(app.step, &k);
            if app.help_open && action != Some(Action::Quit) {
                app.help_open = false;
                return None;
            }
            action.map(Msg::Act)
        }
        Event::Tick => {
            app.link.now = now;
            on_tick(app, now);
            None
        }
        Event::Resize(w, h) => {
            app.size = (w, h);
            None
        }
        Event::JobDone(super::event::JobDone::FinalFit(result)) => {
            final_fit_done(app, *result);
            None
        }
        Event::JobDone(super::event::JobDone::MapBuilt(built)) => {
            map_built(app, *built);
            None
        }
        Event::JobDone(super::event::JobDone::Exported(done)) => {
            exported(app, done.0);
            None
        }
        Event::JobDone(super::event::JobDone::Resumed(r)) => {
            super::resume::rebuilt_walk(app, *r);
            None
        }
        Event::GnssFix(fix) => {
            super::gnss_view::fix_arrived(app, fix, now);
            None
        }
        Event::GnssLost(why) => {
            super::gnss_view::receiver_lost(app, why, now);
            None
        }
        Event::OperatorReady(ready) => {
            app.walk.operator_ready = Some(ready);
            None
        }
    }
}

/// The source is back, its first sample at `back_t`: the operator kept still since the last
/// sample before (the screen said so), and the walk's pace does not count that span.
fn held_still(app: &mut App, back_t: f64) {
    let (Some(from_t), Step::Walk) = (app.last_t, app.step) else {
        return;
    };
    let under_way = app.walk.progress.strip_started_t.is_some();
    let Some(survey) = app.walk.survey.as_mut() else {
        return;
    };
    if survey.hold_still(from_t, back_t) && under_way {
        app.walk.progress = survey.progress();
        app.notice = Some(format!(
            "Source back: its {:.1} s away are not counted as walked along strip {}",
            back_t - from_t,
            app.walk.progress.strips_done + 1
        ));
    }
}

fn on_samples(app: &mut App, batch: &[Sample]) {
    if batch.is_empty() {
        return;
    }
    // Recorded first, whatever the screen: the session never misses a sample it was given.
    if let Err(e) = app.recorder.append(batch) {
        app.record_error = Some(e);
    }
    app.link.samples_total += batch.len() as u64;
    for s in batch {
        app.link.measured.push(s.t);
        if s.is_finite() {
            app.raw.push(s.t, s.magnitude_nt());
        }
    }
    if let Some(last) = batch.iter().rev().find(|s| s.t.is_finite()) {
        app.last_t = Some(last.t);
    }
    match app.step {
        Step::Warmup => {
            if app.warmup.started_t.is_none() {
                app.warmup.started_t = batch.first().map(|s| s.t).filter(|t| t.is_finite());
            }
            for s in batch.iter().filter(|s| s.is_finite()) {
                app.warmup.minute.push(s.t, s.magnitude_nt());
            }
        }
        Step::Spin => {
            if app.spin.started_t.is_none() {
                app.spin.started_t = batch.first().map(|s| s.t);
            }
            // The spin as it was ended is being fitted: what arrives now is recorded only.
            if app.spin.fitting_since.is_none() {
                app.spin.calibrator.push(batch);
            }
        }
        Step::Walk if app.walk.resuming.is_some() => super::resume::hold(app, batch),
        Step::Walk => {
            if let Some(survey) = app.walk.survey.as_mut() {
                let changes = survey.push(batch);
                app.walk.progress = survey.progress();
                log_strip_changes(app, &changes);
            }
            if let Some(cal) = &app.calibration {
                let c = cal.correction();
                for s in batch.iter().filter(|s| s.is_finite()) {
                    app.walk.corrected.push(s.t, c.magnitude_nt(s.raw));
                }
            }
        }
        _ => {}
    }
}

/// strip-start and strip-end events, at the times the tracker found them; a strip's end names
/// where it began as mapped (its start event is logged later than that).
pub(super) fn log_strip_changes(app: &mut App, changes: &[StripChange]) {
    for c in changes {
        app.start_plan_clock(c);
        let (kind, t, detail) = match *c {
            StripChange::Started { strip, t_s } => (EventKind::StripStart, t_s, strip.to_string()),
            StripChange::Finished {
                strip,
                t_s,
                start_t_s,
                cut_short,
                still_s,
            } => {
                if still_s > 0.0 {
                    app.notice = Some(format!(
                        "Strip {strip}: the {still_s:.1} s the source was lost are not counted \
                         as walked"
                    ));
                }
                if let Some(c) = cut_short {
                    // Fits 80 columns: the map's list says the rest.
                    app.notice = Some(format!(
                        "Strip {strip} is cut short: {:.1} m of {:.0} m walked; u undoes it",
                        c.walked_m, c.planned_m
                    ));
                }
                let detail = crate::event_kind::StripEndDetail {
                    strip,
                    start_t_s: Some(start_t_s),
                };
                (EventKind::StripEnd, t_s, detail.to_detail())
            }
        };
        app.log_event_at(t, kind, &detail);
    }
}

fn on_tick(app: &mut App, now: f64) {
    super::gnss_view::tick(app, now);
    if app.step == Step::Map
        && let Some(notice) = map_job_notice(app, now)
    {
        app.notice = Some(notice);
    }
    if app.spin.fitting_since.is_some() && app.step == Step::Spin {
        app.notice = Some(fitting_notice(app, now));
        return;
    }
    if app.step == Step::Spin && app.spin.mode == SpinMode::Calibrate {
        let due = app
            .spin
            .last_fit_at
            .is_none_or(|t| now - t >= REFIT_EVERY_S);
        if due && !app.spin.calibrator.samples().is_empty() {
            let fit = app.spin.calibrator.fit();
            if let Ok(f) = &fit {
                app.spin.residuals.push(f.residual_rms_nt);
                let n = app.spin.residuals.len();
                if n > 10 {
                    app.spin.residuals.drain(..n - 10);
                }
            }
            app.spin.last_fit = Some(fit);
            app.spin.last_fit_at = Some(now);
        }
    }
    if app.walk.resuming.is_some() {
        app.notice = super::resume::resuming_notice(app);
    }
    if app.step == Step::Walk
        && let Some(survey) = app.walk.survey.as_mut()
    {
        let due = app
            .walk
            .last_regrid_at
            .is_none_or(|t| now - t >= REGRID_EVERY_S);
        if due {
            survey.refresh_map();
            app.walk.last_regrid_at = Some(now);
        }
    }
}

fn on_action(app: &mut App, action: Action, now: f64) -> Option<Msg> {
    match action {
        Action::Help => {
            app.help_open = !app.help_open;
            return None;
        }
        Action::Quit => {
            app.help_open = false;
            app.dialog = Some(Dialog::Quit);
            return None;
        }
        _ => {}
    }
    app.notice = None;
    match app.step {
        Step::Warmup => warmup_action(app, action),
        Step::Spin => spin_action(app, action),
        Step::Review => review_action(app, action, now),
        Step::SurveySetup => setup_action(app, action),
        Step::Walk => walk_action(app, action, now),
        Step::Map => map_action(app, action),
    }
    None
}

fn leave_warmup(app: &mut App) {
    if app.calibration.is_some() {
        app.go(Step::SurveySetup);
    } else {
        start_spin(app, SpinMode::Calibrate);
    }
}

fn warmup_action(app: &mut App, action: Action) {
    match action {
        Action::Main => {
            if app.warmup_remaining_s() <= 0.0 || app.drift_stable() {
                app.log_event(EventKind::WarmUp, "done");
                leave_warmup(app);
            } else {
                app.notice = Some(format!(
                    "Still warming up ({:.0} s to go, not yet stable): wait, or press s to skip",
                    app.warmup_remaining_s()
                ));
            }
        }
        Action::SkipWarmup => {
            app.warmup.skipped = true;
            let detail = format!("{:.0} s before the end", app.warmup_remaining_s());
            app.log_event(EventKind::WarmUp, &format!("skipped {detail}"));
            leave_warmup(app);
        }
        _ => {}
    }
}

/// A calibration spin begun anew (a resumed session killed during its spin goes on here).
pub(super) fn start_calibration_spin(app: &mut App) {
    start_spin(app, SpinMode::Calibrate);
}

fn start_spin(app: &mut App, mode: SpinMode) {
    app.spin = SpinState::new(&app.cfg.profile, mode);
    let detail = match mode {
        SpinMode::Calibrate => "1",
        SpinMode::Validate => "validation",
    };
    app.log_event(EventKind::SpinStart, detail);
    app.go(Step::Spin);
}

fn spin_action(app: &mut App, action: Action) {
    match (action, app.spin.mode) {
        (Action::Main, SpinMode::Calibrate) => {
            if app.spin.fitting_since.is_some() {
                // The fit asked for is running: no second one.
                app.notice = Some(fitting_notice(app, app.link.now));
                return;
            }
            let spins = app.spin.spins.to_string();
            app.log_event(EventKind::SpinStop, &spins);
            // The whole spin is fitted off the loop: the screen keeps drawing and the session
            // recording; the review opens when the fit is done (JobDone).
            let calibrator = Box::new(app.spin.calibrator.clone());
            app.jobs.push(super::event::Job::FinalFit(calibrator));
            app.spin.fitting_since = Some(app.link.now);
            app.notice = Some(fitting_notice(app, app.link.now));
        }
        (Action::Main, SpinMode::Validate) => {
            app.log_event(EventKind::SpinStop, "validation");
            let q = validate(app);
            if let Some(r) = app.review.as_mut() {
                r.validation = Some(q);
            }
            app.go(Step::Review);
        }
        (Action::AnotherSpin, SpinMode::Calibrate) => {
            app.spin.calibrator.start_another_spin();
            app.spin.spins += 1;
            let n = app.spin.spins.to_string();
            app.log_event(EventKind::SpinStart, &n);
            app.notice = Some(format!(
                "Spin {n}: its data are united with the earlier spins"
            ));
        }
        (Action::Redo, _) => {
            if app.spin.calibrator.samples().is_empty() {
                let mode = app.spin.mode;
                start_spin(app, mode);
            } else {
                app.dialog = Some(Dialog::RedoSpin);
            }
        }
        (Action::Back, SpinMode::Validate) => app.go(Step::Review),
        (Action::Back, SpinMode::Calibrate) => back_to_review_or_warmup(app),
        _ => {}
    }
}

/// The spin's final fit came back from the worker: the review shows it (unless the spin was
/// thrown away or left while it ran).
fn final_fit_done(
    app: &mut App,
    result: Result<crate::calib::CalibReport, crate::calib::CalibError>,
) {
    if app.spin.fitting_since.take().is_none() || app.step != Step::Spin {
        return;
    }
    app.notice = None;
    match &result {
        Ok(r) => tracing::info!(
            samples = r.samples_used,
            ptp_after = r.quality_after.ptp_nt,
            "fit accepted by engine"
        ),
        Err(e) => tracing::info!(%e, "fit refused"),
    }
    app.review = Some(ReviewState {
        result,
        validation: None,
        saved: None,
    });
    app.go(Step::Review);
}

/// What the spin screen says while its final fit runs.
fn fitting_notice(app: &App, now: f64) -> String {
    let since = app.spin.fitting_since.unwrap_or(now);
    format!(
        "Fitting the spin ({} samples), {:.0} s: the sensor keeps recording",
        app.spin.calibrator.samples().len(),
        (now - since).max(0.0)
    )
}

/// Back from the calibration spin or the setup: to the review when there is a spin to review,
/// else to the warm-up.
fn back_to_review_or_warmup(app: &mut App) {
    if app.review.is_some() {
        app.go(Step::Review);
    } else {
        app.go(Step::Warmup);
    }
}

/// Quality of the held-out spin's |B| after the reviewed correction (calib's own metric).
fn validate(app: &App) -> Result<Quality, String> {
    let Some(Ok(report)) = app.review.as_ref().map(|r| &r.result) else {
        return Err("no accepted fit to check".into());
    };
    let held_out = app.spin.calibrator.samples();
    let good = held_out.iter().filter(|s| s.is_finite()).count();
    if good < 50 {
        return Err(format!(
            "only {good} samples in the validation spin: spin for longer"
        ));
    }
    Ok(crate::calib::strategies::quality_with(
        held_out,
        &report.correction,
        app.spin.calibrator.options().window_s,
    ))
}

fn review_action(app: &mut App, action: Action, now: f64) {
    match action {
        Action::Main => {
            let Some(review) = app.review.as_mut() else {
                return;
            };
            let report = match &review.result {
                Ok(r) => r,
                Err(_) => {
                    app.notice = Some("This spin was refused: press r to spin again".into());
                    return;
                }
            };
            let created = (app.cfg.adapters.utc_stamp)((app.cfg.start_unix_s + now).floor() as i64);
            let cal = report.to_calibration(&app.cfg.profile, &app.cfg.sensor_serial, &created);
            let saved = (app.cfg.adapters.save_calibration)(&app.cfg.data_dir, &cal);
            let detail = match &saved {
                Ok(p) => p.display().to_string(),
                Err(e) => format!("not saved: {e}"),
            };
            review.saved = Some(saved.clone());
            app.log_event(EventKind::CalibrationAccepted, &detail);
            if let Ok(p) = &saved {
                app.recorder.describe(Some(p), None);
            }
            match saved {
                Ok(p) => {
                    app.calibration = Some(cal);
                    // The spin's samples (a minute at 3 kHz is 5 MB) are in the session; free them.
                    app.spin = SpinState::new(&app.cfg.profile, SpinMode::Calibrate);
                    // The notice is one line: the setup screen names the file, shortened from
                    // its start to fit (a long serial or data dir once cut its name off).
                    app.notice = Some(
                        if p.starts_with(&app.cfg.data_dir) {
                            "Calibration saved in the data dir (its file is named above)"
                        } else {
                            "Calibration saved (its file is named above)"
                        }
                        .into(),
                    );
                    app.calibration_path = Some(p);
                    app.go(Step::SurveySetup);
                }
                Err(e) => app.notice = Some(format!("Could not save the calibration: {e}")),
            }
        }
        // A refused fit holds nothing to lose: spin again at once.
        Action::Redo if app.review.as_ref().is_some_and(|r| r.result.is_err()) => {
            start_spin(app, SpinMode::Calibrate)
        }
        Action::Redo => app.dialog = Some(Dialog::RedoSpin),
        Action::Validate => {
            if matches!(app.review.as_ref().map(|r| r.result.is_ok()), Some(true)) {
                start_spin(app, SpinMode::Validate);
            } else {
                app.notice = Some("Nothing to validate: this spin was refused".into());
            }
        }
        Action::Back => app.go(Step::Spin),
        _ => {}
    }
}

/// The operator said `y`: do what the dialog asked about, as an event in the session.
fn confirmed(app: &mut App, dialog: Dialog) -> Option<Msg> {
    match dialog {
        Dialog::Quit => return Some(Msg::Shutdown("quit")),
        Dialog::RedoSpin => redo_spin(app),
        Dialog::UndoStrip => undo_strip(app),
        Dialog::NewWalk { strips_done } => {
            app.log_event(EventKind::WalkRestarted, &strips_done.to_string());
            start_walk(app);
        }
    }
    None
}

/// What the notice says when the operator answered no.
fn kept_notice(dialog: Dialog) -> &'static str {
    match dialog {
        Dialog::Quit => "Not quitting",
        Dialog::RedoSpin => "The spin is kept",
        Dialog::UndoStrip => "The strip is kept",
        Dialog::NewWalk { .. } => "The walk is kept: Esc, then Enter, goes on with it",
    }
}

/// The spin (or the reviewed fit) is left out and a new one begins; its samples stay in the
/// session.
fn redo_spin(app: &mut App) {
    let mode = if app.step == Step::Review {
        SpinMode::Calibrate
    } else {
        app.spin.mode
    };
    let n = app.spin.calibrator.samples().len();
    let what = if app.step == Step::Review {
        "the reviewed fit".to_string()
    } else {
        format!("{n} samples")
    };
    app.log_event(EventKind::SpinDiscarded, &what);
    start_spin(app, mode);
}

/// What a quit leaves: the screen, the strips kept, and that the session can be resumed.
fn quit_detail(app: &App, why: &str) -> String {
    let mut d = format!("{why} on {}", app.step.slug());
    if app.walk.survey.is_some() {
        d.push_str(&format!(", {} strips kept", app.walk.progress.strips_done));
    }
    d
}
