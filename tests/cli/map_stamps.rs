//! `map` of a survey whose logger stamps whole seconds (fifty or a hundred rows share each
//! stamp). Seen on main: exit 0, no word, a target of the wrong amplitude at the wrong place;
//! every stamp 0 gave "0 targets", exit 0. Now coarse stamps of a steady sampler are re-stamped
//! evenly and said; stamps all equal are refused naming the time column.

use crate::support::cmd::{json, targets_xy};
use crate::support::site::{Site, s, stderr};
use std::path::{Path, PathBuf};

/// A copy of the survey `from` as `name` with each time changed by `stamp`.
fn restamped(site: &Site, from: &Path, name: &str, stamp: impl Fn(f64) -> f64) -> PathBuf {
    let text = std::fs::read_to_string(from).unwrap();
    let mut lines = text.lines();
    let mut out = vec![lines.next().unwrap().to_string()];
    for l in lines {
        let (t, rest) = l.split_once(',').unwrap();
        out.push(format!("{},{rest}", stamp(t.parse().unwrap())));
    }
    let p = site.path(name);
    std::fs::write(&p, out.join("\n") + "\n").unwrap();
    p
}

fn map_json(site: &Site, survey: &Path, cal: &Path) -> std::process::Output {
    site.run(&site.map_args(survey, cal, &["--json"]))
}

#[test]
fn whole_second_stamps_are_restamped_and_said_and_map_as_the_fine_ones() {
    let site = Site::new();
    let (_, cal) = site.spin_and_calibration();
    let fine = site.survey("survey.csv");
    let coarse = restamped(&site, &fine, "coarse.csv", f64::floor);
    let o = map_json(&site, &fine, &cal);
    assert!(o.status.success(), "{}", stderr(&o));
    let want = json(&o);
    let o = map_json(&site, &coarse, &cal);
    assert!(o.status.success(), "{}", stderr(&o));
    let got = json(&o);
    let warnings = got["warnings"].to_string();
    assert!(
        warnings.contains("coarse") && warnings.contains("taken from the rate"),
        "{warnings}"
    );
    let (w, g) = (targets_xy(&want), targets_xy(&got));
    assert_eq!(w.len(), g.len(), "{want} vs {got}");
    for (a, b) in w.iter().zip(&g) {
        let d = ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt();
        assert!(d < 0.1, "target moved {d} m: {a:?} vs {b:?}");
    }
    let amp = |r: &serde_json::Value| r["targets"][0]["amplitude_nt"].as_f64().unwrap();
    assert!(
        (amp(&want) - amp(&got)).abs() < 0.05 * amp(&want).abs(),
        "{want} vs {got}"
    );
}

#[test]
fn stamps_all_equal_are_refused_naming_the_time_column() {
    let site = Site::new();
    let (_, cal) = site.spin_and_calibration();
    let fine = site.survey("survey.csv");
    let zero = restamped(&site, &fine, "zero.csv", |_| 0.0);
    let o = map_json(&site, &zero, &cal);
    assert!(!o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains(s(&zero)) && e.contains("time column"), "{e}");
}
