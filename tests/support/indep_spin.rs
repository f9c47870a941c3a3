//! A second simulation of a spun sensor, written apart from `fluxmap::sim` so that the engine
//! is not only checked against the model it was tuned on.
//!
//! Everything differs from the simulator's: the path (random orientations joined by slerp arcs
//! at a set angular rate, so the turn changes direction abruptly at every joint), the random
//! numbers (SplitMix64, Box–Muller), the noise (white plus pink by the Voss–McCartney sum of
//! held random rows), the sensor's filter (first- and second-order Butterworth designed here by
//! the bilinear transform) and the held orientations (the settled DC reading plus the mean of
//! the chain's own noise over the hold). Only the physics is shared: raw = A h + b, filtered,
//! sampled, averaged.

use fluxmap::Sample;
use std::f64::consts::PI;

/// The sensor and the spin of one run of the independent model.
#[derive(Clone, Copy, Debug)]
pub struct IndepSpin {
    /// −3 dB bandwidth of the sensor's Butterworth low-pass, Hz.
    pub bandwidth_hz: f64,
    /// 1 or 2.
    pub order: u32,
    /// Output rate, Hz.
    pub rate_hz: f64,
    /// Conversions per output the converter averages (1: none).
    pub internal_avg: u32,
    /// Angular rate along every arc, °/s.
    pub rate_deg_s: f64,
    pub duration_s: f64,
    /// White noise per conversion, rms nT.
    pub white_nt: f64,
    /// Pink noise (Voss–McCartney), rms nT.
    pub pink_nt: f64,
    pub seed: u64,
}

/// The Earth's field in the lab frame, nT (|B| = 45,000 nT, inclined about 66°).
const FIELD_NT: [f64; 3] = [17_800.0, 3_200.0, 41_205.0];
/// Analog steps per output sample: the filter runs this much finer than the converter.
const ANALOG_PER_OUTPUT: usize = 40;

/// The sensor's DC errors: scale, about 1° of non-orthogonality, offsets of ~100 nT.
pub fn response() -> ([[f64; 3]; 3], [f64; 3]) {
    let d = 1.0f64.to_radians();
    let a = [
        [1.006, 0.0, 0.0],
        [0.994 * d.sin(), 0.994 * d.cos(), 0.0],
        [
            1.003 * (-0.7 * d).sin(),
            1.003 * (0.8 * d).sin(),
            1.003 * (1.0 - (0.7 * d).sin().powi(2) - (0.8 * d).sin().powi(2)).sqrt(),
        ],
    ];
    (a, [-85.0, 110.0, 60.0])
}

fn apply(a: &[[f64; 3]; 3], b: &[f64; 3], h: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| a[i][0] * h[0] + a[i][1] * h[1] + a[i][2] * h[2] + b[i])
}

/// SplitMix64, with Box–Muller normals.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x6A09_E667_F3BC_C908)
    }
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in (0, 1).
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * PI * v).cos()
    }
}

/// Pink noise by Voss–McCartney: row k holds a random value redrawn every 2^k samples; their
/// sum has a spectrum close to 1/f over the rows' octaves.
struct Voss {
    rows: [[f64; 3]; 16],
    n: u64,
    scale: f64,
}

impl Voss {
    fn new(rms_nt: f64, rng: &mut Rng) -> Voss {
        // Each row is a unit normal: the sum of 16 has variance 16.
        let scale = rms_nt / 4.0;
        let rows = std::array::from_fn(|_| std::array::from_fn(|_| rng.normal()));
        Voss { rows, n: 0, scale }
    }
    fn next(&mut self, rng: &mut Rng) -> [f64; 3] {
        self.n += 1;
        let k = (self.n.trailing_zeros() as usize).min(15);
        self.rows[k] = std::array::from_fn(|_| rng.normal());
        std::array::from_fn(|a| self.scale * self.rows.iter().map(|r| r[a]).sum::<f64>())
    }
}

/// One biquad (or first-order) section by the bilinear transform, direct form I, on
/// deviations from the first input.
#[derive(Clone, Copy)]
struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
    x: [[f64; 3]; 2],
    y: [[f64; 3]; 2],
}

impl Biquad {
    fn step(&mut self, x: [f64; 3]) -> [f64; 3] {
        let y = std::array::from_fn(|i| {
            self.b[0] * x[i] + self.b[1] * self.x[0][i] + self.b[2] * self.x[1][i]
                - self.a[0] * self.y[0][i]
                - self.a[1] * self.y[1][i]
        });
        self.x = [x, self.x[0]];
        self.y = [y, self.y[0]];
        y
    }
}

