//! A session directory as the input of a command: what `tui --resume` brings back into the
//! app, what a start offers, and the walk `map SESSION_DIR` / `grid SESSION_DIR` map.

use crate::calib::Calibration;
use crate::io::session::{SessionMeta, SessionWalk, read_session_samples, read_session_walk};
use crate::io::store::DataDir;
use crate::sample::{Marker, Sample};
use crate::survey::plan::Plan;
use crate::tui::offer::{CalibrationOffer, SessionOffer};
use crate::tui::ports::{PlanForm, RecordedWalk, Resume};
use crate::tui::step::Step;
use anyhow::Context;
use std::path::{Path, PathBuf};

/// A session read back for a resume.
#[derive(Clone, Debug)]
pub struct Resumed {
    pub resume: Resume,
    /// The calibration the session used (read from the path `session.toml` names).
    pub calibration: Option<Calibration>,
}

/// Reads what a resume of the session in `dir` needs: the screen it reached, the calibration it
/// used, its plan and its walk.
pub fn read_resume(dir: &Path) -> anyhow::Result<Resumed> {
    let meta = SessionMeta::read(dir)?;
    let step = meta
        .stage
        .as_ref()
        .and_then(|s| Step::from_slug(&s.screen))
        .unwrap_or(Step::Warmup);
    let calibration = meta
        .calibration
        .as_deref()
        .map(|p| {
            super::common::read_calibration(Path::new(p))
                .with_context(|| format!("the calibration {} names", dir.join("session.toml").display()))
        })
        .transpose()?;
    let walk = match step {
        Step::Walk | Step::Map if meta.plan.is_some() => Some(read_session_walk(dir)?),
        _ => None,
    };
    let last_t = match &walk {
        Some(w) => w.last_t,
        None => read_session_samples(dir)?
            .samples
            .iter()
            .rev()
            .map(|s| s.t)
            .find(|t| t.is_finite()),
    };
    let form = match (&walk, &meta.plan) {
        (Some(w), _) => Some(form_of(w)),
        (None, Some(p)) => p.clone().try_into::<Plan>().ok().map(|plan| PlanForm {
            plan,
            segmentation: meta.stage.as_ref().and_then(|s| s.segmentation).unwrap_or_default(),
        }),
        _ => None,
    };
    Ok(Resumed {
        resume: Resume {
            step,
            form,
            walk: walk.map(recorded_walk),
            last_t,
        },
        calibration,
    })
}

fn form_of(w: &SessionWalk) -> PlanForm {
    PlanForm {
        plan: w.plan.clone(),
        segmentation: w.segmentation,
    }
}

/// The session's walk as the app replays it.
fn recorded_walk(w: SessionWalk) -> RecordedWalk {
    RecordedWalk {
        form: form_of(&w),
        strips_kept: w.strips.len(),
        samples: w.samples,
        acts: w.acts,
        open_strip_t: w.open_strip_t,
    }
}

/// The newest session of the data dir, when it is unfinished, as a start offers it.
pub fn session_offer(data: &DataDir) -> Option<SessionOffer> {
    let dir = crate::io::store::resumable_session(data)?;
    let meta = SessionMeta::read(&dir).ok()?;
    let strips = read_session_walk(&dir).ok().map(|w| (w.strips.len(), w.plan.strips));
    Some(SessionOffer {
        created_utc: meta.created_utc,
        screen: meta.stage.map(|s| s.screen).unwrap_or_default(),
        strips,
        samples: meta.counts.samples,
        dir,
    })
}

/// The newest calibration of `serial` in the profiles store, as a fresh start offers it.
pub fn calibration_offer(data: &DataDir, serial: &str) -> Option<CalibrationOffer> {
    let entry = crate::io::store::latest_calibration(data, serial)?;
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64());
    let c = &entry.calibration;
    let age = crate::io::store::age_s(&c.created_utc, now)
        .map(crate::io::store::age_words)
        .unwrap_or_else(|| format!("at {}", c.created_utc));
    Some(CalibrationOffer {
        path: entry.path.clone(),
        serial: serial.to_string(),
        age,
        ptp_after_nt: c.quality_after.ptp_nt,
        coverage_pct: c.coverage_pct,
    })
}

/// What `map SESSION_DIR` maps: the kept strips of the session's last walk, as the markers
/// that open and close them, with the walk's samples, its plan and its calibration.
#[derive(Clone, Debug)]
pub struct SessionSurvey {
    pub plan: Plan,
    pub calibration: Option<PathBuf>,
    /// The walk's samples, from the first kept strip's start to the last one's end.
    pub samples: Vec<Sample>,
    /// `strip_start` / `strip_end` at each kept strip's ends (`index` into `samples`).
    pub markers: Vec<Marker>,
}

/// True when `path` is a session directory (a `session.toml` inside).
pub fn is_session_dir(path: &Path) -> bool {
    path.is_dir() && path.join(crate::io::session::META_FILE).is_file()
}

/// The walk part of a session for mapping: only the strips it kept (an undone strip or one left
/// unfinished is left out), so the map is the one the TUI showed.
pub fn session_survey(dir: &Path) -> anyhow::Result<SessionSurvey> {
    let w = read_session_walk(dir)?;
    anyhow::ensure!(
        !w.strips.is_empty(),
        "{}: the walk in this session kept no strip",
        dir.join("events.csv").display()
    );
    let (first, last) = (w.strips[0].0, w.strips[w.strips.len() - 1].1);
    let samples: Vec<Sample> = w
        .samples
        .into_iter()
        .filter(|s| s.t >= first && s.t <= last)
        .collect();
    let index_of = |t: f64| samples.partition_point(|s| s.t < t);
    let mut markers = Vec::new();
    for &(a, b) in &w.strips {
        for (t, label) in [(a, "strip_start"), (b, "strip_end")] {
            markers.push(Marker {
                t,
                index: index_of(t),
                label: label.into(),
            });
        }
    }
    Ok(SessionSurvey {
        plan: w.plan,
        calibration: w.calibration.map(PathBuf::from),
        samples,
        markers,
    })
}
