//! The live survey plugged into the TUI's survey port: `survey::live::StripTracker` finds,
//! levels and numbers the strips as they are walked, `survey::live_map` keeps the map a strip at
//! a time, and an export writes the session's map bundle.

use super::ports::{
    Cause, CutShort, ExportError, ExportJob, GnssJob, GnssMap, GnssPlaced, LiveMap, MapBuilt,
    MapJob, MapWork, Orientation, PlanForm, Progress, Reading, StripChange, SurveyLive,
    SurveyStartError, TargetRow,
};
use crate::calib::Calibration;
use crate::io::export::{MapBundle, session_bundle_files, write_map_bundle};
use crate::sample::{Marker, Sample};
use crate::survey::live::{StripEvent, StripTracker};
use crate::survey::pipeline::MapOptions;
use crate::survey::segment::{HeadingRule, SegmentMethod};
use crate::survey::targets::Target;
use std::path::{Path, PathBuf};
use std::sync::Arc;

mod gnss;

/// A module's error as the cause a port carries.
fn cause(e: impl std::error::Error + Send + Sync + 'static) -> Cause {
    Arc::new(e)
}

/// Shortest scan spell taken as a strip, s (the survey module's default is 1 s; turning the
/// sensor from rest to idle at the start of a walk can pass through scan for longer than that).
pub const MIN_STRIP_S: f64 = 3.0;

/// The live survey on `survey::live::StripTracker`: strips are found, levelled and (after an
/// undo) renumbered by the tracker as they are walked; the map is re-gridded through
/// `survey::pipeline` (and targets picked) only when a strip is finished or undone.
pub struct LiveSurvey {
    tracker: StripTracker,
    options: MapOptions,
    strip_started_t: Option<f64>,
    /// The tracker's strip counts (finished, undone) the current grid was made from.
    gridded: Option<(usize, usize)>,
    /// The map, updated a strip at a time (`survey::live_map`).
    live_map: crate::survey::live_map::LiveMap,
    rows: Vec<TargetRow>,
    /// The holes along the strips on the map so far, one line each (see `holes_of`).
    holes: Vec<String>,
    /// What the map screen says to heed: the holes, and a strip count beyond the plan.
    heed: Vec<String>,
    markers_open: bool,
    /// The map placed by the session's positions, as `fluxmap map SESSION` places it (shown on
    /// the map screen; the walk screen keeps the plan's frame), and its targets' rows.
    gnss: Option<(GnssMap, Vec<TargetRow>)>,
    /// Why the map could not be placed by the session's positions, when it could not.
    gnss_refused: Option<String>,
    /// The tracker's strip counts the placement (or its refusal) was made from.
    gnss_counts: Option<(usize, usize)>,
}

impl LiveSurvey {
    pub fn new(
        form: &PlanForm,
        cal: &Calibration,
        rate_hz: f64,
    ) -> Result<LiveSurvey, SurveyStartError> {
        let plan = form.survey_plan(rate_hz);
        plan.validate()?;
        // A strip is a walk of the planned length: a scan-like spell of a few seconds (the
        // sensor passing through the scan orientation while being turned) is not one.
        let heading = HeadingRule {
            min_strip_s: MIN_STRIP_S.min(0.5 * form.length_m() / form.plan.speed_m_s),
            ..HeadingRule::default()
        };
        let options = MapOptions {
            plan,
            heading,
            segment: form.segmentation,
            ..MapOptions::default()
        };
        Ok(LiveSurvey {
            tracker: StripTracker::new(options.clone(), cal.correction()),
            options: options.clone(),
            strip_started_t: None,
            gridded: None,
            live_map: crate::survey::live_map::LiveMap::new(options),
            rows: Vec::new(),
            holes: Vec::new(),
            heed: Vec::new(),
            markers_open: false,
            gnss: None,
            gnss_refused: None,
            gnss_counts: None,
        })
    }

    /// The tracker's events in walk order (undone strips do not count).
    fn changes(&mut self, events: Vec<StripEvent>) -> Vec<StripChange> {
        events
            .into_iter()
            .map(|ev| match ev {
                StripEvent::Started { index, t } => {
                    self.strip_started_t = Some(t);
                    StripChange::Started {
                        strip: self.tracker.walk_index(index) + 1,
                        t_s: t,
                    }
                }
                StripEvent::Finished { index, t_end } => {
                    self.strip_started_t = None;
                    let report = self.tracker.strips().get(index).map(|p| &p.report);
                    let start_t_s = report.map_or(t_end, |r| r.t_start);
                    StripChange::Finished {
                        strip: self.tracker.walk_index(index) + 1,
                        t_s: t_end,
                        start_t_s,
                        cut_short: report.and_then(|r| self.cut_short(r)),
                        still_s: self.tracker.still_s(index),
                    }
                }
            })
            .collect()
    }

