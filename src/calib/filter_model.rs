//! The sensor's low-pass as a model: its exact inverse on the spin, and the shrink it causes.
//!
//! [`super::dynamics`] compensates a filter g by the moment approximation
//! `g * h ≈ h(t − μ) + (σ²/2) ḧ`, which is the series of the delayed inverse cut after its
//! second term. For a single pole the next term, `τ³/3 h⃛`, has a radial part of about
//! `τ³ ω ω̇ |h|` wherever the turn rate changes: for a 5 Hz sensor (τ = 32 ms) turned at
//! 1 rad/s and speeding up by 1 rad/s², some 1.5 nT of |B| that the fit takes for shape.
//!
//! So the refinement is given the filter's exact inverse instead. A Butterworth of order n is
//! H(s) = 1 / (1 + a₁s + a₂s² + …); for n = 1 and n = 2 the series stops, and
//! `x = y + a₁ẏ + a₂ÿ` undoes the filter exactly, at every turn rate and through every change
//! of it (for n ≥ 3 the terms from s³ on are left, which only a turn far faster than a hand's
//! would show). The derivatives are the spin's local quadratic ones, the same windows the
//! smear screening uses, so the cost is a window per refined point (the thinned set, not the
//! recording). The pure delay this also takes out is harmless: a delayed field lies on the
//! same ellipsoid.
//!
//! Why not a forward model (the fit predicting raw = filter(C⁻¹ B)) or a regularised
//! deconvolution: both need the true field as a series, either as unknowns (thousands of them
//! per spin) or through an FFT of the whole recording, where the inverse above needs two
//! derivatives that the engine computes anyway, and it is exact for the orders sensors ship
//! with. The noise it adds is a₁ times the derivative's: about 0.08 nT per reading for a 5 Hz
//! sensor at 250 Hz with 0.1 nT of noise, almost all of it along the turn (not in |B|).

use crate::sample::Sample;
use std::f64::consts::PI;

/// The denominator coefficients of a Butterworth low-pass, H(s) = 1 / (1 + a₁s + a₂s² + …).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterModel {
    /// a₁, s: also the filter's delay (the mean of its impulse response).
    pub a1_s: f64,
    /// a₂, s² (0 for a single pole).
    pub a2_s2: f64,
    /// −3 dB bandwidth, Hz, and order, for the shrink.
    pub bandwidth_hz: f64,
    pub order: u32,
}

impl FilterModel {
    /// The Butterworth of `order` at `bandwidth_hz`, or None for a wide-band sensor.
    ///
    /// The normalised Butterworth polynomial has c₁ = 1 / sin γ and c₂ = c₁ cos γ / sin 2γ with
    /// γ = π / 2n; a_k = c_k / ω_c^k.
    pub fn butterworth(bandwidth_hz: Option<f64>, order: u32) -> Option<FilterModel> {
        let b = bandwidth_hz.filter(|b| b.is_finite() && *b > 0.0)?;
        let order = order.max(1);
        let wc = 2.0 * PI * b;
        let g = PI / (2 * order) as f64;
        let c1 = 1.0 / g.sin();
        let c2 = if order == 1 {
            0.0
        } else {
            c1 * g.cos() / (2.0 * g).sin()
        };
        Some(FilterModel {
            a1_s: c1 / wc,
            a2_s2: c2 / (wc * wc),
            bandwidth_hz: b,
            order,
        })
    }

    /// Half the variance of the impulse response, a₁²/2 − a₂, s²: the smear the moment
    /// approximation takes out by `c ḧ` (τ²/2 for a single pole, 0 for a Butterworth of order
    /// ≥ 2, whose response is maximally flat).
    pub fn smear_s2(&self) -> f64 {
        (0.5 * self.a1_s * self.a1_s - self.a2_s2).max(0.0)
    }

    /// What to add to a reading y so that, less the chain's smear `c ÿ` (which the refinement
    /// fits, its prior including this filter's [`smear_s2`](Self::smear_s2)), it is the
    /// filter's exact inverse `y + a₁ẏ + a₂ÿ`: `a₁ẏ + (a₂ + smear) ÿ = a₁ẏ + (a₁²/2) ÿ`.
    #[inline]
    pub fn lead(&self, first: [f64; 3], second: [f64; 3]) -> [f64; 3] {
        let k = 0.5 * self.a1_s * self.a1_s;
        std::array::from_fn(|a| self.a1_s * first[a] + k * second[a])
    }

