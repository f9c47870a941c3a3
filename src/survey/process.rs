//! Signal processing of the survey: calibrated |B|, diurnal correction, smoothing, along-track
//! binning, per-strip levelling, despiking and destaggering.

use crate::calib::Correction;
use crate::numeric::robust::MAD_TO_SIGMA;
use crate::sample::Sample;
use serde::{Deserialize, Serialize};

/// Corrected field vectors, nT.
pub fn corrected_vectors(samples: &[Sample], correction: &Correction) -> Vec<[f64; 3]> {
    samples.iter().map(|s| correction.apply(s.raw)).collect()
}

/// |B| of each vector, nT.
pub fn totals_nt(vectors: &[[f64; 3]]) -> Vec<f64> {
    vectors.iter().map(|v| crate::sample::norm3(*v)).collect()
}

/// The median, for the callers that take it from here (the map command, the live tracker).
pub use crate::numeric::robust::{median, median_in_place};

/// Centred moving average over `len` samples (shrinks at the ends), same length as input: the
/// one the calibration report uses.
pub use crate::calib::quality::moving_average_centred as moving_average_centered;

/// A base-station record of the total field (t, |B| nT) for diurnal correction.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct BaseStation {
    pub t: Vec<f64>,
    pub total_nt: Vec<f64>,
}

impl BaseStation {
    /// From (t, total) pairs; non-finite pairs are dropped and times sorted.
    pub fn new(mut pairs: Vec<(f64, f64)>) -> BaseStation {
        pairs.retain(|(t, v)| t.is_finite() && v.is_finite());
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        BaseStation {
            t: pairs.iter().map(|p| p.0).collect(),
            total_nt: pairs.iter().map(|p| p.1).collect(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Variation of the base field at `t` from its median, nT (held flat outside the record).
    pub fn variation_at(&self, t: f64, median_nt: f64) -> f64 {
        let n = self.t.len();
        if n == 0 {
            return 0.0;
        }
        let i = self.t.partition_point(|x| *x < t);
        let v = if i == 0 {
            self.total_nt[0]
        } else if i >= n {
            self.total_nt[n - 1]
        } else {
            let (t0, t1) = (self.t[i - 1], self.t[i]);
            let (v0, v1) = (self.total_nt[i - 1], self.total_nt[i]);
            if t1 > t0 {
                v0 + (v1 - v0) * (t - t0) / (t1 - t0)
            } else {
                v1
            }
        };
        v - median_nt
    }

    /// Subtracts the base variation from each total (times `t`), in place.
    pub fn correct(&self, t: &[f64], totals_nt: &mut [f64]) {
        if self.is_empty() {
            return;
        }
        let med = median(&self.total_nt);
        for (v, &ti) in totals_nt.iter_mut().zip(t) {
            *v -= self.variation_at(ti, med);
        }
    }
}

/// Hampel despike parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Despike {
    /// Neighbours on each side.
    pub half_window: usize,
    /// Replace a value further than `k` robust σ from its window's median.
    pub k: f64,
}

impl Default for Despike {
    fn default() -> Self {
        Despike {
            half_window: 2,
            k: 4.0,
        }
    }
}

/// Hampel filter: values further than k·σ (σ from the window's MAD, at least `floor_sigma`) from
/// their window's median are replaced by it. Returns the number replaced.
pub fn hampel(values: &mut [f64], d: Despike, floor_sigma: f64) -> usize {
    let n = values.len();
    if n < 3 || d.half_window == 0 {
        return 0;
    }
    let src = values.to_vec();
    let mut win = Vec::with_capacity(2 * d.half_window + 1);
    let mut dev = Vec::with_capacity(2 * d.half_window + 1);
    let mut replaced = 0;
    for i in 0..n {
        let a = i.saturating_sub(d.half_window);
        let b = (i + d.half_window + 1).min(n);
        win.clear();
        win.extend_from_slice(&src[a..b]);
        let m = median_in_place(&mut win);
        dev.clear();
        dev.extend(src[a..b].iter().map(|x| (x - m).abs()));
        let s = (MAD_TO_SIGMA * median_in_place(&mut dev)).max(floor_sigma);
        if (src[i] - m).abs() > d.k * s {
            values[i] = m;
            replaced += 1;
        }
    }
    replaced
}

/// One along-track bin: mean position and robust mean value of the samples in it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bin {
    pub y_m: f64,
    pub t: f64,
    pub value_nt: f64,
    pub count: u32,
}

/// Averages consecutive samples into bins of `bin_m` along the track. Within a bin, samples
/// further than 4 robust σ (or, with few samples, 4× the bin's spread) from the bin median are
/// left out, so a single wild sample cannot move a bin. `ys`, `ts` and `values` have one entry per
/// sample, in walking order.
pub fn bin_along_track(ys: &[f64], ts: &[f64], values: &[f64], bin_m: f64) -> Vec<Bin> {
    let n = ys.len().min(values.len()).min(ts.len());
    let mut out = Vec::new();
    if n == 0 {
        return out;
    }
    let bin_m = if bin_m > 0.0 { bin_m } else { f64::INFINITY };
    let key = |y: f64| (y / bin_m).floor() as i64;
    let mut scratch = Vec::new();
    let mut i = 0;
    while i < n {
        let k = key(ys[i]);
        let mut j = i + 1;
        while j < n && key(ys[j]) == k {
            j += 1;
        }
        if let Some(b) = robust_bin(&ys[i..j], &ts[i..j], &values[i..j], &mut scratch) {
            out.push(b);
        }
        i = j;
    }
    out
}

fn robust_bin(ys: &[f64], ts: &[f64], vs: &[f64], scratch: &mut Vec<f64>) -> Option<Bin> {
    scratch.clear();
    scratch.extend(vs.iter().copied().filter(|v| v.is_finite()));
    if scratch.is_empty() {
        return None;
    }
    let med = median_in_place(scratch);
    let mut keep_dev = f64::INFINITY;
    if vs.len() >= 5 {
        for v in scratch.iter_mut() {
            *v = (*v - med).abs();
        }
        let mad = median_in_place(scratch);
        keep_dev = (4.0 * MAD_TO_SIGMA * mad).max(1e-9);
    }
    let (mut sy, mut st, mut sv, mut c) = (0.0, 0.0, 0.0, 0u32);
    for ((y, t), v) in ys.iter().zip(ts).zip(vs) {
        if v.is_finite() && (v - med).abs() <= keep_dev {
            sy += y;
            st += t;
            sv += v - med;
            c += 1;
        }
    }
    if c == 0 {
        return None;
    }
    let cf = c as f64;
    Some(Bin {
        y_m: sy / cf,
        t: st / cf,
        value_nt: med + sv / cf,
        count: c,
    })
}

/// A strip profile for destaggering: positions and values, in walking order, and its direction.
pub struct Profile<'a> {
    pub ys: &'a [f64],
    pub values: &'a [f64],
    pub goes_up: bool,
}

