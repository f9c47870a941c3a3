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
