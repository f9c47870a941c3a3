//! The calibration's honesty checks (issue 11): the fit-quality gate, spins compared before
//! they are united, the plausibility screen at partial coverage, and coverage by what the
//! directions determine.

use crate::support::sim::spin_for;
use crate::support::spin::{Partial, partial_spin, spin};
use fluxmap::Sample;
use fluxmap::calib::strategies::unite;
use fluxmap::calib::union::{compare_spins, gaps_between_s};
use fluxmap::calib::{CalibError, CalibOptions, CalibReport, LeftOutReason, calibrate};
use fluxmap::io::profiles::shipped;
use fluxmap::sim::run::{Scenario, simulate};
use fluxmap::sim::sensor::{SensorErrors, SensorModel};

/// A 60 s Mag-649 spin at 1 kHz whose offset is the spec's plus `extra_nt` on x, its clock
/// starting at `t0_s`.
fn mag649_spin(extra_nt: f64, t0_s: f64, seed: u64) -> Vec<Sample> {
    let profile = shipped("mag649").unwrap();
    let errors = SensorErrors {
        scale: [0.005, -0.005, 0.003],
        nonorthogonality_deg: [1.0, -0.8, 0.6],
        offset_nt: [100.0 + extra_nt, -100.0, 70.0],
        warmup_drift_nt: [0.0; 3],
    };
    let sensor = SensorModel::with_errors(&profile, errors);
    let mut sc = Scenario::new(sensor, spin_for(60.0, 36.0), seed);
    sc.chain.rate_hz = 1000.0;
    let mut s = simulate(&sc).expect("spin simulates").samples;
    s.iter_mut().for_each(|x| x.t += t0_s);
    s
}

fn mag649_options() -> CalibOptions {
    CalibOptions::for_profile(&shipped("mag649").unwrap())
}

/// The union's verdict: the united fit (whatever its quality) and the comparison's sentences.
fn union_verdict(spins: &[Vec<Sample>]) -> (CalibReport, Vec<String>) {
    let o = mag649_options();
    let lenient = CalibOptions {
        accept_poor_fit: true,
        ..o.clone()
    };
    let united = calibrate(&unite(spins), &lenient).expect("the union fits");
    let cmp = compare_spins(spins, &gaps_between_s(spins), &united.correction, &o);
    let names: Vec<String> = (1..=spins.len()).map(|i| format!("spin{i}.csv")).collect();
    (united, cmp.sentences(&names))
}

#[test]
fn good_spins_pass_the_gate_with_margin() {
    let o = mag649_options();
    for seed in [1, 2, 3] {
        let r = calibrate(&mag649_spin(0.0, 0.0, seed), &o).unwrap();
        eprintln!(
            "mag649 seed {seed}: residual {:.3} nT, explained {:.3} nT, ratio {:.2}, observability {:.2}",
            r.fit_quality.residual_nt,
            r.fit_quality.explained_nt,
            r.fit_quality.ratio,
            r.observability.ratio
        );
        assert!(r.fit_quality.ratio * 3.0 < fluxmap::calib::gate::POOR_FIT_RATIO);
    }
    // The tests' own deterministic spin, on the generic profile (noise measured on the spin).
    let r = calibrate(&spin(0.0, 120.0, 100.0, 30.0), &CalibOptions::default()).unwrap();
    eprintln!(
        "generic spin: residual {:.3} nT, noise {:.3} nT from the {}, ratio {:.2}",
        r.fit_quality.residual_nt,
        r.fit_quality.noise_nt,
        r.fit_quality.noise_from,
        r.fit_quality.ratio
    );
    assert!(r.fit_quality.ratio * 3.0 < fluxmap::calib::gate::POOR_FIT_RATIO);
}

#[test]
fn a_union_of_two_sensor_states_is_refused_naming_the_file() {
    for extra in [500.0, 20_000.0] {
        let spins = [mag649_spin(0.0, 0.0, 5), mag649_spin(extra, 0.0, 6)];
        for s in &spins {
            let alone = calibrate(s, &mag649_options());
            assert!(
                alone.is_ok(),
                "{extra} nT: each alone calibrates: {alone:?}"
            );
        }
        let (united, why) = union_verdict(&spins);
        eprintln!(
            "offsets {extra} nT apart: united ratio {:.0}, {why:?}",
            united.fit_quality.ratio
        );
        assert!(
            !why.is_empty(),
            "{extra} nT apart: the union must be refused"
        );
        assert!(
            why[0].contains("spin2.csv's offset differs from spin1.csv's"),
            "{why:?}"
        );
        // The gate refuses the union by itself too.
        assert!(
            matches!(
                calibrate(&unite(&spins), &mag649_options()),
                Err(CalibError::PoorFit { .. })
            ),
            "{extra} nT"
        );
    }
}

/// The readings of a spin within ±3° of its horizontal plane: a turn in one plane, which
/// cannot be fitted alone (`offset_x_nt` is the x offset it was simulated with).
fn equatorial_band(spin: Vec<Sample>, offset_x_nt: f64) -> Vec<Sample> {
    spin.into_iter()
        .filter(|s| {
            let v = [s.raw[0] - offset_x_nt, s.raw[1] + 100.0, s.raw[2] - 70.0];
            let b = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            (v[2] / b).abs() < 0.05
        })
        .collect()
}

