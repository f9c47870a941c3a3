//! What a session is on disk: its files and their headers, its `session.toml` and the kinds of
//! event in `events.csv`.

use serde::{Deserialize, Serialize};

pub const META_FILE: &str = "session.toml";
pub const SAMPLES_FILE: &str = "samples.csv";
pub const EVENTS_FILE: &str = "events.csv";
pub const SAMPLES_HEADER: &str = "t,x,y,z";
pub const EVENTS_HEADER: &str = "t,kind,detail";
/// Every line the source sent that is not a sample, as it came.
pub const REJECTS_FILE: &str = "rejects.csv";
/// When it arrived (s, the session's clock), why it is no sample, the line itself (bytes that
/// are not printable ASCII, and `\`, written as `\xNN` / `\\`, so any byte survives).
pub const REJECTS_HEADER: &str = "arrival_s,reason,line";
/// Held locked (advisory, `flock`) by the one process writing the session; holds its PID.
pub const LOCK_FILE: &str = "session.lock";

/// What a session is about, and how much it holds (`session.toml`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct SessionMeta {
    /// RFC 3339 UTC time the session was created.
    pub created_utc: String,
    /// Sensor profile name (`mag649`) or path.
    pub sensor: String,
    #[serde(default)]
    pub sensor_model: String,
    #[serde(default)]
    pub sensor_serial: String,
    /// The calibration profile used (path), if any.
    #[serde(default)]
    pub calibration: Option<String>,
    /// The source spec (`serial:/dev/ttyUSB0?baud=115200`).
    #[serde(default)]
    pub source: String,
    /// Rate of the samples, Hz; `rate_from` says whose word it is.
    #[serde(default)]
    pub rate_hz: Option<f64>,
    /// Where `rate_hz` comes from (absent in sessions before it was kept: then the rate lines
    /// without time were stamped at).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_from: Option<RateFrom>,
    /// The survey plan, as its own TOML table.
    #[serde(default)]
    pub plan: Option<toml::Table>,
    #[serde(default)]
    pub notes: String,
    #[serde(default)]
    pub fluxmap_version: String,
    /// RFC 3339 UTC of the last rewrite of this file.
    #[serde(default)]
    pub updated_utc: String,
    /// How many times the session was resumed after a crash or a stop.
    #[serde(default)]
    pub resumed: u32,
    #[serde(default)]
    pub counts: SessionCounts,
    /// Where the session stands (the screen reached), for a resume.
    #[serde(default)]
    pub stage: Option<SessionStage>,
    /// The GNSS receiver beside the sensor (`positions.csv`), if there was one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gnss: Option<GnssMeta>,
}

/// The GNSS receiver of a session (`[gnss]` of `session.toml`): where it was read from, how its
/// fixes are carried to the sensor, and the frame its positions are in.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct GnssMeta {
    /// The receiver's spec (`serial:/dev/ttyACM0?baud=115200`, `tcp:…`, `file:…`, `sim`).
    pub source: String,
    /// The sensor is this far ahead of the antenna along the walk, m.
    #[serde(default)]
    pub antenna_offset_along_m: f64,
    /// ... and this far to the right of it, m.
    #[serde(default)]
    pub antenna_offset_across_m: f64,
    /// A fix describes where the antenna was this long before it arrived, s.
    #[serde(default)]
    pub latency_s: f64,
    /// The frame of the fixes: UTM zone (`33N`), its EPSG code, and the whole-metre origin
    /// taken off (known once the first fix came).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub zone: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub epsg: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin_e_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin_n_m: Option<f64>,
    /// What the frame was laid on (a live receiver's first fix confirmed by the one after it,
    /// the simulator's plan origin, the session's frame kept on resume).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame_laid_on: Option<String>,
    /// Fixes written to `positions.csv`, and NMEA lines kept in `rejects.csv`.
    #[serde(default)]
    pub fixes: u64,
    #[serde(default)]
    pub rejects: u64,
}

/// Where a session stands (`[stage]` of `session.toml`): rewritten on every change of screen,
/// so that a crash anywhere leaves what a resume needs besides the plan and the calibration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct SessionStage {
    /// The screen reached: warm-up, spin, review, survey-setup, walk or map.
    pub screen: String,
    /// How the walk's strips are found, once a walk began.
    #[serde(default)]
    pub segmentation: Option<crate::survey::segment::SegmentMethod>,
    /// The map was shown: the session is done, nothing to resume.
    #[serde(default)]
    pub finished: bool,
}

