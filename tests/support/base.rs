//! Base-station files for `map --base`: a quiet record (45,000 nT and a sway of a few nT) over
//! a span, written as `t,total`, and the span of a survey file's times to cover.

use std::path::Path;

/// A quiet base station's rows (t s, total nT) from `from_s` to `to_s`, one every `step_s`.
pub fn quiet_base(from_s: f64, to_s: f64, step_s: f64) -> Vec<(f64, f64)> {
    let n = ((to_s - from_s) / step_s).floor() as usize;
    (0..=n)
        .map(|k| {
            let t = from_s + k as f64 * step_s;
            (t, 45_000.0 + 3.0 * (t / 60.0).sin())
        })
        .collect()
}

/// Writes `rows` as a base-station CSV (`t,total`; row k on file line k + 2).
pub fn write_base(path: &Path, rows: &[(f64, f64)]) {
    let mut s = String::from("t,total\n");
    for (t, v) in rows {
        s.push_str(&format!("{t},{v}\n"));
    }
    std::fs::write(path, s).unwrap();
}

/// The first and last time of a survey CSV with a header and the time first, s.
pub fn time_span_s(survey: &Path) -> (f64, f64) {
    let text = std::fs::read_to_string(survey).unwrap();
    let times: Vec<f64> = text
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').next()?.parse().ok())
        .collect();
    (times[0], times[times.len() - 1])
}
