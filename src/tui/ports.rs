//! Adapters between the TUI and the modules it stands on (`sim`, `survey`, `io`).
//!
//! The app talks to the simulator, the strip tracker and the session log only through these
//! small traits, so that each module plugs in with a few lines and the screens never compute
//! physics themselves. The implementations on the real modules live in `tui::plug`.

use crate::calib::Calibration;
pub use crate::event_kind::EventKind;
use crate::sample::Sample;
use crate::survey::grid::Grid;
use crate::survey::plan::{Plan, PlanError};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// How strips are found in the stream: the survey core's own choice.
pub use crate::survey::segment::SegmentMethod;

/// What the setup screen edits: the walk's plan itself, and how its strips are to be found.
/// The form always holds a strip length; the sample rate is filled in when the walk starts
/// ([`PlanForm::survey_plan`]), and the survey adapter checks the plan.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanForm {
    pub plan: Plan,
    pub segmentation: SegmentMethod,
}

impl Default for PlanForm {
    fn default() -> Self {
        PlanForm {
            plan: Plan::example_site(),
            segmentation: SegmentMethod::Heading,
        }
    }
}

impl PlanForm {
    /// Length of every strip, m (the form always sets one).
    pub fn length_m(&self) -> f64 {
        self.plan.length_m.unwrap_or(0.0)
    }

    /// The plan with the source's sample rate, as the survey maps by it.
    pub fn survey_plan(&self, rate_hz: f64) -> Plan {
        Plan {
            rate_hz,
            ..self.plan.clone()
        }
    }
}

/// What the current screen asks the (simulated) operator to do.
#[derive(Clone, Debug, PartialEq)]
pub enum OperatorTask {
    Rest,
    Spin,
    /// Walk the plan from strip `first_strip` (0-based) on: 0 for a new walk, the strip to walk
    /// again after an undo, the next strip after a resume.
    Walk {
        plan: Plan,
        first_strip: usize,
    },
    /// A walk by markers, as the Space key says: stand ready at the start of strip `strip`
    /// (0-based) until Space starts it (`walking` false), then walk it at the plan's pace and
    /// stand at its end until Space ends it (`walking` true).
    WalkMarked {
        plan: Plan,
        strip: usize,
        walking: bool,
    },
}

/// Where a session stands, for `session.toml` (what a resume needs besides the plan and the
/// calibration, which [`Recorder::describe`] notes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stage {
    pub step: super::step::Step,
    /// How the walk's strips are found, once a walk began.
    pub segmentation: Option<SegmentMethod>,
    /// The map was shown: nothing is left to resume.
    pub finished: bool,
}

/// A walk as the session recorded it, to be rebuilt on resume: its plan, its samples from the
/// walk's start on, the operator's acts, and where the replay stops (a strip begun and not
/// finished is left out: it is walked again).
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedWalk {
    /// The plan as walked (its `rate_hz` the rate the walk was mapped with).
    pub form: PlanForm,
    /// Its samples from the walk's start on, read afresh on each pass of the replay.
    pub samples: ReplaySamples,
    /// `strip-undone`, `marker`, `source-lost` and `source-back` events at their sensor times,
    /// in order.
    pub acts: Vec<(f64, EventKind)>,
    /// Where the replay stops: before the turn into a strip that was begun and not finished
    /// (None: the whole walk is replayed).
    pub replay_until_t: Option<f64>,
    /// Strips the session kept (finished, not undone): what the replay must find again.
    pub strips_kept: usize,
    /// The raw field held on the first kept strip (median), nT: the scan orientation, for a
    /// replay too short for the tracker to tell scan from idle by itself.
    pub scan_raw_nt: Option<[f64; 3]>,
}

/// The samples of a recorded walk, in order, as one pass of a replay reads them (an item that
/// cannot be read is an error saying why, and ends them).
pub type SampleReplay = Box<dyn Iterator<Item = Result<Sample, String>> + Send>;

/// A recorded walk's samples, read again on each pass of the replay: a day's walk (86 M
/// samples at 3 kHz) is never held in memory, only what the rebuilt live state keeps.
#[derive(Clone)]
pub struct ReplaySamples {
    open: Arc<dyn Fn() -> Result<SampleReplay, String> + Send + Sync>,
    /// Samples one full pass gives, and the time of the first (None: none).
    pub count: usize,
    pub first_t: Option<f64>,
}

