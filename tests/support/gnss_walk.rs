//! Headless GNSS walks for the line-splitting tests: the simulator's zig-zag walked at 1 m/s,
//! its receiver's fixes at a chosen rate and grade, an antenna's slow sway laid on top, written
//! as the session `record --gnss` leaves (samples, `positions.csv`, `[gnss]`, no plan).

use super::cmd::{json, run_no_color as run, text};
use super::gnss::{ORIGIN_LAT_LON, sim_frame};
use super::gnss_session::{survey_samples, write_gnss_session};
use fluxmap::io::gnss::read_nmea_log;
use fluxmap::io::session::GnssMeta;
use fluxmap::sample::Sample;
use fluxmap::survey::gnss_track::Fix;
use std::path::{Path, PathBuf};

/// A walk to simulate: the plan, the receiver and the sway of its antenna pole.
#[derive(Clone, Copy, Debug)]
pub struct WalkSpec {
    pub strips: usize,
    pub spacing_m: f64,
    pub length_m: f64,
    /// `rtk` (2 cm white) or `autonomous` (1.5 m wandering over a minute).
    pub grade: &'static str,
    pub gnss_rate_hz: f64,
    /// The magnetometer's sample rate, Hz.
    pub sample_rate_hz: f64,
    /// Amplitude of the antenna's sway about the walker, each axis, m (0: none).
    pub sway_m: f64,
    /// Period of the sway, s (a pole rocking with the gait, slower than the fixes).
    pub sway_period_s: f64,
    pub seed: u64,
}

impl WalkSpec {
    /// `strips` strips 1 m apart and 20 m long, RTK at `gnss_rate_hz`, a 3 cm sway over 2.5 s.
    pub fn rtk(strips: usize, gnss_rate_hz: f64) -> Self {
        WalkSpec {
            strips,
            spacing_m: 1.0,
            length_m: 20.0,
            grade: "rtk",
            gnss_rate_hz,
            sample_rate_hz: 100.0,
            sway_m: 0.03,
            sway_period_s: 2.5,
            seed: 7,
        }
    }

    /// A short name for files and messages.
    pub fn name(&self) -> String {
        let samples = if self.sample_rate_hz == 100.0 {
            String::new()
        } else {
            format!("-{}sps", self.sample_rate_hz)
        };
        format!(
            "{}x{}-{}-{}hz{samples}",
            self.strips, self.spacing_m, self.grade, self.gnss_rate_hz
        )
    }
}

/// The walk of `spec` simulated in `root` (`sample_rate_hz` samples a second, one weak dipole
/// mid-site) and written as a headless session; the session's directory.
pub fn headless_walk(root: &Path, spec: &WalkSpec) -> PathBuf {
    let name = spec.name();
    let (survey, log) = (
        root.join(format!("{name}.csv")),
        root.join(format!("{name}.nmea")),
    );
    let mid = (
        0.5 * (spec.strips as f64 - 1.0) * spec.spacing_m,
        0.5 * spec.length_m,
    );
    let args: Vec<String> = [
        "simulate",
        "survey",
        "--sensor",
        "generic",
        "--rate",
        &spec.sample_rate_hz.to_string(),
        "--strips",
        &spec.strips.to_string(),
        "--spacing",
        &spec.spacing_m.to_string(),
        "--length",
        &spec.length_m.to_string(),
        "--speed",
        "1",
        "--pace-jitter",
        "0.08",
        "--target",
        &format!("{},{},0.8,1.0", mid.0, mid.1),
        "--seed",
        &spec.seed.to_string(),
        "--gnss-grade",
        spec.grade,
        "--gnss-rate",
        &spec.gnss_rate_hz.to_string(),
        "--origin-latlon",
        &format!("{},{}", ORIGIN_LAT_LON.0, ORIGIN_LAT_LON.1),
        "-o",
        survey.to_str().expect("a UTF-8 temp path"),
        "--gnss-out",
        log.to_str().expect("a UTF-8 temp path"),
    ]
    .map(String::from)
    .to_vec();
    let o = run(&args);
    assert!(o.status.success(), "{}", text(&o));
    let (fixes, _, _, _) = read_nmea_log(
        &std::fs::read_to_string(&log).expect("the simulated log"),
        Some(sim_frame()),
    );
    let dir = root.join(format!("session-{name}"));
    write_headless_session_at(
        &dir,
        spec.sample_rate_hz,
        &survey_samples(&survey),
        &swayed(&fixes, spec),
    );
    dir
}

/// The fixes moved by the antenna's sway: an ellipse of `sway_m` about the walker, one turn a
/// `sway_period_s` (lat/lon moved with x/y, as a receiver would report them).
pub fn swayed(fixes: &[Fix], spec: &WalkSpec) -> Vec<Fix> {
    if spec.sway_m <= 0.0 {
        return fixes.to_vec();
    }
    let frame = sim_frame();
    let w = std::f64::consts::TAU / spec.sway_period_s;
    fixes
        .iter()
        .map(|f| {
            let (x, y) = (
                f.x_m + spec.sway_m * (w * f.t).sin(),
                f.y_m + 0.6 * spec.sway_m * (w * f.t).cos(),
            );
            let (lat_deg, lon_deg) = frame.to_latlon(x, y);
            Fix {
                x_m: x,
                y_m: y,
                lat_deg,
                lon_deg,
                ..*f
            }
        })
        .collect()
}

/// A headless session in `dir`: `samples` and `fixes` (their `t` on the samples' clock), the
/// receiver's `[gnss]` with its frame, no plan — as `record --gnss` writes one.
pub fn write_headless_session(dir: &Path, samples: &[Sample], fixes: &[Fix]) {
    write_headless_session_at(dir, 100.0, samples, fixes);
}

/// [`write_headless_session`] of samples taken `rate_hz` times a second.
pub fn write_headless_session_at(dir: &Path, rate_hz: f64, samples: &[Sample], fixes: &[Fix]) {
    write_gnss_session(
        dir,
        rate_hz,
        samples,
        Some(fixes),
        GnssMeta::default(),
        None,
    );
}

/// What `map SESSION --json` made of a walk's lines.
#[derive(Clone, Debug)]
pub struct WalkLines {
    /// The lines found (the report's `strips`, one letter a line).
    pub lines: usize,
    pub spacing_m: Option<f64>,
    /// The report's notes and warnings (to see a doubt said).
    pub said: String,
    pub report: serde_json::Value,
}

/// `map SESSION --uncalibrated --json` plus `extra`, and its lines.
pub fn map_walk(dir: &Path, extra: &[&str]) -> WalkLines {
    let mut args: Vec<String> = vec![
        "map".into(),
        dir.display().to_string(),
        "--uncalibrated".into(),
        "--json".into(),
    ];
    args.extend(extra.iter().map(|s| s.to_string()));
    let o = run(&args);
    let said = text(&o);
    assert!(o.status.success(), "{said}");
    let report = json(&o);
    WalkLines {
        lines: report["strips"].as_str().map_or(0, str::len),
        spacing_m: report["line_spacing_m"].as_f64(),
        said,
        report,
    }
}
