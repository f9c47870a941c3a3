//! GNSS receivers: NMEA 0183 in (`nmea`), fixes assembled per epoch and projected to a local
//! metric frame (`survey::geo`), positions recorded as `positions.csv` (`positions`), and a
//! receiver read live from the same specs as the magnetometer's `--source` (`source`).

pub mod nmea;
pub mod positions;
pub mod recorder;
pub mod source;

use crate::survey::geo::LocalFrame;
use crate::survey::gnss_track::{Fix, FixQuality};
use nmea::{NmeaError, Sentence};

/// Which clock a fix's `t` is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FixClock {
    /// When its first sentence arrived (a live receiver beside a live sensor).
    Arrival,
    /// The receiver's UTC, seconds of the day (a log replayed beside a recording on that clock).
    Utc,
}

/// What a stream of lines gave.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct NmeaCounts {
    /// Sentences whose checksum held.
    pub good: u64,
    /// Lines with a wrong checksum.
    pub bad_checksum: u64,
    /// Other lines that are no sentence (no checksum, unknown talker, bad field...).
    pub other_rejects: u64,
    pub fixes: u64,
}

/// A line that was no sentence, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct NmeaReject {
    pub line_no: u64,
    pub t: f64,
    pub text: String,
    pub error: NmeaError,
}

#[derive(Default)]
struct Epoch {
    utc_s: Option<f64>,
    arrival_t: f64,
    gga: Option<nmea::Gga>,
    rmc: Option<nmea::Rmc>,
    gst: Option<nmea::Gst>,
}

/// Gathers the sentences of one epoch (same UTC) into one fix: GGA's position, quality and
/// HDOP, else RMC's (valid: autonomous); GST's σ when the receiver sends it.
pub struct FixAssembler {
    clock: FixClock,
    frame: Option<LocalFrame>,
    epoch: Option<Epoch>,
    pub counts: NmeaCounts,
    line_no: u64,
    rejects: Vec<NmeaReject>,
}

impl FixAssembler {
    /// `frame`: the local frame to project into; `None` takes the first fix's.
    pub fn new(clock: FixClock, frame: Option<LocalFrame>) -> FixAssembler {
        FixAssembler {
            clock,
            frame,
            epoch: None,
            counts: NmeaCounts::default(),
            line_no: 0,
            rejects: Vec::new(),
        }
    }

    pub fn frame(&self) -> Option<LocalFrame> {
        self.frame
    }

    /// The rejects kept since the last call.
    pub fn take_rejects(&mut self) -> Vec<NmeaReject> {
        std::mem::take(&mut self.rejects)
    }

    /// One line that arrived at `arrival_t`; a fix when it closed an epoch.
    pub fn push_line(&mut self, line: &str, arrival_t: f64) -> Option<Fix> {
        self.line_no += 1;
        if line.trim().is_empty() {
            return None;
        }
        let s = match nmea::parse_sentence(line) {
            Ok(s) => s,
            Err(error) => {
                match error {
                    NmeaError::Checksum { .. } => self.counts.bad_checksum += 1,
                    _ => self.counts.other_rejects += 1,
                }
                self.rejects.push(NmeaReject {
                    line_no: self.line_no,
                    t: arrival_t,
                    text: line.trim_end().chars().take(200).collect(),
                    error,
                });
                return None;
            }
        };
        self.counts.good += 1;
        let utc = match &s {
            Sentence::Gga(g) => g.utc_s,
            Sentence::Rmc(r) => r.utc_s,
            Sentence::Gst(g) => g.utc_s,
            _ => return None,
        };
        let mut out = None;
        let same = self
            .epoch
            .as_ref()
            .is_some_and(|e| utc.is_some() && e.utc_s == utc);
        if !same {
            out = self.flush();
            self.epoch = Some(Epoch {
                utc_s: utc,
                arrival_t,
                ..Epoch::default()
            });
        }
        if let Some(e) = self.epoch.as_mut() {
            match s {
                Sentence::Gga(g) => e.gga = Some(g),
                Sentence::Rmc(r) => e.rmc = Some(r),
                Sentence::Gst(g) => e.gst = Some(g),
                _ => {}
            }
        }
        out
    }