    /// Brings the map up to the tracker's strips `now` (finished, undone): the strips finished
    /// since are added one by one (each touching only its neighbourhood); an undo renumbers the
    /// strips after it, so the map is built again.
    fn regrid(&mut self, now: (usize, usize)) {
        match self.gridded {
            Some((done, undone)) if undone == now.1 && done <= now.0 => {
                for m in done..now.0 {
                    let points = self.tracker.kept_strip_points(m);
                    if !points.is_empty() {
                        self.holes.extend(self.said_of(m, &points));
                        self.live_map.add_strip(self.tracker.walk_index(m), points);
                    }
                }
            }
            _ => {
                // An undo renumbers the strips after it: what is said of them is said again.
                self.holes = (0..now.0)
                    .flat_map(|m| self.said_of(m, &self.tracker.kept_strip_points(m)))
                    .collect();
                self.live_map.rebuild(&self.tracker.kept_points());
            }
        }
        self.rows = self.live_map.targets().iter().map(target_row).collect();
        self.heed = self.holes.clone();
        let (kept, planned) = (self.tracker.strips_kept(), self.options.plan.strips);
        if planned > 0 && kept > planned {
            self.heed.push(format!(
                "{kept} strips walked, the plan has {planned}: a turn or a pause may have been \
                 taken for a strip (u undoes the last)"
            ));
        }
    }

    /// What the map says of kept tracker strip `m` (its `points`): a hole along it wider than
    /// the line spacing (the sensor lost while walking), and a strip cut short, each as `map`
    /// says it, not left to the eye. Found once, as the strip goes on the map: the cost does
    /// not grow with the strips walked before it.
    fn said_of(&self, m: usize, points: &[crate::survey::pipeline::SurveyPoint]) -> Vec<String> {
        use crate::survey::map_warnings::{hole_warning, holes_along};
        let widest_gap_m = self.options.plan.spacing_m.max(2.0 * self.options.bin());
        let ys: Vec<f64> = points.iter().map(|p| p.y_m).collect();
        let strip = self.tracker.walk_index(m) + 1;
        let mut said: Vec<String> = holes_along(&ys, widest_gap_m)
            .into_iter()
            .map(|(from, to)| hole_warning(strip, from, to))
            .collect();
        let short = self
            .tracker
            .strips()
            .get(m)
            .and_then(|p| self.cut_short(&p.report));
        let still_s = self.tracker.still_s(m);
        if still_s > 0.0 && !points.is_empty() {
            said.push(format!(
                "strip {strip}: the {still_s:.1} s the source was lost are not counted as \
                 walked (the screen said keep still); if you walked on, u undoes the last strip"
            ));
        }
        if let (Some(short), false) = (short, points.is_empty()) {
            said.push(format!(
                "strip {strip} is cut short ({:.1} m walked of {:.1} m planned): positioned by \
                 pace from its start; a stretch after a resume or a pause? u undoes the last strip",
                short.walked_m, short.planned_m
            ));
        }
        said
    }

    /// The walked and planned lengths of a strip cut short (under
    /// `survey::position::CUT_SHORT_FRACTION` of the plan's length: positioned by pace from
    /// its start, not stretched between the ends). Seen after a resume: the rest of the strip
    /// the kill interrupted, walked on to its end, was taken for the whole strip, silently.
    fn cut_short(&self, r: &crate::survey::pipeline::StripReport) -> Option<CutShort> {
        let planned_m = self.options.plan.length_m?;
        r.geometry.cut_short.then_some(CutShort {
            walked_m: r.walked_m,
            planned_m,
        })
    }
}

impl LiveSurvey {
    /// The grid shown: the one placed by GNSS when there is one, else the walk's.
    fn shown_grid(&self) -> Option<&crate::survey::grid::Grid> {
        match &self.gnss {
            Some((g, _)) => Some(&g.grid),
            None => self.live_map.grid(),
        }
    }

