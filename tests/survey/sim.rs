//! The survey chain on the simulator's walks (`fluxmap::sim`): a Mag-649 calibrated from a
//! simulated spin, then walked over three dipoles with pace jitter, wobble and 20 nT/h drift.
//! Segmentation against the simulator's truth, every target found and placed, depth within 30 %.

use crate::support::sim::spin_for;
use crate::support::survey::{assert_spans_agree, nearest_target, placement_errors};
use fluxmap::calib::{CalibOptions, calibrate};
use fluxmap::io::profiles::resolve_sensor;
use fluxmap::sim::field::{Dipole, EarthField, FieldModel};
use fluxmap::sim::motion::{OrientationState, Walker};
use fluxmap::sim::run::{MotionPlan, Scenario, SimOutput, simulate};
use fluxmap::sim::sensor::SensorModel;
use fluxmap::survey::dipole::FieldDirection;
use fluxmap::survey::pipeline::{MapOptions, map_survey};
use fluxmap::survey::plan::{Pattern, Plan};
use fluxmap::survey::targets::TargetOptions;

const RATE_HZ: f64 = 250.0;

struct Run {
    walk: Walker,
    dipoles: Vec<Dipole>,
    out: SimOutput,
    correction: fluxmap::calib::Correction,
}

fn run(seed: u64, pattern: Pattern) -> Run {
    let profile = resolve_sensor("mag649").unwrap();
    let sensor = SensorModel::from_profile(&profile, seed);
    // Calibrate from a simulated spin, as in the field.
    let mut spin = Scenario::new(sensor.clone(), spin_for(60.0, 36.0), seed + 100);
    spin.chain.rate_hz = RATE_HZ;
    let spin_out = simulate(&spin).unwrap();
    let cal = calibrate(&spin_out.samples, &CalibOptions::for_profile(&profile)).unwrap();
    let walk = Walker::new(Plan {
        strips: 21,
        spacing_m: 0.5,
        length_m: Some(12.0),
        pattern,
        ..Plan::example_site()
    });
    let dipoles = vec![
        Dipole::new(2.1, 3.2, 0.9, 0.3).unwrap(),
        Dipole::new(7.3, 4.1, 0.7, 1.0).unwrap(),
        Dipole::new(4.6, 8.9, 0.5, 3.0).unwrap(),
    ];
    let mut sc = Scenario::new(sensor, MotionPlan::Survey(walk.clone()), seed);
    sc.chain.rate_hz = RATE_HZ;
    sc.field = FieldModel::new(EarthField::default(), 20.0, dipoles.clone());
    sc.record_truth = true;
    let out = simulate(&sc).unwrap();
    Run {
        walk,
        dipoles,
        out,
        correction: cal.correction,
    }
}

fn options(r: &Run) -> MapOptions {
    let e = EarthField::default();
    MapOptions {
        plan: Plan {
            rate_hz: RATE_HZ,
            ..r.walk.plan.clone()
        },
        targets: TargetOptions {
            field: FieldDirection {
                inclination_deg: e.inclination_deg(),
                declination_deg: e.declination_deg(),
            },
            ..TargetOptions::default()
        },
        ..MapOptions::default()
    }
}

#[test]
fn simulated_survey_segments_and_maps_within_the_acceptance() {
    for (seed, pattern) in [
        (31, Pattern::ZigZag),
        (32, Pattern::ZigZag),
        (33, Pattern::Parallel),
    ] {
        let r = run(seed, pattern);
        let map = map_survey(&r.out.samples, &[], &r.correction, None, &options(&r)).unwrap();
        // Segmentation against the truth: scan = held in the scan orientation on a strip.
        let mask = map.segmentation.scan_mask(r.out.samples.len());
        let agree = mask
            .iter()
            .zip(&r.out.truth)
            .filter(|(m, t)| **m == (t.state == OrientationState::Scan))
            .count();
        let share = agree as f64 / mask.len() as f64;
        eprintln!(
            "sim seed {seed} {pattern:?}: segmentation {:.3} %, {} strips of {}",
            100.0 * share,
            map.segmentation.found(),
            r.walk.plan.strips
        );
        assert!(share >= 0.995, "seed {seed}: {share}");
        assert_eq!(
            map.segmentation.found(),
            r.walk.plan.strips,
            "{:?}",
            map.warnings
        );
        let mut matched = vec![false; map.targets.targets.len()];
        for d in &r.dipoles {
            let (k, t) = nearest_target(&map.targets.targets, d.x_m, d.y_m).expect("a target");
            matched[k] = true;
            let (err, peak, depth) = placement_errors(t, d.x_m, d.y_m, d.depth_m);
            eprintln!(
                "  {:.1} A·m² at {:.1} m: fit {err:.3} m, peak {peak:.3} m, depth {:.2} m ({:.0} %), moment {:.2}, R² {:.3}",
                d.moment_am2,
                d.depth_m,
                t.depth_m,
                100.0 * depth,
                t.moment_am2,
                t.quality
            );
            assert!(
                err <= 0.25 && peak <= 0.75 && depth <= 0.30,
                "seed {seed}: {t:?}"
            );
        }
        let false_targets = matched.iter().filter(|m| !**m).count();
        assert!(
            false_targets <= 1,
            "seed {seed}: {:#?}",
            map.targets.targets
        );
    }
}

#[test]
fn live_tracker_on_the_simulator_matches_offline() {
    use fluxmap::survey::live::StripTracker;
    let r = run(34, Pattern::ZigZag);
    let o = options(&r);
    let offline = map_survey(&r.out.samples, &[], &r.correction, None, &o).unwrap();
    let mut tr = StripTracker::new(o, r.correction);
    for batch in r.out.samples.chunks(250) {
        tr.push(batch);
    }
    tr.finish();
    // 64 ms at 250 Hz: the live levels come from a reservoir of the walk so far.
    assert_spans_agree(tr.strips(), &offline.strips, 16);
}

#[test]
fn live_tracker_follows_a_parallel_walk_given_a_scan_reference() {
    use fluxmap::survey::live::StripTracker;
    let r = run(35, Pattern::Parallel);
    let o = options(&r);
    let first_scan = r
        .out
        .truth
        .iter()
        .position(|t| t.state == OrientationState::Scan)
        .unwrap();
    let mut tr = StripTracker::new(o, r.correction);
    tr.set_scan_reference(r.out.samples[first_scan + 50].raw);
    for batch in r.out.samples.chunks(500) {
        tr.push(batch);
    }
    tr.finish();
    assert_eq!(tr.strips().len(), r.walk.plan.strips);
    let mid = |sp: fluxmap::survey::segment::StripSpan| (sp.start + sp.end) / 2;
    assert!(
        tr.strips()
            .iter()
            .all(|s| r.out.truth[mid(s.report.span)].state == OrientationState::Scan)
    );
    // The reference decides: told that idle is scan, the tracker maps the walks back.
    let first_idle = r.out.truth[..first_scan]
        .iter()
        .rposition(|t| t.state == OrientationState::Idle)
        .unwrap();
    assert_eq!(r.out.truth[first_idle].state, OrientationState::Idle);
    let mut wrong = StripTracker::new(options(&r), r.correction);
    wrong.set_scan_reference(r.out.samples[first_idle].raw);
    for batch in r.out.samples.chunks(500) {
        wrong.push(batch);
    }
    wrong.finish();
    assert!(!wrong.strips().is_empty());
    assert!(
        wrong
            .strips()
            .iter()
            .all(|s| r.out.truth[mid(s.report.span)].state != OrientationState::Scan)
    );
}