    /// The last epoch's fix (at the end of the stream).
    pub fn flush(&mut self) -> Option<Fix> {
        let e = self.epoch.take()?;
        let (lat, lon, quality, hdop) = if let Some(g) = &e.gga {
            (
                g.lat_deg?,
                g.lon_deg?,
                FixQuality::from_gga(g.quality),
                g.hdop,
            )
        } else {
            let r = e.rmc.as_ref()?;
            let q = if r.valid {
                FixQuality::Autonomous
            } else {
                FixQuality::Invalid
            };
            (r.lat_deg?, r.lon_deg?, q, None)
        };
        if !quality.has_position() {
            return None;
        }
        if self.frame.is_none() {
            self.frame = LocalFrame::about(lat, lon).ok();
        }
        let (x, y) = self.frame?.to_local(lat, lon).ok()?;
        let t = match self.clock {
            FixClock::Arrival => e.arrival_t,
            FixClock::Utc => e.utc_s?,
        };
        self.counts.fixes += 1;
        Some(Fix {
            t,
            utc_s: e.utc_s,
            lat_deg: lat,
            lon_deg: lon,
            x_m: x,
            y_m: y,
            quality,
            hdop,
            sigma_m: e.gst.as_ref().and_then(nmea::Gst::horizontal_sigma_m),
        })
    }
}

/// The fixes of a whole NMEA log, on the receiver's UTC clock, with the counts and rejects.
pub fn read_nmea_log(
    text: &str,
    frame: Option<LocalFrame>,
) -> (Vec<Fix>, NmeaCounts, Vec<NmeaReject>, Option<LocalFrame>) {
    let mut a = FixAssembler::new(FixClock::Utc, frame);
    let mut fixes = Vec::new();
    for line in text.lines() {
        fixes.extend(a.push_line(line, 0.0));
    }
    fixes.extend(a.flush());
    let rejects = a.take_rejects();
    (fixes, a.counts.clone(), rejects, a.frame())
}

/// Speeds over ground the log states (RMC, VTG) by UTC, m/s.
pub fn logged_speeds_m_s(text: &str) -> Vec<(Option<f64>, f64)> {
    const KNOT_M_S: f64 = 1852.0 / 3600.0;
    text.lines()
        .filter_map(|l| match nmea::parse_sentence(l).ok()? {
            Sentence::Rmc(r) => Some((r.utc_s, r.speed_knots? * KNOT_M_S)),
            Sentence::Vtg(v) => Some((None, v.speed_knots? * KNOT_M_S)),
            _ => None,
        })
        .collect()
}

/// GGA, RMC and (with a σ) GST for one fix, checksummed, talker `GN`; `date` is (d, m, yy).
pub fn fix_sentences(f: &Fix, date: (u32, u32, u32)) -> Vec<String> {
    let mut out = vec![
        nmea::format_gga(&nmea::Gga {
            talker: "GN".into(),
            utc_s: f.utc_s,
            lat_deg: Some(f.lat_deg),
            lon_deg: Some(f.lon_deg),
            quality: f.quality.gga_code(),
            satellites: Some(12),
            hdop: f.hdop,
            altitude_m: Some(100.0),
        }),
        nmea::format_rmc(&nmea::Rmc {
            talker: "GN".into(),
            utc_s: f.utc_s,
            valid: f.quality.has_position(),
            lat_deg: Some(f.lat_deg),
            lon_deg: Some(f.lon_deg),
            speed_knots: None,
            course_deg: None,
            date: Some(date),
        }),
    ];
    if let Some(s) = f.sigma_m {
        let axis = s / std::f64::consts::SQRT_2;
        out.push(nmea::format_gst(&nmea::Gst {
            talker: "GN".into(),
            utc_s: f.utc_s,
            rms_m: Some(s),
            sigma_lat_m: Some(axis),
            sigma_lon_m: Some(axis),
            sigma_alt_m: Some(2.0 * s),
        }));
    }
    out
}
