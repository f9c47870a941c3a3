//! Arbitrary input never panics: the readers on arbitrary bytes, the engine on arbitrary
//! samples. A refusal is fine; a panic is a defect.

use fluxmap::Sample;
use fluxmap::calib::{CalibOptions, LiveCalibrator, calibrate};
use fluxmap::io::readers::{ReadOptions, parse_recording};
use proptest::prelude::*;
use std::path::Path;

fn value() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -100_000.0f64..100_000.0,
        1 => Just(0.0),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(1e300),
        1 => Just(-1e-300),
    ]
}

fn sample() -> impl Strategy<Value = Sample> {
    (value(), value(), value(), value()).prop_map(|(t, x, y, z)| Sample::new(t, [x, y, z]))
}

proptest! {
    #![proptest_config(crate::support::props::cases(64))]

    #[test]
    fn csv_and_lvm_readers_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2000)) {
        for name in ["f.csv", "f.lvm"] {
            let _ = parse_recording(&bytes, Path::new(name), &ReadOptions::default());
        }
    }

    #[test]
    fn text_like_input_never_panics(lines in proptest::collection::vec("[-0-9eE.,;\t nNaI*#X_a-z]{0,40}", 0..60)) {
        let text = lines.join("\n");
        for prefix in ["", "t,x,y,z\n", "LabVIEW Measurement\nSeparator\tTab\n***End_of_Header***\nX_Value\ta\tb\tc\n"] {
            let bytes = format!("{prefix}{text}").into_bytes();
            for name in ["f.csv", "f.lvm"] {
                let _ = parse_recording(&bytes, Path::new(name), &ReadOptions::default());
            }
        }
    }

    #[test]
    fn the_engine_never_panics(samples in proptest::collection::vec(sample(), 0..300)) {
        let o = CalibOptions { min_samples: 5, ..CalibOptions::for_profile(&fluxmap::io::profiles::shipped("mag648").unwrap()) };
        let _ = calibrate(&samples, &o);
        let _ = calibrate(&samples, &o.plain_algebraic());
        let mut live = LiveCalibrator::new(o);
        for c in samples.chunks(7) {
            live.push(c);
            let _ = live.fit();
        }
        let _ = live.rate_limit_deg_s();
    }
}

/// A good spin, then damaged: spikes, NaNs, stuck readings, times that jump back or repeat.
fn damaged_spin(n: usize, damage: &[(usize, u8, f64)]) -> Vec<Sample> {
    let mut s: Vec<Sample> = (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let phi = std::f64::consts::TAU * 6.0 * i as f64 / n as f64;
            Sample::new(
                i as f64 / 250.0,
                [
                    45_000.0 * r * phi.cos() + 80.0,
                    45_000.0 * r * phi.sin(),
                    45_000.0 * z - 40.0,
                ],
            )
        })
        .collect();
    for &(at, kind, v) in damage {
        let i = at % n;
        match kind % 5 {
            0 => s[i].raw[(v.abs() as usize) % 3] += v * 1000.0,
            1 => s[i].raw[1] = f64::NAN,
            2 => s[i].t -= v.abs(),
            3 => s[i].t = s[i.saturating_sub(1)].t,
            _ => s[i].raw = s[i.saturating_sub(1)].raw,
        }
    }
    s
}

proptest! {
    #![proptest_config(crate::support::props::cases(32))]

    #[test]
    fn a_damaged_spin_never_panics_and_mostly_calibrates(
        damage in proptest::collection::vec((0usize..5000, any::<u8>(), -50.0f64..50.0), 0..40)
    ) {
        let s = damaged_spin(3000, &damage);
        let o = CalibOptions::for_profile(&fluxmap::io::profiles::shipped("mag648").unwrap());
        let r = calibrate(&s, &o);
        // A few dozen bad readings among 3,000 must not stop a calibration.
        prop_assert!(r.is_ok(), "{:?}", r.err());
        let r = r.unwrap();
        prop_assert!(r.quality_after.ptp_nt < r.quality_before.ptp_nt);
    }
}