#[test]
fn a_part_of_a_spin_from_another_sensor_state_is_named_though_it_cannot_be_fitted_alone() {
    // Seen: a band 20,000 nT off, refused alone, was cut from the union as "spikes" and the
    // union saved as a good fit.
    for extra in [500.0, 20_000.0] {
        let band = equatorial_band(mag649_spin(extra, 0.0, 6), 100.0 + extra);
        assert!(calibrate(&band, &mag649_options()).is_err(), "a band alone");
        let (_, why) = union_verdict(&[mag649_spin(0.0, 0.0, 5), band]);
        assert!(
            why.iter()
                .any(|w| w.contains("spin2.csv lies off the others' shell")),
            "{extra} nT: {why:?}"
        );
    }
    // The same sensor state's band only completes the spin: united without a word.
    let band = equatorial_band(mag649_spin(0.0, 0.0, 6), 100.0);
    let (united, why) = union_verdict(&[mag649_spin(0.0, 0.0, 5), band]);
    assert!(why.is_empty(), "{why:?}");
    assert!(!united.fit_quality.poor, "{:?}", united.fit_quality);
}

#[test]
fn two_warm_spins_ten_minutes_apart_are_united() {
    // 2 nT of warm-sensor offset drift between spins ten minutes apart.
    let spins = [mag649_spin(0.0, 0.0, 7), mag649_spin(2.0, 660.0, 8)];
    let (united, why) = union_verdict(&spins);
    assert!(why.is_empty(), "{why:?}");
    assert!(!united.fit_quality.poor, "{:?}", united.fit_quality);
    assert!(calibrate(&unite(&spins), &mag649_options()).is_ok());
}

#[test]
fn a_spin_with_spikes_still_calibrates() {
    let mut s = spin(0.0, 120.0, 100.0, 30.0);
    let every = 2000; // 0.05 %
    let mut spikes = 0;
    for (i, x) in s.iter_mut().enumerate().skip(every / 2).step_by(every) {
        x.raw[i % 3] += if i % 2 == 0 { 3_000.0 } else { -5_000.0 };
        spikes += 1;
    }
    let r = calibrate(&s, &CalibOptions::default()).unwrap();
    let cut: usize = r
        .left_out
        .iter()
        .filter(|l| matches!(l.reason, LeftOutReason::Glitch | LeftOutReason::Outlier))
        .map(|l| l.count)
        .sum();
    assert!(
        cut >= spikes && cut <= spikes + 2,
        "{cut} cut of {spikes} spikes"
    );
    assert!(
        !r.fit_quality.poor && r.quality_after.std_nt < 1.0,
        "{:?}",
        r.fit_quality
    );
}

/// Samples labelled glitches or outliers (none of these spins has one).
fn cut_as_glitches(r: &CalibReport) -> usize {
    r.left_out
        .iter()
        .filter(|l| matches!(l.reason, LeftOutReason::Glitch | LeftOutReason::Outlier))
        .map(|l| l.count)
        .sum()
}

#[test]
fn partial_coverage_verdicts_name_the_missing_turn() {
    let o = CalibOptions::default();
    let verdict = |p: Partial| calibrate(&partial_spin(p, 12_000), &o);
    // One hemisphere missing: accepted, with a note naming the turn, and nothing dropped.
    let hemi = verdict(Partial::Hemisphere).expect("a hemisphere is accepted");
    assert_eq!(cut_as_glitches(&hemi), 0, "{:?}", hemi.left_out);
    assert!(
        hemi.warnings
            .iter()
            .any(|w| w.contains("turn it about its x or y axis")),
        "{:?}",
        hemi.warnings
    );
    // Three orthogonal great circles: accepted with a note.
    let three = verdict(Partial::GreatCircles(3)).expect("three great circles are accepted");
    assert_eq!(cut_as_glitches(&three), 0, "{:?}", three.left_out);
    assert!(
        three
            .warnings
            .iter()
            .any(|w| w.contains("determine the calibration only in part")),
        "{:?}",
        three.warnings
    );
    // A 60° cap, two great circles, one plane: refused, each naming the turn.
    for (p, turn) in [
        (Partial::Cap(60.0), "about its x or y axis"),
        (Partial::GreatCircles(2), "about its z axis"),
        (Partial::Plane, "about its x or y axis"),
    ] {
        let e = verdict(p).expect_err("refused");
        eprintln!("{p:?}: {e}");
        assert!(
            matches!(
                e,
                CalibError::Unobservable { .. } | CalibError::Planar { .. }
            ),
            "{p:?}: {e:?}"
        );
        assert!(
            e.to_string().contains(&format!("turn it {turn}")),
            "{p:?}: {e}"
        );
    }
    eprintln!(
        "hemisphere: observability {:.3}, fit ratio {:.2}; three circles: {:.3}, {:.2}",
        hemi.observability.ratio,
        hemi.fit_quality.ratio,
        three.observability.ratio,
        three.fit_quality.ratio
    );
}
