//! A resumed session: the plan and the calibration come back, and the walk is rebuilt from what
//! the session recorded — its samples are fed again through the live survey, with the
//! operator's undos and markers at their times — so the map holds the strips kept and the walk
//! goes on at the next strip. A strip begun and not finished is left out (walked again).

use super::app::{App, Step};
use super::ports::{EventKind, RecordedWalk, Resume};

/// Samples fed to the survey at once in the replay (about the loop's batch at 3 kHz).
const REPLAY_BATCH: usize = 150;

/// Applies a resume to a fresh app: the screen reached, the plan, the walk rebuilt.
pub fn apply(app: &mut App, resume: Resume) {
    app.last_t = resume.last_t;
    if let Some(form) = resume.form {
        app.setup = form;
    }
    let target = match (resume.step, app.calibration.is_some()) {
        (_, false) => Step::Warmup,
        (Step::Walk | Step::Map, true) => Step::Walk,
        (_, true) => Step::SurveySetup,
    };
    match (target, resume.walk) {
        (Step::Walk, Some(walk)) => rebuild_walk(app, walk),
        (Step::Walk, None) => {
            app.notice = Some("Resumed: no walk was recorded; Enter starts it".into());
            app.go(Step::SurveySetup);
        }
        (step, _) => {
            app.notice = Some(
                match step {
                    Step::SurveySetup => {
                        "Resumed with the session's calibration: Enter starts the walk"
                    }
                    _ => "Resumed: no calibration in this session, spin first",
                }
                .into(),
            );
            app.go(step);
        }
    }
}

/// The live survey made again for the walk's plan and fed what was recorded.
fn rebuild_walk(app: &mut App, walk: RecordedWalk) {
    let Some(cal) = app.calibration.as_ref() else {
        return;
    };
    let factory = app.cfg.adapters.survey;
    let mut survey = match replayed(factory, cal, &walk, None) {
        Ok(s) => s,
        Err(e) => {
            app.notice = Some(format!("The recorded walk cannot be rebuilt: {e}"));
            app.walk.error = Some(e);
            app.go(Step::SurveySetup);
            return;
        }
    };
    // A replay cut short early in the walk may end before the tracker can tell scan from idle
    // by itself (seen: killed during strip 3, it found none and the walk began again at strip
    // 1, every target 2 m off); the kept strips say which orientation was scan.
    if survey.progress().strips_done < walk.strips_kept
        && let Some(raw) = walk.scan_raw_nt
        && let Ok(again) = replayed(factory, cal, &walk, Some(raw))
        && again.progress().strips_done > survey.progress().strips_done
    {
        survey = again;
    }
    let progress = survey.progress();
    let done = progress.strips_done;
    app.walk.started_t = walk.samples.first().map(|s| s.t);
    app.walk.progress = progress;
    app.walk.survey = Some(survey);
    app.walk.form = Some(walk.form.clone());
    app.walk.walk_from = done;
    app.setup = walk.form;
    let planned = app.setup.plan.strips;
    app.log_event(EventKind::WalkContinued, &(done + 1).to_string());
    app.notice = Some(resume_notice(done, walk.strips_kept, planned));
    app.go(Step::Walk);
}

/// A live survey for the walk's plan, fed the recorded walk up to where the replay stops (with
/// the scan orientation given first, when `scan_raw_nt` says it).
fn replayed(
    factory: super::ports::SurveyFactory,
    cal: &crate::calib::Calibration,
    walk: &RecordedWalk,
    scan_raw_nt: Option<[f64; 3]>,
) -> Result<Box<dyn super::ports::SurveyLive>, super::ports::SurveyStartError> {
    let rate = walk.form.plan.rate_hz;
    let mut survey = factory(&walk.form, cal, rate)?;
    if let Some(raw) = scan_raw_nt {
        survey.set_scan_reference(raw);
    }
    let stop_t = walk.replay_until_t.unwrap_or(f64::INFINITY);
    let fed: Vec<_> = walk.samples.iter().filter(|s| s.t < stop_t).collect();
    let mut acts = walk.acts.iter().filter(|(t, _)| *t < stop_t).peekable();
    let mut batch = Vec::with_capacity(REPLAY_BATCH);
    for s in fed {
        while let Some((t, kind)) = acts.next_if(|(t, _)| *t < s.t) {
            survey.push(&std::mem::take(&mut batch));
            replay_act(survey.as_mut(), *t, *kind);
        }
        batch.push(*s);
        if batch.len() >= REPLAY_BATCH {
            survey.push(&std::mem::take(&mut batch));
        }
    }
    survey.push(&batch);
    for (t, kind) in acts {
        replay_act(survey.as_mut(), *t, *kind);
    }
    survey.refresh_map();
    Ok(survey)
}

/// One recorded act, repeated on the rebuilt survey.
fn replay_act(survey: &mut dyn super::ports::SurveyLive, t: f64, kind: EventKind) {
    match kind {
        EventKind::StripUndone => {
            survey.undo_last_strip();
        }
        EventKind::Marker => {
            survey.mark(t);
        }
        _ => {}
    }
}

/// What the resumed walk says first: the strips the rebuilt map holds and what to walk next (or,
/// when every planned strip was walked before the interruption, that the map is next).
fn resume_notice(done: usize, kept: usize, planned: usize) -> String {
    let next = if done >= planned {
        format!("all {planned} strips walked: Enter for the map")
    } else {
        format!("walk strip {} of {planned}", done + 1)
    };
    if done == kept {
        format!("Resumed: the map holds strips 1-{done}; {next}")
    } else {
        format!("Resumed: the session kept {kept} strips, the rebuilt map has {done}; {next}")
    }
}

#[cfg(test)]
mod tests {
    use super::resume_notice;

    #[test]
    fn a_walk_resumed_after_its_last_strip_points_to_the_map() {
        assert_eq!(
            resume_notice(4, 4, 10),
            "Resumed: the map holds strips 1-4; walk strip 5 of 10"
        );
        // Killed after the last strip: there is no strip 11 of 10 to walk.
        assert_eq!(
            resume_notice(10, 10, 10),
            "Resumed: the map holds strips 1-10; all 10 strips walked: Enter for the map"
        );
        assert_eq!(
            resume_notice(3, 4, 10),
            "Resumed: the session kept 4 strips, the rebuilt map has 3; walk strip 4 of 10"
        );
    }
}
