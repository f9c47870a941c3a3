//! The kinds of event a session log records, as `events.csv` names them. The TUI logs them and
//! `io::session` writes and reads them: one enum, so no kind can be mistyped on the way.

/// The kinds of session event.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventKind {
    WarmUp,
    SpinStart,
    SpinStop,
    CalibrationAccepted,
    /// A walk began (detail: its plan); the strips after it are this walk's.
    SurveyStart,
    StripStart,
    StripEnd,
    Marker,
    SourceLost,
    SourceBack,
    Resumed,
    /// The last strip was undone (detail: its walk-order number); its samples stay in the file.
    StripUndone,
    /// A spin's samples were left out of the fit (redo); they stay in the file.
    SpinDiscarded,
    /// The walk screen was left for the setup (detail: strips done); the walk is kept.
    WalkLeft,
    /// The walk went on after a pause, a resume or a return from the map (detail: next strip).
    WalkContinued,
    /// A new walk replaced the one in progress (detail: strips it had).
    WalkRestarted,
    /// The map was shown: the walk is over (detail: strips kept).
    SurveyEnd,
    /// The operator quit (detail: the screen and what was kept).
    Quit,
    Note,
}

impl EventKind {
    pub const ALL: [EventKind; 19] = [
        EventKind::WarmUp,
        EventKind::SpinStart,
        EventKind::SpinStop,
        EventKind::CalibrationAccepted,
        EventKind::SurveyStart,
        EventKind::StripStart,
        EventKind::StripEnd,
        EventKind::Marker,
        EventKind::SourceLost,
        EventKind::SourceBack,
        EventKind::Resumed,
        EventKind::StripUndone,
        EventKind::SpinDiscarded,
        EventKind::WalkLeft,
        EventKind::WalkContinued,
        EventKind::WalkRestarted,
        EventKind::SurveyEnd,
        EventKind::Quit,
        EventKind::Note,
    ];

    /// The name in `events.csv`.
    pub fn as_str(self) -> &'static str {
        match self {
            EventKind::WarmUp => "warm-up",
            EventKind::SpinStart => "spin-start",
            EventKind::SpinStop => "spin-stop",
            EventKind::CalibrationAccepted => "calibration-accepted",
            EventKind::SurveyStart => "survey-start",
            EventKind::StripStart => "strip-start",
            EventKind::StripEnd => "strip-end",
            EventKind::Marker => "marker",
            EventKind::SourceLost => "source-lost",
            EventKind::SourceBack => "source-back",
            EventKind::Resumed => "resumed",
            EventKind::StripUndone => "strip-undone",
            EventKind::SpinDiscarded => "spin-discarded",
            EventKind::WalkLeft => "walk-left",
            EventKind::WalkContinued => "walk-continued",
            EventKind::WalkRestarted => "walk-restarted",
            EventKind::SurveyEnd => "survey-end",
            EventKind::Quit => "quit",
            EventKind::Note => "note",
        }
    }

    pub fn from_name(name: &str) -> Option<EventKind> {
        EventKind::ALL.into_iter().find(|k| k.as_str() == name)
    }
}

impl std::fmt::Display for EventKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_the_events_csv_kinds_and_read_back() {
        assert_eq!(EventKind::SpinStart.as_str(), "spin-start");
        assert_eq!(
            EventKind::CalibrationAccepted.to_string(),
            "calibration-accepted"
        );
        for k in EventKind::ALL {
            assert_eq!(EventKind::from_name(k.as_str()), Some(k));
        }
        assert_eq!(EventKind::from_name("nap"), None);
    }
}
