//! Streaming moments of a spin: the power sums of every monomial of degree ≤ 4 of the readings.
//!
//! Those 35 sums are all the algebraic ellipsoid fit needs (its normal equations are built from
//! products of degree-2 monomials), so the live screen re-fits every second without re-reading
//! old samples. Readings are centred and scaled into a frame `u = (h − c) / s` with |u| ≈ 1, so
//! the sums stay well conditioned at |B| ≈ 45,000 nT; two accumulators in different frames are
//! merged by re-expressing one in the other's frame (binomial expansion); the fit itself
//! re-expresses them about their centroid before it solves.

/// Exponents (i, j, k) of x^i y^j z^k, i + j + k ≤ 4, in a fixed order.
pub const MONOMIALS: usize = 35;

/// The 35 exponent triples, ordered by total degree.
pub fn exponents() -> &'static [[u8; 3]; MONOMIALS] {
    static E: std::sync::OnceLock<[[u8; 3]; MONOMIALS]> = std::sync::OnceLock::new();
    E.get_or_init(|| {
        let mut e = [[0u8; 3]; MONOMIALS];
        let mut n = 0;
        for deg in 0..=4u8 {
            for i in (0..=deg).rev() {
                for j in (0..=deg - i).rev() {
                    e[n] = [i, j, deg - i - j];
                    n += 1;
                }
            }
        }
        e
    })
}

/// Index of x^i y^j z^k in the sums.
pub fn index_of(i: u8, j: u8, k: u8) -> usize {
    exponents()
        .iter()
        .position(|e| *e == [i, j, k])
        .expect("exponent of degree ≤ 4")
}

/// The frame readings are accumulated in: `u = (h − centre_nt) / scale_nt`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    pub centre_nt: [f64; 3],
    pub scale_nt: f64,
}

impl Frame {
    #[inline]
    pub fn to_unit(&self, h: [f64; 3]) -> [f64; 3] {
        let s = 1.0 / self.scale_nt;
        [
            (h[0] - self.centre_nt[0]) * s,
            (h[1] - self.centre_nt[1]) * s,
            (h[2] - self.centre_nt[2]) * s,
        ]
    }

    /// A frame for a batch: its mean as centre, its RMS distance from that (or |mean|, if larger)
    /// as scale, so that later readings from other orientations still have |u| of order 1.
    pub fn for_batch(batch: &[[f64; 3]]) -> Option<Frame> {
        let n = batch.len();
        if n == 0 {
            return None;
        }
        let mut c = [0.0; 3];
        for h in batch {
            for a in 0..3 {
                c[a] += h[a];
            }
        }
        c.iter_mut().for_each(|v| *v /= n as f64);
        let mut ss = 0.0;
        for h in batch {
            ss += (0..3).map(|a| (h[a] - c[a]).powi(2)).sum::<f64>();
        }
        let spread = (ss / n as f64).sqrt();
        let scale = spread.max(crate::sample::norm3(c));
        if !(scale.is_finite() && c.iter().all(|v| v.is_finite())) {
            return None;
        }
        Some(Frame {
            centre_nt: c,
            scale_nt: if scale > 0.0 { scale } else { 1.0 },
        })
    }
}

/// Power sums Σ u^e over the samples, for every exponent triple e of degree ≤ 4.
#[derive(Clone, Debug, PartialEq)]
pub struct Moments {
    frame: Option<Frame>,
    sums: [f64; MONOMIALS],
}

impl Default for Moments {
    fn default() -> Self {
        Self::new()
    }
}

/// Samples summed into a local block before it is added to the totals (pairwise-style
/// summation: the error grows with log of the count, not with the count).
const BLOCK: usize = 1024;

impl Moments {
    /// An empty accumulator; its frame is set by the first batch.
    pub fn new() -> Self {
        Moments {
            frame: None,
            sums: [0.0; MONOMIALS],
        }
    }

    /// An empty accumulator in a given frame.
    pub fn with_frame(frame: Frame) -> Self {
        Moments {
            frame: Some(frame),
            sums: [0.0; MONOMIALS],
        }
    }

    pub fn frame(&self) -> Option<Frame> {
        self.frame
    }

