//! Property tests of the simulator's invariants.

use fluxmap::io::profiles::shipped;
use fluxmap::sim::field::Dipole;
use fluxmap::sim::{Activity, LiveConfig, LiveSim, SensorErrors, SensorModel};
use proptest::prelude::*;

fn errors() -> impl Strategy<Value = SensorErrors> {
    (
        prop::array::uniform3(-0.05f64..0.05),
        prop::array::uniform3(-5.0f64..5.0),
        prop::array::uniform3(-1000.0f64..1000.0),
    )
        .prop_map(|(scale, nonorthogonality_deg, offset_nt)| SensorErrors {
            scale,
            nonorthogonality_deg,
            offset_nt,
            warmup_drift_nt: [0.0; 3],
        })
}

proptest! {
    #![proptest_config(crate::support::props::cases(64))]

    /// The exposed true correction undoes the DC response for any errors.
    #[test]
    fn true_correction_inverts_the_dc_response(e in errors(), h in prop::array::uniform3(-60_000.0f64..60_000.0)) {
        let sensor = SensorModel::with_errors(&shipped("mag649").unwrap(), e);
        let back = sensor.true_correction().apply(sensor.dc_response(h));
        for i in 0..3 {
            prop_assert!((back[i] - h[i]).abs() < 1e-7, "{back:?} vs {h:?}");
        }
    }

    /// A dipole's field falls as 1/r³ along any ray from it.
    #[test]
    fn dipole_field_falls_as_the_cube_of_distance(
        dir in prop::array::uniform3(-1.0f64..1.0),
        m in 0.1f64..10.0,
        r in 0.3f64..5.0,
    ) {
        let n = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
        prop_assume!(n > 0.1);
        let u = [dir[0] / n, dir[1] / n, dir[2] / n];
        let d = Dipole::new(0.0, 0.0, 1.0, m).unwrap();
        let at = |k: f64| d.field_nt([k * u[0], k * u[1], k * u[2] - 1.0], [0.0, 0.6, -0.8]);
        let (near, far) = (at(r), at(2.0 * r));
        for i in 0..3 {
            prop_assert!((near[i] - 8.0 * far[i]).abs() <= 1e-9 * near[i].abs().max(1.0));
        }
    }
}

proptest! {
    #![proptest_config(crate::support::props::cases(12))]

    /// However the live stream is chunked, it gives the same samples.
    #[test]
    fn live_chunking_never_changes_the_samples(steps in prop::collection::vec(0.001f64..0.7, 1..60)) {
        let profile = shipped("mag648").unwrap();
        let config = LiveConfig { rate_hz: Some(100.0), seed: 8, ..LiveConfig::default() };
        let (mut a, mut b) = (LiveSim::new(&profile, config.clone()), LiveSim::new(&profile, config));
        for live in [&mut a, &mut b] {
            live.advance_to(0.5, &mut Vec::new());
            live.set_activity(Activity::Spin);
        }
        let (mut sa, mut sb) = (Vec::new(), Vec::new());
        let mut t = 0.5;
        for s in &steps {
            t += s;
            a.advance_to(t, &mut sa);
        }
        b.advance_to(t, &mut sb);
        prop_assert_eq!(sa, sb);
    }
}
