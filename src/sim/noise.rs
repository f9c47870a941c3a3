//! Sensor noise at the converter's rate: white noise plus 1/f^α ("pink") noise.
//!
//! Pink noise is a sum of independent first-order low-passed white noises whose corners are
//! spaced evenly in log-frequency and whose levels fall as `f_c^−α`: in the band between the
//! lowest and highest corner the sum's spectrum is `∝ f^−α` with a small ripple. It costs one
//! normal draw and one multiply-add per section per sample, needs no block processing (so a
//! live stream can be chunked any way) and starts stationary.

use rand::Rng;
use rand::rngs::SmallRng;
use rand_distr::StandardNormal;
use std::f64::consts::PI;

/// Lowest corner of the pink bank, Hz: a 10-minute record resolves 1/600 Hz, so the spectrum
/// keeps its slope well below the 0.01 Hz the tests look at.
const PINK_LOWEST_CORNER_HZ: f64 = 1.0e-4;
/// Corners per decade: two keep the ripple of the summed spectrum to a few per cent.
const PINK_CORNERS_PER_DECADE: f64 = 2.0;

/// One first-order section of the pink bank: `y ← a·y + g·w`, `w ~ N(0, 1)`.
#[derive(Clone, Copy, Debug)]
struct PinkSection {
    a: f64,
    g: f64,
}

impl PinkSection {
    /// One-sided power spectral density of this section's output at `freq_hz`, units²/Hz.
    fn psd(&self, freq_hz: f64, rate_hz: f64) -> f64 {
        let w = 2.0 * PI * freq_hz / rate_hz;
        2.0 / rate_hz * self.g * self.g / (1.0 - 2.0 * self.a * w.cos() + self.a * self.a)
    }

    /// Standard deviation of the stationary output.
    fn stationary_std(&self) -> f64 {
        self.g / (1.0 - self.a * self.a).sqrt()
    }
}

/// White + pink noise for three axes, sampled at `rate_hz`.
#[derive(Clone, Debug)]
pub struct SensorNoise {
    white_std_nt: f64,
    sections: Vec<PinkSection>,
    state: Vec<[f64; 3]>,
    started: bool,
}

impl SensorNoise {
    /// Noise whose white part has rms `white_rms_nt` per sample and whose pink part has the
    /// density `pink_pt_per_rthz_at_1hz` (pT/√Hz) at 1 Hz with slope `−alpha` in power.
    pub fn new(
        rate_hz: f64,
        white_rms_nt: f64,
        pink_pt_per_rthz_at_1hz: f64,
        alpha: f64,
    ) -> SensorNoise {
        let sections = if pink_pt_per_rthz_at_1hz > 0.0 {
            pink_bank(rate_hz, pink_pt_per_rthz_at_1hz * 1.0e-3, alpha)
        } else {
            Vec::new()
        };
        SensorNoise {
            white_std_nt: white_rms_nt,
            state: vec![[0.0; 3]; sections.len()],
            sections,
            started: false,
        }
    }

    /// One-sided PSD of the pink part at `freq_hz`, nT²/Hz (the design, for checks).
    pub fn pink_psd(&self, freq_hz: f64, rate_hz: f64) -> f64 {
        self.sections.iter().map(|s| s.psd(freq_hz, rate_hz)).sum()
    }

    /// The noise of the next sample, nT, for the three axes.
    #[inline]
    pub fn next(&mut self, rng: &mut SmallRng) -> [f64; 3] {
        if !self.started {
            self.start_stationary(rng);
        }
        let mut n = [0.0; 3];
        for (s, y) in self.sections.iter().zip(self.state.iter_mut()) {
            for (yi, ni) in y.iter_mut().zip(n.iter_mut()) {
                let w: f64 = rng.sample(StandardNormal);
                *yi = s.a * *yi + s.g * w;
                *ni += *yi;
            }
        }
        if self.white_std_nt > 0.0 {
            for ni in &mut n {
                let w: f64 = rng.sample(StandardNormal);
                *ni += self.white_std_nt * w;
            }
        }
        n
    }

    /// Draws each section's state from its stationary distribution, so the record has no
    /// start-up transient (the slowest section would otherwise take hours to fill).
    fn start_stationary(&mut self, rng: &mut SmallRng) {
        for (s, y) in self.sections.iter().zip(self.state.iter_mut()) {
            let sd = s.stationary_std();
            for yi in y.iter_mut() {
                let w: f64 = rng.sample(StandardNormal);
                *yi = sd * w;
            }
        }
        self.started = true;
    }
}

/// The pink bank for `rate_hz`, scaled so its density at 1 Hz is `density_nt_per_rthz`.
fn pink_bank(rate_hz: f64, density_nt_per_rthz: f64, alpha: f64) -> Vec<PinkSection> {
    let highest_hz = rate_hz / 4.0;
    let decades = (highest_hz / PINK_LOWEST_CORNER_HZ).log10().max(0.0);
    let count = (decades * PINK_CORNERS_PER_DECADE).ceil() as usize + 1;
    let mut sections: Vec<PinkSection> = (0..count)
        .map(|i| {
            let corner_hz = PINK_LOWEST_CORNER_HZ * 10f64.powf(i as f64 / PINK_CORNERS_PER_DECADE);
            let a = (-2.0 * PI * corner_hz / rate_hz).exp();
            // Unit DC gain is (1 − a); the DC level of each section falls as corner^−α.
            let g = (1.0 - a) * corner_hz.powf(-alpha / 2.0);
            PinkSection { a, g }
        })
        .collect();
    let at_1hz: f64 = sections.iter().map(|s| s.psd(1.0, rate_hz)).sum();
    let scale = density_nt_per_rthz / at_1hz.sqrt();
    for s in &mut sections {
        s.g *= scale;
    }
    sections
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Least-squares slope of log10(psd) against log10(f) at log-spaced frequencies.
    fn design_slope(noise: &SensorNoise, rate_hz: f64, lo_hz: f64, hi_hz: f64) -> f64 {
        let pts: Vec<(f64, f64)> = (0..=40)
            .map(|i| {
                let f = lo_hz * (hi_hz / lo_hz).powf(i as f64 / 40.0);
                (f.log10(), noise.pink_psd(f, rate_hz).log10())
            })
            .collect();
        let n = pts.len() as f64;
        let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
        let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
        let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
        sxy / sxx
    }

    #[test]
    fn pink_design_has_the_slope_and_level_asked_for() {
        for &(rate, alpha) in &[(250.0, 0.75), (3000.0, 0.75), (1000.0, 1.0), (1000.0, 0.5)] {
            let noise = SensorNoise::new(rate, 0.0, 20.0, alpha);
            let slope = design_slope(&noise, rate, 0.01, 1.0);
            assert!(
                (slope + alpha).abs() < 0.03,
                "rate {rate} alpha {alpha}: {slope}"
            );
            let d = noise.pink_psd(1.0, rate).sqrt();
            assert!((d - 0.020).abs() < 1e-9, "{d}");
        }
    }

    #[test]
    fn white_noise_has_the_rms_asked_for() {
        let mut noise = SensorNoise::new(1000.0, 0.1, 0.0, 0.75);
        let mut rng = SmallRng::seed_from_u64(7);
        let n = 100_000;
        let ss: f64 = (0..n).map(|_| noise.next(&mut rng)[1].powi(2)).sum();
        let rms = (ss / n as f64).sqrt();
        assert!((rms - 0.1).abs() < 0.002, "{rms}");
    }
}
