//! GNSS helpers: the public dashcam log, a walk's fixes from the simulated receiver, and the
//! frame the simulator lays its plan in.
#![allow(dead_code)]

use super::survey::WalkOut;
use fluxmap::sim::gnss::{GnssGrade, GnssSimOptions, simulate_fixes};
use fluxmap::survey::geo::LocalFrame;
use fluxmap::survey::gnss_track::Fix;
use std::path::PathBuf;

/// A car dashcam's u-blox-style log, St Petersburg 2016 (tests/fixtures/nmea/README.md).
pub fn dashcam_log() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/nmea/dashcam_spb_2016.nmea")
}

/// The plan's (0, 0) on the globe in the GNSS tests: a field near Uppsala.
pub const ORIGIN_LAT_LON: (f64, f64) = (59.8586, 17.6389);

pub fn sim_frame() -> LocalFrame {
    LocalFrame::about(ORIGIN_LAT_LON.0, ORIGIN_LAT_LON.1).expect("a place")
}

/// The walk's true sensor track as (t, x, y).
pub fn walk_track(out: &WalkOut) -> Vec<(f64, f64, f64)> {
    out.samples
        .iter()
        .zip(&out.xy)
        .map(|(s, (x, y))| (s.t, *x, *y))
        .collect()
}

/// Fixes of the simulated receiver along a walk, in `sim_frame()` (x east, y north = the plan's).
pub fn walk_fixes(out: &WalkOut, grade: GnssGrade, seed: u64) -> Vec<Fix> {
    let o = GnssSimOptions {
        grade,
        rate_hz: 5.0,
        dropout_every_s: 15.0,
        dropout_s: 1.0,
        seed,
    };
    simulate_fixes(&walk_track(out), &sim_frame(), &o)
}

/// The three dipoles of the GNSS walks on the command line: (x, y, depth, moment), the plan's
/// metres (the defaults of `survey::Walk`).
pub const CLI_DIPOLES: [(f64, f64, f64, f64); 3] = [
    (2.1, 3.2, 0.9, 0.3),
    (7.3, 4.1, 0.7, 1.0),
    (4.6, 8.9, 0.5, 3.0),
];

/// The plan of the GNSS walks on the command line (`simulate survey` and `map` both take it).
pub const CLI_PLAN: &str = "--strips 21 --spacing 0.5 --length 12 --speed 1";

/// [`CLI_PLAN`] as a [`Plan`], at the simulator's 250 Hz.
pub fn cli_plan() -> fluxmap::survey::plan::Plan {
    fluxmap::survey::plan::Plan {
        strips: 21,
        spacing_m: 0.5,
        length_m: Some(12.0),
        speed_m_s: 1.0,
        rate_hz: 250.0,
        ..fluxmap::survey::plan::Plan::default()
    }
}

