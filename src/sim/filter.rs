//! The signal chain's filters: the sensor's own low-pass, the converter's averaging of `k`
//! conversions, and the converter's quantisation.

use std::f64::consts::PI;

/// One section of a cascade in transposed direct form II, for three axes at once.
///
/// Second-order sections have `b2`/`a2`; first-order ones keep them at zero, which costs two
/// multiplications by zero and keeps a single code path.
#[derive(Clone, Debug)]
struct Section {
    b0: f64,
    b1: f64,
    b2: f64,
    a1: f64,
    a2: f64,
    z1: [f64; 3],
    z2: [f64; 3],
}

impl Section {
    /// The state a section holds after a long run at the constant input `x` (unit DC gain),
    /// so that a simulation starts without a turn-on transient from zero to 45,000 nT.
    fn settle(&mut self, x: [f64; 3]) {
        for (i, &xi) in x.iter().enumerate() {
            self.z2[i] = (self.b2 - self.a2) * xi;
            self.z1[i] = (self.b1 - self.a1) * xi + self.z2[i];
        }
    }

    #[inline]
    fn step(&mut self, x: [f64; 3]) -> [f64; 3] {
        let mut y = [0.0; 3];
        for i in 0..3 {
            let yi = self.b0 * x[i] + self.z1[i];
            self.z1[i] = self.b1 * x[i] - self.a1 * yi + self.z2[i];
            self.z2[i] = self.b2 * x[i] - self.a2 * yi;
            y[i] = yi;
        }
        y
    }
}

/// A Butterworth low-pass of order `n` at `cutoff_hz`, discretised at `rate_hz` by the bilinear
/// transform with pre-warping, so that the gain is exactly −3 dB at the cutoff (the study's
/// filter "designed to achieve a −3 dB reduction of the signal at the maximum bandwidth").
/// Order 1 is the single pole of the shipped profiles.
///
/// The filter works on deviations from the first input it sees: the Earth field's 45,000 nT
/// would otherwise cost digits in the narrow sections' near-unit poles.
#[derive(Clone, Debug)]
pub struct LowPass {
    sections: Vec<Section>,
    reference: [f64; 3],
    started: bool,
}

impl LowPass {
    /// A Butterworth low-pass. `cutoff_hz` must lie below `rate_hz / 2` (callers treat a sensor
    /// whose bandwidth reaches the analog Nyquist limit as wide band and use no filter).
    pub fn butterworth(order: u32, cutoff_hz: f64, rate_hz: f64) -> LowPass {
        let order = order.max(1);
        let k = (PI * cutoff_hz / rate_hz).tan();
        let mut sections = Vec::new();
        for i in 1..=order / 2 {
            // Pole pair k of an order-n Butterworth: Q = 1 / (2 sin((2k − 1)π / 2n)).
            let q = 1.0 / (2.0 * (PI * (2 * i - 1) as f64 / (2 * order) as f64).sin());
            sections.push(second_order_section(k, q));
        }
        if order % 2 == 1 {
            sections.push(first_order_section(k));
        }
        LowPass {
            sections,
            reference: [0.0; 3],
            started: false,
        }
    }

    /// Filters one input vector; the first call settles the filter on that input.
    #[inline]
    pub fn step(&mut self, x: [f64; 3]) -> [f64; 3] {
        if !self.started {
            self.reference = x;
            for s in &mut self.sections {
                s.settle([0.0; 3]);
            }
            self.started = true;
        }
        let mut v = [
            x[0] - self.reference[0],
            x[1] - self.reference[1],
            x[2] - self.reference[2],
        ];
        for s in &mut self.sections {
            v = s.step(v);
        }
        [
            v[0] + self.reference[0],
            v[1] + self.reference[1],
            v[2] + self.reference[2],
        ]
    }

    /// Gain of the discrete filter at `freq_hz` (the design's answer, for checks).
    pub fn gain_at(&self, freq_hz: f64, rate_hz: f64) -> f64 {
        let w = 2.0 * PI * freq_hz / rate_hz;
        let (s1, c1) = w.sin_cos();
        let (s2, c2) = (2.0 * w).sin_cos();
        self.sections
            .iter()
            .map(|s| {
                // |b0 + b1 z^-1 + b2 z^-2| / |1 + a1 z^-1 + a2 z^-2| at z = e^{jw}
                let nr = s.b0 + s.b1 * c1 + s.b2 * c2;
                let ni = -(s.b1 * s1 + s.b2 * s2);
                let dr = 1.0 + s.a1 * c1 + s.a2 * c2;
                let di = -(s.a1 * s1 + s.a2 * s2);
                ((nr * nr + ni * ni) / (dr * dr + di * di)).sqrt()
            })
            .product()
    }
}

