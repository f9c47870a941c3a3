//! Processing options on generated walks: destagger, diurnal correction from a base station,
//! and the study's rule and unlevelled anomaly for comparison.

use crate::support::survey::Walk;
use fluxmap::survey::pipeline::{Levelling, MapOptions, SurveyMap, map_survey};
use fluxmap::survey::process::BaseStation;
use fluxmap::survey::segment::HeadingRule;

fn map(w: &Walk, o: MapOptions, base: Option<&BaseStation>) -> SurveyMap {
    let out = w.run();
    map_survey(&out.samples, &[], &out.correction, base, &o).unwrap()
}

fn worst_target_error(w: &Walk, m: &SurveyMap) -> f64 {
    w.dipoles
        .iter()
        .map(|d| {
            m.targets
                .targets
                .iter()
                .map(|t| (t.x_m - d.x_m).hypot(t.y_m - d.y_m))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

#[test]
fn destagger_finds_and_removes_a_sensor_carried_ahead() {
    let w = Walk {
        sensor_ahead_m: 0.25,
        seed: 41,
        ..Walk::default()
    };
    let plain = map(&w, w.map_options(), None);
    let fixed = map(
        &w,
        MapOptions {
            plan: w.plan(),
            destagger: true,
            ..MapOptions::default()
        },
        None,
    );
    let e = fixed.stagger_m.expect("a stagger");
    eprintln!(
        "stagger {e:+.3} m (truth −0.25); worst target error {:.3} m → {:.3} m",
        worst_target_error(&w, &plain),
        worst_target_error(&w, &fixed)
    );
    assert!((e + 0.25).abs() < 0.05, "{e}");
    assert!(worst_target_error(&w, &fixed) < 0.15);
    assert!(worst_target_error(&w, &fixed) < worst_target_error(&w, &plain));
}

#[test]
fn base_station_removes_a_diurnal_swing_levelling_cannot() {
    // 15 nT with a 40 s period: faster than a strip, so per-strip levelling cannot take it out.
    let w = Walk {
        diurnal: Some((15.0, 40.0)),
        seed: 42,
        ..Walk::default()
    };
    let out = w.run();
    let until = out.samples.last().unwrap().t;
    let base = BaseStation::new(w.base_station(until));
    let o = w.map_options();
    let without = map_survey(&out.samples, &[], &out.correction, None, &o).unwrap();
    let with = map_survey(&out.samples, &[], &out.correction, Some(&base), &o).unwrap();
    let calm = Walk {
        diurnal: None,
        ..w.clone()
    };
    let reference = map(&calm, o.clone(), None).targets.noise_sigma_nt;
    let (a, b) = (without.targets.noise_sigma_nt, with.targets.noise_sigma_nt);
    eprintln!(
        "robust σ of the map: calm day {reference:.2} nT; diurnal swing {a:.2} nT, corrected by the base {b:.2} nT"
    );
    assert!(a > 1.4 * reference, "{a} vs {reference}");
    assert!(
        (b - reference).abs() < 0.1 * reference,
        "{b} vs {reference}"
    );
    assert!(worst_target_error(&w, &with) < 0.25);
}

#[test]
fn study_rule_and_unlevelled_anomaly_still_map_a_clean_walk() {
    // The study's own choices (literal threshold, no trimming, mean removed): a reference the
    // robust chain must not be worse than.
    let w = Walk {
        seed: 43,
        drift_nt_per_h: 0.0,
        wobble_deg: 0.5,
        ..Walk::default()
    };
    let study = map(
        &w,
        MapOptions {
            plan: w.plan(),
            heading: HeadingRule {
                scan_sign: fluxmap::survey::segment::ScanSign::Auto,
                ..HeadingRule::study()
            },
            levelling: Levelling::GlobalMean,
            ..MapOptions::default()
        },
        None,
    );
    let robust = map(&w, w.map_options(), None);
    assert_eq!(study.segmentation.found(), w.strips);
    eprintln!(
        "worst target error: study chain {:.3} m, robust chain {:.3} m",
        worst_target_error(&w, &study),
        worst_target_error(&w, &robust)
    );
    assert!(worst_target_error(&w, &robust) <= 0.25);
    assert!(worst_target_error(&w, &study) < 1.0);
}
