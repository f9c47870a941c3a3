//! A session directory as the input of a command: what `tui --resume` brings back into the
//! app, what a start offers, and the walk `map SESSION_DIR` / `grid SESSION_DIR` map.

use crate::calib::Calibration;
use crate::io::session::{
    SessionMeta, SessionWalk, WalkRows, read_session_walk, read_walk_events, session_last_t,
};
use crate::io::store::DataDir;
use crate::sample::{Marker, Sample};
use crate::survey::plan::Plan;
use crate::tui::offer::{CalibrationOffer, SessionOffer};
use crate::tui::ports::{PlanForm, RecordedWalk, ReplaySamples, Resume};
use crate::tui::step::Step;
use anyhow::Context;
use std::path::{Path, PathBuf};

/// A session read back for a resume.
#[derive(Clone, Debug)]
pub struct Resumed {
    pub resume: Resume,
    /// The calibration the session used (read from the path `session.toml` names).
    pub calibration: Option<Calibration>,
    /// That path.
    pub calibration_path: Option<PathBuf>,
    /// The newest time the session holds, its last sample's or its last whole fix's
    /// ([`crate::io::session::last_recorded_t`]): the resumed source's clock goes on after it.
    pub clock_from_t: Option<f64>,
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
            super::common::read_calibration(Path::new(p)).with_context(|| {
                format!(
                    "the calibration {} names",
                    dir.join("session.toml").display()
                )
            })
        })
        .transpose()?;
    let walk = match step {
        Step::Walk | Step::Map if meta.plan.is_some() => Some(read_session_walk(dir)?),
        _ => None,
    };
    let last_t = match &walk {
        Some(w) => w.last_t,
        None => session_last_t(dir)?,
    };
    let form = match (&walk, &meta.plan) {
        (Some(w), _) => Some(form_of(w)),
        (None, Some(p)) => p.clone().try_into::<Plan>().ok().map(|plan| PlanForm {
            plan,
            segmentation: meta
                .stage
                .as_ref()
                .and_then(|s| s.segmentation)
                .unwrap_or_default(),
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
        calibration_path: meta.calibration.as_deref().map(PathBuf::from),
        clock_from_t: crate::io::session::last_recorded_t(dir, last_t)?,
    })
}

fn form_of(w: &SessionWalk) -> PlanForm {
    PlanForm {
        plan: w.plan.clone(),
        segmentation: w.segmentation,
    }
}

/// The median raw field over the middle half of the first kept strip, nT: what the sensor read
/// in the scan orientation.
fn first_strip_raw_nt(w: &SessionWalk) -> Option<[f64; 3]> {
    if w.first_strip.is_empty() {
        return None;
    }
    let axis = |k: usize| {
        let v: Vec<f64> = w.first_strip.iter().map(|s| s.raw[k]).collect();
        crate::numeric::robust::median(&v)
    };
    Some([axis(0), axis(1), axis(2)])
}

/// The session's walk as the app replays it: up to the idle time after the last kept strip
/// when a strip was begun after it and not finished (the turn into that strip is left out too,
/// or the rebuilt tracker would take it for a strip's start). Its samples stay in the file:
/// each pass of the replay reads them again.
fn recorded_walk(w: SessionWalk) -> RecordedWalk {
    let replay_until_t = w.open_strip_t.map(|open| match w.strips.last() {
        Some(&(a, b)) => strip_window(a, b, &w.strip_times).1.min(open),
        None => open - STRIP_MARGIN_S,
    });
    RecordedWalk {
        form: form_of(&w),
        strips_kept: w.strips.len(),
        scan_raw_nt: first_strip_raw_nt(&w),
        samples: replay_samples(w.samples),
        acts: w.acts,
        replay_until_t,
    }
}

/// The walk's rows in the session's file, as the app's replay reads them (afresh each pass).
fn replay_samples(rows: WalkRows) -> ReplaySamples {
    let (count, first_t) = (rows.count as usize, rows.first_t);
    ReplaySamples::new(count, first_t, move || {
        let read = rows.read().map_err(|e| e.to_string())?;
        Ok(Box::new(read.map(|r| r.map_err(|e| e.to_string()))))
    })
}

