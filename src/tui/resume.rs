//! A resumed session: the plan and the calibration come back, and the walk is rebuilt from what
//! the session recorded — its samples are fed again through the live survey, with the
//! operator's undos and markers at their times — so the map holds the strips kept and the walk
//! goes on at the next strip. A strip begun and not finished is left out (walked again).

use super::app::{App, Step};
use super::ports::{EventKind, PlanForm, RecordedWalk, Resume, SurveyLive, SurveyStartError};
use crate::sample::Sample;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Samples fed to the survey at once in the replay (about the loop's batch at 3 kHz).
const REPLAY_BATCH: usize = 150;

/// Applies a resume to a fresh app: the screen reached, the plan; a walk is rebuilt by a
/// [`ResumeJob`] off the loop (the walk screen says how far it is; samples that arrive
/// meanwhile are recorded and held for the rebuilt walk).
pub fn apply(app: &mut App, resume: Resume) {
    app.last_t = resume.last_t;
    if let Some(form) = resume.form {
        app.setup = form;
    }
    let target = match (resume.step, app.calibration.is_some()) {
        // Killed during the spin or its review: the day goes on at the spin (the sensor has
        // been on; the interrupted spin is not fitted).
        (Step::Spin | Step::Review, false) => {
            super::app::start_calibration_spin(app);
            app.notice = Some("Resumed at the spin: spin again to calibrate".into());
            return;
        }
        (_, false) => Step::Warmup,
        (Step::Walk | Step::Map, true) => Step::Walk,
        (_, true) => Step::SurveySetup,
    };
    match (target, resume.walk) {
        (Step::Walk, Some(walk)) => start_rebuild(app, walk),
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

/// The walk being rebuilt: how far the replay is, and what arrived meanwhile.
#[derive(Debug)]
pub struct Resuming {
    /// Samples the replay has fed so far (the worker counts them), of `total` (per pass).
    pub fed: Arc<AtomicUsize>,
    pub total: usize,
    /// Samples that arrived while the replay ran: fed to the rebuilt walk after it.
    pub held: Vec<Sample>,
    /// Strips the session kept: the walk goes on at the one after.
    pub strips_kept: usize,
}

impl Resuming {
    /// How far the replay is, percent (a second pass, when one is needed, starts again at 0).
    pub fn percent(&self) -> f64 {
        let fed = self.fed.load(Ordering::Relaxed) as f64;
        (100.0 * fed / self.total.max(1) as f64).min(100.0)
    }
}

/// The replay of a recorded walk through a new live survey, run on a worker.
#[derive(Clone, Debug)]
pub struct ResumeJob {
    factory: super::ports::SurveyFactory,
    calibration: crate::calib::Calibration,
    walk: RecordedWalk,
    fed: Arc<AtomicUsize>,
}

impl ResumeJob {
    /// Rebuilds the walk (on whatever thread calls it).
    pub fn run(self) -> Resumed {
        let ResumeJob {
            factory,
            calibration,
            walk,
            fed,
        } = self;
        let survey = rebuilt(factory, &calibration, &walk, &fed);
        Resumed {
            survey: Arc::new(Mutex::new(Some(survey))),
            form: walk.form,
            started_t: walk.samples.first_t,
            strips_kept: walk.strips_kept,
        }
    }
}

/// A rebuilt survey (or why it could not be), to be taken once.
type Rebuilt = Arc<Mutex<Option<Result<Box<dyn SurveyLive>, SurveyStartError>>>>;

/// A rebuilt walk, handed back to the loop once.
#[derive(Clone)]
pub struct Resumed {
    survey: Rebuilt,
    form: PlanForm,
    started_t: Option<f64>,
    strips_kept: usize,
}

impl std::fmt::Debug for Resumed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Resumed")
            .field("strips_kept", &self.strips_kept)
            .finish_non_exhaustive()
    }
}

impl PartialEq for Resumed {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.survey, &other.survey)
    }
}

