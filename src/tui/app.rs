//! The app: one owner of all state, changed only by [`update`].
//!
//! Time comes in as `now` (seconds on the loop's monotonic clock); sensor time comes with the
//! samples. Nothing here reads a clock, draws or sleeps, so tests drive it with keys and time.

use super::event::{Event, SourceStatus};
use super::keys::{self, Action};
use super::ports::{
    NoRecorder, OperatorTask, PlanForm, Progress, Recorder, Segmentation, StripChange,
    SurveyFactory, SurveyLive,
};
use super::stats::{RateMeter, Trace};
use super::theme::Theme;
use crate::calib::{
    CalibError, CalibOptions, CalibReport, Calibration, LiveCalibrator, LiveFit, Quality,
};
use crate::profile::SensorProfile;
use crate::sample::Sample;
use crate::survey::plan::Pattern;
use std::path::PathBuf;

/// The workflow's screens, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Step {
    Warmup,
    Spin,
    Review,
    SurveySetup,
    Walk,
    Map,
}

impl Step {
    pub const ALL: [Step; 6] = [
        Step::Warmup,
        Step::Spin,
        Step::Review,
        Step::SurveySetup,
        Step::Walk,
        Step::Map,
    ];

    pub fn title(&self) -> &'static str {
        match self {
            Step::Warmup => "Warm-up",
            Step::Spin => "Spin",
            Step::Review => "Review",
            Step::SurveySetup => "Survey setup",
            Step::Walk => "Walk",
            Step::Map => "Map",
        }
    }
}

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
    /// Where an accepted calibration is saved, and under which serial.
    pub sensor_serial: String,
    pub theme: Theme,
    /// Unix time at `now = 0`, s: stamps calibration profiles.
    pub start_unix_s: f64,
    pub survey_factory: SurveyFactory,
    /// Saves an accepted calibration; returns where it went.
    pub save_calibration: fn(&std::path::Path, &Calibration) -> Result<PathBuf, String>,
}