    /// The coefficient of s³ in the delayed inverse e^(−a₁s) / H(s), a₁³/3 − a₁a₂, s³: the
    /// first term the moment approximation drops (τ³/3 for a single pole).
    pub fn third_order_s3(&self) -> f64 {
        self.a1_s.powi(3) / 3.0 - self.a1_s * self.a2_s2
    }

    /// What the moment approximation leaves in |B| on a brisk hand turn (ω = 2 rad/s, speeding
    /// up by 2 rad/s²), nT: the radial part of the dropped `k₃ h⃛`, 3 |k₃| ω ω̇ |h|.
    pub fn moment_error_nt(&self, field_nt: f64) -> f64 {
        let (w, w_dot) = (2.0, 2.0);
        3.0 * self.third_order_s3().abs() * w * w_dot * field_nt
    }

    /// Whether the exact inverse is worth its noise: where the moment approximation's error
    /// would show (above [`EXACT_INVERSE_WORTH_NT`]), from about 24 Hz down for a single pole.
    /// Measured on the 30 Hz + 5-sample averaging acceptance spin, the exact inverse moved the
    /// heading error from 0.254 to 0.270 nT (the derivative's noise, and the averaging's cross
    /// term it does not undo, against a dropped term of 0.02 nT); on a 5 Hz spin at 69 °/s
    /// it moved it from 1.56 to 0.25 nT.
    pub fn exact_inverse_pays(&self, field_nt: f64) -> bool {
        self.moment_error_nt(field_nt) > EXACT_INVERSE_WORTH_NT
    }

    /// The fraction by which a steady turn at `rate_rad_s` shortens the field vector,
    /// 1 − |H(jω)| = 1 − 1/√(1 + (ω/ω_c)^2n): for a single pole about (ωτ)²/2, for order 2
    /// the fourth power.
    pub fn shrink(&self, rate_rad_s: f64) -> f64 {
        let x = rate_rad_s / (2.0 * PI * self.bandwidth_hz);
        let p = x.powi(2 * self.order as i32);
        // 1 − 1/√(1+p), written so that small p keeps its digits.
        p / ((1.0 + p).sqrt() * (1.0 + (1.0 + p).sqrt()))
    }
}

/// The moment approximation's error (at a brisk turn) from which the exact inverse is used, nT.
pub const EXACT_INVERSE_WORTH_NT: f64 = 0.05;

/// The inward bias of |B| a steady turn at `rate_rad_s` causes, uncompensated, nT: the
/// filter's exact shrink plus the converter averaging's `c_avg ω²` (`avg_smear_s2` = half the
/// averaging window's variance).
pub fn chain_bias_nt(
    filter: Option<&FilterModel>,
    avg_smear_s2: f64,
    rate_rad_s: f64,
    field_nt: f64,
) -> f64 {
    let f = filter.map_or(0.0, |f| f.shrink(rate_rad_s));
    (f + avg_smear_s2 * rate_rad_s * rate_rad_s) * field_nt
}

/// The turn rate at which [`chain_bias_nt`] reaches `bias_nt`, rad/s, searched up to
/// `max_rad_s` (returned when the bias stays below even there). The bias rises with the rate,
/// so bisection finds it; 60 halvings leave no digit to gain.
pub fn rate_for_chain_bias_rad_s(
    filter: Option<&FilterModel>,
    avg_smear_s2: f64,
    bias_nt: f64,
    field_nt: f64,
    max_rad_s: f64,
) -> f64 {
    let bias = |w: f64| chain_bias_nt(filter, avg_smear_s2, w, field_nt);
    // (A NaN bias compares false: the search bound is returned.)
    if bias(max_rad_s).partial_cmp(&bias_nt) != Some(std::cmp::Ordering::Greater) {
        return max_rad_s;
    }
    let (mut lo, mut hi) = (0.0, max_rad_s);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if bias(mid) > bias_nt {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    lo
}

/// How the refinement undoes the filter: its model and the derivative windows of the spin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterLead {
    pub model: FilterModel,
    pub dt_s: f64,
    /// Half-width of the derivative window, samples (as the smear screening's).
    pub half: usize,
}

impl FilterLead {
    /// The lead of sample `i` given its second derivative (already known to the screening),
    /// nT; zero where the window runs off the ends.
    pub fn at(&self, samples: &[Sample], i: usize, second: [f64; 3]) -> [f64; 3] {
        match first_derivative_at(samples, i, self.half, self.dt_s) {
            Some(d1) => self.model.lead(d1, second),
            None => [0.0; 3],
        }
    }
}

