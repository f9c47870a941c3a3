//! The real modules plugged into the TUI's ports: the calibration store, the simulator and the
//! session log (the live survey is in `plug_survey`, the GNSS receiver in `plug_gnss`).

use super::event::{Event, SourceStatus};
use super::ports::{Adapters, Cause, EventKind, RecordError, SaveError};
use super::ports::{DiskRoom, OperatorTask, Recorder, Simulator};
use crate::calib::Calibration;
use crate::io::session::{RateFrom, Session, SessionCounts, SessionError, SessionMeta};
use crate::io::source::{
    RejectSink, SourceError, SourceEvent, SourceHandle, SourceOptions, SourceSpec, StampClock,
    spawn_source_keeping_rejects,
};
use crate::io::store::DataDir;
use crate::profile::SensorProfile;
use crate::sample::Sample;
use crate::sim::live::{Activity, LiveConfig, LiveSim};
use crate::sim::motion::Walker;
use crate::survey::plan::Plan;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The real modules behind the app's ports (what `fluxmap tui` runs with).
pub fn adapters() -> Adapters {
    Adapters {
        survey: make_survey,
        save_calibration,
        utc_stamp: crate::io::clock::format_rfc3339,
    }
}

/// A module's error as the cause a port carries.
fn cause(e: impl std::error::Error + Send + Sync + 'static) -> Cause {
    Arc::new(e)
}

/// Saves an accepted calibration in the profiles store (`calibrations/SERIAL/STAMP.toml`),
/// atomically and never over an earlier one: every calibration is kept, the newest is used.
pub fn save_calibration(data_dir: &Path, cal: &Calibration) -> Result<PathBuf, SaveError> {
    crate::io::store::save_calibration(&DataDir::at(data_dir), cal).map_err(|e| SaveError(cause(e)))
}

/// The simulator with its operator (`sim::live::LiveSim`), for `--source sim`.
pub struct SimOperator {
    sim: LiveSim,
    /// The clock offset of its samples (a resumed session's), s.
    time_offset_s: f64,
}

impl SimOperator {
    pub fn new(profile: &SensorProfile, seed: u64) -> SimOperator {
        Self::with_config(
            profile,
            LiveConfig {
                seed,
                ..LiveConfig::default()
            },
        )
    }

    pub fn with_config(profile: &SensorProfile, config: LiveConfig) -> SimOperator {
        SimOperator {
            time_offset_s: if config.time_offset_s.is_finite() {
                config.time_offset_s
            } else {
                0.0
            },
            sim: LiveSim::new(profile, config),
        }
    }

    /// The simulated site's buried objects (x, y) — what the map should show.
    pub fn target_positions(&self) -> Vec<(f64, f64)> {
        self.sim
            .field()
            .dipoles()
            .iter()
            .map(|d| (d.x_m, d.y_m))
            .collect()
    }

    pub fn operator(&self) -> crate::sim::live::OperatorState {
        self.sim.operator()
    }

    /// The simulator's walk of a plan (its pace jitter, wobble and turns kept from the
    /// simulator's own default walk).
    fn walker(&self, plan: &Plan) -> Walker {
        Walker {
            plan: plan.clone(),
            ..self.sim.default_plan().clone()
        }
    }
}

impl Simulator for SimOperator {
    fn set_task(&mut self, task: &OperatorTask) {
        let activity = match task {
            OperatorTask::Rest => Activity::Rest,
            OperatorTask::Spin => Activity::Spin,
            OperatorTask::Walk { plan, first_strip } => Activity::Walk(Walker {
                first_strip: *first_strip,
                ..self.walker(plan)
            }),
            OperatorTask::WalkMarked {
                plan,
                strip,
                walking: false,
            } => Activity::ReadyAt {
                walk: self.walker(plan),
                strip: *strip,
            },
            OperatorTask::WalkMarked {
                plan,
                strip,
                walking: true,
            } => Activity::WalkStrip {
                walk: self.walker(plan),
                strip: *strip,
            },
        };
        self.sim.set_activity(activity);
    }
    fn advance_to(&mut self, t_s: f64, out: &mut Vec<Sample>) {
        self.sim.advance_to(t_s, out);
    }
    fn rate_hz(&self) -> f64 {
        self.sim.rate_hz()
    }
    fn ready_at_start(&self) -> Option<bool> {
        self.sim.ready_at_start()
    }
    fn truth(&self) -> Option<(f64, f64, f64)> {
        let op = self.sim.operator();
        Some((op.t_s + self.time_offset_s, op.x_m, op.y_m))
    }
}

