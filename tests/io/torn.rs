//! Lines torn inside a field (bytes lost on the wire) against legitimate streams: what a lost
//! byte can leave is a reject naming the field; what a sensor sends, however its values move
//! (a slow crossing of 10000 or of zero, a jump to digits no lost byte could leave), is not.

use crate::support::props;
use fluxmap::Sample;
use fluxmap::io::source::{LineDecoder, RejectedLine};
use proptest::prelude::*;

/// The samples and rejects of `text` decoded as one stream without a stated rate.
fn decode(text: &str) -> (Vec<Sample>, Vec<RejectedLine>) {
    let mut d = LineDecoder::new(1.0, None, Some(100.0), 0.0);
    let mut out = Vec::new();
    for chunk in text.as_bytes().chunks(4096) {
        d.push(chunk, 0.0, &mut out);
    }
    d.end_of_stream(0.0, &mut out);
    (out, d.take_rejected())
}

/// The reasons and lines of rejects, for a failure message.
fn said(kept: &[RejectedLine]) -> Vec<(String, String)> {
    kept.iter()
        .map(|r| {
            (
                r.reason.clone(),
                String::from_utf8_lossy(&r.line).into_owned(),
            )
        })
        .collect()
}

/// Seen in the serial test's stream: `7.000,7.000,7.000` after `5599.000,3.000,4.000` (a
/// sentinel the test sends last) was taken for a torn line ("field x has 1 digits where the
/// line before had 4"), and the test waited for it for ever. No byte lost from a value near
/// 5599.000 leaves 7.000; nor is 7.000 a sign lost from -5599.000.
#[test]
fn a_jump_to_digits_no_lost_byte_could_leave_is_no_tear() {
    for sign in [1.0, -1.0] {
        let mut text: String = (0..600)
            .map(|k| format!("{:.3},3.000,4.000\n", sign * (5000.0 + k as f64)))
            .collect();
        text.push_str("7.000,7.000,7.000\n");
        let (out, kept) = decode(&text);
        assert_eq!((out.len(), kept.len()), (601, 0), "{:?}", said(&kept));
    }
}

/// How one field of a generated stream moves.
#[derive(Clone, Debug)]
struct Walk {
    start: f64,
    /// Per line, in the stream's units.
    drift: f64,
    /// Each line's noise is uniform within ± this.
    noise: f64,
}

fn walk() -> impl Strategy<Value = Walk> {
    // Starts near the places where the digits change (10000, zero, 1000, 100000) or anywhere.
    let start = prop_oneof![
        -99_999.0..99_999.0f64,
        (-30.0..30.0f64).prop_map(|d| 10_000.0 + d),
        (-30.0..30.0f64).prop_map(|d| -10_000.0 + d),
        (-3.0..3.0f64),
        (-3.0..3.0f64).prop_map(|d| 1_000.0 + d),
        (-30.0..30.0f64).prop_map(|d| -99_990.0 + d),
    ];
    (start, -3.0..2.0f64, -1.0..1.0f64, 0.0..1.0f64).prop_map(|(start, scale, drift, noise)| {
        let scale = 10f64.powf(scale);
        Walk {
            start,
            drift: drift * scale,
            noise: noise * scale,
        }
    })
}

/// A stream of `n` lines of three walks printed with `decimals`, with a time column or not,
/// by a writer that prints every decimal or by one that prints the shortest round trip.
///
/// A shortest-round-trip writer is told from a fixed one by the lines whose last decimal is a
/// zero (dropped) among the first 256: the rule counts on a sensor's noise moving its last
/// digit. A walk without such noise (a value drifting one decimal step in 45 lines) printed
/// so is a writer no lines can tell apart from a fixed one that is then torn, so these walks
/// get a noise of a few units of their last decimal.
fn stream(
    walks: &[Walk; 3],
    n: usize,
    decimals: usize,
    timed: bool,
    shortest: bool,
    seed: u64,
) -> String {
    let last_digit_noise = if shortest {
        5.0 * 10f64.powi(-(decimals as i32))
    } else {
        0.0
    };
    let mut x = seed | 1;
    let mut uniform = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut text = String::new();
    for k in 0..n {
        if timed {
            text.push_str(&format!("{:.2},", k as f64 * 0.01));
        }
        let fields: Vec<String> = walks
            .iter()
            .map(|w| {
                let v = w.start + w.drift * k as f64 + w.noise.max(last_digit_noise) * uniform();
                if shortest {
                    let scale = 10f64.powi(decimals as i32);
                    format!("{}", (v * scale).round() / scale)
                } else {
                    format!("{v:.decimals$}")
                }
            })
            .collect();
        text.push_str(&fields.join(","));
        text.push('\n');
    }
    text
}

proptest! {
    #![proptest_config(props::cases(96))]

    /// Every line of a legitimate stream is a sample: none is taken for a torn one, from its
    /// first line on, whatever its walks cross.
    #[test]
    fn a_legitimate_stream_has_no_torn_line(
        walks in [walk(), walk(), walk()],
        n in 20usize..700,
        decimals in 1usize..7,
        timed: bool,
        shortest: bool,
        seed: u64,
    ) {
        let text = stream(&walks, n, decimals, timed, shortest, seed);
        let (out, kept) = decode(&text);
        prop_assert_eq!(kept.len(), 0, "{:?}", said(&kept));
        prop_assert_eq!(out.len(), n);
    }
}
