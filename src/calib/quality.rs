//! Quality metrics of |B|: peak-to-peak, variance (nT²), standard deviation, with and without a
//! moving average, and a residual histogram.

use serde::{Deserialize, Serialize};

/// Spread of |B| over a recording. Variance is in nT² and named so; the study wrote "nT".
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct Quality {
    pub mean_nt: f64,
    pub ptp_nt: f64,
    pub variance_nt2: f64,
    pub std_nt: f64,
    /// Width of the moving average used for the `_avg` figures, s (0 = none applied).
    pub window_s: f64,
    pub ptp_avg_nt: f64,
    pub variance_avg_nt2: f64,
    pub std_avg_nt: f64,
}

/// Mean, peak-to-peak and variance of a series.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Spread {
    pub n: usize,
    pub mean: f64,
    pub ptp: f64,
    pub variance: f64,
}

impl Spread {
    /// Two passes, both free of divisions so they vectorise: the mean (summed relative to the
    /// first value, so 45,000 nT offsets keep their digits), then the squared deviations.
    pub fn of(values: &[f64]) -> Spread {
        let Some(&first) = values.first() else {
            return Spread::default();
        };
        let n = values.len() as f64;
        let (mut sum, mut lo, mut hi) = (0.0, f64::INFINITY, f64::NEG_INFINITY);
        for &v in values {
            sum += v - first;
            lo = lo.min(v);
            hi = hi.max(v);
        }
        let mean = first + sum / n;
        let m2: f64 = values.iter().map(|&v| (v - mean) * (v - mean)).sum();
        Spread {
            n: values.len(),
            mean,
            ptp: hi - lo,
            variance: m2 / n,
        }
    }
}

/// Number of samples in a window of `window_s` at the median sample spacing of `times`.
/// Returns 1 (no averaging) when the window is zero or the times do not say.
pub fn window_len(times: &[f64], window_s: f64) -> usize {
    if window_s <= 0.0 || times.len() < 2 {
        return 1;
    }
    let dt = median_spacing_s(times);
    if !(dt.is_finite() && dt > 0.0) {
        return 1;
    }
    ((window_s / dt).round() as usize).clamp(1, times.len())
}

/// Median time between consecutive samples, s (robust to gaps and a few bad stamps).
pub fn median_spacing_s(times: &[f64]) -> f64 {
    // A long recording is sampled: 100,000 spacings fix the median well enough.
    let stride = times.len().div_ceil(100_000).max(1);
    let mut d: Vec<f64> = times
        .windows(2)
        .step_by(stride)
        .map(|w| w[1] - w[0])
        .filter(|d| d.is_finite() && *d > 0.0)
        .collect();
    if d.is_empty() {
        return f64::NAN;
    }
    let mid = d.len() / 2;
    let (_, m, _) = d.select_nth_unstable_by(mid, f64::total_cmp);
    *m
}

/// Moving average over `len` samples, "valid" part only (every output is a full window).
pub fn moving_average(values: &[f64], len: usize) -> Vec<f64> {
    if len <= 1 || values.len() < len {
        return values.to_vec();
    }
    let mut out = Vec::with_capacity(values.len() - len + 1);
    // Sum relative to the first value so 45,000 nT offsets do not eat the digits.
    let base = values[0];
    let mut sum: f64 = values[..len].iter().map(|v| v - base).sum();
    out.push(base + sum / len as f64);
    for i in len..values.len() {
        sum += values[i] - values[i - len];
        out.push(base + sum / len as f64);
    }
    out
}

/// Centred moving average of the same length (the window shrinks at the ends).
pub fn moving_average_centred(values: &[f64], len: usize) -> Vec<f64> {
    let n = values.len();
    if len <= 1 || n == 0 {
        return values.to_vec();
    }
    let half = len / 2;
    let base = values[0];
    let mut prefix = vec![0.0; n + 1];
    for i in 0..n {
        prefix[i + 1] = prefix[i] + (values[i] - base);
    }
    (0..n)
        .map(|i| {
            let lo = i.saturating_sub(half);
            let hi = (i + half + 1).min(n);
            base + (prefix[hi] - prefix[lo]) / (hi - lo) as f64
        })
        .collect()
}