/// The simulator with its operator, for `--source sim`.
pub fn make_simulator(profile: &SensorProfile, seed: u64) -> Box<dyn Simulator> {
    Box::new(SimOperator::new(profile, seed))
}

/// A path as `session.toml` keeps it: absolute, so a session can be resumed or mapped from
/// any directory (a relative `--calibration` once made it unreadable elsewhere).
fn absolute_text(p: &Path) -> String {
    std::path::absolute(p)
        .unwrap_or_else(|_| p.to_path_buf())
        .display()
        .to_string()
}

/// The session log on `io::session::Session`.
pub struct SessionRecorder {
    session: Option<Session>,
    dir: PathBuf,
    written: u64,
    disk: Option<DiskRoom>,
    /// Sensor time the free space was last looked at.
    disk_checked_t: Option<f64>,
    /// The GNSS receiver's `[gnss]`, kept up by its link (`plug_gnss`).
    gnss: Option<std::sync::Arc<std::sync::Mutex<crate::io::session::GnssMeta>>>,
    /// The line counts the session held when it was opened (a resumed one's), to which this
    /// run's source adds its own.
    base_counts: SessionCounts,
    /// When `session.toml` was last written for the counts alone.
    counts_saved_at: Option<std::time::Instant>,
}

/// How often new line counts alone rewrite `session.toml` (a kill loses at most this much of
/// them; a close writes them all).
const COUNTS_SAVE_EVERY: std::time::Duration = std::time::Duration::from_secs(5);

/// Copies the receiver's `[gnss]` into the session's meta before it is written.
fn copy_gnss(
    session: &mut Session,
    gnss: &Option<std::sync::Arc<std::sync::Mutex<crate::io::session::GnssMeta>>>,
) {
    if let Some(g) = gnss
        && let Ok(m) = g.lock()
    {
        session.meta_mut().gnss = Some(m.clone());
    }
}

/// The free space is looked at this often, s of sensor time.
const DISK_CHECK_EVERY_S: f64 = 1.0;
/// What a sample takes in `samples.csv` until enough are written to measure it, bytes.
const BYTES_PER_SAMPLE_GUESS: f64 = 48.0;

/// Bytes free for an unprivileged writer on the file system holding `path`.
pub fn free_bytes(path: &Path) -> std::io::Result<u64> {
    let st = rustix::fs::statvfs(path)?;
    Ok(st.f_bavail.saturating_mul(st.f_frsize))
}

impl SessionRecorder {
    /// The session's directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Where a second source puts its lines that are no reading (None once closed).
    pub fn reject_log(&self) -> Option<crate::io::session::RejectLog> {
        self.session.as_ref().map(Session::reject_log)
    }

    /// Records a GNSS receiver's `[gnss]` (kept up by its link) with the session, now and at
    /// every later write of `session.toml`.
    pub fn record_gnss(
        &mut self,
        gnss: std::sync::Arc<std::sync::Mutex<crate::io::session::GnssMeta>>,
    ) {
        self.gnss = Some(gnss);
        if let Some(s) = self.session.as_mut() {
            copy_gnss(s, &self.gnss);
            if let Err(e) = s.save_meta() {
                tracing::warn!(%e, "session.toml");
            }
        }
    }

    /// Undoes a start that failed (the source could not be started): the session, still holding
    /// nothing the sensor sent, is removed, so no empty session is left behind.
    pub fn discard(mut self) -> Result<(), SessionError> {
        match self.session.take() {
            Some(s) => s.discard(),
            None => Ok(()),
        }
    }

    /// Looks at the free space once a second of sensor time.
    fn check_disk(&mut self, t_s: f64) {
        if self
            .disk_checked_t
            .is_some_and(|c| (0.0..DISK_CHECK_EVERY_S).contains(&(t_s - c)))
        {
            return;
        }
        self.disk_checked_t = Some(t_s);
        let csv = self.dir.join(crate::io::session::SAMPLES_FILE);
        let bytes_per_sample = match std::fs::metadata(&csv) {
            Ok(m) if self.written >= 1000 => m.len() as f64 / self.written as f64,
            _ => BYTES_PER_SAMPLE_GUESS,
        };
        self.disk = match free_bytes(&self.dir) {
            Ok(free_bytes) => Some(DiskRoom {
                free_bytes,
                bytes_per_sample: bytes_per_sample.max(1.0),
            }),
            Err(e) => {
                tracing::debug!(%e, "free space");
                None
            }
        };
    }

