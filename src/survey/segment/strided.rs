//! Levels of long recordings from a strided sample: a percentile or a median spacing over
//! millions of samples reads every `stride`-th one, so segmenting an hour at kHz stays fast.

/// Value at fraction `q` (0..1) of `values` (the caller strides them, to stay fast on
/// millions of samples): the nearest rank, NaN without finite values.
pub(super) fn percentile_strided(values: impl Iterator<Item = f64>, q: f64) -> f64 {
    let mut v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    let k = ((v.len() - 1) as f64 * q.clamp(0.0, 1.0)).round() as usize;
    let (_, m, _) = v.select_nth_unstable_by(k, f64::total_cmp);
    *m
}

/// The stride that reads at most about 200,000 of `n` samples.
pub(super) fn stride_for(n: usize) -> usize {
    (n / 200_000).max(1)
}

/// Median sample spacing of `times`, s (1 when unknown).
pub(super) fn median_dt(times: &[f64]) -> f64 {
    let stride = stride_for(times.len());
    let d = percentile_strided(
        times
            .windows(2)
            .step_by(stride)
            .map(|w| w[1] - w[0])
            .filter(|d| *d > 0.0),
        0.5,
    );
    if d.is_finite() && d > 0.0 { d } else { 1.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_by_nearest_rank() {
        let v = [5.0, f64::NAN, 1.0, 3.0, 2.0, 4.0];
        assert_eq!(percentile_strided(v.into_iter(), 0.0), 1.0);
        assert_eq!(percentile_strided(v.into_iter(), 0.5), 3.0);
        assert_eq!(percentile_strided(v.into_iter(), 1.0), 5.0);
        assert!(percentile_strided(std::iter::empty(), 0.5).is_nan());
    }

    #[test]
    fn median_spacing_skips_repeats_and_falls_back_to_one() {
        assert_eq!(median_dt(&[0.0, 0.5, 0.5, 1.0, 1.5]), 0.5);
        assert_eq!(median_dt(&[2.0]), 1.0);
        assert_eq!(stride_for(199_999), 1);
        assert_eq!(stride_for(1_000_000), 5);
    }
}