/// Queues the walk's replay: the walk screen shows its progress until [`rebuilt_walk`].
fn start_rebuild(app: &mut App, walk: RecordedWalk) {
    let Some(cal) = app.calibration.clone() else {
        return;
    };
    let fed = Arc::new(AtomicUsize::new(0));
    app.walk.resuming = Some(Resuming {
        fed: fed.clone(),
        total: replay_len(&walk),
        held: Vec::new(),
        strips_kept: walk.strips_kept,
    });
    app.walk.form = Some(walk.form.clone());
    app.setup = walk.form.clone();
    app.jobs.push(super::event::Job::Resume(Box::new(ResumeJob {
        factory: app.cfg.adapters.survey,
        calibration: cal,
        walk,
        fed,
    })));
    app.notice = resuming_notice(app);
    app.go(Step::Walk);
}

/// What the walk screen says while the replay runs.
pub fn resuming_notice(app: &App) -> Option<String> {
    let r = app.walk.resuming.as_ref()?;
    Some(format!(
        "Resuming the walk … {:.0} %: the sensor keeps recording",
        r.percent().floor()
    ))
}

/// What a key on the walk screen is told while the replay runs: it waits (a Space would be a
/// marker — a strip's start when strips are marked — the walk cannot place yet).
pub fn wait_notice(app: &App) -> Option<String> {
    let r = app.walk.resuming.as_ref()?;
    Some(format!(
        "Resuming the walk … {:.0} %: wait, it goes on at strip {}",
        r.percent().floor(),
        r.strips_kept + 1
    ))
}

/// Samples that came while the replay runs: kept for the rebuilt walk (they are recorded
/// already).
pub fn hold(app: &mut App, batch: &[Sample]) {
    if let Some(r) = app.walk.resuming.as_mut() {
        r.held.extend_from_slice(batch);
    }
}

/// The replay came back: the walk goes on at the next strip, fed what arrived meanwhile.
pub fn rebuilt_walk(app: &mut App, resumed: Resumed) {
    let Some(resuming) = app.walk.resuming.take() else {
        return;
    };
    let taken = match resumed.survey.lock() {
        Ok(mut g) => g.take(),
        Err(poisoned) => poisoned.into_inner().take(),
    };
    let mut survey = match taken {
        Some(Ok(s)) => s,
        Some(Err(e)) => {
            app.notice = Some(format!("The recorded walk cannot be rebuilt: {e}"));
            app.walk.error = Some(e);
            app.go(Step::SurveySetup);
            return;
        }
        None => return,
    };
    let progress = survey.progress();
    let done = progress.strips_done;
    app.walk.started_t = resumed.started_t;
    app.walk.form = Some(resumed.form.clone());
    app.walk.walk_from = done;
    app.setup = resumed.form;
    let planned = app.setup.plan.strips;
    // The strip the walk goes on at; none past the plan's last (seen: "walk-continued,9" of 8).
    if done < planned {
        app.log_event(EventKind::WalkContinued, &(done + 1).to_string());
    } else {
        app.log_event(
            EventKind::Note,
            &format!("walk resumed with all {planned} strips walked"),
        );
    }
    app.notice = Some(resume_notice(done, resumed.strips_kept, planned));
    if !resuming.held.is_empty() {
        // Logged as the live walk logs them, after the walk's continuation.
        let changes = survey.push(&resuming.held);
        super::app::log_strip_changes(app, &changes);
        survey.refresh_map();
    }
    app.walk.progress = survey.progress();
    app.walk.survey = Some(survey);
}

/// Samples one pass of the replay reads (it stops a little before when the walk ended in a
/// strip not finished: the percent shown then ends short of 100).
fn replay_len(walk: &RecordedWalk) -> usize {
    walk.samples.count
}