impl ReplaySamples {
    /// `count` samples from `first_t` on, each pass read by `open`.
    pub fn new(
        count: usize,
        first_t: Option<f64>,
        open: impl Fn() -> Result<SampleReplay, String> + Send + Sync + 'static,
    ) -> ReplaySamples {
        ReplaySamples {
            open: Arc::new(open),
            count,
            first_t,
        }
    }

    /// Samples held in memory (a test's, a short walk's).
    pub fn in_memory(samples: Vec<Sample>) -> ReplaySamples {
        let samples = Arc::new(samples);
        let first_t = samples.first().map(|s| s.t);
        ReplaySamples::new(samples.len(), first_t, move || {
            let samples = Arc::clone(&samples);
            Ok(Box::new((0..samples.len()).map(move |i| Ok(samples[i]))))
        })
    }

    /// One pass over the samples, from the first.
    pub fn read(&self) -> Result<SampleReplay, String> {
        (self.open)()
    }
}

impl std::fmt::Debug for ReplaySamples {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReplaySamples")
            .field("count", &self.count)
            .field("first_t", &self.first_t)
            .finish_non_exhaustive()
    }
}

impl PartialEq for ReplaySamples {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.open, &other.open)
    }
}

/// What a resumed session brings back (read by `cli::tui` from the session's files).
#[derive(Clone, Debug, PartialEq)]
pub struct Resume {
    /// The screen the session had reached.
    pub step: super::step::Step,
    /// The plan of the setup (the walk's, when there was one).
    pub form: Option<PlanForm>,
    pub walk: Option<RecordedWalk>,
    /// Sensor time of the newest recorded sample.
    pub last_t: Option<f64>,
}

/// A simulated sensor with its operator: the TUI tells it what the screen asks and advances it
/// to the sensor time the clock has reached.
pub trait Simulator {
    fn set_task(&mut self, task: &OperatorTask);
    /// Appends every sample up to sensor time `t_s`.
    fn advance_to(&mut self, t_s: f64, out: &mut Vec<Sample>);
    /// Nominal sample rate, Hz.
    fn rate_hz(&self) -> f64;
    /// Where the sensor truly is now: (t on the samples' clock, x, y of the plan), for the
    /// simulated GNSS receiver (None: the simulator does not say).
    fn truth(&self) -> Option<(f64, f64, f64)> {
        None
    }
    /// On a walk by markers: whether the simulated operator stands ready at the strip's start
    /// (true) or is still getting there, so the screen asks for Space only then (None: not
    /// waiting for it).
    fn ready_at_start(&self) -> Option<bool> {
        None
    }
}

/// What a module behind a port reported, kept as the error it is (shown with its own words).
pub type Cause = Arc<dyn std::error::Error + Send + Sync>;

/// The session log could not take what it was given.
#[derive(Clone, Debug, thiserror::Error)]
pub enum RecordError {
    #[error("session {} is closed", .0.display())]
    Closed(PathBuf),
    #[error(transparent)]
    Session(Cause),
}

/// The session log: samples and events, flushed and closed cleanly.
pub trait Recorder {
    fn append(&mut self, samples: &[Sample]) -> Result<(), RecordError>;
    /// An event on the samples' clock; `detail` is free text.
    fn event(&mut self, t_s: f64, kind: EventKind, detail: &str) -> Result<(), RecordError>;
    fn flush(&mut self) -> Result<(), RecordError>;
    /// Notes the calibration in use and the survey plan in the session's description.
    fn describe(&mut self, calibration: Option<&Path>, plan: Option<&Plan>) {
        let _ = (calibration, plan);
    }
    /// Notes the screen reached (and the walk's segmentation) in the session's description.
    fn stage(&mut self, stage: &Stage) {
        let _ = stage;
    }
    /// Notes the samples' rate in the session's description: measured from the arrivals of
    /// lines without time (`measured`), else the rate of the lines' own times.
    fn note_rate(&mut self, rate_hz: f64, measured: bool) {
        let _ = (rate_hz, measured);
    }
    /// Notes the source's counts of lines that are no sample, by kind, in the session's
    /// description.
    fn note_counts(&mut self, status: &crate::tui::event::SourceStatus) {
        let _ = status;
    }
    /// The lines the source sent that were no sample since the session was opened, and why
    /// (None: none, or no session keeps them).
    fn rejects_seen(&self) -> Option<crate::io::session::RejectsSeen> {
        None
    }
    /// Room left where the session is written (None: not known).
    fn disk(&self) -> Option<DiskRoom> {
        None
    }
    /// Flushes and closes for good (later calls fail).
    fn close(&mut self) -> Result<(), RecordError> {
        self.flush()
    }
    /// The session directory, once there is one.
    fn path(&self) -> Option<&Path>;
    fn samples_written(&self) -> u64;
}

