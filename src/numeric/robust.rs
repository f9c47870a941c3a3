//! Robust statistics: the median and the MAD estimate of a standard deviation.

/// 1 / Φ⁻¹(3/4): scales a median absolute deviation to the standard deviation of a normal.
pub const MAD_TO_SIGMA: f64 = 1.4826;

/// Median, reordering `v`; the mean of the two middle values for an even count, NaN when empty.
/// `v` must hold no NaN (callers filter first; a NaN sorts last and shifts the result).
pub fn median_in_place(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mid = v.len() / 2;
    let odd = v.len() % 2 == 1;
    let (lo, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    let upper = *m;
    if odd {
        return upper;
    }
    let lower = lo.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    0.5 * (lower + upper)
}

/// Median of the finite values (NaN when there are none).
pub fn median(values: &[f64]) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    median_in_place(&mut v)
}

/// Robust standard deviation of the finite values: 1.4826 × their median absolute deviation
/// from their median.
pub fn mad_sigma(values: &[f64]) -> f64 {
    let m = median(values);
    let mut d: Vec<f64> = values
        .iter()
        .filter(|x| x.is_finite())
        .map(|x| (x - m).abs())
        .collect();
    MAD_TO_SIGMA * median_in_place(&mut d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn medians_known_answers() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(median(&[]).is_nan());
        assert_eq!(median(&[f64::NAN, 5.0, f64::INFINITY, 1.0]), 3.0);
    }

    #[test]
    fn mad_sigma_of_a_symmetric_set() {
        // |x − 0| = 0, 1, 1, 2, 2 → MAD 1.
        let s = mad_sigma(&[-2.0, -1.0, 0.0, 1.0, 2.0]);
        assert!((s - MAD_TO_SIGMA).abs() < 1e-12);
    }

    #[test]
    fn mad_sigma_ignores_one_wild_value() {
        let mut v: Vec<f64> = (0..101).map(|i| (i as f64 - 50.0) / 50.0).collect();
        let clean = mad_sigma(&v);
        v[0] = 1e12;
        assert!((mad_sigma(&v) - clean).abs() < 0.05 * clean);
    }
}