/// A Butterworth low-pass of order 1 or 2 at `fc` Hz, sampled at `fs` Hz (pre-warped).
struct Butterworth {
    section: Biquad,
    origin: Option<[f64; 3]>,
}

impl Butterworth {
    fn new(order: u32, fc: f64, fs: f64) -> Butterworth {
        // s = (2 fs)(1 − z⁻¹)/(1 + z⁻¹), with ωc pre-warped: Ω = tan(π fc / fs).
        let w = (PI * fc / fs).tan();
        let section = if order == 1 {
            // H(s) = 1 / (1 + s/ωc)  →  w (1 + z⁻¹) / ((1 + w) + (w − 1) z⁻¹)
            let d = 1.0 + w;
            Biquad {
                b: [w / d, w / d, 0.0],
                a: [(w - 1.0) / d, 0.0],
                x: [[0.0; 3]; 2],
                y: [[0.0; 3]; 2],
            }
        } else {
            // H(s) = 1 / (1 + √2 s/ωc + s²/ωc²)
            let r2 = std::f64::consts::SQRT_2;
            let d = 1.0 + r2 * w + w * w;
            let b0 = w * w / d;
            Biquad {
                b: [b0, 2.0 * b0, b0],
                a: [2.0 * (w * w - 1.0) / d, (1.0 - r2 * w + w * w) / d],
                x: [[0.0; 3]; 2],
                y: [[0.0; 3]; 2],
            }
        };
        Butterworth {
            section,
            origin: None,
        }
    }

    fn step(&mut self, x: [f64; 3]) -> [f64; 3] {
        let o = *self.origin.get_or_insert(x);
        let y = self.section.step(std::array::from_fn(|i| x[i] - o[i]));
        std::array::from_fn(|i| y[i] + o[i])
    }
}

type Quat = [f64; 4];

fn random_quat(rng: &mut Rng) -> Quat {
    let q: Quat = std::array::from_fn(|_| rng.normal());
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    q.map(|v| v / n)
}