/// Room left on the disk a session is written to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DiskRoom {
    pub free_bytes: u64,
    /// What one sample takes in `samples.csv`, bytes (measured from what was written).
    pub bytes_per_sample: f64,
}

impl DiskRoom {
    /// Seconds of recording left at `rate_hz` (None when the rate is not known).
    pub fn seconds_left(&self, rate_hz: f64) -> Option<f64> {
        let per_s = rate_hz * self.bytes_per_sample;
        (per_s.is_finite() && per_s > 0.0).then(|| self.free_bytes as f64 / per_s)
    }
}

/// No session (the session module is not in this build, or it could not be opened): the
/// status bar says "not recording" and nothing pretends otherwise.
pub struct NoRecorder;

impl Recorder for NoRecorder {
    fn append(&mut self, _: &[Sample]) -> Result<(), RecordError> {
        Ok(())
    }
    fn event(&mut self, _: f64, _: EventKind, _: &str) -> Result<(), RecordError> {
        Ok(())
    }
    fn flush(&mut self) -> Result<(), RecordError> {
        Ok(())
    }
    fn path(&self) -> Option<&Path> {
        None
    }
    fn samples_written(&self) -> u64 {
        0
    }
}

/// Orientation of the sensor as the strip tracker sees it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Orientation {
    Unknown,
    Scan,
    Idle,
}

/// Where the walk stands, as the strip tracker reports it.
#[derive(Clone, Debug, PartialEq)]
pub struct Progress {
    pub strips_done: usize,
    pub orientation: Orientation,
    /// Sensor time the current strip began (scanning now), s.
    pub strip_started_t: Option<f64>,
    /// The scan orientation is known (held and marked with Space, or from strip 1).
    pub scan_reference: bool,
    /// How far to turn the sensor left (negative: right) to be back on the scan heading, °.
    pub turn_left_deg: Option<f64>,
    /// A strip's scan is over and the tracker has yet to confirm it: the strip just walked is
    /// the last one (the one an undo now takes), though not yet in `strips_done`.
    pub strip_ending: bool,
    /// Seconds of the strip under way held still (the source lost, the screen saying keep
    /// still): the pace along it leaves them out.
    pub still_s: f64,
}

impl Progress {
    /// The last strip walked (1-based; 0 before any): the one an undo takes.
    pub fn last_strip(&self) -> usize {
        self.strips_done + usize::from(self.strip_ending)
    }
}

/// A target as the target list shows it.
#[derive(Clone, Debug, PartialEq)]
pub struct TargetRow {
    pub x_m: f64,
    pub y_m: f64,
    pub amplitude_nt: f64,
    pub depth_m: Option<f64>,
}

/// The value under the map cursor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reading {
    pub x_m: f64,
    pub y_m: f64,
    /// None outside the gap mask.
    pub value_nt: Option<f64>,
}

/// A strip began or ended (1-based walk-order number, sensor time).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StripChange {
    /// `t_s` is when the tracker was sure a strip is under way (it lags the strip's start).
    Started { strip: usize, t_s: f64 },
    /// The strip's span as mapped: `start_t_s` to `t_s` (its first and last sample).
    Finished {
        strip: usize,
        t_s: f64,
        start_t_s: f64,
        /// The strip is far shorter than planned (mapped from its start by pace): kept, and
        /// said on the walk screen (u undoes it), never taken silently for a whole strip.
        cut_short: Option<CutShort>,
        /// Seconds of it held still (the source lost): not counted as walked.
        still_s: f64,
    },
}

/// A strip walked far shorter than the plan's length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CutShort {
    pub walked_m: f64,
    pub planned_m: f64,
}

/// The live map as the map widget draws it: plain data, no drawing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LiveMap<'a> {
    /// No grid yet; `strips_finished` counts every strip finished, undone ones too.
    NotYet { strips_finished: usize },
    /// The grid of the strips kept and the targets picked from it.
    Ready {
        grid: &'a Grid,
        targets: &'a [TargetRow],
        /// The colour range, nT, when the survey keeps it (found once a strip, not each frame:
        /// it reads every cell); None: the widget finds it.
        clip_nt: Option<f64>,
    },
}

