//! The walked survey: the simulated anomaly of a buried dipole against the analytic one, and
//! the walk itself (strips, scan/idle orientations) against the plan.

use fluxmap::io::profiles::shipped;
use fluxmap::sim::field::{Dipole, EarthField, FieldModel};
use fluxmap::sim::{MotionPlan, OrientationState, Scenario, SensorModel, Walker, simulate};
use fluxmap::survey::plan::Plan;

fn survey(targets: Vec<Dipole>, plan: Walker, seed: u64) -> (Scenario, fluxmap::sim::SimOutput) {
    let profile = shipped("mag649").unwrap();
    let sensor = SensorModel::from_profile(&profile, seed);
    let mut s = Scenario::new(sensor, MotionPlan::Survey(plan), seed);
    s.chain.rate_hz = 1000.0;
    s.chain.analog_rate_hz = 10_000.0;
    s.field = FieldModel::new(EarthField::from_elements(48_000.0, 63.0, 4.0), 0.0, targets);
    s.record_truth = true;
    let out = simulate(&s).unwrap();
    (s, out)
}

#[test]
fn measured_anomaly_peak_matches_the_analytic_dipole_within_2_percent() {
    let target = Dipole::new(1.0, 10.0, 0.7, 1.5).unwrap();
    let plan = Walker::new(Plan {
        strips: 3,
        spacing_m: 1.0,
        length_m: Some(20.0),
        ..Plan::example_site()
    });
    let (s, out) = survey(vec![target], plan, 7);
    let correction = s.sensor.true_correction();
    let earth_nt = s.field.earth().total_nt();
    let (mut measured, mut analytic, mut truth) = (0.0f64, 0.0f64, 0.0f64);
    for (sample, row) in out.samples.iter().zip(&out.truth) {
        // The strip that passes over the target.
        if row.strip != 2 || row.state != OrientationState::Scan {
            continue;
        }
        let m = correction.magnitude_nt(sample.raw) - earth_nt;
        let a = s.field.analytic_anomaly_nt([row.x_m, row.y_m, 0.0]);
        measured = measured.max(m);
        analytic = analytic.max(a);
        truth = truth.max(row.anomaly_nt);
    }
    eprintln!(
        "anomaly peak: measured {measured:.2} nT, truth {truth:.2} nT, analytic {analytic:.2} nT"
    );
    assert!(analytic > 100.0, "the target should stand out: {analytic}");
    assert!(
        ((measured - analytic) / analytic).abs() < 0.02,
        "{measured} vs {analytic}"
    );
    assert!(
        ((truth - analytic) / analytic).abs() < 0.02,
        "{truth} vs {analytic}"
    );
}

#[test]
fn walk_follows_the_plan_and_the_strongest_axis_flips_between_scan_and_idle() {
    let plan = Walker::new(Plan {
        strips: 4,
        spacing_m: 0.5,
        length_m: Some(6.0),
        ..Plan::example_site()
    });
    let (_, out) = survey(Vec::new(), plan.clone(), 8);
    let mut strips = Vec::new();
    let (mut scan_y, mut idle_y) = (Vec::new(), Vec::new());
    for (sample, row) in out.samples.iter().zip(&out.truth) {
        match row.state {
            OrientationState::Scan => {
                if strips.last() != Some(&row.strip) {
                    strips.push(row.strip);
                }
                assert!((row.x_m - plan.plan.strip_x_m(row.strip as usize - 1)).abs() < 1e-9);
                assert!(row.y_m >= -1e-9 && row.y_m <= plan.strip_length_m() + 1e-9);
                scan_y.push(sample.raw[1]);
            }
            OrientationState::Idle => {
                assert_eq!(row.strip, 0);
                idle_y.push(sample.raw[1]);
            }
            _ => {}
        }
    }
    assert_eq!(strips, vec![1, 2, 3, 4]);
    // The scan orientation points the sensor's y axis south (x west): y reads −B_h, idle +B_h.
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (s, i) = (mean(&scan_y), mean(&idle_y));
    eprintln!("sensor y axis: scan {s:.0} nT, idle {i:.0} nT");
    assert!(s < -15_000.0 && i > 15_000.0, "scan {s}, idle {i}");
    // Zig-zag: the first strip runs north, the second south.
    let first = out.truth.iter().find(|r| r.strip == 2).unwrap();
    assert!(
        (first.y_m - plan.strip_length_m()).abs() < 0.05,
        "strip 2 starts at the top: {}",
        first.y_m
    );
}

#[test]
fn pace_varies_within_the_jitter() {
    let plan = Walker {
        plan: Plan {
            strips: 6,
            length_m: Some(10.0),
            ..Plan::example_site()
        },
        pace_jitter: 0.05,
        ..Walker::default()
    };
    let (_, out) = survey(Vec::new(), plan.clone(), 9);
    for m in 1..=plan.plan.strips as u32 {
        let rows: Vec<_> = out.truth.iter().filter(|r| r.strip == m).collect();
        let duration = rows.last().unwrap().t - rows.first().unwrap().t;
        let pace = plan.strip_length_m() / duration;
        assert!(
            (pace / plan.plan.speed_m_s - 1.0).abs() <= 0.051,
            "strip {m}: {pace} m/s"
        );
    }
}

#[test]
fn the_economical_analog_rate_gives_the_same_survey_as_50_khz() {
    let profile = shipped("mag649").unwrap();
    let plan = Walker::new(Plan {
        strips: 2,
        length_m: Some(6.0),
        ..Plan::example_site()
    });
    let run = |analog_hz: f64| {
        let sensor = SensorModel::from_profile(&profile, 12);
        let mut s = Scenario::new(sensor, MotionPlan::Survey(plan.clone()), 12);
        s.chain.rate_hz = 3000.0;
        if analog_hz > 0.0 {
            s.chain.analog_rate_hz = analog_hz;
        }
        s.field = FieldModel::new(
            EarthField::default(),
            20.0,
            vec![Dipole::new(1.0, 3.0, 0.5, 1.0).unwrap()],
        );
        s.record_truth = true;
        (s.chain.analog_rate_hz, simulate(&s).unwrap())
    };
    let (economical_hz, cheap) = run(0.0);
    let (_, full) = run(50_000.0);
    assert!(economical_hz < 20_000.0, "{economical_hz}");
    assert_eq!(cheap.samples.len(), full.samples.len());
    let (mut worst_total, mut worst_scan) = (0.0f64, 0.0f64);
    for ((a, b), row) in cheap.samples.iter().zip(&full.samples).zip(&full.truth) {
        worst_total = worst_total.max((a.magnitude_nt() - b.magnitude_nt()).abs());
        if row.state == OrientationState::Scan {
            for i in 0..3 {
                worst_scan = worst_scan.max((a.raw[i] - b.raw[i]).abs());
            }
        }
    }
    eprintln!(
        "economical ({economical_hz} Hz) vs 50 kHz analog: |B| differs by at most {worst_total:.4} nT, \
         components while scanning by {worst_scan:.4} nT"
    );
    // The noise draws are the same. What is left is the filter's delay, a few µs shorter at
    // the lower rate: it moves the vector by up to ~1 nT during a 180° turn but leaves |B|
    // and the slowly wobbling scan alone (to a few hundredths of a nT, and a code).
    assert!(worst_total < 0.1, "|B|: {worst_total} nT");
    assert!(worst_scan < 0.1, "scan: {worst_scan} nT");
}