/// `simulate survey` of the three dipoles, paced sloppily, with its receiver written as NMEA
/// (`grade`: rtk or autonomous): the survey CSV and the log, in `dir`.
pub fn simulate_survey_with_gnss(
    dir: &std::path::Path,
    grade: &str,
    seed: u64,
) -> (PathBuf, PathBuf) {
    let (survey, log) = (
        dir.join(format!("walk-{grade}.csv")),
        dir.join(format!("walk-{grade}.nmea")),
    );
    let mut args: Vec<String> = ["simulate", "survey", "--sensor", "generic", "--rate", "250"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    args.extend(CLI_PLAN.split_whitespace().map(String::from));
    for (x, y, d, m) in CLI_DIPOLES {
        args.extend(["--target".into(), format!("{x},{y},{d},{m}")]);
    }
    args.extend(
        [
            "--pace-jitter",
            "0.08",
            "--markers",
            "--seed",
            &seed.to_string(),
            "--gnss-grade",
            grade,
            "--origin-latlon",
            &format!("{},{}", ORIGIN_LAT_LON.0, ORIGIN_LAT_LON.1),
            "-o",
        ]
        .map(String::from),
    );
    args.push(survey.display().to_string());
    args.push("--gnss-out".into());
    args.push(log.display().to_string());
    let o = super::cmd::run(&args);
    assert!(o.status.success(), "{}", super::cmd::text(&o));
    (survey, log)
}

/// A point of the GNSS-positioned map (UTM easting, northing) in the plan's metres (the
/// simulator laid the plan's (0, 0) at `ORIGIN_LAT_LON`, x east, y north, in the same zone).
pub fn plan_xy_of(easting_m: f64, northing_m: f64) -> (f64, f64) {
    let f = sim_frame();
    (easting_m - f.origin_e_m, northing_m - f.origin_n_m)
}

/// A receiver's output for a straight walk north at 1 m/s from the plan's origin: one string
/// per epoch (its GGA, RMC and GST, CRLF-ended), `rate_hz` epochs a second from UTC `utc0_s`.
pub fn nmea_epochs(n: usize, rate_hz: f64, utc0_s: f64) -> Vec<String> {
    let f = sim_frame();
    (0..n)
        .map(|k| {
            let dt = k as f64 / rate_hz;
            let (lat, lon) = f.to_latlon(1.0, 1.0 + dt);
            let fix = Fix {
                t: dt,
                utc_s: Some(utc0_s + dt),
                lat_deg: lat,
                lon_deg: lon,
                x_m: 1.0,
                y_m: 1.0 + dt,
                quality: fluxmap::survey::gnss_track::FixQuality::RtkFixed,
                hdop: Some(0.7),
                sigma_m: Some(0.02),
            };
            fluxmap::io::gnss::fix_sentences(&fix, (16, 12, 26))
                .into_iter()
                .map(|s| s + "\r\n")
                .collect()
        })
        .collect()
}

/// The fixes of a session's `positions.csv` (on the session's clock, in its first fix's frame).
pub fn session_positions(dir: &std::path::Path) -> Vec<Fix> {
    use fluxmap::io::gnss::{FixClock, positions::read_positions};
    read_positions(&dir.join("positions.csv"), FixClock::Arrival, None)
        .expect("positions.csv reads")
        .0
}

/// A receiver's log with bad sentences at known lines, some of them inside an epoch that itself
/// gives no fix (its reject is known only when the next epoch begins): the text (CRLF-ended)
/// and, in line order, each reject's 1-based line and a word of its reason. Epochs 0.2 s apart
/// from UTC 36,000 s, near the plan's origin.
pub fn nmea_with_rejects() -> (String, Vec<(u64, &'static str)>) {
    use fluxmap::io::gnss::nmea::{Gga, Rmc, format_gga, format_rmc, with_checksum};
    let f = sim_frame();
    let at = |k: usize| f.to_latlon(1.0, 1.0 + 0.2 * k as f64);
    let gga = |k: usize, quality: u8, hdop: f64| {
        let (lat, lon) = at(k);
        format_gga(&Gga {
            talker: "GN".into(),
            utc_s: Some(36_000.0 + 0.2 * k as f64),
            lat_deg: Some(lat),
            lon_deg: Some(lon),
            quality,
            satellites: Some(12),
            hdop: Some(hdop),
            altitude_m: Some(20.0),
        })
    };
    let rmc = |k: usize, valid: bool| {
        let (lat, lon) = at(k);
        format_rmc(&Rmc {
            talker: "GN".into(),
            utc_s: Some(36_000.0 + 0.2 * k as f64),
            valid,
            lat_deg: valid.then_some(lat),
            lon_deg: valid.then_some(lon),
            speed_knots: None,
            course_deg: None,
            date: Some((16, 12, 26)),
        })
    };
    let lines = [
        gga(0, 4, 0.7),
        rmc(0, true),
        // Epoch 1 gives no fix (quality 0); two bad lines come before it is closed.
        gga(1, 0, 0.7),
        "hello from the receiver".to_string(),
        gga(1, 4, 0.7).replacen("GNGGA,", "GNGGA,9", 1),
        rmc(1, false),
        gga(2, 4, 0.7),
        // A corrupt field, then epoch 3 of an RMC without a fix, a bad checksum inside it.
        gga(3, 4, -1.2),
        rmc(3, false),
        with_checksum("GNGGA,broken").replacen('*', "0*", 1),
        gga(4, 4, 0.7),
        gga(5, 4, 0.7),
    ];
    let text = lines.iter().map(|l| format!("{l}\r\n")).collect();
    let rejects = vec![
        (3, "quality 0"),
        (4, "no leading '$'"),
        (5, "checksum mismatch"),
        (8, "dilution of precision below zero"),
        (9, "status V"),
        (10, "checksum mismatch"),
    ];
    (text, rejects)
}

/// `f` moved `dx_m` east and `dy_m` north in `sim_frame()` (its lat/lon with it), as a
/// receiver's glitch reports it.
pub fn moved(f: &Fix, dx_m: f64, dy_m: f64) -> Fix {
    let (x_m, y_m) = (f.x_m + dx_m, f.y_m + dy_m);
    let (lat_deg, lon_deg) = sim_frame().to_latlon(x_m, y_m);
    Fix {
        x_m,
        y_m,
        lat_deg,
        lon_deg,
        ..*f
    }
}

/// The fixes as a receiver's NMEA log (GGA, RMC, GST each, CRLF-ended), all on 1 Jan 2026.
pub fn nmea_text(fixes: &[Fix]) -> String {
    nmea_text_dated(fixes.iter().map(|f| (f, (1, 1, 26))))
}

/// Fixes each with its RMC date (day, month, two-digit year) as a receiver's NMEA log.
pub fn nmea_text_dated<'a>(fixes: impl IntoIterator<Item = (&'a Fix, (u32, u32, u32))>) -> String {
    fixes
        .into_iter()
        .flat_map(|(f, date)| fluxmap::io::gnss::fix_sentences(f, date))
        .map(|s| s + "\r\n")
        .collect()
}