    /// Number of samples accumulated.
    pub fn count(&self) -> f64 {
        self.sums[0]
    }

    /// Σ u^e for the exponent triple at `index`.
    pub fn sum(&self, index: usize) -> f64 {
        self.sums[index]
    }

    pub fn sums(&self) -> &[f64; MONOMIALS] {
        &self.sums
    }

    /// Adds a batch of raw readings (nT). Non-finite readings must be filtered out before.
    pub fn add_batch(&mut self, batch: &[[f64; 3]]) {
        if batch.is_empty() {
            return;
        }
        let frame = match self.frame {
            Some(f) => f,
            None => match Frame::for_batch(batch) {
                Some(f) => {
                    self.frame = Some(f);
                    f
                }
                None => return,
            },
        };
        for block in batch.chunks(BLOCK) {
            let mut local = [0.0; MONOMIALS];
            for &h in block {
                accumulate_monomials(&mut local, frame.to_unit(h));
            }
            for (t, l) in self.sums.iter_mut().zip(local.iter()) {
                *t += l;
            }
        }
    }

    /// Takes readings added before back out (moments are sums): the moments of a recording
    /// less a few of its readings, without a pass over the rest. Nothing happens before the
    /// first batch set the frame.
    pub fn remove_batch(&mut self, batch: &[[f64; 3]]) {
        let Some(frame) = self.frame else {
            return;
        };
        for block in batch.chunks(BLOCK) {
            let mut local = [0.0; MONOMIALS];
            for &h in block {
                accumulate_monomials(&mut local, frame.to_unit(h));
            }
            for (t, l) in self.sums.iter_mut().zip(local.iter()) {
                *t -= l;
            }
        }
    }

    /// RMS of |h − c| over the readings summed, nT: the radius of the sphere about `c_nt`
    /// (None when nothing was summed).
    pub fn rms_distance_nt(&self, c_nt: [f64; 3]) -> Option<f64> {
        self.mean_square_distance_nt2(c_nt).map(f64::sqrt)
    }

    /// Mean of |h − c|² over the readings summed, nT², for a point `c_nt` (from the first and
    /// second moments, without a pass over the readings); None when nothing was summed.
    pub fn mean_square_distance_nt2(&self, c_nt: [f64; 3]) -> Option<f64> {
        let frame = self.frame?;
        let n = self.count();
        if n < 1.0 {
            return None;
        }
        // h − c = s (u − v) with v = (c − centre) / s; the frame keeps |u| of order 1, so the
        // expansion mean|u|² − 2 v·mean(u) + |v|² loses no digits.
        let s = frame.scale_nt;
        let v: [f64; 3] = std::array::from_fn(|a| (c_nt[a] - frame.centre_nt[a]) / s);
        let mean = [
            self.sums[index_of(1, 0, 0)] / n,
            self.sums[index_of(0, 1, 0)] / n,
            self.sums[index_of(0, 0, 1)] / n,
        ];
        let square = (self.sums[index_of(2, 0, 0)]
            + self.sums[index_of(0, 2, 0)]
            + self.sums[index_of(0, 0, 2)])
            / n;
        let cross = v[0] * mean[0] + v[1] * mean[1] + v[2] * mean[2];
        let vv = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
        Some(s * s * (square - 2.0 * cross + vv).max(0.0))
    }

    /// The same moments expressed in another frame.
    pub fn reframed(&self, to: Frame) -> Moments {
        let Some(from) = self.frame else {
            return Moments::with_frame(to);
        };
        // u' = (h − c') / s' = α u + β with α = s / s', β = (c − c') / s'.
        let alpha = from.scale_nt / to.scale_nt;
        let beta = [
            (from.centre_nt[0] - to.centre_nt[0]) / to.scale_nt,
            (from.centre_nt[1] - to.centre_nt[1]) / to.scale_nt,
            (from.centre_nt[2] - to.centre_nt[2]) / to.scale_nt,
        ];
        let e = exponents();
        let mut out = [0.0; MONOMIALS];
        for (n, p) in e.iter().enumerate() {
            let mut acc = 0.0;
            for q0 in 0..=p[0] {
                for q1 in 0..=p[1] {
                    for q2 in 0..=p[2] {
                        let coeff = binomial(p[0], q0)
                            * binomial(p[1], q1)
                            * binomial(p[2], q2)
                            * alpha.powi((q0 + q1 + q2) as i32)
                            * beta[0].powi((p[0] - q0) as i32)
                            * beta[1].powi((p[1] - q1) as i32)
                            * beta[2].powi((p[2] - q2) as i32);
                        if coeff != 0.0 {
                            acc += coeff * self.sums[index_of(q0, q1, q2)];
                        }
                    }
                }
            }
            out[n] = acc;
        }
        Moments {
            frame: Some(to),
            sums: out,
        }
    }