/// Resamples a profile onto `y0 + k·step`, k = 0..n (linear; NaN outside).
fn resample(ys: &[f64], vs: &[f64], y0: f64, step: f64, n: usize) -> Vec<f64> {
    let mut pts: Vec<(f64, f64)> = ys.iter().copied().zip(vs.iter().copied()).collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out = vec![f64::NAN; n];
    let mut j = 0;
    for (k, o) in out.iter_mut().enumerate() {
        let y = y0 + k as f64 * step;
        while j + 1 < pts.len() && pts[j + 1].0 < y {
            j += 1;
        }
        if j + 1 < pts.len() && pts[j].0 <= y {
            let (a, b) = (pts[j], pts[j + 1]);
            *o = if b.0 > a.0 {
                a.1 + (b.1 - a.1) * (y - a.0) / (b.0 - a.0)
            } else {
                a.1
            };
        }
    }
    out
}

/// Most points a strip pair is resampled to for destaggering (20 km at 0.02 m).
pub const MAX_RESAMPLED: usize = 1_000_000;

/// Estimates the stagger: the along-walk offset `e` (m) such that a feature at y appears at
/// y + e·dir in every strip (dir = +1 up, −1 down). Found as half the lag that best aligns
/// neighbouring opposite-direction strips (cross-correlation on a common 0.02 m grid, within
/// ±`max_offset_m`), as the median over pairs. `None` without opposite-direction pairs with
/// enough signal.
pub fn estimate_stagger(profiles: &[Profile<'_>], max_offset_m: f64) -> Option<f64> {
    let step = 0.02;
    let max_lag = ((2.0 * max_offset_m / step).ceil() as isize).max(1);
    let mut lags = Vec::new();
    for w in profiles.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if a.goes_up == b.goes_up || a.ys.len() < 4 || b.ys.len() < 4 {
            continue;
        }
        let (up, down) = if a.goes_up { (a, b) } else { (b, a) };
        let (lo, hi) = up
            .ys
            .iter()
            .chain(down.ys)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &y| {
                (lo.min(y), hi.max(y))
            });
        if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
            continue;
        }
        // A pair longer than the resampling's budget (strips stretched by a bad time) says
        // nothing about a stagger of a few centimetres; it is not resampled.
        let span_steps = (hi - lo) / step;
        if span_steps.is_nan() || span_steps >= MAX_RESAMPLED as f64 {
            continue;
        }
        let n = span_steps as usize + 1;
        let fu = resample(up.ys, up.values, lo, step, n);
        let fd = resample(down.ys, down.values, lo, step, n);
        if let Some(l) = best_lag(&fu, &fd, max_lag) {
            lags.push(l as f64 * step);
        }
    }
    if lags.is_empty() {
        return None;
    }
    Some(0.5 * median(&lags))
}