impl Config {
    /// A configuration for the given profile with no session and no survey module plugged in.
    pub fn new(profile: SensorProfile, data_dir: PathBuf) -> Config {
        Config {
            profile,
            source_name: "sim".into(),
            is_sim: true,
            data_dir,
            calibration: None,
            sensor_serial: String::new(),
            theme: Theme::COLOR,
            start_unix_s: 0.0,
            survey_factory: super::plug::make_survey,
            save_calibration: super::plug::save_calibration,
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
    pub ended: bool,
    pub samples_total: u64,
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
    fn new() -> Self {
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
}

impl SpinState {
    fn new(profile: &SensorProfile, mode: SpinMode) -> Self {
        SpinState {
            mode,
            calibrator: LiveCalibrator::new(CalibOptions::for_profile(profile)),
            spins: 1,
            started_t: None,
            last_fit: None,
            residuals: Vec::new(),
            last_fit_at: None,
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
    pub saved: Option<Result<PathBuf, String>>,
}

/// The setup form's fields, in screen order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    Strips,
    Spacing,
    Length,
    Pace,
    Pattern,
    Segmentation,
}

impl Field {
    pub const ALL: [Field; 6] = [
        Field::Strips,
        Field::Spacing,
        Field::Length,
        Field::Pace,
        Field::Pattern,
        Field::Segmentation,
    ];
}

pub struct WalkState {
    pub survey: Option<Box<dyn SurveyLive>>,
    pub error: Option<String>,
    pub started_t: Option<f64>,
    /// Corrected |B| for the sparkline.
    pub corrected: Trace,
    pub marks: u32,
    pub last_regrid_at: Option<f64>,
    pub progress: Progress,
}

impl WalkState {
    fn new() -> Self {
        WalkState {
            survey: None,
            error: None,
            started_t: None,
            corrected: Trace::new(0.05, 400),
            marks: 0,
            last_regrid_at: None,
            progress: Progress {
                strips_done: 0,
                orientation: super::ports::Orientation::Unknown,
                strip_started_t: None,
            },
        }
    }
}

#[derive(Default)]
pub struct MapState {
    pub cursor: (usize, usize),
    pub target_index: Option<usize>,
    pub exported: Option<Result<Vec<PathBuf>, String>>,
}

/// Everything the program knows.
pub struct App {
    pub cfg: Config,
    pub step: Step,
    pub help_open: bool,
    pub confirm_quit: bool,
    pub should_quit: bool,
    /// Terminal size (columns, rows).
    pub size: (u16, u16),
    pub link: Link,
    pub recorder: Box<dyn Recorder>,
    pub record_error: Option<String>,
    /// Sensor time of the newest sample.
    pub last_t: Option<f64>,
    /// Raw |B| for the sparklines.
    pub raw: Trace,
    pub warmup: WarmupState,
    pub spin: SpinState,
    pub review: Option<ReviewState>,
    /// The calibration in use (accepted, or from the command line).
    pub calibration: Option<Calibration>,
    pub setup: PlanForm,
    pub setup_field: usize,
    pub walk: WalkState,
    pub map: MapState,
    /// A one-line message (what was just saved, why an action was refused).
    pub notice: Option<String>,
}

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

impl App {
    pub fn new(cfg: Config, recorder: Box<dyn Recorder>) -> App {
        let spin = SpinState::new(&cfg.profile, SpinMode::Calibrate);
        let calibration = cfg.calibration.clone();
        App {
            cfg,
            step: Step::Warmup,
            help_open: false,
            confirm_quit: false,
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
            setup: PlanForm::default(),
            setup_field: 0,
            walk: WalkState::new(),
            map: MapState::default(),
            notice: None,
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
            Step::Walk if self.walk.survey.is_some() => OperatorTask::Walk(self.setup.plan.clone()),
            _ => OperatorTask::Rest,
        }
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

    fn event_t(&self) -> f64 {
        self.last_t.unwrap_or(0.0)
    }

    /// Writes an event to the session; a failure is shown, never fatal.
    fn log_event(&mut self, kind: &str, detail: &str) {
        let t = self.event_t();
        if let Err(e) = self.recorder.event(t, kind, detail) {
            self.record_error = Some(e);
        }
        tracing::info!(t, kind, detail, "event");
    }

    fn go(&mut self, step: Step) {
        if self.step != step {
            tracing::info!(from = ?self.step, to = ?step, "screen");
        }
        self.step = step;
        self.help_open = false;
    }
}

/// Applies one message; returns the follow-up message, if any.
pub fn update(app: &mut App, msg: Msg, now: f64) -> Option<Msg> {
    match msg {
        Msg::Event(e) => on_event(app, e, now),
        Msg::Act(a) => on_action(app, a, now),
        Msg::Shutdown(why) => {
            app.log_event("note", &format!("quit ({why})"));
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
            on_samples(app, &batch);
            None
        }
        Event::Status(s) => {
            app.link.status = s;
            None
        }
        Event::SourceLost(why) => {
            app.log_event("source-lost", &why);
            app.link.lost = Some((why, now));
            None
        }
        Event::SourceBack => {
            if app.link.lost.take().is_some() {
                app.log_event("source-back", "");
            }
            None
        }
        Event::SourceEnded => {
            app.link.ended = true;
            app.log_event("note", "source ended");
            None
        }
        Event::Key(k) => {
            if keys::is_interrupt(&k) {
                return Some(Msg::Shutdown("ctrl-c"));
            }
            if app.confirm_quit {
                app.confirm_quit = false;
                if matches!(k.code, crossterm::event::KeyCode::Char('y' | 'Y')) {
                    return Some(Msg::Shutdown("quit"));
                }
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
            on_tick(app, now);
            None
        }
        Event::Resize(w, h) => {
            app.size = (w, h);
            None
        }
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
            app.spin.calibrator.push(batch);
        }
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

/// strip-start and strip-end events, at the times the tracker found them.
fn log_strip_changes(app: &mut App, changes: &[StripChange]) {
    for c in changes {
        let (kind, strip, t) = match *c {
            StripChange::Started { strip, t_s } => ("strip-start", strip, t_s),
            StripChange::Finished { strip, t_s } => ("strip-end", strip, t_s),
        };
        if let Err(e) = app.recorder.event(t, kind, &strip.to_string()) {
            app.record_error = Some(e);
        }
    }
}

fn on_tick(app: &mut App, now: f64) {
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
            app.confirm_quit = true;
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
                app.log_event("warm-up", "done");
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
            app.log_event("warm-up", &format!("skipped {detail}"));
            leave_warmup(app);
        }
        _ => {}
    }
}

fn start_spin(app: &mut App, mode: SpinMode) {
    app.spin = SpinState::new(&app.cfg.profile, mode);
    let detail = match mode {
        SpinMode::Calibrate => "1",
        SpinMode::Validate => "validation",
    };
    app.log_event("spin-start", detail);
    app.go(Step::Spin);
}

fn spin_action(app: &mut App, action: Action) {
    match (action, app.spin.mode) {
        (Action::Main, SpinMode::Calibrate) => {
            let spins = app.spin.spins.to_string();
            app.log_event("spin-stop", &spins);
            let result = app.spin.calibrator.finish();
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
        (Action::Main, SpinMode::Validate) => {
            app.log_event("spin-stop", "validation");
            let q = validate(app);
            if let Some(r) = app.review.as_mut() {
                r.validation = Some(q);
            }
            app.go(Step::Review);
        }
        (Action::AnotherSpin, SpinMode::Calibrate) => {
            app.spin.spins += 1;
            let n = app.spin.spins.to_string();
            app.log_event("spin-start", &n);
            app.notice = Some(format!(
                "Spin {n}: its data are united with the earlier spins"
            ));
        }
        (Action::Redo, _) => {
            let mode = app.spin.mode;
            app.log_event("note", "spin thrown away (redo)");
            start_spin(app, mode);
        }
        (Action::Back, SpinMode::Validate) => app.go(Step::Review),
        (Action::Back, SpinMode::Calibrate) => {
            if app.review.is_some() {
                app.go(Step::Review);
            } else {
                app.go(Step::Warmup);
            }
        }
        _ => {}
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
            let created =
                crate::io::clock::format_rfc3339((app.cfg.start_unix_s + now).floor() as i64);
            let cal = report.to_calibration(&app.cfg.profile, &app.cfg.sensor_serial, &created);
            let saved = (app.cfg.save_calibration)(&app.cfg.data_dir, &cal);
            let detail = match &saved {
                Ok(p) => p.display().to_string(),
                Err(e) => format!("not saved: {e}"),
            };
            review.saved = Some(saved.clone());
            app.log_event("calibration-accepted", &detail);
            if let Ok(p) = &saved {
                app.recorder.describe(Some(&p.display().to_string()), None);
            }
            match saved {
                Ok(p) => {
                    app.calibration = Some(cal);
                    // The spin's samples (a minute at 3 kHz is 5 MB) are in the session; free them.
                    app.spin = SpinState::new(&app.cfg.profile, SpinMode::Calibrate);
                    app.notice = Some(format!("Calibration saved to {}", p.display()));
                    app.go(Step::SurveySetup);
                }
                Err(e) => app.notice = Some(format!("Could not save the calibration: {e}")),
            }
        }
        Action::Redo => start_spin(app, SpinMode::Calibrate),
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

fn setup_action(app: &mut App, action: Action) {
    let n = Field::ALL.len();
    match action {
        Action::Up => app.setup_field = (app.setup_field + n - 1) % n,
        Action::Down => app.setup_field = (app.setup_field + 1) % n,
        Action::Left => adjust(&mut app.setup, Field::ALL[app.setup_field], -1),
        Action::Right => adjust(&mut app.setup, Field::ALL[app.setup_field], 1),
        Action::Main => start_walk(app),
        Action::Back => {
            if app.review.is_some() {
                app.go(Step::Review);
            } else {
                app.go(Step::Warmup);
            }
        }
        _ => {}
    }
}

/// One step of a setup field, kept in a sensible range.
fn adjust(form: &mut PlanForm, field: Field, dir: i32) {
    let d = dir as f64;
    let length_m = form.length_m();
    let p = &mut form.plan;
    match field {
        Field::Strips => {
            p.strips = (p.strips as i64 + dir as i64).clamp(1, 500) as usize;
        }
        Field::Spacing => p.spacing_m = (p.spacing_m + 0.25 * d).clamp(0.25, 10.0),
        Field::Length => p.length_m = Some((length_m + 1.0 * d).clamp(1.0, 500.0)),
        Field::Pace => p.speed_m_s = ((p.speed_m_s + 0.1 * d) * 10.0).round() / 10.0,
        Field::Pattern => {
            p.pattern = match p.pattern {
                Pattern::ZigZag => Pattern::Parallel,
                Pattern::Parallel => Pattern::ZigZag,
            }
        }
        Field::Segmentation => {
            let all = [
                Segmentation::Heading,
                Segmentation::Markers,
                Segmentation::Both,
            ];
            let i = all
                .iter()
                .position(|s| *s == form.segmentation)
                .unwrap_or(0);
            form.segmentation = all[(i as i32 + dir).rem_euclid(3) as usize];
        }
    }
    form.plan.speed_m_s = form.plan.speed_m_s.clamp(0.1, 3.0);
}

fn start_walk(app: &mut App) {
    let Some(cal) = app.calibration.as_ref() else {
        app.notice = Some("No calibration yet: spin first (Esc)".into());
        return;
    };
    let rate = app.rate_hz().unwrap_or(0.0);
    let made = (app.cfg.survey_factory)(&app.setup, cal, rate);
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
            app.log_event("note", &format!("survey start {plan}"));
            let table = toml::Table::try_from(app.setup.survey_plan(rate)).ok();
            app.recorder.describe(None, table);
        }
        Err(e) => app.walk.error = Some(e),
    }
    app.map = MapState::default();
    app.go(Step::Walk);
}

fn walk_action(app: &mut App, action: Action, now: f64) {
    match action {
        Action::Mark => {
            let t = app.event_t();
            app.walk.marks += 1;
            if let Some(s) = app.walk.survey.as_mut() {
                let changes = s.mark(t);
                app.walk.progress = s.progress();
                log_strip_changes(app, &changes);
            }
            let n = app.walk.marks.to_string();
            app.log_event("marker", &n);
            app.notice = Some(format!("Mark {n} at t = {t:.1} s"));
        }
        Action::UndoStrip => {
            let undone = app
                .walk
                .survey
                .as_mut()
                .map(|s| s.undo_last_strip())
                .unwrap_or(false);
            if undone {
                let done = app.walk.survey.as_ref().map(|s| s.progress());
                if let Some(p) = done {
                    app.walk.progress = p;
                }
                let n = (app.walk.progress.strips_done + 1).to_string();
                app.log_event("note", &format!("strip {n} undone"));
                app.notice = Some(format!("Last strip undone: walk strip {n} again"));
            } else {
                app.notice = Some("No strip to undo yet".into());
            }
        }
        Action::Main => {
            if let Some(s) = app.walk.survey.as_mut() {
                s.refresh_map();
                app.walk.last_regrid_at = Some(now);
                let done = app.walk.progress.strips_done.to_string();
                app.log_event("note", &format!("survey end, {done} strips"));
                app.map.target_index = None;
                app.go(Step::Map);
                // Start with the cursor on the strongest target.
                map_action(app, Action::NextTarget);
            } else {
                app.notice = Some("Nothing to map".into());
            }
        }
        Action::Back => app.go(Step::SurveySetup),
        _ => {}
    }
}

fn map_action(app: &mut App, action: Action) {
    let size = app.walk.survey.as_ref().and_then(|s| s.grid_size());
    let (c, r) = app.map.cursor;
    match (action, size) {
        (Action::Up, Some((_, rows))) => app.map.cursor.1 = (r + 1).min(rows.saturating_sub(1)),
        (Action::Down, Some(_)) => app.map.cursor.1 = r.saturating_sub(1),
        (Action::Left, Some(_)) => app.map.cursor.0 = c.saturating_sub(1),
        (Action::Right, Some((cols, _))) => app.map.cursor.0 = (c + 1).min(cols.saturating_sub(1)),
        (Action::NextTarget, Some((cols, rows))) => {
            let Some(survey) = app.walk.survey.as_ref() else {
                return;
            };
            let targets = survey.targets();
            if targets.is_empty() {
                return;
            }
            let i = app.map.target_index.map_or(0, |i| (i + 1) % targets.len());
            app.map.target_index = Some(i);
            app.map.cursor = nearest_cell(survey.as_ref(), &targets[i], cols, rows);
        }
        (Action::Main, _) => {
            let dir = app
                .recorder
                .path()
                .map(|p| p.to_path_buf())
                .unwrap_or_else(|| app.cfg.data_dir.clone());
            let result = match app.walk.survey.as_ref() {
                Some(s) => s.export(&dir),
                None => Err("nothing to export".into()),
            };
            let detail = match &result {
                Ok(files) => files
                    .iter()
                    .map(|f| f.display().to_string())
                    .collect::<Vec<_>>()
                    .join(" "),
                Err(e) => e.clone(),
            };
            app.log_event("note", &format!("export {detail}"));
            app.map.exported = Some(result);
        }
        (Action::Back, _) => app.go(Step::Walk),
        _ => {}
    }
}

/// The grid cell whose centre is nearest a target.
fn nearest_cell(
    survey: &dyn SurveyLive,
    t: &super::ports::TargetRow,
    cols: usize,
    rows: usize,
) -> (usize, usize) {
    let mut best = (0, 0);
    let mut best_d = f64::INFINITY;
    for r in 0..rows {
        for c in 0..cols {
            if let Some(rd) = survey.reading(c, r) {
                let d = (rd.x_m - t.x_m).powi(2) + (rd.y_m - t.y_m).powi(2);
                if d < best_d {
                    best_d = d;
                    best = (c, r);
                }
            }
        }
    }
    best
}

/// An app with no session, for the tests of this module and the snapshot tests.
pub fn app_for_tests(profile: SensorProfile) -> App {
    App::new(
        Config::new(profile, std::env::temp_dir()),
        Box::new(NoRecorder),
    )
}