    fn live(&mut self) -> Result<&mut Session, RecordError> {
        self.session
            .as_mut()
            .ok_or_else(|| RecordError::Closed(self.dir.clone()))
    }
}

/// A session module failure as the port's error.
fn session_error(e: SessionError) -> RecordError {
    RecordError::Session(cause(e))
}

impl Recorder for SessionRecorder {
    fn append(&mut self, samples: &[Sample]) -> Result<(), RecordError> {
        self.live()?.append(samples).map_err(session_error)?;
        self.written += samples.len() as u64;
        if let Some(last) = samples.last().filter(|s| s.t.is_finite()) {
            self.check_disk(last.t);
        }
        Ok(())
    }
    fn note_rate(&mut self, rate_hz: f64, measured: bool) {
        let from = if measured {
            RateFrom::Measured
        } else {
            RateFrom::Sensor
        };
        if let Some(s) = self.session.as_mut() {
            let m = s.meta();
            // A stated rate stays; a rate within 0.5 % of the one noted is not rewritten.
            let same = m.rate_from == Some(from)
                && m.rate_hz.is_some_and(|r| (r / rate_hz - 1.0).abs() < 0.005);
            if m.rate_from == Some(RateFrom::Stated) || same || !rate_hz.is_finite() {
                return;
            }
            s.meta_mut().rate_hz = Some(rate_hz);
            s.meta_mut().rate_from = Some(from);
            copy_gnss(s, &self.gnss);
            if let Err(e) = s.save_meta() {
                tracing::warn!(%e, "session.toml");
            }
        }
    }
    fn rejects_seen(&self) -> Option<crate::io::session::RejectsSeen> {
        self.session.as_ref()?.rejects_seen()
    }
    fn disk(&self) -> Option<DiskRoom> {
        self.disk
    }
    fn note_counts(&mut self, st: &SourceStatus) {
        let base = &self.base_counts;
        let Some(s) = self.session.as_mut() else {
            return;
        };
        let c = &mut s.meta_mut().counts;
        let before = c.clone();
        c.set_source_lines(base, &crate::io::session::SourceLines::from(st));
        let changed = *c != before;
        let due = self
            .counts_saved_at
            .is_none_or(|at| at.elapsed() >= COUNTS_SAVE_EVERY);
        if changed && due {
            self.counts_saved_at = Some(std::time::Instant::now());
            copy_gnss(s, &self.gnss);
            if let Err(e) = s.save_meta() {
                tracing::warn!(%e, "session.toml");
            }
        }
    }
    fn event(&mut self, t_s: f64, kind: EventKind, detail: &str) -> Result<(), RecordError> {
        self.live()?.event(t_s, kind, detail).map_err(session_error)
    }
    fn flush(&mut self) -> Result<(), RecordError> {
        self.live()?.flush().map_err(session_error)
    }
    fn describe(&mut self, calibration: Option<&Path>, plan: Option<&Plan>) {
        if let Some(s) = self.session.as_mut() {
            if let Some(c) = calibration {
                s.meta_mut().calibration = Some(absolute_text(c));
            }
            if let Some(p) = plan.and_then(|p| toml::Table::try_from(p).ok()) {
                s.meta_mut().plan = Some(p);
            }
            copy_gnss(s, &self.gnss);
            if let Err(e) = s.save_meta() {
                tracing::warn!(%e, "session.toml");
            }
        }
    }
    fn stage(&mut self, stage: &super::ports::Stage) {
        if let Some(s) = self.session.as_mut() {
            s.meta_mut().stage = Some(crate::io::session::SessionStage {
                screen: stage.step.slug().into(),
                segmentation: stage.segmentation,
                finished: stage.finished,
            });
            copy_gnss(s, &self.gnss);
            if let Err(e) = s.save_meta() {
                tracing::warn!(%e, "session.toml");
            }
        }
    }
    fn close(&mut self) -> Result<(), RecordError> {
        match self.session.take() {
            Some(mut s) => {
                copy_gnss(&mut s, &self.gnss);
                s.close().map(|_| ()).map_err(session_error)
            }
            None => Ok(()),
        }
    }
    fn path(&self) -> Option<&Path> {
        Some(&self.dir)
    }
    fn samples_written(&self) -> u64 {
        self.written
    }
}