    /// The placement by the session's positions the map screen shows, or why there is none.
    fn install_gnss(&mut self, p: GnssPlaced) {
        self.gnss_counts = Some(p.counts);
        match p.placed {
            Ok(m) => {
                self.gnss = m.map(|m| {
                    let rows = m.targets.iter().map(target_row).collect();
                    (m, rows)
                });
                self.gnss_refused = None;
            }
            Err(why) => {
                self.gnss = None;
                self.gnss_refused = Some(format!(
                    "Map by pace in the plan's frame: the session's positions could not place it ({why})"
                ));
            }
        }
    }

    /// The placement of the kept strips by the positions in `session`, when it has them and
    /// the map shown is not placed from these strips yet.
    fn gnss_job(&self, session: Option<&Path>) -> Option<GnssJob> {
        use crate::io::gnss::positions::POSITIONS_FILE;
        let counts = self.tracker.strip_counts();
        let dir = session.filter(|d| d.join(POSITIONS_FILE).is_file())?;
        (self.gnss_counts != Some(counts)).then(|| GnssJob {
            session: dir.to_path_buf(),
            points: self.tracker.kept_points(),
            strips: self.kept_reports(),
            options: self.options.clone(),
            counts,
        })
    }

    /// The kept strips' reports, each numbered in walk order as its points are.
    fn kept_reports(&self) -> Vec<crate::survey::pipeline::StripReport> {
        (0..self.tracker.strips().len())
            .filter(|&m| !self.tracker.kept_strip_points(m).is_empty())
            .map(|m| {
                let mut r = self.tracker.strips()[m].report.clone();
                r.geometry.index = self.tracker.walk_index(m);
                r
            })
            .collect()
    }
}

/// A target as the target list shows it (an unknown depth left out).
fn target_row(t: &Target) -> TargetRow {
    TargetRow {
        x_m: t.x_m,
        y_m: t.y_m,
        amplitude_nt: t.amplitude_nt,
        depth_m: t.depth_m.is_finite().then_some(t.depth_m),
    }
}

impl SurveyLive for LiveSurvey {
    fn push(&mut self, batch: &[Sample]) -> Vec<StripChange> {
        let events = self.tracker.push(batch);
        self.changes(events)
    }

    fn set_scan_reference(&mut self, raw_nt: [f64; 3]) {
        self.tracker.set_scan_reference(raw_nt);
    }

