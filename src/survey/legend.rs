//! The two numbers a map is read against: the colour range of its values and a round length
//! for its scale bar. The terminal map and the PNG export both draw them, so they are computed
//! once, here, from the grid alone.

use super::grid::Grid;

/// A symmetric colour range: the 99th percentile of |value| (a strong target does not wash out
/// the rest), at least 1 nT.
pub fn robust_clip_nt(grid: &Grid) -> f64 {
    let mut a: Vec<f64> = grid
        .values
        .iter()
        .filter(|v| v.is_finite())
        .map(|v| v.abs())
        .collect();
    if a.is_empty() {
        return 1.0;
    }
    let k = ((a.len() - 1) as f64 * 0.99) as usize;
    let (_, m, _) = a.select_nth_unstable_by(k, f64::total_cmp);
    m.max(1.0)
}

/// A round length for the scale bar: 1, 2 or 5 × 10ⁿ m, about a quarter of `width_m`.
pub fn scale_bar_m(width_m: f64) -> f64 {
    let target = (width_m / 4.0).max(1e-3);
    let p = 10f64.powf(target.log10().floor());
    [5.0, 2.0, 1.0]
        .iter()
        .map(|k| k * p)
        .find(|v| *v <= target)
        .unwrap_or(p)
}

/// A round tick step, m (1, 2 or 5 × 10ⁿ) leaving at least `min_px` between ticks.
pub fn tick_step_m(px_per_m: f64, min_px: f64) -> f64 {
    let least = (min_px / px_per_m.max(1e-9)).max(1e-6);
    let p = 10f64.powf(least.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|k| k * p)
        .find(|v| *v >= least * (1.0 - 1e-9))
        .unwrap_or(10.0 * p)
}

/// The multiples of `step` in [lo, hi].
pub fn ticks_in(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// A tick label: as many decimals as the step has.
pub fn tick_label(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10()).ceil() as usize
    };
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        "0".into()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid_of(values: Vec<f64>) -> Grid {
        Grid {
            nx: values.len(),
            ny: 1,
            x0_m: 0.0,
            y0_m: 0.0,
            cell_m: 1.0,
            values,
        }
    }

    #[test]
    fn clip_is_the_99th_percentile_of_the_magnitudes_and_at_least_one() {
        // 0..=100 nT with one sign flipped: the 99th of 101 sorted |values| is 99.
        let mut v: Vec<f64> = (0..=100).map(f64::from).collect();
        v[50] = -50.0;
        v.push(f64::NAN);
        assert_eq!(robust_clip_nt(&grid_of(v)), 99.0);
        assert_eq!(robust_clip_nt(&grid_of(vec![0.1, -0.2])), 1.0);
        assert_eq!(robust_clip_nt(&grid_of(vec![f64::NAN])), 1.0);
    }

    #[test]
    fn scale_bar_is_a_round_length_near_a_quarter() {
        assert_eq!(scale_bar_m(20.0), 5.0);
        assert_eq!(scale_bar_m(7.0), 1.0);
        assert_eq!(scale_bar_m(10.0), 2.0);
        assert_eq!(scale_bar_m(400.0), 100.0);
    }
}