/// Bilinear transform of 1 / (s² + s/Q + 1) with the pre-warped `k = tan(π fc / fs)`.
fn second_order_section(k: f64, q: f64) -> Section {
    let norm = 1.0 / (1.0 + k / q + k * k);
    let b0 = k * k * norm;
    Section {
        b0,
        b1: 2.0 * b0,
        b2: b0,
        a1: 2.0 * (k * k - 1.0) * norm,
        a2: (1.0 - k / q + k * k) * norm,
        z1: [0.0; 3],
        z2: [0.0; 3],
    }
}

/// Bilinear transform of 1 / (s + 1) with the pre-warped `k`.
fn first_order_section(k: f64) -> Section {
    let b0 = k / (1.0 + k);
    Section {
        b0,
        b1: b0,
        b2: 0.0,
        a1: (k - 1.0) / (k + 1.0),
        a2: 0.0,
        z1: [0.0; 3],
        z2: [0.0; 3],
    }
}

/// The converter's internal averaging: each output is the mean of the last `k` conversions.
///
/// This is what the study calls internal averaging ("unwanted averaging every 5 samples"): the
/// output keeps the rate `fs` but every sample is smeared over `k / fs` seconds, which shortens
/// the field vector while the sensor turns.
#[derive(Clone, Debug)]
pub struct ConverterAverage {
    window: Vec<[f64; 3]>,
    next: usize,
    filled: bool,
}

impl ConverterAverage {
    pub fn new(k: u32) -> ConverterAverage {
        ConverterAverage {
            window: vec![[0.0; 3]; k.max(1) as usize],
            next: 0,
            filled: false,
        }
    }

    /// Adds one conversion and returns the mean of the last `k` (the first fills the window,
    /// as if the converter had been running before the recording started).
    #[inline]
    pub fn push(&mut self, x: [f64; 3]) -> [f64; 3] {
        let k = self.window.len();
        if k == 1 {
            return x;
        }
        if !self.filled {
            self.window.fill(x);
            self.filled = true;
        }
        self.window[self.next] = x;
        self.next = (self.next + 1) % k;
        // Summing deviations from the newest value keeps the digits at 45,000 nT.
        let mut sum = [0.0; 3];
        for w in &self.window {
            for i in 0..3 {
                sum[i] += w[i] - x[i];
            }
        }
        let inv = 1.0 / k as f64;
        [
            x[0] + sum[0] * inv,
            x[1] + sum[1] * inv,
            x[2] + sum[2] * inv,
        ]
    }
}

/// A converter of `bits` over ±`range_nt`: rounds to the nearest code and saturates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quantiser {
    lsb_nt: f64,
    range_nt: f64,
}

impl Quantiser {
    pub fn new(bits: u32, range_nt: f64) -> Quantiser {
        Quantiser {
            lsb_nt: 2.0 * range_nt / 2f64.powi(bits as i32),
            range_nt,
        }
    }

    /// The size of one code, nT.
    pub fn lsb_nt(&self) -> f64 {
        self.lsb_nt
    }

    #[inline]
    pub fn quantise(&self, v: f64) -> f64 {
        ((v / self.lsb_nt).round() * self.lsb_nt).clamp(-self.range_nt, self.range_nt)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn butterworth_is_minus_3db_at_cutoff_for_every_order() {
        for order in 1..=6 {
            let f = LowPass::butterworth(order, 30.0, 50_000.0);
            let g = f.gain_at(30.0, 50_000.0);
            assert!((g - 0.5f64.sqrt()).abs() < 1e-9, "order {order}: {g}");
            assert!((f.gain_at(0.0, 50_000.0) - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn lowpass_starts_settled_on_a_constant() {
        let mut f = LowPass::butterworth(3, 5.0, 50_000.0);
        for _ in 0..1000 {
            let y = f.step([45_000.0, -100.0, 3.0]);
            assert!((y[0] - 45_000.0).abs() < 1e-9 && (y[1] + 100.0).abs() < 1e-9);
        }
    }

    #[test]
    fn converter_average_is_the_mean_of_the_last_k() {
        let mut a = ConverterAverage::new(3);
        a.push([0.0; 3]);
        a.push([3.0; 3]);
        let y = a.push([6.0; 3]);
        assert!((y[0] - 3.0).abs() < 1e-12);
        let y = a.push([9.0; 3]);
        assert!((y[0] - 6.0).abs() < 1e-12);
    }

    #[test]
    fn quantiser_rounds_to_codes_and_saturates() {
        let q = Quantiser::new(24, 100_000.0);
        assert!((q.lsb_nt() - 200_000.0 / 16_777_216.0).abs() < 1e-15);
        let v = q.quantise(12_345.678_9);
        assert!((v - 12_345.678_9).abs() <= q.lsb_nt() / 2.0);
        assert!(((v / q.lsb_nt()) - (v / q.lsb_nt()).round()).abs() < 1e-6);
        assert_eq!(q.quantise(1e9), 100_000.0);
    }
}