/// Estimates the stagger as [`estimate_stagger`] does, but comparing each strip with the mean of
/// its two neighbours (both walked the other way): the neighbours sit symmetrically either side,
/// so an anomaly's shape changing across the strips (an inclined field, a target between strips)
/// cancels to first order instead of biasing the lag. Surveys of real positions (a logger's
/// fiducials) and time-positioned strips both pass their profiles here. `None` without such
/// triples with a clear correlation.
pub fn estimate_stagger_bracketed(profiles: &[Profile<'_>], max_offset_m: f64) -> Option<f64> {
    let step = 0.02;
    let max_lag = ((2.0 * max_offset_m / step).ceil() as isize).max(1);
    let mut lags: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    for w in profiles.windows(3) {
        let (l, c, r) = (&w[0], &w[1], &w[2]);
        if l.goes_up == c.goes_up || r.goes_up == c.goes_up {
            continue;
        }
        if [l, c, r].iter().any(|p| p.ys.len() < 4) {
            continue;
        }
        let (lo, hi) =
            c.ys.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &y| {
                    (lo.min(y), hi.max(y))
                });
        let span_steps = (hi - lo) / step;
        if !(span_steps > 0.0 && span_steps < MAX_RESAMPLED as f64) {
            continue;
        }
        let n = span_steps as usize + 1;
        let fc = resample(c.ys, c.values, lo, step, n);
        let fl = resample(l.ys, l.values, lo, step, n);
        let fr = resample(r.ys, r.values, lo, step, n);
        let side: Vec<f64> = fl.iter().zip(&fr).map(|(a, b)| 0.5 * (a + b)).collect();
        let lag = if c.goes_up {
            best_lag_fractional(&fc, &side, max_lag)
        } else {
            best_lag_fractional(&side, &fc, max_lag)
        };
        if let Some(lag) = lag {
            lags[usize::from(c.goes_up)].push(lag * step);
        }
    }
    // An anomaly's shape changing across the lines biases the lag one way when an up line is
    // in the middle and the other way when a down line is: the two kinds are averaged.
    let meds: Vec<f64> = lags
        .iter()
        .filter(|l| !l.is_empty())
        .map(|l| median(l))
        .collect();
    if meds.is_empty() {
        return None;
    }
    Some(0.5 * meds.iter().sum::<f64>() / meds.len() as f64)
}

/// Removes a robust straight-line trend of `values` against `along_m` (the line's distance):
/// fitted to the points within 3 robust σ of the median, so an anomaly does not tilt it.
/// Returns the level removed at the line's middle, nT.
pub fn remove_linear_trend(along_m: &[f64], values: &mut [f64]) -> f64 {
    let n = along_m.len().min(values.len());
    if n == 0 {
        return 0.0;
    }
    let med = median(&values[..n]);
    let sigma = crate::numeric::robust::mad_sigma(&values[..n]).max(1e-9);
    let keep: Vec<usize> = (0..n)
        .filter(|&i| (values[i] - med).abs() <= 3.0 * sigma && along_m[i].is_finite())
        .collect();
    if keep.len() < 3 {
        for v in values[..n].iter_mut() {
            *v -= med;
        }
        return med;
    }
    let k = keep.len() as f64;
    let sm = keep.iter().map(|&i| along_m[i]).sum::<f64>() / k;
    let vm = keep.iter().map(|&i| values[i]).sum::<f64>() / k;
    let sxx: f64 = keep.iter().map(|&i| (along_m[i] - sm).powi(2)).sum();
    let sxv: f64 = keep
        .iter()
        .map(|&i| (along_m[i] - sm) * (values[i] - vm))
        .sum();
    let slope = if sxx > 0.0 { sxv / sxx } else { 0.0 };
    for i in 0..n {
        values[i] -= vm + slope * (along_m[i] - sm);
    }
    vm
}

