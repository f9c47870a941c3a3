//! The one event enum: everything the loop hears arrives as an [`Event`].
//!
//! The sensor task, the key reader and the ticker each send `Event`s down one channel; the app
//! loop owns all state, applies them with [`crate::tui::app::update`] and redraws.

use crate::sample::Sample;
use crossterm::event::KeyEvent;

/// Counters a source reports about itself (io's `SourceEvent::Status`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SourceStatus {
    /// Rate of the samples' own clock, Hz (None: not known yet): the sensor's (lines without
    /// time: measured from their arrival, or stated), a file's recorded rate however fast it is
    /// read.
    pub rate_hz: Option<f64>,
    /// The rate was measured from the arrivals of lines without time (not the lines' own times
    /// nor a stated rate).
    pub rate_measured: bool,
    /// Lines that could not be parsed, all kinds together.
    pub parse_errors: u64,
    /// Samples dropped because the reader could not keep up.
    pub drops: u64,
    /// Readings beyond the sensor's range.
    pub saturated: u64,
    /// Of `parse_errors`: lines that are no reading (junk, bad numbers, too many fields).
    pub malformed: u64,
    /// Of `parse_errors`: lines cut short (too few fields, a fragment at a reconnect).
    pub partial: u64,
    /// Of `parse_errors`: lines with NaN or infinite values.
    pub non_finite: u64,
    /// Header lines the stream began with (its layout, no error).
    pub headers: u64,
}

impl From<&SourceStatus> for crate::io::session::SourceLines {
    fn from(st: &SourceStatus) -> Self {
        crate::io::session::SourceLines {
            malformed: st.malformed,
            partial: st.partial,
            non_finite: st.non_finite,
            saturated: st.saturated,
            dropped: st.drops,
            headers: st.headers,
        }
    }
}

/// Something that happened outside the app.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// A batch of samples from the source, in arrival order.
    Samples(Vec<Sample>),
    /// The source's counters.
    Status(SourceStatus),
    /// The source disappeared (unplugged, connection lost); the reason as the source says it.
    SourceLost(String),
    /// The source is back after [`Event::SourceLost`].
    SourceBack,
    /// The source's own clock went back; its samples are moved on after it (the offset said).
    ClockRestarted(crate::io::source::ClockRestart),
    /// The source has no more data (end of a replayed file).
    SourceEnded,
    /// A key press.
    Key(KeyEvent),
    /// The redraw ticker (20 per second).
    Tick,
    /// The terminal changed size (columns, rows).
    Resize(u16, u16),
    /// A [`Job`] the app asked for is done, off the loop (the loop kept drawing and recording).
    JobDone(JobDone),
    /// A fix from the GNSS receiver.
    GnssFix(crate::survey::gnss_track::Fix),
    /// The GNSS receiver went quiet or disconnected; the reason.
    GnssLost(String),
    /// On a walk by markers, the simulated operator stands ready at the strip's start (true)
    /// or is still getting there (false).
    OperatorReady(bool),
}

/// Work too long for the loop (a whole spin's final fit, the map's last build, an export): the
/// app queues it in [`App::jobs`](crate::tui::app::App::jobs), the loop runs it on a worker
/// thread and hands its outcome back as [`Event::JobDone`]. Each carries plain data copied
/// out of the app (the survey itself is not `Send`); only an export writes files.
#[derive(Clone, Debug)]
pub enum Job {
    /// The final fit of the spin as it was when the operator ended it.
    FinalFit(Box<crate::calib::live::LiveCalibrator>),
    /// The map's last build when the walk ends.
    BuildMap(Box<super::ports::MapJob>),
    /// The grid, the targets and a PNG written into the session.
    Export(Box<super::ports::ExportJob>),
    /// A resumed session's walk replayed through a new live survey.
    Resume(Box<super::resume::ResumeJob>),
}

/// What a [`Job`] gave.
#[derive(Clone, Debug, PartialEq)]
pub enum JobDone {
    /// Boxed: a report is large beside the loop's other events.
    FinalFit(Box<Result<crate::calib::CalibReport, crate::calib::CalibError>>),
    MapBuilt(Box<super::ports::MapBuilt>),
    Exported(Exported),
    Resumed(Box<super::resume::Resumed>),
}

/// The files an export wrote, or why it could not.
#[derive(Clone, Debug)]
pub struct Exported(pub Result<Vec<std::path::PathBuf>, super::ports::ExportError>);

impl PartialEq for Exported {
    fn eq(&self, other: &Self) -> bool {
        match (&self.0, &other.0) {
            (Ok(a), Ok(b)) => a == b,
            (Err(a), Err(b)) => a.to_string() == b.to_string(),
            _ => false,
        }
    }
}

impl Job {
    /// Does the work (on whatever thread calls it).
    pub fn run(self) -> JobDone {
        match self {
            Job::FinalFit(c) => JobDone::FinalFit(Box::new(c.finish())),
            Job::BuildMap(m) => JobDone::MapBuilt(Box::new(m.run())),
            Job::Export(e) => JobDone::Exported(Exported(e.run())),
            Job::Resume(r) => JobDone::Resumed(Box::new(r.run())),
        }
    }
}