/// The fixes of a simulated log (`simulate_survey_with_gnss`), in `sim_frame()`.
pub fn log_fixes(log: &std::path::Path) -> Vec<Fix> {
    fluxmap::io::gnss::read_nmea_log(
        &std::fs::read_to_string(log).expect("the simulated log"),
        Some(sim_frame()),
    )
    .0
}

/// `fixes` written as a loose `positions.csv` in `dir` (its UTM in the simulator's zone),
/// without dates (as a file written before positions.csv had them); its path.
pub fn write_positions(dir: &std::path::Path, fixes: &[Fix]) -> PathBuf {
    write_positions_dated(dir, fixes.iter().map(|f| (f, None)))
}

/// Fixes each with its UTC date (days since 1970, or none) as a loose `positions.csv` in
/// `dir`; its path.
pub fn write_positions_dated<'a>(
    dir: &std::path::Path,
    fixes: impl IntoIterator<Item = (&'a Fix, Option<i64>)>,
) -> PathBuf {
    std::fs::create_dir_all(dir).expect("a directory");
    let mut w = fluxmap::io::gnss::positions::PositionsWriter::open(dir).expect("positions.csv");
    for (f, day) in fixes {
        w.write(f, sim_frame().zone, day).expect("a row");
    }
    w.sync().expect("synced");
    dir.join("positions.csv")
}

/// `map SURVEY --gnss POSITIONS --json` (the plan of [`CLI_PLAN`]), and its output.
pub fn map_survey(survey: &std::path::Path, positions: &std::path::Path) -> std::process::Output {
    let mut args: Vec<String> = vec!["map".into(), survey.display().to_string()];
    args.extend(["--uncalibrated", "--json", "--gnss"].map(String::from));
    args.push(positions.display().to_string());
    args.extend(CLI_PLAN.split_whitespace().map(String::from));
    super::cmd::run_no_color(&args)
}