impl Quality {
    /// Quality of a |B| series; `times` set the moving-average window length.
    pub fn of_magnitudes(magnitudes_nt: &[f64], times: &[f64], window_s: f64) -> Quality {
        let s = Spread::of(magnitudes_nt);
        let len = window_len(times, window_s);
        let avg = Spread::of(&moving_average(magnitudes_nt, len));
        Quality {
            mean_nt: s.mean,
            ptp_nt: s.ptp,
            variance_nt2: s.variance,
            std_nt: s.variance.sqrt(),
            window_s: if len > 1 { window_s } else { 0.0 },
            ptp_avg_nt: avg.ptp,
            variance_avg_nt2: avg.variance,
            std_avg_nt: avg.variance.sqrt(),
        }
    }
}

/// Counts of residuals (|B| − R) in equal bins, for the report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct Histogram {
    /// Lower edge of the first bin, nT.
    pub start_nt: f64,
    /// Width of each bin, nT.
    pub bin_nt: f64,
    pub counts: Vec<usize>,
}

impl Histogram {
    /// `bins` equal bins spanning the central 99.8 % of `values` (the tails go in the end bins).
    pub fn of(values: &[f64], bins: usize) -> Histogram {
        let bins = bins.max(1);
        // The edges come from a thinned copy of a long series; every value is still counted.
        let stride = values.len().div_ceil(200_000).max(1);
        let mut finite: Vec<f64> = values
            .iter()
            .step_by(stride)
            .copied()
            .filter(|v| v.is_finite())
            .collect();
        if finite.is_empty() {
            return Histogram::default();
        }
        let last = finite.len() - 1;
        let mut q = |p: f64| {
            let k = (last as f64 * p).round() as usize;
            *finite.select_nth_unstable_by(k, f64::total_cmp).1
        };
        let (lo, hi) = (q(0.001), q(0.999));
        let width = if hi > lo {
            (hi - lo) / bins as f64
        } else {
            1.0
        };
        let mut counts = vec![0usize; bins];
        for v in values.iter().filter(|v| v.is_finite()) {
            let k = ((v - lo) / width).floor();
            let k = if k < 0.0 {
                0
            } else {
                (k as usize).min(bins - 1)
            };
            counts[k] += 1;
        }
        Histogram {
            start_nt: lo,
            bin_nt: width,
            counts,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_known_answer() {
        let s = Spread::of(&[45_000.0, 45_002.0, 45_004.0]);
        assert_eq!(s.n, 3);
        assert!((s.mean - 45_002.0).abs() < 1e-9);
        assert!((s.ptp - 4.0).abs() < 1e-9);
        assert!((s.variance - 8.0 / 3.0).abs() < 1e-9);
    }

    #[test]
    fn moving_average_of_a_ramp_is_the_ramp_shifted() {
        let v: Vec<f64> = (0..10).map(|i| i as f64).collect();
        let a = moving_average(&v, 3);
        assert_eq!(a.len(), 8);
        assert!((a[0] - 1.0).abs() < 1e-12 && (a[7] - 8.0).abs() < 1e-12);
    }

    #[test]
    fn centred_average_keeps_length_and_a_constant() {
        let v = vec![5.0; 10];
        assert_eq!(moving_average_centred(&v, 3), v);
        let r: Vec<f64> = (0..5).map(|i| i as f64).collect();
        assert_eq!(moving_average_centred(&r, 3), vec![0.5, 1.0, 2.0, 3.0, 3.5]);
    }

    #[test]
    fn window_len_from_rate() {
        let t: Vec<f64> = (0..1000).map(|i| i as f64 / 250.0).collect();
        assert_eq!(window_len(&t, 0.1), 25);
        assert_eq!(window_len(&t, 0.0), 1);
    }

    #[test]
    fn histogram_counts_everything() {
        let v: Vec<f64> = (0..1000).map(|i| (i as f64 * 0.37).sin()).collect();
        let h = Histogram::of(&v, 10);
        assert_eq!(h.counts.iter().sum::<usize>(), 1000);
    }
}