    /// Adds another accumulator (another batch or another spin) into this one.
    pub fn merge(&mut self, other: &Moments) {
        let Some(of) = other.frame else { return };
        match self.frame {
            None => *self = other.clone(),
            Some(f) => {
                let o = if of == f {
                    other.clone()
                } else {
                    other.reframed(f)
                };
                for (a, b) in self.sums.iter_mut().zip(o.sums.iter()) {
                    *a += b;
                }
            }
        }
    }
}

fn binomial(n: u8, k: u8) -> f64 {
    const C: [[f64; 5]; 5] = [
        [1.0, 0.0, 0.0, 0.0, 0.0],
        [1.0, 1.0, 0.0, 0.0, 0.0],
        [1.0, 2.0, 1.0, 0.0, 0.0],
        [1.0, 3.0, 3.0, 1.0, 0.0],
        [1.0, 4.0, 6.0, 4.0, 1.0],
    ];
    C[n as usize][k as usize]
}

/// Adds every monomial of degree ≤ 4 of `u` into `acc`, in the order of [`exponents`].
#[inline]
fn accumulate_monomials(acc: &mut [f64; MONOMIALS], u: [f64; 3]) {
    let [x, y, z] = u;
    let (xx, yy, zz) = (x * x, y * y, z * z);
    let (xy, xz, yz) = (x * y, x * z, y * z);
    let m: [f64; MONOMIALS] = [
        1.0,
        // degree 1: x, y, z
        x,
        y,
        z,
        // degree 2: x², xy, xz, y², yz, z²
        xx,
        xy,
        xz,
        yy,
        yz,
        zz,
        // degree 3
        xx * x,
        xx * y,
        xx * z,
        x * yy,
        x * yz,
        x * zz,
        yy * y,
        yy * z,
        y * zz,
        zz * z,
        // degree 4
        xx * xx,
        xx * xy,
        xx * xz,
        xx * yy,
        xx * yz,
        xx * zz,
        xy * yy,
        xy * yz,
        xy * zz,
        xz * zz,
        yy * yy,
        yy * yz,
        yy * zz,
        yz * zz,
        zz * zz,
    ];
    for (a, v) in acc.iter_mut().zip(m.iter()) {
        *a += v;
    }
}

