//! What the app holds: its configuration, the state of each screen and the [`App`] that owns
//! them all. Changed only by `tui::app::update`; the screens read it.

use super::event::SourceStatus;
use super::ports::{
    Adapters, EventKind, ExportError, OperatorTask, Orientation, PlanForm, Progress, RecordError,
    Recorder, Resume, SaveError, SegmentMethod, Stage, StripChange, SurveyLive, SurveyStartError,
};
use super::stats::{RateMeter, Trace};
use super::step::Step;
use super::theme::Theme;
use crate::calib::{
    CalibError, CalibOptions, CalibReport, Calibration, LiveCalibrator, LiveFit, Quality,
};
use crate::profile::SensorProfile;
use std::path::PathBuf;

/// Drift below this is "stable", nT/min.
pub const STABLE_DRIFT_NT_PER_MIN: f64 = 1.0;
/// Coverage from which finishing the spin is suggested.
pub const SUGGEST_COVERAGE: f64 = 0.90;
/// Consecutive live fits whose residuals agree within this share count as stable.
pub const STABLE_RESIDUAL_SHARE: f64 = 0.10;
/// Residuals closer than this always agree, nT (a noise-free spin fits to zero).
pub const STABLE_RESIDUAL_FLOOR_NT: f64 = 0.05;
/// Live re-fit period, s of the loop's clock.
pub const REFIT_EVERY_S: f64 = 1.0;
/// Map re-grid period during the walk, s.
pub const REGRID_EVERY_S: f64 = 1.0;
/// Time of one 180° turn between scan and idle, s (for the expected duration and the pace).
pub const TURN_S: f64 = 1.5;

/// What the app is started with.
pub struct Config {
    pub profile: SensorProfile,
    /// The source as the user gave it (`sim`, `serial:/dev/ttyUSB0`, ...).
    pub source_name: String,
    pub is_sim: bool,
    pub data_dir: PathBuf,
    /// A calibration given on the command line: the spin may be skipped.
    pub calibration: Option<Calibration>,
    /// The file it was read from (the command line's, a resumed session's), to show.
    pub calibration_path: Option<PathBuf>,
    /// Where an accepted calibration is saved, and under which serial.
    pub sensor_serial: String,
    pub theme: Theme,
    /// Unix time at `now = 0`, s: stamps calibration profiles.
    pub start_unix_s: f64,
    /// The modules behind the ports (the survey, the calibration store, ...).
    pub adapters: Adapters,
    /// A session being resumed: its plan and walk come back ([`App::new`] rebuilds the map).
    pub resume: Option<Resume>,
}

impl Config {
    /// A configuration for the given profile on the given adapters, with no calibration yet.
    pub fn new(profile: SensorProfile, data_dir: PathBuf, adapters: Adapters) -> Config {
        Config {
            profile,
            source_name: "sim".into(),
            is_sim: true,
            data_dir,
            calibration: None,
            calibration_path: None,
            sensor_serial: String::new(),
            theme: Theme::COLOR,
            start_unix_s: 0.0,
            adapters,
            resume: None,
        }
    }
}

/// The source as the status bar shows it.
#[derive(Clone, Debug, Default)]
pub struct Link {
    pub status: SourceStatus,
    pub measured: RateMeter,
    /// Why and since when (loop clock) the source is gone.
    pub lost: Option<(String, f64)>,
    /// Back after a loss, and no sample since: `source-back` is written with the first one
    /// (the newest sample's time is the loss's, not the return's).
    pub back_pending: bool,
    pub ended: bool,
    pub samples_total: u64,
    /// Loop time the last samples came (None: none yet).
    pub last_data_at: Option<f64>,
    /// Loop time of the latest tick (what the screens measure silences against).
    pub now: f64,
    /// Loop time the source's count of lines that are no sample last grew.
    pub rejects_grew_at: Option<f64>,
    /// The profile's rate, once the sensor's was found more than 5 % from it (warned once).
    pub rate_differs_from: Option<f64>,
    /// The rate last noted in the session's description, Hz.
    pub rate_noted: Option<f64>,
    /// The source's rate and the loop time since which it has held within 2 %: a warning waits
    /// for a steady rate (a backlog the port held before it was opened arrives as one burst).
    pub rate_steady: Option<(f64, f64)>,
}

#[derive(Debug)]
pub struct WarmupState {
    /// Sensor time of the first warm-up sample.
    pub started_t: Option<f64>,
    /// Per-second means of raw |B| over the last minute (the drift).
    pub minute: Trace,
    pub skipped: bool,
}

