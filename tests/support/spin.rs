//! Synthetic spins of a sensor with a known error: the directions a hand turns it through and
//! the raw readings that sensor gives, as samples or as a `t,x,y,z` file.

use fluxmap::Sample;
use std::path::Path;

/// Direction `i` of `n` on the golden-angle spiral: z steps evenly from pole to pole while the
/// azimuth turns by the golden angle, so any `n` points cover the sphere about evenly.
pub fn golden_spiral_unit(i: usize, n: usize) -> [f64; 3] {
    let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
    let r = (1.0 - z * z).sqrt();
    let phi = i as f64 * 2.399_963;
    [r * phi.cos(), r * phi.sin(), z]
}

/// A spin of a sensor with a known error, written as `t,x,y,z` (nT, 100 Hz): directions on the
/// golden spiral over the whole sphere in a 45,000 nT field; row `nan_at` (0-based) has y = NaN.
pub fn write_spin(path: &Path, n: usize, nan_at: Option<usize>) {
    let mut s = String::from("t,x,y,z\n");
    for i in 0..n {
        let h = golden_spiral_unit(i, n).map(|u| 45_000.0 * u);
        let raw = [
            1.004 * h[0] + 0.012 * h[1] + 95.0,
            0.996 * h[1] - 60.0,
            1.002 * h[2] + 0.01 * h[0] + 30.0,
        ];
        if Some(i) == nan_at {
            s.push_str(&format!("{},{},NaN,{}\n", i as f64 / 100.0, raw[0], raw[2]));
        } else {
            s.push_str(&format!(
                "{},{},{},{}\n",
                i as f64 / 100.0,
                raw[0],
                raw[1],
                raw[2]
            ));
        }
    }
    std::fs::write(path, s).unwrap();
}

/// A held sensor: a fixed raw vector with a slow linear drift of |B| (nT/s) and no noise.
pub fn still(t0: f64, seconds: f64, rate_hz: f64, drift_nt_s: f64) -> Vec<Sample> {
    let n = (seconds * rate_hz).round() as usize;
    let dir: [f64; 3] = [0.4, 0.1, 0.91];
    let norm = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
    (0..n)
        .map(|i| {
            let t = t0 + i as f64 / rate_hz;
            let b = 48_000.0 + drift_nt_s * t;
            Sample::new(t, dir.map(|d| d / norm * b))
        })
        .collect()
}

/// A hand spin of a distorted sensor (offset, scale errors, 1° skew), deterministic: the
/// direction spirals about z at `deg_s` while its z goes from pole to pole and back every 120 s,
/// so about a minute covers the sphere.
pub fn spin(t0: f64, seconds: f64, rate_hz: f64, deg_s: f64) -> Vec<Sample> {
    let n = (seconds * rate_hz).round() as usize;
    let field = 48_000.0;
    let skew = 1.0f64.to_radians();
    let half_period_s = 60.0;
    (0..n)
        .map(|i| {
            let t = t0 + i as f64 / rate_hz;
            let a = deg_s.to_radians() * t;
            let ph = (t % (2.0 * half_period_s)) / half_period_s;
            let z = if ph <= 1.0 {
                1.0 - 2.0 * ph
            } else {
                2.0 * ph - 3.0
            }
            .clamp(-1.0, 1.0);
            let r = (1.0 - z * z).max(0.0).sqrt();
            let h = [r * a.cos(), r * a.sin(), z].map(|v| v * field);
            let raw = [
                1.004 * h[0] + 120.0 + noise(3 * i),
                0.997 * (h[1] + skew * h[0]) - 80.0 + noise(3 * i + 1),
                1.002 * h[2] + 45.0 + noise(3 * i + 2),
            ];
            Sample::new(t, raw)
        })
        .collect()
}

/// Deterministic noise, uniform in ±0.5 nT (a Weyl sequence: no generator state to carry).
pub fn noise(i: usize) -> f64 {
    let x = (i as f64 * 0.754_877_666_246_692_8).fract();
    x - 0.5
}

/// Which part of the sphere a partial spin covers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Partial {
    /// Every direction with z > 0 (one hemisphere missing).
    Hemisphere,
    /// Directions within this many degrees of +z.
    Cap(f64),
    /// Full turns about the first `k` of the sensor's axes x, y, z (k great circles).
    GreatCircles(usize),
    /// One turn about z only (one plane).
    Plane,
}

/// A partial spin of the distorted sensor of [`spin`] (same offset, scale errors and skew,
/// ±0.5 nT noise) in a 48,000 nT field, `n` samples at 100 Hz, moving smoothly from one
/// direction to the next.
pub fn partial_spin(part: Partial, n: usize) -> Vec<Sample> {
    let dirs: Vec<[f64; 3]> = match part {
        Partial::Hemisphere => sweep(n, 0.0),
        Partial::Cap(deg) => sweep(n, deg.to_radians().cos()),
        Partial::GreatCircles(k) => (0..n)
            .map(|i| {
                let axis = i * k / n;
                let a = (i as f64 / (n / k) as f64) * std::f64::consts::TAU * 3.0;
                let mut u = [0.0; 3];
                u[(axis + 1) % 3] = a.cos();
                u[(axis + 2) % 3] = a.sin();
                u
            })
            .collect(),
        Partial::Plane => (0..n)
            .map(|i| {
                let a = i as f64 * 0.01;
                [a.cos(), a.sin(), 0.0]
            })
            .collect(),
    };
    distorted(&dirs, 100.0)
}

/// A spiral sweep from the pole +z down to z = `z_min`, and back, azimuth turning steadily.
fn sweep(n: usize, z_min: f64) -> Vec<[f64; 3]> {
    (0..n)
        .map(|i| {
            let f = i as f64 / n as f64;
            let tri = 1.0 - (2.0 * f - 1.0).abs(); // 0 → 1 → 0
            let z = 1.0 - (1.0 - z_min) * (0.02 + 0.98 * tri);
            let r = (1.0 - z * z).max(0.0).sqrt();
            let a = i as f64 * 0.02;
            [r * a.cos(), r * a.sin(), z]
        })
        .collect()
}

/// The raw readings of the sensor of [`spin`] along unit directions, at `rate_hz`.
pub fn distorted(dirs: &[[f64; 3]], rate_hz: f64) -> Vec<Sample> {
    let field = 48_000.0;
    let skew = 1.0f64.to_radians();
    dirs.iter()
        .enumerate()
        .map(|(i, u)| {
            let h = u.map(|v| v * field);
            let raw = [
                1.004 * h[0] + 120.0 + noise(3 * i),
                0.997 * (h[1] + skew * h[0]) - 80.0 + noise(3 * i + 1),
                1.002 * h[2] + 45.0 + noise(3 * i + 2),
            ];
            Sample::new(i as f64 / rate_hz, raw)
        })
        .collect()
}

/// Samples written as a `t,x,y,z` file (nT).
pub fn write_samples(path: &Path, samples: &[Sample]) {
    let mut s = String::from("t,x,y,z\n");
    for x in samples {
        s.push_str(&format!("{},{},{},{}\n", x.t, x.raw[0], x.raw[1], x.raw[2]));
    }
    std::fs::write(path, s).unwrap();
}