    fn mark(&mut self, t_s: f64) -> Vec<StripChange> {
        if self.options.segment != SegmentMethod::Markers {
            // Heading mode: Space before strip 1 marks the scan orientation held now.
            if !self.tracker.has_scan_reference() && self.tracker.strips().is_empty() {
                self.tracker.take_scan_reference();
            }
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

    fn hold_still(&mut self, from_t: f64, to_t: f64) -> bool {
        self.tracker.hold_still(from_t, to_t)
    }

    fn undo_last_strip(&mut self) -> bool {
        let undone = self.tracker.undo_last_strip();
        if undone {
            // The tracker dropped a strip under way with it: the next mark starts a strip.
            self.markers_open = false;
            self.strip_started_t = None;
        }
        undone
    }

    fn progress(&self) -> Progress {
        let orientation = if self.tracker.walking().is_some() {
            Orientation::Scan
        } else if !self.tracker.strips().is_empty() {
            Orientation::Idle
        } else {
            Orientation::Unknown
        };
        Progress {
            strips_done: self.tracker.strips_kept(),
            orientation,
            strip_started_t: self.tracker.walking().and(self.strip_started_t),
            scan_reference: self.tracker.has_scan_reference(),
            turn_left_deg: self.tracker.heading_offset_deg().map(|h| h.turn_left_deg),
            strip_ending: self.tracker.strip_ending(),
            still_s: self
                .tracker
                .walking()
                .and(self.strip_started_t)
                .map_or(0.0, |t| self.tracker.still_since_s(t)),
        }
    }

    fn refresh_map(&mut self) {
        let now = self.tracker.strip_counts();
        if self.gridded != Some(now) {
            self.regrid(now);
            self.gridded = Some(now);
        }
    }

    fn targets(&self) -> &[TargetRow] {
        match &self.gnss {
            Some((_, rows)) => rows,
            None => &self.rows,
        }
    }

    fn targets_left_out(&self) -> usize {
        match &self.gnss {
            Some((g, _)) => g.outside_hull,
            None => self.live_map.targets_outside(),
        }
    }

    fn heed(&self) -> &[String] {
        &self.heed
    }

    fn plan_frame(&mut self) {
        self.gnss = None;
        self.gnss_refused = None;
        self.gnss_counts = None;
    }

    fn frame_note(&self) -> Option<&str> {
        match &self.gnss {
            Some((g, _)) => Some(&g.frame_note),
            None => self.gnss_refused.as_deref(),
        }
    }

    fn grid_size(&self) -> Option<(usize, usize)> {
        self.shown_grid().map(|g| (g.nx, g.ny))
    }

    fn reading(&self, col: usize, row: usize) -> Option<Reading> {
        let g = self.shown_grid()?;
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

    fn map(&self) -> LiveMap<'_> {
        if let Some((g, rows)) = &self.gnss {
            return LiveMap::Ready {
                grid: &g.grid,
                targets: rows,
                clip_nt: None,
            };
        }
        match self.live_map.grid() {
            Some(grid) => LiveMap::Ready {
                grid,
                targets: &self.rows,
                clip_nt: Some(self.live_map.clip_nt()),
            },
            None => LiveMap::NotYet {
                strips_finished: self.tracker.strips().len(),
            },
        }
    }

    fn export(&self, dir: &Path) -> Result<Vec<PathBuf>, ExportError> {
        self.export_job(dir)?.run()
    }

    fn export_job(&self, dir: &Path) -> Result<ExportJob, ExportError> {
        if let Some((g, _)) = &self.gnss {
            return Ok(ExportJob {
                grid: g.grid.clone(),
                targets: g.targets.clone(),
                dir: dir.to_path_buf(),
            });
        }
        let Some(grid) = self.live_map.grid() else {
            return Err(ExportError::NoMap);
        };
        Ok(ExportJob {
            grid: grid.clone(),
            targets: self.live_map.targets().to_vec(),
            dir: dir.to_path_buf(),
        })
    }

    fn take_map_job(&mut self, session: Option<&Path>) -> Option<MapJob> {
        let now = self.tracker.strip_counts();
        let gnss = self.gnss_job(session);
        let work = match self.gridded {
            // The map is up to date; only its placement by the positions is still to come.
            Some(g) if g == now && gnss.is_some() => MapWork::Add(Vec::new()),
            Some(g) if g == now => return None,
            Some((done, undone)) if undone == now.1 && done <= now.0 => MapWork::Add(
                (done..now.0)
                    .map(|m| {
                        (
                            self.tracker.walk_index(m),
                            self.tracker.kept_strip_points(m),
                        )
                    })
                    .filter(|(_, p)| !p.is_empty())
                    .collect(),
            ),
            _ => MapWork::Rebuild(self.tracker.kept_points()),
        };
        let empty = crate::survey::live_map::LiveMap::new(self.options.clone());
        // Until it comes back the survey has no map; a refresh meanwhile starts again.
        self.gridded = None;
        Some(MapJob {
            map: std::mem::replace(&mut self.live_map, empty),
            work,
            counts: now,
            gnss,
        })
    }

    fn install_map(&mut self, built: MapBuilt) {
        if let Some(p) = built.gnss
            && p.counts == self.tracker.strip_counts()
        {
            self.install_gnss(p);
        }
        if self.gridded.is_some() {
            // Rebuilt on the loop meanwhile (a refresh while it ran): that one is newer.
            return;
        }
        self.live_map = built.map;
        self.gridded = Some(built.counts);
        self.rows = self.live_map.targets().iter().map(target_row).collect();
    }
}

impl ExportJob {
    /// Writes the grid, the target list and a PNG into the job's directory (on whatever
    /// thread calls it); returns the files written.
    pub fn run(&self) -> Result<Vec<PathBuf>, ExportError> {
        let dir = &self.dir;
        std::fs::create_dir_all(dir).map_err(|e| {
            ExportError::Write(cause(std::io::Error::new(
                e.kind(),
                format!("{}: {e}", dir.display()),
            )))
        })?;
        let bundle = MapBundle {
            grid: &self.grid,
            targets: &self.targets,
            points: &[],
        };
        write_map_bundle(&bundle, &session_bundle_files(dir))
            .map_err(|e| ExportError::Write(cause(e)))
    }
}

/// The live survey on the survey module.
pub fn make_survey(
    plan: &PlanForm,
    cal: &Calibration,
    rate_hz: f64,
) -> Result<Box<dyn SurveyLive>, SurveyStartError> {
    Ok(Box::new(LiveSurvey::new(plan, cal, rate_hz)?))
}
