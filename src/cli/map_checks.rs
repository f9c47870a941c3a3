//! What `map` says of a time base and a smoothing the map cannot stand on. Seen on main: a
//! survey whose time column was in milliseconds mapped strips thousands of metres long without
//! a word (where `calibrate` warns of the same file: its rule is shared here), and
//! `--smooth 1e9` averaged every strip to its mean, a flat map with no target and no remark.

use crate::survey::pipeline::SurveyMap;
use std::path::Path;

/// The warning for a survey `file` whose samples are `dt_s` apart (their median spacing) at a
/// pace of `speed_m_s`: `calibrate`'s rule ([`crate::calib::report::slow_samples_note`]), with
/// how far apart that puts them along a strip.
pub(super) fn slow_samples(file: &Path, dt_s: f64, speed_m_s: Option<f64>) -> Option<String> {
    let what = match speed_m_s.filter(|v| v.is_finite() && *v > 0.0) {
        Some(v) => format!(
            "a walked survey ({:.1} m apart along a strip at {v} m/s)",
            dt_s * v
        ),
        None => "a walked survey".into(),
    };
    crate::calib::report::slow_samples_note(dt_s, &what).map(|n| format!("{}: {n}", file.display()))
}

/// `--smooth S` (a centred moving average over S seconds of each strip) judged against the
/// strips `map` found: refused when the window is longer than half the median strip's walk
/// (every value then averages half its strip or more: what is levelled off next is the
/// anomaly itself); the warning when it spans more along a strip than `spacing_m`, the strips'
/// spacing (the map is then blurred along the strips more than it is sampled across them).
pub(super) fn smoothing(
    smooth_s: f64,
    map: &SurveyMap,
    spacing_m: Option<f64>,
) -> anyhow::Result<Option<String>> {
    if smooth_s <= 0.0 || map.strips.is_empty() {
        return Ok(None);
    }
    let durations: Vec<f64> = map.strips.iter().map(|s| s.t_end - s.t_start).collect();
    let strip_s = crate::survey::process::median(&durations);
    // The pace the strips were walked at, as the map placed them (walked_m is time × pace).
    let speed_m_s = map
        .strips
        .iter()
        .find(|s| s.t_end > s.t_start)
        .map_or(f64::NAN, |s| s.walked_m / (s.t_end - s.t_start));
    let window_m = smooth_s * speed_m_s;
    if smooth_s > 0.5 * strip_s {
        anyhow::bail!(
            "--smooth {smooth_s}: a window of {smooth_s} s is more than half a strip's walk (the median strip took {strip_s:.1} s, {:.1} m): it would average each strip's anomalies away and leave a flat map; smooth over less than {:.1} s (a fraction of a target's width at the walking pace)",
            strip_s * speed_m_s,
            0.5 * strip_s
        );
    }
    Ok(spacing_m
        .filter(|d| window_m > *d)
        .map(|d| {
            format!(
                "--smooth {smooth_s} s spans {window_m:.2} m along a strip, more than the {d} m between strips: targets are blurred along the strips more than the strips sample them across"
            )
        }))
}
