//! Dynamics: what the sensor's low-pass and the converter's averaging do to a turning sensor.
//!
//! A linear filter with impulse response g turns the true field h(t) into
//! `(g * h)(t) ≈ h(t − μ) + (σ²/2) ḧ(t)`, where μ and σ² are the mean and variance of g.
//! The delay μ keeps readings on the ellipsoid; the second term pulls them inside it by an
//! amount that grows with the square of the turn rate, so fast turns bias an ellipsoid fit.
//! fluxmap compensates readings by `h − c ḧ` with the smear `c = σ²/2` (from the profile, then
//! refined on the spin itself) and leaves out what turns too fast to compensate.

use crate::sample::{Sample, norm3};

/// Variance of the impulse response of an n-th order Butterworth low-pass at `bandwidth_hz`, s².
///
/// For H(s) = 1/(1 + a₁s + a₂s² + …) the variance is a₁² − 2a₂; for a Butterworth filter of
/// order ≥ 2 that is exactly zero (its |H|² is maximally flat), for a single pole it is 1/ω_c².
pub fn filter_variance_s2(bandwidth_hz: f64, order: u32) -> f64 {
    if !(bandwidth_hz.is_finite() && bandwidth_hz > 0.0) {
        return 0.0;
    }
    let wc = 2.0 * std::f64::consts::PI * bandwidth_hz;
    match order {
        1 => 1.0 / (wc * wc),
        _ => 0.0,
    }
}

/// Variance of a converter that outputs the mean of its last `k` samples at `rate_hz`, s².
pub fn averaging_variance_s2(k: u32, rate_hz: f64) -> f64 {
    if k <= 1 || !(rate_hz.is_finite() && rate_hz > 0.0) {
        return 0.0;
    }
    let k = k as f64;
    (k * k - 1.0) / (12.0 * rate_hz * rate_hz)
}

/// The smear coefficient c = σ²/2 of the whole chain, s².
pub fn smear_prior_s2(
    bandwidth_hz: Option<f64>,
    order: u32,
    internal_avg: u32,
    rate_hz: f64,
) -> f64 {
    let filt = bandwidth_hz.map_or(0.0, |b| filter_variance_s2(b, order));
    0.5 * (filt + averaging_variance_s2(internal_avg, rate_hz))
}

/// Inward bias of |B| a turn at `rate_rad_s` causes for smear `c`, nT (uncompensated).
pub fn smear_bias_nt(smear_s2: f64, rate_rad_s: f64, field_nt: f64) -> f64 {
    smear_s2 * rate_rad_s * rate_rad_s * field_nt
}

/// Turn rate at which the uncompensated bias reaches `bias_nt`, rad/s (∞ for no smear).
pub fn rate_for_bias_rad_s(smear_s2: f64, bias_nt: f64, field_nt: f64) -> f64 {
    if smear_s2 <= 0.0 || field_nt <= 0.0 {
        f64::INFINITY
    } else {
        (bias_nt / (smear_s2 * field_nt)).sqrt()
    }
}

/// Half-width of the derivative window in samples: about 20 ms, at least 2, at most 16.
pub fn derivative_half_window(rate_hz: f64) -> usize {
    ((0.02 * rate_hz).round() as usize).clamp(2, 16)
}

/// Local quadratic (Savitzky–Golay) second derivatives, nT/s², and first derivatives, nT/s.
///
/// `None` where the window runs off the ends or over a gap in the time stamps (a spacing
/// outside 0.5–1.5 × the nominal `dt_s`). The serial, one-`Option`-per-sample form the tests
/// hold [`spin_dynamics`] to; the engine uses `spin_dynamics`.
#[cfg(test)]
pub struct Derivatives {
    pub first: Vec<Option<[f64; 3]>>,
    pub second: Vec<Option<[f64; 3]>>,
}

#[cfg(test)]
pub fn derivatives(samples: &[Sample], dt_s: f64, half: usize) -> Derivatives {
    derivatives_with(samples, dt_s, half, true)
}