/// The lab field seen in the sensor frame of orientation q: Rᵀ B.
fn field_in_sensor(q: Quat, b: [f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = q;
    // Rotation by the conjugate of q.
    let (x, y, z) = (-x, -y, -z);
    let t = [
        2.0 * (y * b[2] - z * b[1]),
        2.0 * (z * b[0] - x * b[2]),
        2.0 * (x * b[1] - y * b[0]),
    ];
    [
        b[0] + w * t[0] + (y * t[2] - z * t[1]),
        b[1] + w * t[1] + (z * t[0] - x * t[2]),
        b[2] + w * t[2] + (x * t[1] - y * t[0]),
    ]
}

fn slerp(a: Quat, b: Quat, f: f64, theta: f64) -> Quat {
    if theta < 1e-9 {
        return a;
    }
    let (sa, sb) = (
        ((1.0 - f) * theta).sin() / theta.sin(),
        (f * theta).sin() / theta.sin(),
    );
    std::array::from_fn(|i| sa * a[i] + sb * b[i])
}

/// The orientation path at analog rate: random points joined by slerp at the set rate.
fn path(spin: &IndepSpin, analog_hz: f64, steps: usize, rng: &mut Rng) -> Vec<Quat> {
    let rate = spin.rate_deg_s.to_radians();
    let mut out = Vec::with_capacity(steps);
    let mut from = random_quat(rng);
    while out.len() < steps {
        let mut to = random_quat(rng);
        let mut dot: f64 = (0..4).map(|i| from[i] * to[i]).sum();
        if dot < 0.0 {
            to = to.map(|v| -v);
            dot = -dot;
        }
        // The quaternion angle is half the rotation's.
        let theta = dot.min(1.0).acos();
        let n = ((2.0 * theta / rate) * analog_hz).round().max(1.0) as usize;
        for k in 0..n {
            out.push(slerp(from, to, k as f64 / n as f64, theta));
        }
        from = to;
    }
    out.truncate(steps);
    out
}

/// The chain from true field to output samples: noise per conversion, filter, averaging.
struct Chain {
    a: [[f64; 3]; 3],
    b: [f64; 3],
    filter: Butterworth,
    pink: Voss,
    white_nt: f64,
    window: Vec<[f64; 3]>,
}

impl Chain {
    fn new(spin: &IndepSpin, rng: &mut Rng) -> Chain {
        let (a, b) = response();
        let analog_hz = spin.rate_hz * ANALOG_PER_OUTPUT as f64;
        Chain {
            a,
            b,
            filter: Butterworth::new(spin.order, spin.bandwidth_hz, analog_hz),
            pink: Voss::new(spin.pink_nt, rng),
            white_nt: spin.white_nt,
            window: Vec::new(),
        }
    }

    /// One conversion's noise, nT.
    fn noise(&mut self, rng: &mut Rng) -> [f64; 3] {
        let p = self.pink.next(rng);
        std::array::from_fn(|i| p[i] + self.white_nt * rng.normal())
    }

    /// The mean of the last `k` conversions.
    fn average(&mut self, x: [f64; 3], k: usize) -> [f64; 3] {
        if self.window.is_empty() {
            self.window = vec![x; k];
        }
        self.window.rotate_left(1);
        *self.window.last_mut().unwrap() = x;
        let n = self.window.len() as f64;
        std::array::from_fn(|i| x[i] + self.window.iter().map(|w| w[i] - x[i]).sum::<f64>() / n)
    }
}

/// The spin's output samples.
pub fn spin_samples(spin: &IndepSpin) -> Vec<Sample> {
    let mut rng = Rng::new(spin.seed);
    let analog_hz = spin.rate_hz * ANALOG_PER_OUTPUT as f64;
    let outputs = (spin.duration_s * spin.rate_hz).round() as usize;
    let q = path(spin, analog_hz, outputs * ANALOG_PER_OUTPUT, &mut rng);
    let mut chain = Chain::new(spin, &mut rng);
    let k = spin.internal_avg.max(1) as usize;
    let mut out = Vec::with_capacity(outputs);
    for (step, qi) in q.iter().enumerate() {
        let x = apply(&chain.a, &chain.b, field_in_sensor(*qi, FIELD_NT));
        let y = chain.filter.step(x);
        if (step + 1) % ANALOG_PER_OUTPUT == 0 {
            let n = chain.noise(&mut rng);
            let conv = std::array::from_fn(|i| y[i] + n[i]);
            let avg = chain.average(conv, k);
            out.push(Sample::new(out.len() as f64 / spin.rate_hz, avg));
        }
    }
    out
}

/// The mean raw reading of each of `holds` random static orientations held `hold_s` each: the
/// settled DC reading (a filter of unit DC gain passes it unchanged) plus the mean of the
/// chain's noise over the hold.
pub fn hold_means(spin: &IndepSpin, holds: usize, hold_s: f64) -> Vec<[f64; 3]> {
    let mut rng = Rng::new(spin.seed ^ 0xB01D);
    let mut chain = Chain::new(spin, &mut rng);
    let per = (hold_s * spin.rate_hz).round().max(1.0) as usize;
    (0..holds)
        .map(|_| {
            let h = apply(
                &chain.a,
                &chain.b,
                field_in_sensor(random_quat(&mut rng), FIELD_NT),
            );
            let mut sum = [0.0; 3];
            for _ in 0..per {
                let n = chain.noise(&mut rng);
                (0..3).for_each(|i| sum[i] += n[i]);
            }
            std::array::from_fn(|i| h[i] + sum[i] / per as f64)
        })
        .collect()
}

/// The gain of this module's Butterworth at `freq_hz`, measured by running a sine through it
/// (the filter's own steps, not its design formula): the amplitude over the last of 40 periods.
pub fn gain_at(order: u32, cutoff_hz: f64, freq_hz: f64, fs: f64) -> f64 {
    let mut f = Butterworth::new(order, cutoff_hz, fs);
    if freq_hz <= 0.0 {
        return f.step([1.0; 3])[0].max(f.step([1.0; 3])[0]);
    }
    let per = fs / freq_hz;
    let n = (40.0 * per) as usize;
    let mut peak = 0.0f64;
    f.step([0.0; 3]);
    for i in 0..n {
        let y = f.step([(2.0 * PI * freq_hz * i as f64 / fs).sin(), 0.0, 0.0]);
        if i as f64 > n as f64 - per {
            peak = peak.max(y[0].abs());
        }
    }
    peak
}

/// The correction that undoes this sensor exactly (A⁻¹, b), for the noise floor.
pub fn true_magnitude_nt(raw: [f64; 3]) -> f64 {
    let (a, b) = response();
    let d: [f64; 3] = std::array::from_fn(|i| raw[i] - b[i]);
    // A is lower triangular: forward substitution.
    let x0 = d[0] / a[0][0];
    let x1 = (d[1] - a[1][0] * x0) / a[1][1];
    let x2 = (d[2] - a[2][0] * x0 - a[2][1] * x1) / a[2][2];
    (x0 * x0 + x1 * x1 + x2 * x2).sqrt()
}