impl WarmupState {
    pub(super) fn new() -> Self {
        WarmupState {
            started_t: None,
            minute: Trace::new(1.0, 60),
            skipped: false,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpinMode {
    /// Spins that go into the fit.
    Calibrate,
    /// A held-out spin that checks an accepted fit.
    Validate,
}

pub struct SpinState {
    pub mode: SpinMode,
    pub calibrator: LiveCalibrator,
    /// Spins united so far (1 for the first).
    pub spins: u32,
    pub started_t: Option<f64>,
    pub last_fit: Option<Result<LiveFit, CalibError>>,
    /// Residuals of the last few live fits, for "stable".
    pub residuals: Vec<f64>,
    pub last_fit_at: Option<f64>,
    /// The final fit is running off the loop since this loop time, s (samples go on arriving).
    pub fitting_since: Option<f64>,
}

impl SpinState {
    pub(super) fn new(profile: &SensorProfile, mode: SpinMode) -> Self {
        SpinState {
            mode,
            calibrator: LiveCalibrator::new(CalibOptions::for_profile(profile)),
            spins: 1,
            started_t: None,
            last_fit: None,
            residuals: Vec::new(),
            last_fit_at: None,
            fitting_since: None,
        }
    }

    /// True when the last three live fits agree within [`STABLE_RESIDUAL_SHARE`].
    pub fn residual_stable(&self) -> bool {
        let n = self.residuals.len();
        if n < 3 {
            return false;
        }
        let last = &self.residuals[n - 3..];
        let hi = last.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let lo = last.iter().cloned().fold(f64::INFINITY, f64::min);
        hi.is_finite()
            && lo >= 0.0
            && (hi - lo) <= STABLE_RESIDUAL_SHARE * hi + STABLE_RESIDUAL_FLOOR_NT
    }
}

pub struct ReviewState {
    pub result: Result<CalibReport, CalibError>,
    /// Corrected |B| quality of a held-out validation spin.
    pub validation: Option<Result<Quality, String>>,
    pub saved: Option<Result<PathBuf, SaveError>>,
}

pub struct WalkState {
    pub survey: Option<Box<dyn SurveyLive>>,
    pub error: Option<SurveyStartError>,
    pub started_t: Option<f64>,
    /// Corrected |B| for the sparkline.
    pub corrected: Trace,
    pub marks: u32,
    pub last_regrid_at: Option<f64>,
    pub progress: Progress,
    /// The strip (0-based) the operator was last sent to walk from: 0 at the start, the strip
    /// to walk again after an undo, the next one after a resume or a return to the walk.
    pub walk_from: usize,
    /// The plan the walk in progress was started with (a changed plan on setup starts anew).
    pub form: Option<PlanForm>,
    /// A resumed walk being rebuilt off the loop (`tui::resume`).
    pub resuming: Option<super::resume::Resuming>,
    /// The plan laid on the GNSS receiver's frame (learned anew with each walk).
    pub frame: super::gnss_view::PlanFrame,
    /// Where the plan's schedule is counted from: the sensor time the first strip of this run
    /// began, and the strips kept then. None until a strip begins: the time on the setup, at
    /// the corner, or closed before a resume is not "behind plan" (a resumed walk's earlier
    /// lead or delay is not carried over; its clock starts again with its next strip).
    pub plan_clock: Option<(f64, usize)>,
    /// On a walk by markers on the simulator: whether its operator stands ready at the strip's
    /// start (None: no simulator says, a person walks).
    pub operator_ready: Option<bool>,
}

impl WalkState {
    pub(super) fn new() -> Self {
        WalkState {
            survey: None,
            error: None,
            started_t: None,
            corrected: Trace::new(0.05, 400),
            marks: 0,
            last_regrid_at: None,
            progress: Progress {
                strips_done: 0,
                orientation: Orientation::Unknown,
                strip_started_t: None,
                scan_reference: false,
                turn_left_deg: None,
                strip_ending: false,
                still_s: 0.0,
            },
            walk_from: 0,
            form: None,
            resuming: None,
            frame: Default::default(),
            plan_clock: None,
            operator_ready: None,
        }
    }
}

#[derive(Default)]
pub struct MapState {
    pub cursor: (usize, usize),
    pub target_index: Option<usize>,
    pub exported: Option<Result<Vec<PathBuf>, ExportError>>,
    /// When the map's last build went to the worker (None: not building).
    pub building_since: Option<f64>,
    /// When the export went to the worker (None: not exporting).
    pub exporting_since: Option<f64>,
}

/// A question the operator answers with `y` (any other key: no) before the program ends or
/// work leaves what is being built; what each says is in `tui::screens::dialog`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dialog {
    /// `q`: leave the program (the session is kept and can be resumed).
    Quit,
    /// `r` on the spin or the review: the spin's samples leave the fit.
    RedoSpin,
    /// `u` on the walk: the last strip kept leaves the map, to be walked again. Which one is
    /// read when drawn and when answered: the walk goes on behind the question.
    UndoStrip,
    /// Enter on the setup with another plan while a walk is in progress: its strips leave
    /// the map.
    NewWalk { strips_done: usize },
}

/// Everything the program knows.
pub struct App {
    pub cfg: Config,
    pub step: Step,
    pub help_open: bool,
    /// The question on screen, if any: every key goes to it.
    pub dialog: Option<Dialog>,
    pub should_quit: bool,
    /// Terminal size (columns, rows).
    pub size: (u16, u16),
    pub link: Link,
    pub recorder: Box<dyn Recorder>,
    pub record_error: Option<RecordError>,
    /// Sensor time of the newest sample.
    pub last_t: Option<f64>,
    /// Raw |B| for the sparklines.
    pub raw: Trace,
    pub warmup: WarmupState,
    pub spin: SpinState,
    pub review: Option<ReviewState>,
    /// The calibration in use (accepted, or from the command line).
    pub calibration: Option<Calibration>,
    /// The file the calibration in use is kept in, when it has one (saved on accept, or the
    /// command line's): the setup screen names it.
    pub calibration_path: Option<PathBuf>,
    pub setup: PlanForm,
    pub setup_field: usize,
    pub walk: WalkState,
    pub map: MapState,
    /// A one-line message (what was just saved, why an action was refused).
    pub notice: Option<String>,
    /// What the GNSS receiver said lately (nothing without one).
    pub gnss: super::gnss_view::GnssState,
    /// Work queued for the loop to run off it ([`Event::JobDone`](super::event::Event) brings
    /// the outcome back); the loop drains it after every message.
    pub jobs: Vec<super::event::Job>,
}

impl App {
    pub fn new(mut cfg: Config, recorder: Box<dyn Recorder>) -> App {
        let resume = cfg.resume.take();
        let mut app = App::fresh(cfg, recorder);
        if let Some(r) = resume {
            super::resume::apply(&mut app, r);
        }
        app
    }

    fn fresh(cfg: Config, recorder: Box<dyn Recorder>) -> App {
        let spin = SpinState::new(&cfg.profile, SpinMode::Calibrate);
        let calibration = cfg.calibration.clone();
        let calibration_path = cfg.calibration_path.clone();
        App {
            cfg,
            step: Step::Warmup,
            help_open: false,
            dialog: None,
            should_quit: false,
            size: (80, 24),
            link: Link::default(),
            recorder,
            record_error: None,
            last_t: None,
            raw: Trace::new(0.05, 400),
            warmup: WarmupState::new(),
            spin,
            review: None,
            calibration,
            calibration_path,
            setup: PlanForm::default(),
            setup_field: 0,
            walk: WalkState::new(),
            map: MapState::default(),
            notice: None,
            gnss: Default::default(),
            jobs: Vec::new(),
        }
    }

    /// The profile's warm-up time, s (0 when the profile does not say).
    pub fn warmup_total_s(&self) -> f64 {
        self.cfg.profile.warmup_s.unwrap_or(0.0)
    }

    /// Warm-up time still to go, s of sensor time.
    pub fn warmup_remaining_s(&self) -> f64 {
        let elapsed = match (self.warmup.started_t, self.last_t) {
            (Some(a), Some(b)) => (b - a).max(0.0),
            _ => 0.0,
        };
        (self.warmup_total_s() - elapsed).max(0.0)
    }

    /// Drift of raw |B| over the last minute, nT/min (None until ten seconds are in).
    pub fn drift_nt_per_min(&self) -> Option<f64> {
        if self.warmup.minute.span_s() < 10.0 {
            return None;
        }
        self.warmup.minute.slope_per_s().map(|s| s * 60.0)
    }

    pub fn drift_stable(&self) -> bool {
        self.drift_nt_per_min()
            .is_some_and(|d| d.abs() < STABLE_DRIFT_NT_PER_MIN)
    }

    /// The sample rate to show and plan with: the source's word, else measured, else the profile.
    pub fn rate_hz(&self) -> Option<f64> {
        self.link
            .status
            .rate_hz
            .or(self.link.measured.rate_hz)
            .or(self.cfg.profile.default_rate_hz)
    }

    /// What the screen asks the simulated operator to do.
    pub fn operator_task(&self) -> OperatorTask {
        match self.step {
            Step::Spin => OperatorTask::Spin,
            Step::Walk if self.walk.survey.is_some() && !self.walk_complete() => {
                let form = self.walk.form.as_ref().unwrap_or(&self.setup);
                let plan = form.plan.clone();
                if form.segmentation == SegmentMethod::Markers {
                    // Strips start and end where Space says: the operator waits for it.
                    let p = &self.walk.progress;
                    OperatorTask::WalkMarked {
                        plan,
                        strip: self.walk.walk_from.max(p.strips_done),
                        walking: p.strip_started_t.is_some(),
                    }
                } else {
                    OperatorTask::Walk {
                        plan,
                        first_strip: self.walk.walk_from,
                    }
                }
            }
            _ => OperatorTask::Rest,
        }
    }

    /// True when every strip of the walk's plan is walked (the operator then rests).
    pub fn walk_complete(&self) -> bool {
        let planned = self.walk.form.as_ref().unwrap_or(&self.setup).plan.strips;
        self.walk.survey.is_some() && self.walk.progress.strips_done >= planned
    }

    /// True when the spin screen should suggest finishing.
    pub fn spin_ready(&self) -> bool {
        self.spin.mode == SpinMode::Calibrate
            && self.spin.calibrator.coverage().fraction() >= SUGGEST_COVERAGE
            && self.spin.residual_stable()
    }

    /// The plan's derived figures from `survey::plan::Plan`: samples per metre along a strip
    /// and the expected duration, s (None while the rate is not known).
    pub fn plan_figures(&self) -> (Option<f64>, Option<f64>) {
        let Some(rate) = self.rate_hz() else {
            return (None, None);
        };
        let plan = self.setup.survey_plan(rate);
        (Some(plan.samples_per_m()), plan.expected_duration_s(TURN_S))
    }

    /// Starts the plan's clock at the first strip begun in this run of the walk (strip 1 is
    /// often known only once finished: its start then comes with its end).
    pub(super) fn start_plan_clock(&mut self, change: &StripChange) {
        if self.walk.plan_clock.is_some() {
            return;
        }
        let (strip, t_s) = match *change {
            StripChange::Started { strip, t_s } => (strip, t_s),
            StripChange::Finished {
                strip, start_t_s, ..
            } => (strip, start_t_s),
        };
        if t_s.is_finite() {
            self.walk.plan_clock = Some((t_s, strip.saturating_sub(1)));
        }
    }

    /// Sensor time events are stamped with: the newest sample's.
    pub(super) fn event_t(&self) -> f64 {
        self.last_t.unwrap_or(0.0)
    }

    /// Writes an event to the session; a failure is shown, never fatal.
    pub(super) fn log_event(&mut self, kind: EventKind, detail: &str) {
        let t = self.event_t();
        self.log_event_at(t, kind, detail);
    }

    /// Writes an event at sensor time `t_s` (a strip's start or end, as the tracker timed it).
    pub(super) fn log_event_at(&mut self, t_s: f64, kind: EventKind, detail: &str) {
        if let Err(e) = self.recorder.event(t_s, kind, detail) {
            self.record_error = Some(e);
        }
        tracing::info!(t = t_s, kind = kind.as_str(), detail, "event");
    }

    pub(super) fn go(&mut self, step: Step) {
        if self.step != step {
            tracing::info!(from = ?self.step, to = ?step, "screen");
        }
        self.step = step;
        self.help_open = false;
        self.note_stage();
    }

    /// Notes in the session where it stands, so that a crash on any screen can be resumed.
    pub(super) fn note_stage(&mut self) {
        let stage = Stage {
            step: self.step,
            segmentation: self.walk.form.as_ref().map(|f| f.segmentation),
            // The map looked at mid-walk (strips left) finishes nothing: a surveyor who
            // quits from it for lunch resumes at the next strip.
            finished: self.step == Step::Map && self.walk_complete(),
        };
        self.recorder.stage(&stage);
    }
}