/// As [`derivatives`]; with `check_gaps` false the samples are taken as evenly spaced at
/// `dt_s` whatever their stamps say (for coarse or jittery stamps of a steady converter).
#[cfg(test)]
pub fn derivatives_with(
    samples: &[Sample],
    dt_s: f64,
    half: usize,
    check_gaps: bool,
) -> Derivatives {
    let n = samples.len();
    let mut first = vec![None; n];
    let mut second = vec![None; n];
    each_derivative(samples, dt_s, half, check_gaps, 0..n, |i, d1, d2| {
        first[i] = Some(d1);
        second[i] = Some(d2);
    });
    Derivatives { first, second }
}

/// The sliding sums start afresh every this many samples (see [`each_derivative`]).
pub(super) const RESTART: usize = 64;

/// Calls `f(i, ḣ, ḧ)`, in order, for every sample `i` in `range` whose window of `half`
/// samples either side is whole and (with `check_gaps`) free of gaps in the time stamps.
///
/// Sliding sums over the window, S0 = Σ x, S1 = Σ j x, S2 = Σ j² x (x the reading less a
/// reference), are moved one sample per step in a few operations instead of a pass over the
/// window; the derivatives are S1 / Σj² and the quadratic term S2 − m S0. The sums start afresh
/// at every `RESTART`-th sample from `half` on (from a reference in that stretch), so that
/// rounding cannot build up, and so that any range starting at such a sample gives the same
/// digits as the whole.
pub(super) fn each_derivative(
    samples: &[Sample],
    dt_s: f64,
    half: usize,
    check_gaps: bool,
    range: std::ops::Range<usize>,
    mut f: impl FnMut(usize, [f64; 3], [f64; 3]),
) {
    let n = samples.len();
    if n < 2 * half + 1 || dt_s.is_nan() || dt_s <= 0.0 {
        return;
    }
    let (lo, hi) = (range.start.max(half), range.end.min(n - half));
    if lo >= hi {
        return;
    }
    let k = half as f64;
    let m = k * (k + 1.0) / 3.0; // mean of j² over the window
    let sum_j2: f64 = (1..=half).map(|j| 2.0 * (j * j) as f64).sum();
    let sum_q2: f64 = (-(half as i64)..=half as i64)
        .map(|j| ((j * j) as f64 - m).powi(2))
        .sum();
    // Bad spacings (spacing j lies between samples j and j + 1) counted from `base` on: the
    // window around i is free of gaps when none of the spacings i − half .. i + half is bad.
    let base = lo - half;
    let mut bad_prefix = Vec::with_capacity(hi + half - base);
    bad_prefix.push(0usize);
    for j in base..hi + half - 1 {
        let d = samples[j + 1].t - samples[j].t;
        let bad = check_gaps && !(d > 0.5 * dt_s && d < 1.5 * dt_s);
        bad_prefix.push(bad_prefix[j - base] + usize::from(bad));
    }
    let inv_d1 = 1.0 / (sum_j2 * dt_s);
    let inv_d2 = 2.0 / (sum_q2 * dt_s * dt_s);
    let h = half as i64;
    let mut sums = WindowSums::at(samples, lo, h);
    for i in lo..hi {
        if i > lo {
            if (i - half).is_multiple_of(RESTART) {
                sums = WindowSums::at(samples, i, h);
            } else {
                sums.slide(samples, i, h);
            }
        }
        if bad_prefix[i + half - base] - bad_prefix[i - half - base] > 0 {
            continue;
        }
        let (d1, d2) = (sums.s1, sums.quadratic(m));
        f(
            i,
            [d1[0] * inv_d1, d1[1] * inv_d1, d1[2] * inv_d1],
            [d2[0] * inv_d2, d2[1] * inv_d2, d2[2] * inv_d2],
        );
    }
}

/// What the smear screening needs of every sample, computed on all cores.
pub struct SpinDynamics {
    /// ḧ, nT/s² (zero where unknown).
    pub second: Vec<[f64; 3]>,
    /// Whether the window around the sample was whole and free of gaps.
    pub known: Vec<bool>,
    /// Turn rate about the centre, rad/s (NaN where unknown).
    pub rate_rad_s: Vec<f64>,
}