/// Readings on a 45,000 nT horizontal circle about `centre_nt` (x, y), one every 0.1 rad, at
/// the height `z_nt(i, angle)`: test data for sums that must merge and reframe exactly.
#[cfg(test)]
pub(crate) fn circle_readings_nt(
    n: usize,
    centre_nt: [f64; 2],
    z_nt: impl Fn(usize, f64) -> f64,
) -> Vec<[f64; 3]> {
    (0..n)
        .map(|i| {
            let a = i as f64 * 0.1;
            [
                45_000.0 * a.cos() + centre_nt[0],
                45_000.0 * a.sin() + centre_nt[1],
                z_nt(i, a),
            ]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn monomial(u: [f64; 3], e: [u8; 3]) -> f64 {
        u[0].powi(e[0] as i32) * u[1].powi(e[1] as i32) * u[2].powi(e[2] as i32)
    }

    #[test]
    fn removing_readings_leaves_the_moments_of_the_rest() {
        let pts: Vec<[f64; 3]> = (0..3000)
            .map(|i| {
                let a = i as f64 * 0.01;
                [
                    45_000.0 * a.cos(),
                    45_000.0 * a.sin() * 0.8,
                    27_000.0 * (a * 0.3).sin(),
                ]
            })
            .collect();
        let mut all = Moments::new();
        all.add_batch(&pts);
        let out: Vec<[f64; 3]> = pts.iter().step_by(7).copied().collect();
        let rest: Vec<[f64; 3]> = (0..pts.len())
            .filter(|i| i % 7 != 0)
            .map(|i| pts[i])
            .collect();
        all.remove_batch(&out);
        let mut direct = Moments::with_frame(all.frame().unwrap());
        direct.add_batch(&rest);
        for (a, b) in all.sums().iter().zip(direct.sums()) {
            assert!((a - b).abs() < 1e-9 * (1.0 + b.abs()), "{a} vs {b}");
        }
        let mut empty = Moments::new();
        empty.remove_batch(&out);
        assert_eq!(empty, Moments::new());
    }

    #[test]
    fn rms_distance_of_a_sphere_about_its_centre_is_its_radius() {
        // Directions spread over the sphere, 45,000 nT from (100, −50, 20).
        let c = [100.0, -50.0, 20.0];
        let pts: Vec<[f64; 3]> = (0..2000)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / 2000.0;
                let (r, phi) = ((1.0 - z * z).sqrt(), i as f64 * 2.4);
                let d = [r * phi.cos(), r * phi.sin(), z];
                std::array::from_fn(|a| c[a] + 45_000.0 * d[a])
            })
            .collect();
        let mut m = Moments::new();
        m.add_batch(&pts);
        let got = m.rms_distance_nt(c).unwrap();
        assert!((got - 45_000.0).abs() < 1e-6, "{got}");
        assert_eq!(Moments::new().rms_distance_nt(c), None);
    }

    #[test]
    fn mean_square_distance_from_moments_equals_a_pass_over_the_readings() {
        let pts: Vec<[f64; 3]> = (0..5000)
            .map(|i| {
                let (a, b) = (i as f64 * 0.01, i as f64 * 0.0037);
                let r = 45_000.0 + (i % 7) as f64;
                [
                    r * a.cos() * b.cos() + 95.0,
                    r * a.sin() * b.cos() - 60.0,
                    r * b.sin() + 30.0,
                ]
            })
            .collect();
        let mut m = Moments::new();
        for chunk in pts.chunks(700) {
            m.add_batch(chunk);
        }
        for c in [[0.0; 3], [95.0, -60.0, 30.0], [1e4, 2e4, -3e4]] {
            let by_pass = pts
                .iter()
                .map(|h| (0..3).map(|a| (h[a] - c[a]).powi(2)).sum::<f64>())
                .sum::<f64>()
                / pts.len() as f64;
            let got = m.mean_square_distance_nt2(c).unwrap();
            assert!(
                (got - by_pass).abs() < 1e-9 * by_pass,
                "{c:?}: {got} vs {by_pass}"
            );
        }
        assert_eq!(Moments::new().mean_square_distance_nt2([0.0; 3]), None);
    }

    #[test]
    fn exponent_order_matches_the_hand_written_monomials() {
        let u = [0.3, -0.7, 1.1];
        let mut acc = [0.0; MONOMIALS];
        accumulate_monomials(&mut acc, u);
        for (n, e) in exponents().iter().enumerate() {
            assert!((acc[n] - monomial(u, *e)).abs() < 1e-12, "{e:?}");
        }
    }

    #[test]
    fn reframing_equals_accumulating_in_the_new_frame() {
        let pts = circle_readings_nt(500, [80.0, -30.0], |_, a| 500.0 * a.sin());
        let f1 = Frame {
            centre_nt: [100.0, 0.0, 0.0],
            scale_nt: 40_000.0,
        };
        let f2 = Frame {
            centre_nt: [-200.0, 50.0, 10.0],
            scale_nt: 46_000.0,
        };
        let mut a = Moments::with_frame(f1);
        a.add_batch(&pts);
        let mut b = Moments::with_frame(f2);
        b.add_batch(&pts);
        let r = a.reframed(f2);
        for n in 0..MONOMIALS {
            let tol = 1e-9 * b.sum(n).abs().max(1.0);
            assert!(
                (r.sum(n) - b.sum(n)).abs() < tol,
                "{n}: {} {}",
                r.sum(n),
                b.sum(n)
            );
        }
    }
}