/// The normalised correlation of f(k) with g(k − lag) over their common finite samples
/// (`None` with fewer than 10 of them or no signal).
fn correlation_at(f: &[f64], g: &[f64], lag: isize) -> Option<f64> {
    let n = f.len() as isize;
    let (mut sfg, mut sff, mut sgg, mut c) = (0.0, 0.0, 0.0, 0usize);
    for k in 0..n {
        let j = k - lag;
        if j < 0 || j >= g.len() as isize {
            continue;
        }
        let (a, b) = (f[k as usize], g[j as usize]);
        if a.is_finite() && b.is_finite() {
            sfg += a * b;
            sff += a * a;
            sgg += b * b;
            c += 1;
        }
    }
    if c < 10 || sff <= 0.0 || sgg <= 0.0 {
        return None;
    }
    Some(sfg / (sff * sgg).sqrt())
}

/// The lag L (samples) maximising the normalised correlation of f(k) with g(k − L), and that
/// correlation.
fn best_lag_r(f: &[f64], g: &[f64], max_lag: isize) -> Option<(isize, f64)> {
    let mut best: Option<(isize, f64)> = None;
    for lag in -max_lag..=max_lag {
        if let Some(r) = correlation_at(f, g, lag)
            && best.is_none_or(|(_, br)| r > br)
        {
            best = Some((lag, r));
        }
    }
    // Only trust a clear correlation (a strip pair over featureless ground says nothing).
    best.filter(|(_, r)| *r > 0.5)
}

/// The lag L (samples) maximising the normalised correlation of f(k) with g(k − L).
fn best_lag(f: &[f64], g: &[f64], max_lag: isize) -> Option<isize> {
    best_lag_r(f, g, max_lag).map(|(l, _)| l)
}

/// As [`best_lag`], refined between samples by the parabola through the correlation at the
/// best lag and its two neighbours.
fn best_lag_fractional(f: &[f64], g: &[f64], max_lag: isize) -> Option<f64> {
    let (l, r0) = best_lag_r(f, g, max_lag)?;
    let (Some(rm), Some(rp)) = (correlation_at(f, g, l - 1), correlation_at(f, g, l + 1)) else {
        return Some(l as f64);
    };
    let curv = rm - 2.0 * r0 + rp;
    if curv >= 0.0 {
        return Some(l as f64);
    }
    Some(l as f64 + (0.5 * (rm - rp) / curv).clamp(-0.5, 0.5))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_and_sigma() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&[]).is_nan());
        let s = crate::numeric::mad_sigma(&[1.0, 2.0, 3.0, 4.0, 100.0]);
        assert!((s - 1.4826).abs() < 1e-9);
    }

    #[test]
    fn hampel_removes_a_spike_and_keeps_a_ramp() {
        let mut v: Vec<f64> = (0..20).map(|i| i as f64).collect();
        v[10] = 500.0;
        let n = hampel(&mut v, Despike::default(), 0.1);
        assert_eq!(n, 1);
        // replaced by its window median (8, 9, 11, 12, 500 → 11)
        assert_eq!(v[10], 11.0);
    }

    #[test]
    fn bins_ignore_a_wild_sample() {
        let ys: Vec<f64> = (0..100).map(|i| i as f64 * 0.01).collect();
        let ts = ys.clone();
        let mut vs = vec![5.0; 100];
        vs[3] = 1e6;
        let b = bin_along_track(&ys, &ts, &vs, 0.1);
        assert_eq!(b.len(), 10);
        assert!(b.iter().all(|b| (b.value_nt - 5.0).abs() < 1e-9));
        assert_eq!(b[0].count, 9);
    }

    #[test]
    fn base_station_removes_drift() {
        let base = BaseStation::new(vec![(0.0, 100.0), (10.0, 110.0), (20.0, 120.0)]);
        let t = [0.0, 5.0, 20.0];
        let mut v = [100.0, 105.0, 120.0];
        base.correct(&t, &mut v);
        assert_eq!(v, [110.0, 110.0, 110.0]);
    }

    #[test]
    fn stagger_is_recovered() {
        let ys: Vec<f64> = (0..500).map(|i| i as f64 * 0.02).collect();
        let bump = |y: f64| (-(y - 5.0) * (y - 5.0) / 0.2).exp();
        let e = 0.15;
        let up: Vec<f64> = ys.iter().map(|y| bump(y - e)).collect();
        let down: Vec<f64> = ys.iter().map(|y| bump(y + e)).collect();
        let p = [
            Profile {
                ys: &ys,
                values: &up,
                goes_up: true,
            },
            Profile {
                ys: &ys,
                values: &down,
                goes_up: false,
            },
        ];
        let s = estimate_stagger(&p, 0.5).unwrap();
        assert!((s - e).abs() < 0.021, "{s}");
    }

    #[test]
    fn centred_average_keeps_length() {
        let v = [0.0, 3.0, 6.0, 9.0];
        assert_eq!(moving_average_centered(&v, 3), vec![1.5, 3.0, 6.0, 7.5]);
    }
}