/// The second derivatives, where they are known, and the turn rates about `centre_nt` of
/// every sample (as [`derivatives_with`] and [`turn_rates_rad_s`]; the same digits), each core
/// filling its own stretch of the results.
pub fn spin_dynamics(
    samples: &[Sample],
    dt_s: f64,
    half: usize,
    check_gaps: bool,
    centre_nt: [f64; 3],
) -> SpinDynamics {
    let n = samples.len();
    // Zeroed allocations: the pages are touched by the cores that fill them.
    let mut out = SpinDynamics {
        second: vec![[0.0; 3]; n],
        known: vec![false; n],
        rate_rad_s: vec![0.0; n],
    };
    let cores = super::parallel::cores();
    // Stretches start at restart points of the sliding sums, so each gives the serial digits.
    let per = (n / cores.max(1)).div_ceil(RESTART).max(1) * RESTART;
    let mut starts: Vec<usize> = (1..cores)
        .map(|k| half + k * per)
        .filter(|&b| b < n)
        .collect();
    starts.insert(0, 0);
    std::thread::scope(|scope| {
        let (mut second, mut known, mut rate) = (
            out.second.as_mut_slice(),
            out.known.as_mut_slice(),
            out.rate_rad_s.as_mut_slice(),
        );
        for (k, &a) in starts.iter().enumerate() {
            let b = starts.get(k + 1).copied().unwrap_or(n);
            let (s, rest_s) = std::mem::take(&mut second).split_at_mut(b - a);
            let (kn, rest_k) = std::mem::take(&mut known).split_at_mut(b - a);
            let (r, rest_r) = std::mem::take(&mut rate).split_at_mut(b - a);
            (second, known, rate) = (rest_s, rest_k, rest_r);
            scope.spawn(move || {
                r.fill(f64::NAN);
                each_derivative(samples, dt_s, half, check_gaps, a..b, |i, d1, d2| {
                    s[i - a] = d2;
                    kn[i - a] = true;
                    r[i - a] = turn_rate_rad_s(samples[i].raw, d1, centre_nt);
                });
            });
        }
    });
    out
}

/// Σ x, Σ j x and Σ j² x over the window j = −h..h around a sample, per axis, with x the
/// reading less a reference reading near the window (which keeps the digits).
#[derive(Clone, Copy, Debug, Default)]
struct WindowSums {
    reference: [f64; 3],
    s0: [f64; 3],
    s1: [f64; 3],
    s2: [f64; 3],
}

impl WindowSums {
    /// The sums for the window around `i`, from scratch.
    fn at(samples: &[Sample], i: usize, h: i64) -> WindowSums {
        let mut w = WindowSums {
            reference: samples[i].raw,
            ..WindowSums::default()
        };
        for j in -h..=h {
            let v = samples[(i as i64 + j) as usize].raw;
            let jf = j as f64;
            for (a, va) in v.iter().enumerate() {
                let x = va - w.reference[a];
                w.s0[a] += x;
                w.s1[a] += jf * x;
                w.s2[a] += jf * jf * x;
            }
        }
        w
    }

    /// Moves the window from around `i − 1` to around `i`: the reading at i − 1 − h leaves
    /// (at j = −h − 1 after the shift), the one at i + h enters.
    #[inline]
    fn slide(&mut self, samples: &[Sample], i: usize, h: i64) {
        let out = samples[i - 1 - h as usize].raw;
        let inn = samples[i + h as usize].raw;
        let (hf, h1) = (h as f64, (h + 1) as f64);
        for a in 0..3 {
            let (xo, xi) = (out[a] - self.reference[a], inn[a] - self.reference[a]);
            // With k = j + 1: Σ (k − 1) x = S1 − S0, Σ (k − 1)² x = S2 − 2 S1 + S0.
            let s0 = self.s0[a];
            let s1 = self.s1[a];
            self.s2[a] += -2.0 * s1 + s0 - h1 * h1 * xo + hf * hf * xi;
            self.s1[a] += -s0 + h1 * xo + hf * xi;
            self.s0[a] += -xo + xi;
        }
    }

    /// Σ (j² − m) x per axis.
    #[inline]
    fn quadratic(&self, m: f64) -> [f64; 3] {
        std::array::from_fn(|a| self.s2[a] - m * self.s0[a])
    }
}

