//! The kinds of event a session log records, as `events.csv` names them. The TUI logs them and
//! `io::session` writes and reads them: one enum, so no kind can be mistyped on the way.

/// The kinds of session event.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventKind {
    WarmUp,
    SpinStart,
    SpinStop,
    CalibrationAccepted,
    StripStart,
    StripEnd,
    Marker,
    SourceLost,
    SourceBack,
    Resumed,
    Note,
}

impl EventKind {
    pub const ALL: [EventKind; 11] = [
        EventKind::WarmUp,
        EventKind::SpinStart,
        EventKind::SpinStop,
        EventKind::CalibrationAccepted,
        EventKind::StripStart,
        EventKind::StripEnd,
        EventKind::Marker,
        EventKind::SourceLost,
        EventKind::SourceBack,
        EventKind::Resumed,
        EventKind::Note,
    ];

    /// The name in `events.csv`.
    pub fn as_str(self) -> &'static str {
        match self {
            EventKind::WarmUp => "warm-up",
            EventKind::SpinStart => "spin-start",
            EventKind::SpinStop => "spin-stop",
            EventKind::CalibrationAccepted => "calibration-accepted",
            EventKind::StripStart => "strip-start",
            EventKind::StripEnd => "strip-end",
            EventKind::Marker => "marker",
            EventKind::SourceLost => "source-lost",
            EventKind::SourceBack => "source-back",
            EventKind::Resumed => "resumed",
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