impl SessionMeta {
    /// True when the session got as far as the spin and its map was not shown: worth
    /// offering to resume. A day killed during the spin or its review is offered too (it
    /// resumes at the spin): `--resume DIR` opened it while the start offered nothing.
    pub fn resumable(&self) -> bool {
        self.stage.as_ref().is_some_and(|s| {
            !s.finished
                && matches!(
                    s.screen.as_str(),
                    "spin" | "review" | "survey-setup" | "walk" | "map"
                )
        })
    }
}

impl GnssMeta {
    /// The frame the session's positions are in, once its first fix named one.
    pub fn frame(&self) -> Option<crate::survey::geo::LocalFrame> {
        Some(crate::survey::geo::LocalFrame {
            zone: crate::survey::geo::UtmZone::parse(self.zone.as_deref()?)?,
            origin_e_m: self.origin_e_m?,
            origin_n_m: self.origin_n_m?,
        })
    }

    /// Notes `frame` (when there is one yet) as the session's.
    pub fn note_frame(&mut self, frame: Option<crate::survey::geo::LocalFrame>) {
        if let Some(f) = frame {
            self.zone = Some(f.zone.label());
            self.epsg = Some(f.zone.epsg());
            self.origin_e_m = Some(f.origin_e_m);
            self.origin_n_m = Some(f.origin_n_m);
        }
    }
}

/// Whose word a session's `rate_hz` is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RateFrom {
    /// Stated (`--rate`): lines without time were stamped at it.
    Stated,
    /// Measured from the arrivals of lines without time (they were stamped on that clock).
    Measured,
    /// The lines' own time column.
    Sensor,
    /// The sensor profile's default (nothing measured yet).
    Profile,
}

impl SessionMeta {
    /// The rate a resumed run stamps lines without time at: only one stated for the session
    /// (a measured rate is measured again).
    pub fn stamping_rate_hz(&self) -> Option<f64> {
        match self.rate_from {
            None | Some(RateFrom::Stated) => self.rate_hz,
            Some(_) => None,
        }
    }

    /// The `session.toml` of the session in `dir`.
    pub fn read(dir: &std::path::Path) -> Result<SessionMeta, super::SessionError> {
        let path = dir.join(META_FILE);
        super::SessionError::unless_regular(
            &path,
            "a session's session.toml must be a regular file",
        )?;
        let text = std::fs::read_to_string(&path)
            .map_err(|e| super::SessionError::io(&path, "read", &e))?;
        // One line naming where and why, never the parser's multi-line snippet.
        toml::from_str(&text).map_err(|e| super::SessionError::Invalid {
            path,
            reason: crate::echo::toml_error(&e, &text),
        })
    }
}

/// Counts kept in `session.toml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct SessionCounts {
    /// Samples in `samples.csv`.
    pub samples: u64,
    /// Events in `events.csv`.
    pub events: u64,
    pub malformed: u64,
    pub partial: u64,
    pub non_finite: u64,
    pub saturated: u64,
    pub dropped: u64,
    /// Torn last lines cut off by resumes.
    #[serde(default)]
    pub torn_lines_repaired: u64,
    /// Lines kept in `rejects.csv`.
    #[serde(default)]
    pub rejects: u64,
    /// Rejected lines not kept because `rejects.csv` had reached its cap.
    #[serde(default)]
    pub rejects_cut: u64,
    /// Header lines (`t,x,y,z`) a source began with: its layout, noted here, not a reject.
    #[serde(default)]
    pub headers: u64,
}

pub use crate::event_kind::EventKind;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn meta_with_a_plan_round_trips() {
        let mut m = SessionMeta {
            created_utc: "2026-12-13T07:00:00Z".into(),
            sensor: "mag649".into(),
            source: "sim".into(),
            ..SessionMeta::default()
        };
        let plan: toml::Table =
            toml::from_str("strips = 10\nspacing_m = 0.5\npace_m_s = 0.8").unwrap();
        m.plan = Some(plan);
        m.notes = "field 7, north corner".into();
        m.rate_hz = Some(3000.0);
        let text = toml::to_string_pretty(&m).unwrap();
        let back: SessionMeta = toml::from_str(&text).unwrap();
        assert_eq!(back, m);
        m.rate_hz = Some(499.8);
        m.rate_from = Some(RateFrom::Measured);
        let text = toml::to_string_pretty(&m).unwrap();
        assert!(text.contains("rate_from = \"measured\""), "{text}");
        let back: SessionMeta = toml::from_str(&text).unwrap();
        assert_eq!(back, m);
        assert_eq!(
            back.stamping_rate_hz(),
            None,
            "a measured rate is measured again"
        );
    }

    #[test]
    fn event_names_round_trip() {
        for k in EventKind::ALL {
            assert_eq!(EventKind::from_name(k.as_str()), Some(k));
        }
        assert_eq!(EventKind::from_name("nap"), None);
    }
}