/// The live survey could not be started.
#[derive(Clone, Debug, thiserror::Error)]
pub enum SurveyStartError {
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// The recorded walk could not be read back for its replay (the file, the line, why).
    #[error("the recorded walk could not be read: {0}")]
    Replay(String),
}

/// The map could not be exported.
#[derive(Clone, Debug, thiserror::Error)]
pub enum ExportError {
    #[error("no map yet: walk at least two strips")]
    NoMap,
    #[error("nothing to export")]
    NoSurvey,
    #[error(transparent)]
    Write(Cause),
}

/// The live survey: segmentation, positions, gridding and targets, behind one face.
/// `Send`: a resumed walk is rebuilt on a worker and handed to the loop.
pub trait SurveyLive: Send {
    /// Raw samples in arrival order (the adapter applies the calibration it was made with);
    /// returns the strips that began or ended.
    fn push(&mut self, batch: &[Sample]) -> Vec<StripChange>;
    fn mark(&mut self, t_s: f64) -> Vec<StripChange>;
    /// Tells the survey which orientation is scan from a raw reading held on a strip (a resume
    /// knows it from the strips the session kept).
    fn set_scan_reference(&mut self, raw_nt: [f64; 3]) {
        let _ = raw_nt;
    }
    /// Drops the last strip; false when there is none.
    fn undo_last_strip(&mut self) -> bool;
    /// The operator held still from sensor time `from_t` to `to_t` (the source was lost and the
    /// screen said keep still): the span does not advance the position along a strip. False
    /// when it is too short to count.
    fn hold_still(&mut self, from_t: f64, to_t: f64) -> bool {
        let _ = (from_t, to_t);
        false
    }
    fn progress(&self) -> Progress;
    /// Re-grids what has been walked (called about once a second and at the end, never per frame).
    fn refresh_map(&mut self);
    fn targets(&self) -> &[TargetRow];
    /// Targets fitted outside the walked area and left out, as `map SESSION` leaves them out
    /// and counts them (`survey::map_warnings::outside_hull_line` says it).
    fn targets_left_out(&self) -> usize {
        0
    }
    /// What the map screen says to heed (a hole along a strip, more strips than planned), as of
    /// the last [`SurveyLive::refresh_map`].
    fn heed(&self) -> &[String] {
        &[]
    }
    /// Back to the plan's frame (the walk goes on: the operator steers by the plan), after the
    /// map screen showed the map placed by the session's positions ([`MapJob::gnss`]).
    fn plan_frame(&mut self) {}
    /// What the map screen says of the frame its map is in, when it is not the plan's (or why
    /// the session's positions could not place it).
    fn frame_note(&self) -> Option<&str> {
        None
    }
    /// Grid columns and rows, once there is a grid.
    fn grid_size(&self) -> Option<(usize, usize)>;
    fn reading(&self, col: usize, row: usize) -> Option<Reading>;
    /// The anomaly map and its targets, for `tui::widgets::map` to draw.
    fn map(&self) -> LiveMap<'_>;
    /// Writes the grid, the target list and a PNG into `dir`; returns the files written.
    fn export(&self, dir: &Path) -> Result<Vec<PathBuf>, ExportError>;
    /// What an export into `dir` needs, copied out as plain data for a worker thread
    /// ([`ExportJob::run`] writes it): the survey itself is not `Send`.
    fn export_job(&self, dir: &Path) -> Result<ExportJob, ExportError>;
    /// The map's last build, handed to a worker thread (None: nothing to build). The survey
    /// shows no map until [`SurveyLive::install_map`] brings it back (a lost job is rebuilt
    /// from the kept points at the next refresh). With the `session` directory and positions
    /// in it, the job also places the map by them as `fluxmap map SESSION` does
    /// ([`MapJob::gnss`]): the map screen then shows that map, its frame and its targets.
    fn take_map_job(&mut self, session: Option<&Path>) -> Option<MapJob> {
        let _ = session;
        None
    }
    /// A map a [`MapJob`] built.
    fn install_map(&mut self, built: MapBuilt) {
        let _ = built;
    }
}

/// An export copied out of the survey: the grid, the targets and where they go.
#[derive(Clone, Debug)]
pub struct ExportJob {
    pub grid: Grid,
    pub targets: Vec<crate::survey::targets::Target>,
    pub dir: PathBuf,
}

