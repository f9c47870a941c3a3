//! Noise spectra: a small radix-2 FFT and Welch's averaged periodogram, enough to check a
//! simulated (or recorded) noise floor and its 1/f^α slope without another crate.

use std::f64::consts::PI;

/// In-place iterative radix-2 FFT of `re + j·im`.
///
/// # Panics
/// When the length is not a power of two or the two slices differ in length (a caller's
/// bug, never a property of data: [`welch_psd`] picks its own lengths).
pub fn fft_in_place(re: &mut [f64], im: &mut [f64]) {
    let n = re.len();
    assert!(
        n.is_power_of_two() && im.len() == n,
        "FFT length must be a power of two"
    );
    let mut j = 0;
    for i in 1..n {
        let mut bit = n >> 1;
        while j & bit != 0 {
            j ^= bit;
            bit >>= 1;
        }
        j |= bit;
        if i < j {
            re.swap(i, j);
            im.swap(i, j);
        }
    }
    let mut len = 2;
    while len <= n {
        let ang = -2.0 * PI / len as f64;
        let (ws, wc) = ang.sin_cos();
        for start in (0..n).step_by(len) {
            let (mut cr, mut ci) = (1.0, 0.0);
            for k in 0..len / 2 {
                let a = start + k;
                let b = a + len / 2;
                let tr = re[b] * cr - im[b] * ci;
                let ti = re[b] * ci + im[b] * cr;
                re[b] = re[a] - tr;
                im[b] = im[a] - ti;
                re[a] += tr;
                im[a] += ti;
                let next = cr * wc - ci * ws;
                ci = cr * ws + ci * wc;
                cr = next;
            }
        }
        len <<= 1;
    }
}

/// A one-sided power spectral density: `psd[i]` at `freq_hz[i]`, units²/Hz.
#[derive(Clone, Debug, PartialEq)]
pub struct Psd {
    pub freq_hz: Vec<f64>,
    pub psd: Vec<f64>,
}

/// Welch's method: Hann-windowed segments of `segment_len` (a power of two) overlapping by
/// half, each detrended by its mean, periodograms averaged. Returns an empty spectrum when the
/// series is shorter than one segment.
pub fn welch_psd(values: &[f64], rate_hz: f64, segment_len: usize) -> Psd {
    let n = segment_len;
    if !n.is_power_of_two() || n < 8 || values.len() < n {
        return Psd {
            freq_hz: Vec::new(),
            psd: Vec::new(),
        };
    }
    let window: Vec<f64> = (0..n)
        .map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / n as f64).cos())
        .collect();
    let window_power: f64 = window.iter().map(|w| w * w).sum();
    let mut acc = vec![0.0; n / 2 + 1];
    let mut segments = 0usize;
    let (mut re, mut im) = (vec![0.0; n], vec![0.0; n]);
    let mut start = 0;
    while start + n <= values.len() {
        let seg = &values[start..start + n];
        let mean = seg.iter().sum::<f64>() / n as f64;
        for i in 0..n {
            re[i] = (seg[i] - mean) * window[i];
            im[i] = 0.0;
        }
        fft_in_place(&mut re, &mut im);
        for (k, a) in acc.iter_mut().enumerate() {
            *a += re[k] * re[k] + im[k] * im[k];
        }
        segments += 1;
        start += n / 2;
    }
    let scale = 1.0 / (rate_hz * window_power * segments as f64);
    let psd = acc
        .iter()
        .enumerate()
        .map(|(k, a)| {
            // One-sided: double everything but DC and Nyquist.
            let two = if k == 0 || k == n / 2 { 1.0 } else { 2.0 };
            a * scale * two
        })
        .collect();
    let freq_hz = (0..=n / 2).map(|k| k as f64 * rate_hz / n as f64).collect();
    Psd { freq_hz, psd }
}

impl Psd {
    /// Mean PSD over `lo_hz ≤ f < hi_hz` (NaN when no bin falls there).
    pub fn band_mean(&self, lo_hz: f64, hi_hz: f64) -> f64 {
        let (sum, count) = self
            .freq_hz
            .iter()
            .zip(&self.psd)
            .filter(|(f, _)| **f >= lo_hz && **f < hi_hz)
            .fold((0.0, 0usize), |(s, c), (_, p)| (s + p, c + 1));
        if count == 0 {
            f64::NAN
        } else {
            sum / count as f64
        }
    }

    /// Least-squares slope of log PSD against log f, from band means over `bands_per_decade`
    /// log-spaced bands between `lo_hz` and `hi_hz` (so each decade weighs the same).
    pub fn log_slope(&self, lo_hz: f64, hi_hz: f64, bands_per_decade: usize) -> f64 {
        let decades = (hi_hz / lo_hz).log10();
        let bands = ((decades * bands_per_decade as f64).round() as usize).max(2);
        let pts: Vec<(f64, f64)> = (0..bands)
            .filter_map(|i| {
                let a = lo_hz * 10f64.powf(decades * i as f64 / bands as f64);
                let b = lo_hz * 10f64.powf(decades * (i + 1) as f64 / bands as f64);
                let m = self.band_mean(a, b);
                (m.is_finite() && m > 0.0).then(|| ((a * b).sqrt().log10(), m.log10()))
            })
            .collect();
        let n = pts.len() as f64;
        let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
        let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
        let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
        sxy / sxx
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::SmallRng;
    use rand::{Rng, SeedableRng};
    use rand_distr::StandardNormal;

    #[test]
    fn fft_of_a_cosine_is_two_lines() {
        let n = 64;
        let mut re: Vec<f64> = (0..n)
            .map(|i| (2.0 * PI * 5.0 * i as f64 / n as f64).cos())
            .collect();
        let mut im = vec![0.0; n];
        fft_in_place(&mut re, &mut im);
        for k in 0..n {
            let mag = (re[k] * re[k] + im[k] * im[k]).sqrt();
            let expect = if k == 5 || k == n - 5 { 32.0 } else { 0.0 };
            assert!((mag - expect).abs() < 1e-9, "bin {k}: {mag}");
        }
    }

    #[test]
    fn welch_of_white_noise_is_its_density() {
        let mut rng = SmallRng::seed_from_u64(5);
        let sigma = 0.3;
        let rate = 200.0;
        let v: Vec<f64> = (0..200_000)
            .map(|_| sigma * rng.sample::<f64, _>(StandardNormal))
            .collect();
        let p = welch_psd(&v, rate, 1024);
        let floor = p.band_mean(5.0, 95.0);
        let expect = 2.0 * sigma * sigma / rate;
        assert!((floor / expect - 1.0).abs() < 0.03, "{floor} vs {expect}");
        assert!(p.log_slope(1.0, 90.0, 5).abs() < 0.05);
    }

    #[test]
    fn welch_of_a_sinusoid_has_its_power() {
        let rate = 100.0;
        let v: Vec<f64> = (0..8192)
            .map(|i| 2.0 * (2.0 * PI * 12.5 * i as f64 / rate).sin())
            .collect();
        let p = welch_psd(&v, rate, 1024);
        let df = rate / 1024.0;
        let power: f64 = p.psd.iter().map(|x| x * df).sum();
        assert!((power - 2.0).abs() < 0.02, "{power}"); // A²/2
    }
}
