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
    /// The source's own clock went back (a sensor power-cycled); detail: its time and the
    /// offset its times are written with from here on ([`crate::io::source::ClockRestart`]).
    ClockRestarted,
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
    /// The GNSS fix got worse (detail: how: a worse fix type, a high HDOP, no fix, lost).
    GnssDegraded,
    /// The GNSS fix is good again after [`EventKind::GnssDegraded`] (detail: the fix now).
    GnssRecovered,
    Note,
}

impl EventKind {
    pub const ALL: [EventKind; 22] = [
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
        EventKind::ClockRestarted,
        EventKind::Resumed,
        EventKind::StripUndone,
        EventKind::SpinDiscarded,
        EventKind::WalkLeft,
        EventKind::WalkContinued,
        EventKind::WalkRestarted,
        EventKind::SurveyEnd,
        EventKind::Quit,
        EventKind::GnssDegraded,
        EventKind::GnssRecovered,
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
            EventKind::ClockRestarted => "clock-restarted",
            EventKind::Resumed => "resumed",
            EventKind::StripUndone => "strip-undone",
            EventKind::SpinDiscarded => "spin-discarded",
            EventKind::WalkLeft => "walk-left",
            EventKind::WalkContinued => "walk-continued",
            EventKind::WalkRestarted => "walk-restarted",
            EventKind::SurveyEnd => "survey-end",
            EventKind::Quit => "quit",
            EventKind::GnssDegraded => "gnss-degraded",
            EventKind::GnssRecovered => "gnss-recovered",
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

/// The detail of a `strip-end` event: the strip's walk-order number and, since the live tracker
/// announces a strip only once it is sure (seconds after it began), the time of the strip's
/// first sample as mapped (`4 start_s=324.612`), so a re-map takes the strip the TUI mapped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StripEndDetail {
    pub strip: usize,
    /// None in sessions written before the start was recorded.
    pub start_t_s: Option<f64>,
}

impl StripEndDetail {
    const START_KEY: &'static str = "start_s=";

    /// The detail with the start as the shortest text that reads back to it.
    pub fn to_detail(self) -> String {
        self.to_detail_with(|t| t.to_string())
    }

    /// The detail with the start written by `time_text`: a session writes it as it writes its
    /// samples' times, so the start reads back equal to the first sample's time as the file
    /// holds it (not a hair after it, which would leave that sample out of the strip).
    pub fn to_detail_with(self, time_text: impl FnOnce(f64) -> String) -> String {
        match self.start_t_s {
            Some(t) => format!("{} {}{}", self.strip, Self::START_KEY, time_text(t)),
            None => self.strip.to_string(),
        }
    }

    /// Reads a detail written by [`to_detail`](Self::to_detail) (a bare number too); None when
    /// it starts with no strip number ≥ 1.
    pub fn parse(detail: &str) -> Option<StripEndDetail> {
        let mut words = detail.split_whitespace();
        let strip = words.next()?.parse::<usize>().ok().filter(|n| *n >= 1)?;
        let start_t_s = words
            .find_map(|w| w.strip_prefix(Self::START_KEY))
            .and_then(|t| t.parse::<f64>().ok())
            .filter(|t| t.is_finite());
        Some(StripEndDetail { strip, start_t_s })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_strip_end_detail_reads_back_with_its_start() {
        let d = StripEndDetail {
            strip: 4,
            start_t_s: Some(324.6123333333333),
        };
        assert_eq!(d.to_detail(), "4 start_s=324.6123333333333");
        assert_eq!(StripEndDetail::parse(&d.to_detail()), Some(d));
        assert_eq!(
            StripEndDetail::parse(" 7 "),
            Some(StripEndDetail {
                strip: 7,
                start_t_s: None
            })
        );
        assert_eq!(StripEndDetail::parse("0"), None);
        assert_eq!(StripEndDetail::parse("x start_s=1"), None);
    }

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