/// A session opened for the TUI: what the app records through, and where the source puts every
/// line it sent that is not a sample (the session's `rejects.csv`).
pub struct OpenedSession {
    pub recorder: SessionRecorder,
    pub rejects: Box<dyn RejectSink>,
}

/// Opens a new session under `data_dir/sessions/` for this sensor and source; `rate_hz` is a
/// rate stated for it (`--rate`), else the profile's is noted until one is measured.
pub fn open_session(
    data_dir: &Path,
    sensor: &str,
    profile: &SensorProfile,
    serial: &str,
    source: &str,
    calibration: Option<&Path>,
    rate_hz: Option<f64>,
) -> Result<OpenedSession, SessionError> {
    let created = crate::io::clock::utc_now_rfc3339();
    let dir = DataDir::at(data_dir).new_session_dir(&created);
    let meta = SessionMeta {
        created_utc: created,
        sensor: sensor.to_string(),
        sensor_model: profile.model.clone(),
        sensor_serial: serial.to_string(),
        calibration: calibration.map(absolute_text),
        source: source.to_string(),
        rate_hz: rate_hz.or(profile.default_rate_hz),
        rate_from: Some(if rate_hz.is_some() {
            RateFrom::Stated
        } else {
            RateFrom::Profile
        }),
        ..SessionMeta::default()
    };
    let session = Session::create(&dir, meta)?;
    let rejects = Box::new(session.reject_log());
    Ok(OpenedSession {
        recorder: SessionRecorder {
            session: Some(session),
            dir,
            written: 0,
            disk: None,
            disk_checked_t: None,
            gnss: None,
            base_counts: SessionCounts::default(),
            counts_saved_at: None,
        },
        rejects,
    })
}

/// Continues the session in `dir` (`io::session::Session::resume`: torn lines repaired, a
/// `resumed` event written), for `fluxmap tui --resume`.
pub fn resume_session(dir: &Path) -> Result<OpenedSession, SessionError> {
    let session = Session::resume(dir)?;
    let rejects = Box::new(session.reject_log());
    let written = session.meta().counts.samples;
    let base_counts = session.meta().counts.clone();
    Ok(OpenedSession {
        recorder: SessionRecorder {
            session: Some(session),
            dir: dir.to_path_buf(),
            written,
            disk: None,
            disk_checked_t: None,
            gnss: None,
            base_counts,
            counts_saved_at: None,
        },
        rejects,
    })
}

/// An outside source (serial, tcp, file, stdin) on `io::source`; every line it sends that is not
/// a sample goes to `rejects` (the session's `rejects.csv`, from [`open_session`]).
/// `options.rate_hz` is a stated rate (`--rate`); without it a sensor's rate is measured.
pub fn spawn_source(
    spec: SourceSpec,
    profile: &SensorProfile,
    options: SourceOptions,
    rejects: Box<dyn RejectSink>,
) -> Result<(tokio::sync::mpsc::Receiver<SourceEvent>, SourceHandle), SourceError> {
    spawn_source_keeping_rejects(spec, profile, options, Some(rejects))
}

/// An io source event as the app's event.
pub fn source_event(e: SourceEvent) -> Event {
    match e {
        SourceEvent::Samples(s) => Event::Samples(s),
        SourceEvent::Status(st) => Event::Status(SourceStatus {
            // The samples' own clock, never how fast they are read (a file read as fast as it
            // goes would show millions).
            rate_hz: match st.clock {
                Some(StampClock::Measured(r)) => Some(r),
                _ => st.sample_rate_hz,
            },
            rate_measured: matches!(st.clock, Some(StampClock::Measured(_))),
            parse_errors: st.parse_errors(),
            drops: st.dropped,
            saturated: st.saturated,
            malformed: st.malformed,
            partial: st.partial,
            non_finite: st.non_finite,
            headers: st.headers,
        }),
        SourceEvent::Lost(why) => Event::SourceLost(why),
        SourceEvent::Back => Event::SourceBack,
        SourceEvent::ClockRestarted(c) => Event::ClockRestarted(c),
        SourceEvent::Ended => Event::SourceEnded,
    }
}

pub use super::plug_survey::{LiveSurvey, MIN_STRIP_S, make_survey};
