//! The sensor's own clock: a spin sent by a 500 Hz sensor as `x,y,z` lines (no time), read in
//! USB bursts, is timed by the rate measured from the arrivals, so the spin screen's turn rate
//! is the truth's (within 10 %); timed by the profile's 3,000 Hz it would be six times too fast.

use crate::support::spin::spin;
use fluxmap::Sample;
use fluxmap::calib::{CalibOptions, LiveCalibrator};
use fluxmap::io::profiles::resolve_sensor;
use fluxmap::io::source::{LineDecoder, SourceOptions, StampClock};

/// The lines of `samples` as a logger prints them, decoded as they would arrive: bursts every
/// 16 ms (what was sent by then), each read up to 4 ms late.
fn decode_in_bursts(
    samples: &[Sample],
    rate_hz: f64,
    mut d: LineDecoder,
) -> (Vec<Sample>, LineDecoder) {
    let lines: Vec<String> = samples
        .iter()
        .map(|s| format!("{:.3},{:.3},{:.3}\n", s.raw[0], s.raw[1], s.raw[2]))
        .collect();
    let mut out = Vec::new();
    let mut sent = 0;
    let mut k = 0u64;
    while sent < lines.len() {
        let at = k as f64 * 0.016;
        let upto = ((at * rate_hz).floor() as usize + 1).min(lines.len());
        let late = 0.004 * ((k * 7919) % 13) as f64 / 13.0;
        if upto > sent {
            d.push(lines[sent..upto].concat().as_bytes(), at + late, &mut out);
            sent = upto;
        }
        k += 1;
    }
    d.end_of_stream(k as f64 * 0.016, &mut out);
    (out, d)
}

fn turn_rate_deg_s(samples: &[Sample]) -> f64 {
    let profile = resolve_sensor("mag649").unwrap();
    let mut cal = LiveCalibrator::new(CalibOptions::for_profile(&profile));
    for chunk in samples.chunks(50) {
        cal.push(chunk);
    }
    cal.angular_rate_deg_s()
}

#[test]
fn a_500_hz_spin_without_time_turns_at_its_true_rate() {
    let profile = resolve_sensor("mag649").unwrap();
    assert_eq!(profile.default_rate_hz, Some(3000.0));
    let truth = spin(0.0, 20.0, 500.0, 90.0);
    let truth_deg_s = turn_rate_deg_s(&truth);

    let d = LineDecoder::for_profile(&profile, &SourceOptions::default())
        .unwrap()
        .clocked_by_arrival();
    let (timed, d) = decode_in_bursts(&truth, 500.0, d);
    assert_eq!(timed.len(), truth.len());
    let Some(StampClock::Measured(rate)) = d.clock() else {
        panic!("{:?}", d.clock());
    };
    let measured_deg_s = turn_rate_deg_s(&timed);

    let counted = LineDecoder::for_profile(&profile, &SourceOptions::default()).unwrap();
    let (by_profile, _) = decode_in_bursts(&truth, 500.0, counted);
    let profile_deg_s = turn_rate_deg_s(&by_profile);
    println!(
        "500 Hz spin: rate measured {rate:.2} Hz; turn rate {measured_deg_s:.1} °/s (truth {truth_deg_s:.1}, timed by the profile {profile_deg_s:.1})"
    );
    assert!((rate / 500.0 - 1.0).abs() < 0.02, "{rate}");
    assert!(
        (measured_deg_s / truth_deg_s - 1.0).abs() < 0.10,
        "{measured_deg_s} vs {truth_deg_s}"
    );
    // The test can fail: timed by the profile's rate the turn is six times too fast.
    assert!(profile_deg_s > 3.0 * truth_deg_s, "{profile_deg_s}");
    for w in timed.windows(2) {
        assert!(
            ((w[1].t - w[0].t) / 0.002 - 1.0).abs() < 0.01,
            "{}",
            w[1].t - w[0].t
        );
    }
}