/// A test spin: `n` samples at `fs_hz` of a 45,000 nT field wandering over the sphere (two
/// slow angles, one with a wobble), every sample from `gap_from` on 0.5 s later (a gap).
#[cfg(test)]
pub(crate) fn wandering_spin_with_gap(n: usize, fs_hz: f64, gap_from: usize) -> Vec<Sample> {
    (0..n)
        .map(|i| {
            let t = i as f64 / fs_hz;
            let (a, b) = (0.9 * t, 0.4 * t + 0.2 * (3.0 * t).sin());
            let r = 45_000.0;
            let gap_s = if i >= gap_from { 0.5 } else { 0.0 };
            Sample::new(
                t + gap_s,
                [r * a.cos() * b.cos(), r * a.sin() * b.cos(), r * b.sin()],
            )
        })
        .collect()
}

/// Turn rate of each sample, rad/s, from the first derivative of the field about `centre_nt`:
/// the tangential part of ḣ divided by |h − centre|. (Serial, for the tests, as [`Derivatives`].)
#[cfg(test)]
pub fn turn_rates_rad_s(
    samples: &[Sample],
    first: &[Option<[f64; 3]>],
    centre_nt: [f64; 3],
) -> Vec<f64> {
    samples
        .iter()
        .zip(first)
        .map(|(s, d)| d.map_or(f64::NAN, |d| turn_rate_rad_s(s.raw, d, centre_nt)))
        .collect()
}