/// The newest session of the data dir, when it is unfinished, as a start offers it.
pub fn session_offer(data: &DataDir) -> Option<SessionOffer> {
    let dir = crate::io::store::resumable_session(data)?;
    let meta = SessionMeta::read(&dir).ok()?;
    // The events alone say it: a day's samples are not read to offer its resume.
    let strips = read_walk_events(&dir)
        .ok()
        .map(|w| (w.strips.len(), w.plan.strips));
    // The counts are the files' (a kill leaves session.toml's behind them): the sample rows
    // are counted, not parsed, and every count session.toml had otherwise is said.
    let mut counts = meta.counts.clone();
    let (recounted, uncounted) = match crate::io::session::file_counts(&dir) {
        Ok(files) => (
            crate::io::session::agree_with_files(&mut counts, &files),
            None,
        ),
        Err(e) => (Vec::new(), Some(e.to_string())),
    };
    Some(SessionOffer {
        created_utc: meta.created_utc,
        screen: meta.stage.map(|s| s.screen).unwrap_or_default(),
        strips,
        samples: counts.samples,
        recounted,
        uncounted,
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
    /// How the session found its strips; markers when the session recorded each kept strip as
    /// mapped (the markers at the kept strips' ends then are its strips).
    pub segmentation: crate::survey::segment::SegmentMethod,
    pub calibration: Option<PathBuf>,
    /// The kept strips' samples, with the idle time about each.
    pub samples: Vec<Sample>,
    /// `strip_start` / `strip_end` at each kept strip's ends (`index` into `samples`).
    pub markers: Vec<Marker>,
}

/// True when `path` is a session directory (a `session.toml` inside, in any form: one that is
/// a pipe or a link that loops is refused by name when it is read, not taken for no session).
pub fn is_session_dir(path: &Path) -> bool {
    path.is_dir() && std::fs::symlink_metadata(path.join(crate::io::session::META_FILE)).is_ok()
}

/// Idle time kept on each side of a kept strip, s: enough for the turns that bound it, so
/// the heading segmentation finds its ends as the live tracker did.
pub const STRIP_MARGIN_S: f64 = 3.0;

/// The walk part of a session for mapping: only the strips it kept, each with the idle time
/// about it (at most [`STRIP_MARGIN_S`], and never into another strip, undone or unfinished),
/// so the map is the one the TUI showed.
pub fn session_survey(dir: &Path) -> anyhow::Result<SessionSurvey> {
    let w = read_session_walk(dir)?;
    anyhow::ensure!(
        !w.strips.is_empty(),
        "{}: the walk in this session kept no strip",
        dir.join("events.csv").display()
    );
    let windows: Vec<(f64, f64)> = w
        .strips
        .iter()
        .map(|&(a, b)| strip_window(a, b, &w.strip_times))
        .collect();
    // Streamed from the file: only the kept strips' samples are held.
    let samples: Vec<Sample> = w
        .samples
        .collect_where(|s| windows.iter().any(|&(a, b)| s.t >= a && s.t <= b))?;
    let markers = strip_markers(&samples, &w.strips, w.plan.rate_hz);
    // Spans the TUI recorded as it mapped them are taken as they are: found again by the
    // heading rule, a strip whose start event lagged its start (seen after a resume: 4 s) was
    // cut at the window's edge and mapped shorter, its target 0.4 m off the TUI's.
    let segmentation = if w.strips_exact {
        crate::survey::segment::SegmentMethod::Markers
    } else {
        w.segmentation
    };
    Ok(SessionSurvey {
        plan: w.plan,
        segmentation,
        calibration: w.calibration.map(PathBuf::from),
        samples,
        markers,
    })
}

/// `strip_start` / `strip_end` markers at each strip's first and last sample (the end marker's
/// index one past it), within half a sample of the recorded times.
fn strip_markers(samples: &[Sample], strips: &[(f64, f64)], rate_hz: f64) -> Vec<Marker> {
    let half_dt = if rate_hz > 0.0 { 0.5 / rate_hz } else { 0.0 };
    let mut markers = Vec::with_capacity(2 * strips.len());
    for &(a, b) in strips {
        let first = samples.partition_point(|s| s.t < a - half_dt);
        let past_last = samples.partition_point(|s| s.t <= b + half_dt);
        for (t, index, label) in [(a, first, "strip_start"), (b, past_last, "strip_end")] {
            markers.push(Marker {
                t,
                index,
                label: label.into(),
            });
        }
    }
    markers
}

/// The strip `a`..`b` with idle time about it, stopping half-way to any other strip's start or
/// end.
pub(crate) fn strip_window(a: f64, b: f64, strip_times: &[f64]) -> (f64, f64) {
    let before = strip_times
        .iter()
        .filter(|&&t| t < a)
        .fold(f64::NEG_INFINITY, |m, &t| m.max(t));
    let after = strip_times
        .iter()
        .filter(|&&t| t > b)
        .fold(f64::INFINITY, |m, &t| m.min(t));
    (
        a - STRIP_MARGIN_S.min(0.5 * (a - before)),
        b + STRIP_MARGIN_S.min(0.5 * (after - b)),
    )
}

/// `map SESSION_DIR`: what the command line leaves out comes from the session — its plan (the
/// rate it was mapped at), its calibration and its segmentation, on the kept strips only.
pub fn fill_map_args(args: &mut super::map::Args, s: &SessionSurvey) {
    args.strips.get_or_insert(s.plan.strips);
    args.spacing.get_or_insert(s.plan.spacing_m);
    args.speed.get_or_insert(s.plan.speed_m_s);
    if args.length.is_none() {
        args.length = s.plan.length_m;
    }
    if args.input.rate.is_none() && s.plan.rate_hz > 0.0 {
        args.input.rate = Some(s.plan.rate_hz);
    }
    args.pattern = s.plan.pattern;
    args.start = s.plan.start;
    args.segment = s.segmentation;
    if args.calibration.is_none() && !args.uncalibrated {
        args.calibration = s.calibration.clone();
    }
}

/// The session's walk as the recording `map` reads.
pub fn session_recording(s: SessionSurvey, dir: &Path) -> crate::io::readers::Recording {
    crate::io::readers::Recording {
        path: dir.join(crate::io::session::SAMPLES_FILE),
        samples: s.samples,
        markers: s.markers,
        has_time: true,
        ..Default::default()
    }
}