/// What a [`MapJob`] still has to add to its map.
#[derive(Clone, Debug)]
pub enum MapWork {
    /// Finished strips (walk order, their points) not yet on the map.
    Add(Vec<(usize, Vec<crate::survey::pipeline::SurveyPoint>)>),
    /// The strips were renumbered (an undo): the map is made again from all kept points.
    Rebuild(Vec<crate::survey::pipeline::SurveyPoint>),
}

/// The map's last build, moved out of the survey with the work it still needs.
#[derive(Clone, Debug)]
pub struct MapJob {
    pub map: crate::survey::live_map::LiveMap,
    pub work: MapWork,
    /// The tracker's strip counts (finished, undone) the map will be up to.
    pub counts: (usize, usize),
    /// The same strips to be placed by the session's positions, when it has them.
    pub gnss: Option<GnssJob>,
}

/// The kept strips of a walk to be placed by the positions of its session as `fluxmap map
/// SESSION` places them (the offline map's own GNSS branch, run by [`GnssJob::run`]): one
/// frame and one set of targets for the map screen and the office map.
#[derive(Clone, Debug)]
pub struct GnssJob {
    /// The session directory (its `positions.csv` and `session.toml`'s `[gnss]`).
    pub session: PathBuf,
    /// The kept points, by pace in the plan's frame.
    pub points: Vec<crate::survey::pipeline::SurveyPoint>,
    /// The kept strips' reports, numbered in walk order as the points are.
    pub strips: Vec<crate::survey::pipeline::StripReport>,
    pub options: crate::survey::pipeline::MapOptions,
    /// The tracker's strip counts (finished, undone) the points are of.
    pub counts: (usize, usize),
}

/// A walk's map placed by its session's positions.
#[derive(Clone, Debug, PartialEq)]
pub struct GnssMap {
    pub grid: Grid,
    pub targets: Vec<crate::survey::targets::Target>,
    /// Targets fitted outside the surveyed area and left out, as `map SESSION` counts them.
    pub outside_hull: usize,
    /// One line: the frame (UTM zone, EPSG, the origin taken off) and the strips by GNSS and
    /// by pace, as `fluxmap map SESSION` says them.
    pub frame_note: String,
}

/// What a [`GnssJob`] gave: the map (None: the session has no positions, the map stays by
/// pace in the plan's frame), or why the positions could not place it (as `map` refuses).
#[derive(Clone, Debug, PartialEq)]
pub struct GnssPlaced {
    pub counts: (usize, usize),
    pub placed: Result<Option<GnssMap>, String>,
}

/// A map built off the loop.
#[derive(Clone, Debug)]
pub struct MapBuilt {
    pub map: crate::survey::live_map::LiveMap,
    pub counts: (usize, usize),
    pub gnss: Option<GnssPlaced>,
}

impl PartialEq for MapBuilt {
    fn eq(&self, other: &Self) -> bool {
        self.counts == other.counts
            && self.map.grid() == other.map.grid()
            && self.map.targets() == other.map.targets()
            && self.gnss == other.gnss
    }
}

impl MapJob {
    /// Puts the strips on the map (pure: computes only).
    pub fn run(self) -> MapBuilt {
        let mut map = self.map;
        match self.work {
            MapWork::Add(strips) => {
                for (walk_index, points) in strips {
                    map.add_strip(walk_index, points);
                }
            }
            MapWork::Rebuild(points) => map.rebuild(&points),
        }
        MapBuilt {
            map,
            counts: self.counts,
            gnss: self.gnss.map(GnssJob::run),
        }
    }
}

/// Makes the live survey for a plan, a calibration and a sample rate.
pub type SurveyFactory =
    fn(&PlanForm, &Calibration, f64) -> Result<Box<dyn SurveyLive>, SurveyStartError>;

/// An accepted calibration could not be saved.
#[derive(Clone, Debug, thiserror::Error)]
#[error(transparent)]
pub struct SaveError(pub Cause);

/// Saves an accepted calibration under the data directory; returns where it went.
pub type CalibrationSaver = fn(&Path, &Calibration) -> Result<PathBuf, SaveError>;

/// The modules the app stands on, chosen by whoever starts it (`cli::tui`, or a test): the app
/// reaches them only through these.
#[derive(Clone, Copy)]
pub struct Adapters {
    pub survey: SurveyFactory,
    pub save_calibration: CalibrationSaver,
    /// A Unix time, s, as the RFC 3339 UTC stamp a calibration profile carries.
    pub utc_stamp: fn(i64) -> String,
}