impl FilterLead {
    /// The fraction of |h| that the exact inverse, taken through these derivative windows,
    /// leaves on a steady turn at `rate_rad_s` (signed: positive is inward), with the
    /// converter's `avg` samples undone by the refinement's smear term.
    ///
    /// On a steady turn every stage is a gain at ω: the filter's |H(jω)| (exact, any order),
    /// the boxcar's [`boxcar_gain`], and the correction `1 + a₁ jω r₁ + (c_avg − a₂) ω² r₂`
    /// where r₁, r₂ are what the windows' slope and curvature make of a sinusoid (1 for a
    /// slow turn, less as a turn fills the window). So this is the error that is left after
    /// the model has done all it can: from the windows, and from the filter's terms beyond
    /// s² at order ≥ 3 — never the shrink itself, which the model undoes.
    pub fn residual_shrink(&self, rate_rad_s: f64, avg: u32) -> f64 {
        let w = rate_rad_s;
        let x = w * self.dt_s;
        let (r1, r2) = (
            slope_response(self.half, x),
            curvature_response(self.half, x),
        );
        let avg_smear_s2 = 0.5 * super::dynamics::averaging_variance_s2(avg, 1.0 / self.dt_s);
        // x = y + a₁ẏ + a₂ÿ undoes the filter, y − c_avg ÿ the boxcar's smear; ÿ = −ω² y.
        let re = 1.0 + (avg_smear_s2 - self.model.a2_s2) * w * w * r2;
        let im = self.model.a1_s * w * r1;
        let gain = (1.0 - self.model.shrink(w)) * boxcar_gain(avg, x) * re.hypot(im);
        1.0 - gain
    }
}

/// The gain at ω of a converter that outputs the mean of its last `n` samples, x = ω dt:
/// sin(n x/2) / (n sin(x/2)) — the boxcar's exact shrink (its lag, (n − 1)/2 samples, is a
/// delay, which leaves the field on its ellipsoid). Its leading term is the smear
/// 1 − (n² − 1) x² / 24 the refinement fits.
pub fn boxcar_gain(n: u32, x: f64) -> f64 {
    if n <= 1 || x == 0.0 {
        return 1.0;
    }
    let n = n as f64;
    (0.5 * n * x).sin() / (n * (0.5 * x).sin())
}

/// What the local cubic slope ([`first_derivative_at`]) makes of sin(ω t) at its centre,
/// over ω: 1 for a slow turn. x = ω dt.
pub fn slope_response(half: usize, x: f64) -> f64 {
    if x == 0.0 {
        return 1.0;
    }
    let (mut m2, mut m4, mut m6) = (0.0, 0.0, 0.0);
    let (mut s1, mut s3) = (0.0, 0.0);
    for j in 1..=half {
        let jf = j as f64;
        let odd = 2.0 * (jf * x).sin();
        s1 += jf * odd;
        s3 += jf.powi(3) * odd;
        m2 += 2.0 * jf * jf;
        m4 += 2.0 * jf.powi(4);
        m6 += 2.0 * jf.powi(6);
    }
    let det = m2 * m6 - m4 * m4;
    let slope = if det > 0.0 {
        (m6 * s1 - m4 * s3) / det
    } else {
        s1 / m2
    };
    slope / x
}

/// What the screening's local quadratic curvature makes of cos(ω t) at its centre, over
/// −ω²: 1 for a slow turn. x = ω dt.
pub fn curvature_response(half: usize, x: f64) -> f64 {
    if x == 0.0 {
        return 1.0;
    }
    let k = half as f64;
    let m = k * (k + 1.0) / 3.0;
    let h = half as i64;
    let (mut num, mut den) = (0.0, 0.0);
    for j in -h..=h {
        let q = (j * j) as f64 - m;
        num += q * (j as f64 * x).cos();
        den += q * q;
    }
    -2.0 * num / den / (x * x)
}

