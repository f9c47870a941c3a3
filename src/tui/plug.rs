//! The real modules plugged into the TUI's ports: the calibration store and, as they land, the
//! simulator, the strip tracker and the session log.

use super::event::{Event, SourceStatus};
use super::ports::{OperatorTask, Recorder, Simulator};
use super::ports::{
    Orientation, PlanForm, Progress, Reading, Segmentation, StripChange, SurveyLive, TargetRow,
};
use super::theme::Theme;
use super::widgets::map::{MapWidget, NEG_RAMP, POS_RAMP, SCALE};
use crate::calib::Calibration;
use crate::io::session::{EventKind, Session, SessionMeta};
use crate::io::source::{SourceEvent, SourceHandle, SourceOptions, SourceSpec};
use crate::io::store::DataDir;
use crate::profile::SensorProfile;
use crate::sample::{Marker, Sample};
use crate::sim::live::{Activity, LiveConfig, LiveSim};
use crate::sim::motion::Walker;
use crate::survey::grid::{Grid, grid_points};
use crate::survey::live::{StripEvent, StripTracker};
use crate::survey::pipeline::MapOptions;
use crate::survey::plan::Plan;
use crate::survey::segment::{HeadingRule, SegmentMethod};
use crate::survey::targets::{Target, find_targets};
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::widgets::Widget;
use std::path::{Path, PathBuf};

/// Saves an accepted calibration in the profiles store (`calibrations/SERIAL/STAMP.toml`),
/// atomically and never over an earlier one: every calibration is kept, the newest is used.
pub fn save_calibration(data_dir: &Path, cal: &Calibration) -> Result<PathBuf, String> {
    crate::io::store::save_calibration(&DataDir::at(data_dir), cal).map_err(|e| e.to_string())
}

/// The simulator with its operator (`sim::live::LiveSim`), for `--source sim`.
pub struct SimOperator {
    sim: LiveSim,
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
            OperatorTask::Walk(plan) => Activity::Walk(self.walker(plan)),
        };
        self.sim.set_activity(activity);
    }
    fn advance_to(&mut self, t_s: f64, out: &mut Vec<Sample>) {
        self.sim.advance_to(t_s, out);
    }
    fn rate_hz(&self) -> f64 {
        self.sim.rate_hz()
    }
}

/// The simulator with its operator, for `--source sim`.
pub fn make_simulator(profile: &SensorProfile, seed: u64) -> Box<dyn Simulator> {
    Box::new(SimOperator::new(profile, seed))
}

/// The session log on `io::session::Session`.
pub struct SessionRecorder {
    session: Option<Session>,
    dir: PathBuf,
    written: u64,
}

impl SessionRecorder {
    fn live(&mut self) -> Result<&mut Session, String> {
        self.session
            .as_mut()
            .ok_or_else(|| format!("session {} is closed", self.dir.display()))
    }
}

