//! A seed gives the same data every time, whatever the chunking of a live stream.

use crate::support::sim::spin_for;
use fluxmap::Sample;
use fluxmap::io::profiles::shipped;
use fluxmap::sim::{
    Activity, LiveConfig, LiveSim, OrientationState, Scenario, SensorModel, Walker, simulate,
};
use fluxmap::survey::plan::Plan;

fn spin(seed: u64) -> Vec<Sample> {
    let profile = shipped("mag648").unwrap();
    let sensor = SensorModel::from_profile(&profile, seed);
    let mut s = Scenario::new(sensor, spin_for(5.0, 60.0), seed);
    s.chain.analog_rate_hz = 20_000.0;
    simulate(&s).unwrap().samples
}

#[test]
fn the_same_seed_gives_the_same_samples_and_another_does_not() {
    let (a, b, c) = (spin(5), spin(5), spin(6));
    assert_eq!(a, b);
    assert_eq!(a.len(), 5000);
    assert_ne!(a, c);
    assert!(a.iter().all(|s| s.is_finite()));
}

/// Drives a live source through rest, spin and a small walk, advancing in steps of `step_s`,
/// with the activities asked for at the same times.
fn live_run(step_s: f64) -> (Vec<Sample>, Vec<OperatorStateSnapshot>) {
    let profile = shipped("mag649").unwrap();
    let plan = Walker::new(Plan {
        strips: 2,
        length_m: Some(4.0),
        ..Plan::example_site()
    });
    let mut live = LiveSim::new(
        &profile,
        LiveConfig {
            rate_hz: Some(500.0),
            seed: 3,
            plan: plan.clone(),
            ..LiveConfig::default()
        },
    );
    let schedule = [
        (2.0, Activity::Spin),
        (9.0, Activity::Walk(plan)),
        (40.0, Activity::Rest),
    ];
    let mut out = Vec::new();
    let mut states = Vec::new();
    let mut t = 0.0;
    for (at, activity) in schedule {
        while t + step_s < at {
            t += step_s;
            live.advance_to(t, &mut out);
        }
        live.advance_to(at, &mut out);
        t = at;
        states.push(OperatorStateSnapshot::of(&live));
        live.set_activity(activity);
    }
    while t < 45.0 {
        t += step_s;
        live.advance_to(t.min(45.0), &mut out);
    }
    states.push(OperatorStateSnapshot::of(&live));
    (out, states)
}

#[derive(Debug, PartialEq)]
struct OperatorStateSnapshot {
    activity: String,
    state: OrientationState,
    finished: bool,
}

impl OperatorStateSnapshot {
    fn of(live: &LiveSim) -> Self {
        let o = live.operator();
        OperatorStateSnapshot {
            activity: format!("{:?}", o.activity).chars().take(4).collect(),
            state: o.state,
            finished: o.walk_finished,
        }
    }
}

#[test]
fn live_stream_does_not_depend_on_chunking() {
    let (a, sa) = live_run(0.0137);
    let (b, sb) = live_run(0.5);
    let (c, sc) = live_run(3.0);
    assert_eq!(a.len(), 45 * 500 + 1);
    assert_eq!(a, b);
    assert_eq!(a, c);
    assert_eq!(sa, sb);
    assert_eq!(sa, sc);
    // Times are the converter's clock, continuous across calls.
    for w in a.windows(2) {
        assert!((w[1].t - w[0].t - 1.0 / 500.0).abs() < 1e-9);
    }
}

#[test]
fn live_operator_spins_walks_and_rests_when_done() {
    let profile = shipped("mag649").unwrap();
    let plan = Walker::new(Plan {
        strips: 2,
        length_m: Some(3.0),
        ..Plan::example_site()
    });
    let mut live = LiveSim::new(
        &profile,
        LiveConfig {
            rate_hz: Some(200.0),
            plan: plan.clone(),
            ..LiveConfig::default()
        },
    );
    let mut out = Vec::new();
    live.advance_to(1.0, &mut out);
    assert_eq!(live.operator().activity, Activity::Rest);
    assert_eq!(live.operator().state, OrientationState::Static);
    live.set_activity(Activity::Spin);
    live.advance_to(10.0, &mut out);
    assert_eq!(live.operator().state, OrientationState::Spin);
    live.set_activity(Activity::Walk(plan));
    let mut strips_seen = Vec::new();
    let mut t = 10.0;
    while !live.operator().walk_finished && t < 200.0 {
        t += 0.1;
        live.advance_to(t, &mut out);
        let o = live.operator();
        if o.scanning && strips_seen.last() != Some(&o.strip) {
            strips_seen.push(o.strip);
        }
    }
    let o = live.operator();
    assert!(o.walk_finished, "the walk should end");
    assert_eq!(o.activity, Activity::Rest);
    assert_eq!(strips_seen, vec![1, 2]);
    assert!(out.iter().all(|s| s.is_finite()));
}