/// The local cubic (Savitzky–Golay) first derivative at sample `i`, nT/s, over `half`
/// samples either side, taken directly (a window per point: it is only asked for the refined
/// points). None where the window runs off the ends.
///
/// Cubic, not the line the screening fits: a line's slope is off by `h⃛ Σj⁴ dt² / (6 Σj²)`,
/// and h⃛ has a radial part of −3 ω ω̇ |h| wherever the turn speeds up; times a₁ that is some
/// 0.2 nT of |B| for a 5 Hz sensor on a ±20 ms window — the error this module is here to
/// remove. The cubic's slope is exact to the fifth derivative, for about twice the noise
/// (along the turn, mostly).
pub fn first_derivative_at(
    samples: &[Sample],
    i: usize,
    half: usize,
    dt_s: f64,
) -> Option<[f64; 3]> {
    if i < half || i + half >= samples.len() || dt_s.is_nan() || dt_s <= 0.0 {
        return None;
    }
    let c = samples[i].raw;
    // Odd sums Σ j x and Σ j³ x (the even part of the window cannot move the slope).
    let (mut s1, mut s3) = ([0.0; 3], [0.0; 3]);
    let (mut m2, mut m4, mut m6) = (0.0, 0.0, 0.0);
    for j in 1..=half {
        let (p, m) = (samples[i + j].raw, samples[i - j].raw);
        let jf = j as f64;
        let j3 = jf * jf * jf;
        for a in 0..3 {
            // (x₊ − c) − (x₋ − c): the reference cancels, the digits stay.
            let odd = (p[a] - c[a]) - (m[a] - c[a]);
            s1[a] += jf * odd;
            s3[a] += j3 * odd;
        }
        m2 += 2.0 * jf * jf;
        m4 += 2.0 * jf.powi(4);
        m6 += 2.0 * jf.powi(6);
    }
    // Least squares of x = b₀ + b₁j + b₂j² + b₃j³: the odd normal equations
    // [m2 m4; m4 m6] (b₁, b₃) = (S1, S3).
    let det = m2 * m6 - m4 * m4;
    if det.is_nan() || det <= 0.0 {
        // Fewer than two samples either side: the line's slope.
        return Some(s1.map(|v| v / (m2 * dt_s)));
    }
    Some(std::array::from_fn(|a| {
        (m6 * s1[a] - m4 * s3[a]) / (det * dt_s)
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn butterworth_coefficients_of_orders_one_and_two() {
        let wc = 2.0 * PI * 5.0;
        let f1 = FilterModel::butterworth(Some(5.0), 1).unwrap();
        assert!((f1.a1_s - 1.0 / wc).abs() < 1e-15 && f1.a2_s2 == 0.0);
        assert!((f1.smear_s2() - 0.5 / (wc * wc)).abs() < 1e-15);
        let f2 = FilterModel::butterworth(Some(5.0), 2).unwrap();
        assert!((f2.a1_s - 2f64.sqrt() / wc).abs() < 1e-15);
        assert!((f2.a2_s2 - 1.0 / (wc * wc)).abs() < 1e-15);
        assert!(f2.smear_s2() < 1e-15);
        // Order 3: 1 + 2s + 2s² + s³.
        let f3 = FilterModel::butterworth(Some(1.0 / (2.0 * PI)), 3).unwrap();
        assert!((f3.a1_s - 2.0).abs() < 1e-12 && (f3.a2_s2 - 2.0).abs() < 1e-12);
        assert!((f1.third_order_s3() - f1.a1_s.powi(3) / 3.0).abs() < 1e-18);
        // Order 2: √2/(3ωc³) in size.
        assert!((f2.third_order_s3().abs() - 2f64.sqrt() / (3.0 * wc.powi(3))).abs() < 1e-15);
        assert!(f1.exact_inverse_pays(45_000.0));
        let f30 = FilterModel::butterworth(Some(30.0), 1).unwrap();
        assert!(!f30.exact_inverse_pays(45_000.0));
        assert!(FilterModel::butterworth(None, 1).is_none());
        assert!(FilterModel::butterworth(Some(0.0), 1).is_none());
    }

    #[test]
    fn shrink_is_one_less_the_gain_and_the_small_turn_limit_is_the_smear() {
        let f = FilterModel::butterworth(Some(5.0), 1).unwrap();
        let w = 2.0 * PI * 5.0; // at the cutoff the gain is 1/√2
        assert!((f.shrink(w) - (1.0 - 0.5f64.sqrt())).abs() < 1e-12);
        let slow = 0.5;
        assert!((f.shrink(slow) / (f.smear_s2() * slow * slow) - 1.0).abs() < 1e-3);
        let f2 = FilterModel::butterworth(Some(5.0), 2).unwrap();
        assert!((f2.shrink(w) - (1.0 - 0.5f64.sqrt())).abs() < 1e-12);
        // Order 2 at a fifth of the cutoff: (1/5)⁴ / 2.
        assert!((f2.shrink(w / 5.0) / (0.5 * 0.2f64.powi(4)) - 1.0).abs() < 2e-3);
    }

    #[test]
    fn the_rate_for_a_bias_inverts_the_bias() {
        let f = FilterModel::butterworth(Some(5.0), 2).unwrap();
        let w = rate_for_chain_bias_rad_s(Some(&f), 1e-5, 50.0, 45_000.0, 100.0);
        assert!((chain_bias_nt(Some(&f), 1e-5, w, 45_000.0) - 50.0).abs() < 1e-6);
        assert_eq!(
            rate_for_chain_bias_rad_s(None, 0.0, 50.0, 45_000.0, 4.0),
            4.0
        );
    }

    #[test]
    fn the_boxcar_gain_is_its_smear_for_slow_turns_and_zero_at_its_first_null() {
        let x = 0.01;
        let smear = 24.0 * x * x / 24.0; // (n² − 1) x² / 24 for n = 5
        assert!(((1.0 - boxcar_gain(5, x)) / smear - 1.0).abs() < 1e-3);
        assert!(boxcar_gain(5, 2.0 * PI / 5.0).abs() < 1e-12);
        assert_eq!(boxcar_gain(1, 0.3), 1.0);
    }

    /// On a steady turn the exact inverse leaves only the windows' error: nothing of the
    /// shrink, which for a 5 Hz single pole at 260 °/s is 1 % (about 470 nT of 45,000).
    #[test]
    fn the_exact_inverse_leaves_under_a_nt_of_a_one_percent_shrink() {
        let f = FilterModel::butterworth(Some(5.0), 1).unwrap();
        let w = 260f64.to_radians();
        assert!(f.shrink(w) * 45_000.0 > 400.0);
        let lead = FilterLead {
            model: f,
            dt_s: 1.0 / 250.0,
            half: 5,
        };
        // With 5-sample averaging the boxcar's x⁴ term and its cross term with the filter
        // (neither fitted) leave about 0.3 nT.
        for (avg, bound_nt) in [(1, 0.01), (5, 0.5)] {
            let left = lead.residual_shrink(w, avg).abs() * 45_000.0;
            assert!(left < bound_nt, "avg {avg}: {left} nT");
        }
        // Were the lead's sign wrong (lag added, not taken out) it would double the shrink.
        assert!(slope_response(5, 0.02) > 0.999 && curvature_response(5, 0.02) > 0.99);
    }

    /// y = (1/(1+τs)) x for x a turn that speeds up: y + τẏ is x again, where the moment
    /// approximation y(t) − (τ²/2) ÿ is off by the τ³/3 term.
    #[test]
    fn the_lead_undoes_a_single_pole_on_an_accelerating_turn() {
        let (tau, fs, r) = (1.0 / (2.0 * PI * 5.0), 20_000.0, 45_000.0);
        let f = FilterModel::butterworth(Some(5.0), 1).unwrap();
        // Angle θ(t) = 0.5 t + 0.5 t² (rate 0.5 → 2.5 rad/s over 2 s); the filter is stepped
        // exactly for a piecewise-linear input at 20 kHz.
        let n = 40_000;
        let a = (-1.0 / (tau * fs)).exp();
        let x = |t: f64| {
            let th = 0.5 * t + 0.5 * t * t;
            [r * th.cos(), r * th.sin(), 0.0]
        };
        let (mut y, mut prev) = (x(0.0), x(0.0));
        let mut s = Vec::with_capacity(n);
        for k in 0..n {
            let t = k as f64 / fs;
            let xt = x(t);
            for i in 0..3 {
                // The input's mean over the step (a linear input's exact response, nearly).
                y[i] = a * y[i] + (1.0 - a) * 0.5 * (xt[i] + prev[i]);
            }
            prev = xt;
            s.push(Sample::new(t, y));
        }
        let i = 30_000;
        let half = 400; // 20 ms
        let d1 = first_derivative_at(&s, i, half, 1.0 / fs).unwrap();
        let want = x(i as f64 / fs);
        let exact: [f64; 3] = std::array::from_fn(|k| s[i].raw[k] + tau * d1[k]);
        let m = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        // The one-sample lag of the discrete step leaves a few hundredths of a nT.
        assert!(
            (m(exact) - m(want)).abs() < 0.05,
            "{} vs {}",
            m(exact),
            m(want)
        );
        assert!(f.lead(d1, [0.0; 3])[0] == tau * d1[0]);
    }
}