impl Recorder for SessionRecorder {
    fn append(&mut self, samples: &[Sample]) -> Result<(), String> {
        self.live()?.append(samples).map_err(|e| e.to_string())?;
        self.written += samples.len() as u64;
        Ok(())
    }
    fn event(&mut self, t_s: f64, kind: &str, detail: &str) -> Result<(), String> {
        let (k, detail) = match EventKind::from_name(kind) {
            Some(k) => (k, detail.to_string()),
            None => (EventKind::Note, format!("{kind}: {detail}")),
        };
        self.live()?
            .event(t_s, k, &detail)
            .map_err(|e| e.to_string())
    }
    fn flush(&mut self) -> Result<(), String> {
        self.live()?.flush().map_err(|e| e.to_string())
    }
    fn describe(&mut self, calibration: Option<&str>, plan: Option<toml::Table>) {
        if let Some(s) = self.session.as_mut() {
            if let Some(c) = calibration {
                s.meta_mut().calibration = Some(c.to_string());
            }
            if plan.is_some() {
                s.meta_mut().plan = plan;
            }
            if let Err(e) = s.save_meta() {
                tracing::warn!(%e, "session.toml");
            }
        }
    }
    fn close(&mut self) -> Result<(), String> {
        match self.session.take() {
            Some(s) => s.close().map(|_| ()).map_err(|e| e.to_string()),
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

/// Opens a new session under `data_dir/sessions/` for this sensor and source.
pub fn open_session(
    data_dir: &Path,
    sensor: &str,
    profile: &SensorProfile,
    serial: &str,
    source: &str,
    calibration: Option<&Path>,
) -> Result<Box<dyn Recorder>, String> {
    let created = crate::io::clock::utc_now_rfc3339();
    let dir = DataDir::at(data_dir).new_session_dir(&created);
    let meta = SessionMeta {
        created_utc: created,
        sensor: sensor.to_string(),
        sensor_model: profile.model.clone(),
        sensor_serial: serial.to_string(),
        calibration: calibration.map(|p| p.display().to_string()),
        source: source.to_string(),
        rate_hz: profile.default_rate_hz,
        ..SessionMeta::default()
    };
    let session = Session::create(&dir, meta).map_err(|e| e.to_string())?;
    Ok(Box::new(SessionRecorder {
        session: Some(session),
        dir,
        written: 0,
    }))
}

/// An outside source (serial, tcp, file, stdin) on `io::source`.
pub fn spawn_source(
    spec: &str,
    profile: &SensorProfile,
) -> Result<(tokio::sync::mpsc::Receiver<SourceEvent>, SourceHandle), String> {
    let spec = SourceSpec::parse(spec).map_err(|e| e.to_string())?;
    crate::io::source::spawn_source(spec, profile, SourceOptions::default())
        .map_err(|e| e.to_string())
}

/// An io source event as the app's event.
pub fn source_event(e: SourceEvent) -> Event {
    match e {
        SourceEvent::Samples(s) => Event::Samples(s),
        SourceEvent::Status(st) => Event::Status(SourceStatus {
            rate_hz: (st.rate_hz > 0.0).then_some(st.rate_hz),
            parse_errors: st.parse_errors(),
            drops: st.dropped,
            saturated: st.saturated,
        }),
        SourceEvent::Lost(why) => Event::SourceLost(why),
        SourceEvent::Back => Event::SourceBack,
        SourceEvent::Ended => Event::SourceEnded,
    }
}

/// The survey plan of the setup form (checked by `survey::plan::Plan::validate`).
pub fn survey_plan(form: &PlanForm, rate_hz: f64) -> Plan {
    form.survey_plan(rate_hz)
}

/// Shortest scan spell taken as a strip, s (the survey module's default is 1 s; turning the
/// sensor from rest to idle at the start of a walk can pass through scan for longer than that).
pub const MIN_STRIP_S: f64 = 3.0;

/// The live survey on `survey::live::StripTracker`: strips are found and levelled as they are
/// walked; the map is re-gridded (and targets picked) only when a strip is finished or undone.
pub struct LiveSurvey {
    tracker: StripTracker,
    options: MapOptions,
    /// Tracker strip indices the operator undid (walked again).
    undone: Vec<usize>,
    strip_started_t: Option<f64>,
    /// Strips (tracker's count, undone count) the current grid was made from.
    gridded: Option<(usize, usize)>,
    grid: Option<Grid>,
    targets: Vec<Target>,
    rows: Vec<TargetRow>,
    markers_open: bool,
}

impl LiveSurvey {
    pub fn new(form: &PlanForm, cal: &Calibration, rate_hz: f64) -> Result<LiveSurvey, String> {
        let plan = survey_plan(form, rate_hz);
        plan.validate().map_err(|e| e.to_string())?;
        // A strip is a walk of the planned length: a scan-like spell of a few seconds (the
        // sensor passing through the scan orientation while being turned) is not one.
        let heading = HeadingRule {
            min_strip_s: MIN_STRIP_S.min(0.5 * form.length_m() / form.plan.speed_m_s),
            ..HeadingRule::default()
        };
        let options = MapOptions {
            plan,
            heading,
            segment: match form.segmentation {
                Segmentation::Heading => SegmentMethod::Heading,
                Segmentation::Markers => SegmentMethod::Markers,
                Segmentation::Both => SegmentMethod::Both,
            },
            ..MapOptions::default()
        };
        Ok(LiveSurvey {
            tracker: StripTracker::new(options.clone(), cal.correction()),
            options,
            undone: Vec::new(),
            strip_started_t: None,
            gridded: None,
            grid: None,
            targets: Vec::new(),
            rows: Vec::new(),
            markers_open: false,
        })
    }

    /// Walk-order index a tracker strip takes once the undone strips before it are removed.
    fn plan_index(&self, tracker_index: usize) -> usize {
        tracker_index - self.undone.iter().filter(|&&u| u < tracker_index).count()
    }

    /// The kept strips' points, each strip placed where its walk-order index puts it. A strip
    /// walked again after an undo was positioned by the tracker as the next strip; it is moved
    /// to its plan position (and mirrored along y if that strip runs the other way).
    fn points(&self) -> Vec<(f64, f64, f64)> {
        let plan = &self.options.plan;
        let mut out = Vec::new();
        for (m, strip) in self.tracker.strips().iter().enumerate() {
            if self.undone.contains(&m) {
                continue;
            }
            let p = self.plan_index(m);
            let g = strip.report.geometry;
            let x = if p == m { g.x_m } else { plan.strip_x_m(p) };
            let mirror = p != m && plan.strip_goes_up(p) != g.goes_up;
            for b in &strip.bins {
                let y = if mirror {
                    g.y_start_m + g.y_end_m - b.y_m
                } else {
                    b.y_m
                };
                out.push((x, y, b.value_nt));
            }
        }
        out
    }

    /// The tracker's events in walk order (undone strips do not count).
    fn changes(&mut self, events: Vec<StripEvent>) -> Vec<StripChange> {
        events
            .into_iter()
            .map(|ev| match ev {
                StripEvent::Started { index, t } => {
                    self.strip_started_t = Some(t);
                    StripChange::Started {
                        strip: self.plan_index(index) + 1,
                        t_s: t,
                    }
                }
                StripEvent::Finished { index, t_end } => {
                    self.strip_started_t = None;
                    StripChange::Finished {
                        strip: self.plan_index(index) + 1,
                        t_s: t_end,
                    }
                }
            })
            .collect()
    }

    fn regrid(&mut self) {
        let pts = self.points();
        if pts.is_empty() {
            self.grid = None;
            self.targets.clear();
            self.rows.clear();
            return;
        }
        let xs: Vec<f64> = pts.iter().map(|p| p.0).collect();
        let ys: Vec<f64> = pts.iter().map(|p| p.1).collect();
        let vs: Vec<f64> = pts.iter().map(|p| p.2).collect();
        match grid_points(&xs, &ys, &vs, &self.options.grid_options()) {
            Ok(grid) => {
                self.targets = find_targets(&grid, &pts, &self.options.targets).targets;
                self.rows = self
                    .targets
                    .iter()
                    .map(|t| TargetRow {
                        x_m: t.x_m,
                        y_m: t.y_m,
                        amplitude_nt: t.amplitude_nt,
                        depth_m: t.depth_m.is_finite().then_some(t.depth_m),
                    })
                    .collect();
                self.grid = Some(grid);
            }
            Err(e) => {
                // One strip cannot be triangulated: no map yet, and that is no error.
                tracing::debug!(%e, "no grid yet");
                self.grid = None;
            }
        }
    }
}

impl SurveyLive for LiveSurvey {
    fn push(&mut self, batch: &[Sample]) -> Vec<StripChange> {
        let events = self.tracker.push(batch);
        self.changes(events)
    }

    fn mark(&mut self, t_s: f64) -> Vec<StripChange> {
        if self.options.segment != SegmentMethod::Markers {
            return Vec::new();
        }
        let label = if self.markers_open {
            "strip_end"
        } else {
            "strip_start"
        };
        self.markers_open = !self.markers_open;
        let marker = Marker {
            t: t_s,
            index: self.tracker.samples_seen(),
            label: label.into(),
        };
        let events = self.tracker.push_marker(&marker);
        self.changes(events)
    }

    fn undo_last_strip(&mut self) -> bool {
        let kept = (0..self.tracker.strips().len())
            .rev()
            .find(|m| !self.undone.contains(m));
        match kept {
            Some(m) => {
                self.undone.push(m);
                true
            }
            None => false,
        }
    }

    fn progress(&self) -> Progress {
        let finished = self.tracker.strips().len();
        let done = finished - self.undone.len();
        let orientation = if self.tracker.walking().is_some() {
            Orientation::Scan
        } else if finished > 0 {
            Orientation::Idle
        } else {
            Orientation::Unknown
        };
        Progress {
            strips_done: done,
            orientation,
            strip_started_t: self.tracker.walking().and(self.strip_started_t),
        }
    }

    fn refresh_map(&mut self) {
        let now = (self.tracker.strips().len(), self.undone.len());
        if self.gridded != Some(now) {
            self.regrid();
            self.gridded = Some(now);
        }
    }

    fn targets(&self) -> &[TargetRow] {
        &self.rows
    }

    fn grid_size(&self) -> Option<(usize, usize)> {
        self.grid.as_ref().map(|g| (g.nx, g.ny))
    }

    fn reading(&self, col: usize, row: usize) -> Option<Reading> {
        let g = self.grid.as_ref()?;
        if col >= g.nx || row >= g.ny {
            return None;
        }
        let v = g.get(col, row);
        Some(Reading {
            x_m: g.x_of(col),
            y_m: g.y_of(row),
            value_nt: v.is_finite().then_some(v),
        })
    }

    fn draw_map(&self, area: Rect, buf: &mut Buffer, cursor: Option<(usize, usize)>, theme: Theme) {
        let Some(g) = self.grid.as_ref() else {
            let msg = if self.tracker.strips().is_empty() {
                " The map fills in here strip by strip."
            } else {
                " The map appears once two strips are walked."
            };
            ratatui::text::Line::styled(msg, theme.dim()).render(area, buf);
            return;
        };
        if area.height < 3 {
            return;
        }
        let map_area = Rect::new(
            area.x + 1,
            area.y,
            area.width.saturating_sub(1),
            area.height - 1,
        );
        let widget = MapWidget::new(g)
            .targets(self.targets.iter().map(|t| (t.x_m, t.y_m)))
            .cursor(cursor.map(|(c, r)| (g.x_of(c), g.y_of(r))))
            .colour(theme.color);
        let clip = widget.scale_nt();
        let m_per_col = widget.metres_per_column(map_area.width, map_area.height);
        widget.render(map_area, buf);
        let shown_m = m_per_col * map_area.width as f64;
        let bar_m = crate::io::export::scale_bar_m(shown_m.min(g.nx as f64 * g.cell_m * 2.0));
        let cols = (bar_m / m_per_col).round().max(1.0) as usize;
        let ramp: String = if theme.color {
            " ".repeat(SCALE.len())
        } else {
            let neg: String = NEG_RAMP
                .iter()
                .rev()
                .filter(|c| **c != b' ')
                .map(|c| *c as char)
                .collect();
            let pos: String = POS_RAMP
                .iter()
                .filter(|c| **c != b' ')
                .map(|c| *c as char)
                .collect();
            format!("{neg} {pos}")
        };
        let head = format!(" scale ±{clip:.0} nT  −");
        let legend = format!(
            "{head}{ramp}+   X target   {} {bar_m} m",
            "─".repeat(cols.min(40)),
        );
        let y = area.bottom() - 1;
        buf.set_stringn(area.x, y, &legend, area.width as usize, theme.dim());
        if theme.color {
            // The colour ramp itself, from strong negative to strong positive.
            let x0 = area.x + head.chars().count() as u16;
            for (i, c) in SCALE.iter().enumerate() {
                if let Some(cell) = buf.cell_mut((x0 + i as u16, y)) {
                    cell.set_char('█').set_fg(*c);
                }
            }
        }
    }

    fn export(&self, dir: &Path) -> Result<Vec<PathBuf>, String> {
        let Some(g) = self.grid.as_ref() else {
            return Err("no map yet: walk at least two strips".into());
        };
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let files = [
            ("map.asc", crate::io::export::esri_ascii(g).into_bytes()),
            (
                "targets.csv",
                crate::io::export::targets_csv(&self.targets).into_bytes(),
            ),
            (
                "map.png",
                crate::io::export::map_png(
                    g,
                    &self.targets,
                    &crate::io::export::PngOptions::default(),
                ),
            ),
        ];
        let mut written = Vec::new();
        for (name, bytes) in files {
            let p = dir.join(name);
            crate::io::export::write_file(&p, &bytes).map_err(|e| format!("{e:#}"))?;
            written.push(p);
        }
        Ok(written)
    }
}

/// The live survey on the survey module.
pub fn make_survey(
    plan: &PlanForm,
    cal: &Calibration,
    rate_hz: f64,
) -> Result<Box<dyn SurveyLive>, String> {
    Ok(Box::new(LiveSurvey::new(plan, cal, rate_hz)?))
}