/// The tangential part of ḣ divided by |h − centre|, rad/s (NaN at the centre).
#[inline]
pub(super) fn turn_rate_rad_s(raw: [f64; 3], d: [f64; 3], centre_nt: [f64; 3]) -> f64 {
    let v = [
        raw[0] - centre_nt[0],
        raw[1] - centre_nt[1],
        raw[2] - centre_nt[2],
    ];
    let r = norm3(v);
    if r <= 0.0 {
        return f64::NAN;
    }
    let radial = (d[0] * v[0] + d[1] * v[1] + d[2] * v[2]) / r;
    let total2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    (total2 - radial * radial).max(0.0).sqrt() / r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_pole_variance_is_one_over_omega_squared() {
        let v = filter_variance_s2(30.0, 1);
        let tau = 1.0 / (2.0 * std::f64::consts::PI * 30.0);
        assert!((v - tau * tau).abs() < 1e-15);
        assert_eq!(filter_variance_s2(30.0, 2), 0.0);
    }

    #[test]
    fn boxcar_variance_known_answer() {
        // 5 samples at 1 Hz: offsets −2..2 s, variance 2 s².
        assert!((averaging_variance_s2(5, 1.0) - 2.0).abs() < 1e-12);
        assert_eq!(averaging_variance_s2(1, 250.0), 0.0);
    }

    #[test]
    fn derivatives_of_a_circle() {
        // h = R (cos ωt, sin ωt, 0): |ḣ| = Rω, ḧ = −ω² h.
        let (r, w, fs) = (45_000.0, 1.5, 1000.0);
        let s: Vec<Sample> = (0..2000)
            .map(|i| {
                let t = i as f64 / fs;
                Sample::new(t, [r * (w * t).cos(), r * (w * t).sin(), 0.0])
            })
            .collect();
        let d = derivatives(&s, 1.0 / fs, 10);
        let i = 1000;
        let d2 = d.second[i].unwrap();
        let expect = [-w * w * s[i].raw[0], -w * w * s[i].raw[1]];
        assert!((d2[0] - expect[0]).abs() < 1e-3 * r * w * w);
        assert!((d2[1] - expect[1]).abs() < 1e-3 * r * w * w);
        let rates = turn_rates_rad_s(&s, &d.first, [0.0; 3]);
        assert!((rates[i] - w).abs() < 1e-4, "{}", rates[i]);
        assert!(d.second[3].is_none());
    }

    /// The window sums of the Savitzky–Golay derivatives taken directly, one window at a time.
    fn direct(samples: &[Sample], i: usize, half: usize) -> ([f64; 3], [f64; 3]) {
        let k = half as f64;
        let m = k * (k + 1.0) / 3.0;
        let (mut d1, mut d2) = ([0.0; 3], [0.0; 3]);
        let c = samples[i].raw;
        for j in -(half as i64)..=half as i64 {
            let v = samples[(i as i64 + j) as usize].raw;
            let jf = j as f64;
            for a in 0..3 {
                d1[a] += jf * (v[a] - c[a]);
                d2[a] += (jf * jf - m) * (v[a] - c[a]);
            }
        }
        (d1, d2)
    }

    #[test]
    fn sliding_sums_equal_the_window_sums_taken_directly() {
        // A wobbling spin at 45,000 nT, sampled at 1 kHz, with noise-like ripple.
        let fs = 1000.0;
        let s: Vec<Sample> = (0..5000)
            .map(|i| {
                let t = i as f64 / fs;
                let (a, b) = (0.9 * t + 0.3 * (7.0 * t).sin(), 0.4 * t);
                let r = 45_000.0 + 0.1 * ((i * 7919) % 13) as f64;
                Sample::new(
                    t,
                    [r * a.cos() * b.cos(), r * a.sin() * b.cos(), r * b.sin()],
                )
            })
            .collect();
        for half in [2, 5, 16] {
            let d = derivatives(&s, 1.0 / fs, half);
            let k = half as f64;
            let sum_j2: f64 = (1..=half).map(|j| 2.0 * (j * j) as f64).sum();
            let m = k * (k + 1.0) / 3.0;
            let sum_q2: f64 = (-(half as i64)..=half as i64)
                .map(|j| ((j * j) as f64 - m).powi(2))
                .sum();
            for i in (half..s.len() - half).step_by(37) {
                let (w1, w2) = direct(&s, i, half);
                let (g1, g2) = (d.first[i].unwrap(), d.second[i].unwrap());
                for a in 0..3 {
                    let want1 = w1[a] * fs / sum_j2;
                    let want2 = 2.0 * w2[a] * fs * fs / sum_q2;
                    // The sliding sums round like sums of readings of 45,000 nT (about 1e-8
                    // nT over a restart), which the derivatives scale by fs / Σj² and
                    // 2 fs² / Σq²: with the smear c ≤ 3e-4 s², a few 1e-6 nT of |B| at most.
                    let tol1 = 1e-7 * fs / sum_j2 + 1e-9 * want1.abs();
                    let tol2 = 1e-7 * fs * fs / sum_q2 + 1e-9 * want2.abs();
                    assert!(
                        (g1[a] - want1).abs() < tol1,
                        "{half} {i}: {g1:?} vs {want1}"
                    );
                    assert!(
                        (g2[a] - want2).abs() < tol2,
                        "{half} {i}: {g2:?} vs {want2}"
                    );
                }
            }
        }
    }

    #[test]
    fn spin_dynamics_on_all_cores_equals_the_serial_derivatives() {
        let fs = 1000.0;
        let s = wandering_spin_with_gap(20_011, fs, 7_000);
        let centre = [10.0, -20.0, 5.0];
        for (half, check) in [(3, true), (16, true), (16, false)] {
            let d = derivatives_with(&s, 1.0 / fs, half, check);
            let rates = turn_rates_rad_s(&s, &d.first, centre);
            let p = spin_dynamics(&s, 1.0 / fs, half, check, centre);
            for (i, (second, rate)) in d.second.iter().zip(&rates).enumerate() {
                assert_eq!(p.known[i], second.is_some(), "{half} {i}");
                assert_eq!(p.second[i], second.unwrap_or([0.0; 3]), "{half} {i}");
                assert_eq!(p.rate_rad_s[i].to_bits(), rate.to_bits(), "{half} {i}");
            }
            assert_eq!(p.known.iter().filter(|k| !**k).count() > 2 * half, check);
        }
        let tiny = spin_dynamics(&s[..5], 1e-3, 3, true, centre);
        assert!(tiny.known.iter().all(|k| !k) && tiny.rate_rad_s.iter().all(|r| r.is_nan()));
    }

    #[test]
    fn a_gap_in_time_stamps_blanks_the_window() {
        let mut s: Vec<Sample> = (0..100)
            .map(|i| Sample::new(i as f64 * 0.01, [1.0, 2.0, 3.0]))
            .collect();
        for x in s.iter_mut().skip(50) {
            x.t += 1.0;
        }
        let d = derivatives(&s, 0.01, 3);
        assert!(d.second[50].is_none() && d.second[47].is_none());
        assert!(d.second[40].is_some() && d.second[60].is_some());
    }
}