/// The live survey made again for the walk's plan and fed what was recorded. A replay cut
/// short early in the walk may end before the tracker can tell scan from idle by itself
/// (seen: killed during strip 3, it found none and the walk began again at strip 1, every
/// target 2 m off); the kept strips say which orientation was scan, so it is fed again with it.
fn rebuilt(
    factory: super::ports::SurveyFactory,
    cal: &crate::calib::Calibration,
    walk: &RecordedWalk,
    fed: &AtomicUsize,
) -> Result<Box<dyn SurveyLive>, SurveyStartError> {
    let survey = replayed(factory, cal, walk, None, fed)?;
    if survey.progress().strips_done < walk.strips_kept
        && let Some(raw) = walk.scan_raw_nt
    {
        fed.store(0, Ordering::Relaxed);
        if let Ok(again) = replayed(factory, cal, walk, Some(raw), fed)
            && again.progress().strips_done > survey.progress().strips_done
        {
            return Ok(again);
        }
    }
    Ok(survey)
}

/// A live survey for the walk's plan, fed the recorded walk up to where the replay stops (with
/// the scan orientation given first, when `scan_raw_nt` says it); `fed` counts the samples.
fn replayed(
    factory: super::ports::SurveyFactory,
    cal: &crate::calib::Calibration,
    walk: &RecordedWalk,
    scan_raw_nt: Option<[f64; 3]>,
    fed: &AtomicUsize,
) -> Result<Box<dyn SurveyLive>, SurveyStartError> {
    let rate = walk.form.plan.rate_hz;
    let mut survey = factory(&walk.form, cal, rate)?;
    if let Some(raw) = scan_raw_nt {
        survey.set_scan_reference(raw);
    }
    let stop_t = walk.replay_until_t.unwrap_or(f64::INFINITY);
    // Streamed: the pass holds one batch, whatever the walk's length.
    let mut samples = walk.samples.read().map_err(SurveyStartError::Replay)?;
    let mut acts = walk.acts.iter().filter(|(t, _)| *t < stop_t).peekable();
    let mut batch = Vec::with_capacity(REPLAY_BATCH);
    // When the source was lost, until it is back: the span is held still, as it was live.
    let mut lost_t = None;
    let push = |survey: &mut dyn SurveyLive, batch: &mut Vec<Sample>| {
        survey.push(batch);
        fed.fetch_add(batch.len(), Ordering::Relaxed);
        batch.clear();
    };
    for s in samples.by_ref() {
        let s = s.map_err(SurveyStartError::Replay)?;
        if s.t >= stop_t {
            // (Not the end: a row after it whose clock ran back is still before it.)
            continue;
        }
        while let Some((t, kind)) = acts.next_if(|(t, _)| *t < s.t) {
            push(survey.as_mut(), &mut batch);
            replay_act(survey.as_mut(), *t, *kind, &mut lost_t);
        }
        batch.push(s);
        if batch.len() >= REPLAY_BATCH {
            push(survey.as_mut(), &mut batch);
        }
    }
    push(survey.as_mut(), &mut batch);
    for (t, kind) in acts {
        replay_act(survey.as_mut(), *t, *kind, &mut lost_t);
    }
    survey.refresh_map();
    Ok(survey)
}

/// One recorded act, repeated on the rebuilt survey (`lost_t`: when the source was lost, until
/// its return says how long the operator held still).
fn replay_act(
    survey: &mut dyn super::ports::SurveyLive,
    t: f64,
    kind: EventKind,
    lost_t: &mut Option<f64>,
) {
    match kind {
        EventKind::SourceLost => *lost_t = Some(t),
        EventKind::SourceBack => {
            if let Some(from_t) = lost_t.take() {
                survey.hold_still(from_t, t);
            }
        }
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
        let held = match done {
            0 => "no strip".to_string(),
            1 => "strip 1".to_string(),
            d => format!("strips 1-{d}"),
        };
        format!("Resumed: the map holds {held}; {next}")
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
