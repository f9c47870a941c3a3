//! A simulated GNSS receiver carried on the walk: fixes of the walker's true track with an
//! RTK-like 2 cm noise or an autonomous 1.5 m error that wanders (first-order Gauss–Markov,
//! 60 s), and 1 s dropouts. Its clock is UTC seconds of the simulated day, starting at midnight,
//! so a fix's UTC is the magnetometer's sample time.

use crate::survey::geo::LocalFrame;
use crate::survey::gnss_track::{Fix, FixQuality};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

/// What receiver is simulated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GnssGrade {
    /// RTK fixed: 2 cm horizontal σ, white.
    Rtk,
    /// A stand-alone receiver: 1.5 m horizontal σ, correlated over a minute.
    Autonomous,
}

impl GnssGrade {
    pub fn sigma_m(self) -> f64 {
        match self {
            GnssGrade::Rtk => 0.02,
            GnssGrade::Autonomous => 1.5,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GnssSimOptions {
    pub grade: GnssGrade,
    pub rate_hz: f64,
    /// Mean time between dropouts, s (0: none).
    pub dropout_every_s: f64,
    pub dropout_s: f64,
    pub seed: u64,
}

impl Default for GnssSimOptions {
    fn default() -> Self {
        GnssSimOptions {
            grade: GnssGrade::Rtk,
            rate_hz: 5.0,
            dropout_every_s: 20.0,
            dropout_s: 1.0,
            seed: 1,
        }
    }
}

/// Fixes along `track` ((t, x east, y north) in `frame`, ascending t; NaN positions are no fix).
pub fn simulate_fixes(
    track: &[(f64, f64, f64)],
    frame: &LocalFrame,
    o: &GnssSimOptions,
) -> Vec<Fix> {
    let mut sim = GnssSim::new(*frame, *o);
    let mut out = Vec::new();
    for &(t, x, y) in track {
        sim.push(t, x, y, &mut out);
    }
    out
}

/// The simulated receiver, fed the walk's true track point by point as it is walked (the live
/// simulator) or all at once ([`simulate_fixes`]): the same fixes either way.
#[derive(Clone, Debug)]
pub struct GnssSim {
    frame: LocalFrame,
    o: GnssSimOptions,
    rng: SmallRng,
    dt: f64,
    rate: f64,
    /// The wandering error of an autonomous receiver, east and north, m.
    ex: f64,
    ey: f64,
    phi: f64,
    next_drop: f64,
    /// Index of the next epoch (its time is `k / rate`).
    k: i64,
    /// The last track point pushed.
    last: Option<(f64, f64, f64)>,
}

impl GnssSim {
    pub fn new(frame: LocalFrame, o: GnssSimOptions) -> GnssSim {
        let rate = if o.rate_hz.is_finite() && o.rate_hz > 0.0 {
            o.rate_hz
        } else {
            1.0
        };
        let dt = 1.0 / rate;
        let tau_s = 60.0;
        GnssSim {
            frame,
            o,
            rng: SmallRng::seed_from_u64(o.seed ^ 0x6e55),
            dt,
            rate,
            ex: 0.0,
            ey: 0.0,
            phi: (-dt / tau_s).exp(),
            next_drop: f64::INFINITY,
            k: 0,
            last: None,
        }
    }

    fn axis_sigma_m(&self) -> f64 {
        self.o.grade.sigma_m() / std::f64::consts::SQRT_2
    }

    /// The sensor was at (x, y) at `t` (ascending; NaN: nowhere known): the fixes of the epochs
    /// up to `t` go into `out`.
    pub fn push(&mut self, t: f64, x: f64, y: f64, out: &mut Vec<Fix>) {
        if !t.is_finite() {
            return;
        }
        let Some(prev) = self.last else {
            self.start(t);
            self.last = Some((t, x, y));
            self.epochs_until(t, (t, x, y), (t, x, y), out);
            return;
        };
        if t < prev.0 {
            return;
        }
        self.last = Some((t, x, y));
        self.epochs_until(t, prev, (t, x, y), out);
    }

    fn start(&mut self, t0: f64) {
        let axis = self.axis_sigma_m();
        if let (GnssGrade::Autonomous, Ok(u)) = (self.o.grade, Normal::new(0.0, 1.0)) {
            self.ex = axis * u.sample(&mut self.rng);
            self.ey = axis * u.sample(&mut self.rng);
        }
        self.next_drop = next_dropout(&mut self.rng, t0, &self.o);
        self.k = (t0 * self.rate).ceil() as i64;
    }

    /// The epochs in (a.t, b.t], b.t included, between the track points a and b.
    fn epochs_until(
        &mut self,
        until: f64,
        a: (f64, f64, f64),
        b: (f64, f64, f64),
        out: &mut Vec<Fix>,
    ) {
        loop {
            let t = self.k as f64 * self.dt;
            if t > until {
                break;
            }
            self.k += 1;
            if let Some(f) = self.epoch(t, a, b) {
                out.push(f);
            }
        }
    }

    fn epoch(&mut self, t: f64, a: (f64, f64, f64), b: (f64, f64, f64)) -> Option<Fix> {
        let axis = self.axis_sigma_m();
        let unit = Normal::new(0.0, 1.0).ok();
        if let (GnssGrade::Autonomous, Some(u)) = (self.o.grade, unit) {
            let s = axis * (1.0 - self.phi * self.phi).sqrt();
            self.ex = self.phi * self.ex + s * u.sample(&mut self.rng);
            self.ey = self.phi * self.ey + s * u.sample(&mut self.rng);
        }
        if t >= self.next_drop {
            if t < self.next_drop + self.o.dropout_s {
                return None;
            }
            self.next_drop = next_dropout(&mut self.rng, t, &self.o);
        }
        let (x, y) = interpolate(a, b, t)?;
        let (nx, ny) = match (self.o.grade, Normal::new(0.0, axis.max(1e-9))) {
            (GnssGrade::Rtk, Ok(w)) => (w.sample(&mut self.rng), w.sample(&mut self.rng)),
            _ => (self.ex, self.ey),
        };
        let (lat, lon) = self.frame.to_latlon(x + nx, y + ny);
        let (fx, fy) = self.frame.to_local(lat, lon).ok()?;
        Some(Fix {
            t,
            utc_s: Some(t),
            lat_deg: lat,
            lon_deg: lon,
            x_m: fx,
            y_m: fy,
            quality: match self.o.grade {
                GnssGrade::Rtk => FixQuality::RtkFixed,
                GnssGrade::Autonomous => FixQuality::Autonomous,
            },
            hdop: Some(match self.o.grade {
                GnssGrade::Rtk => 0.8,
                GnssGrade::Autonomous => 1.1,
            }),
            sigma_m: Some(self.o.grade.sigma_m()),
        })
    }
}

fn next_dropout(rng: &mut SmallRng, after: f64, o: &GnssSimOptions) -> f64 {
    if o.dropout_every_s <= 0.0 || o.dropout_s <= 0.0 {
        return f64::INFINITY;
    }
    after + o.dropout_every_s * rng.random_range(0.5..1.5)
}

/// The point at `t` on the straight step from `a` to `b`.
fn interpolate(a: (f64, f64, f64), b: (f64, f64, f64), t: f64) -> Option<(f64, f64)> {
    let w = if b.0 > a.0 {
        ((t - a.0) / (b.0 - a.0)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (x, y) = (a.1 + w * (b.1 - a.1), a.2 + w * (b.2 - a.2));
    (x.is_finite() && y.is_finite()).then_some((x, y))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fed_point_by_point_or_at_once_the_fixes_are_the_same() {
        let frame = LocalFrame::about(59.8586, 17.6389).unwrap();
        let track: Vec<(f64, f64, f64)> = (0..3000)
            .map(|i| {
                let t = i as f64 * 0.013;
                (t, 0.5 * t, (t * 0.1).sin())
            })
            .collect();
        for grade in [GnssGrade::Rtk, GnssGrade::Autonomous] {
            let o = GnssSimOptions {
                grade,
                dropout_every_s: 5.0,
                ..GnssSimOptions::default()
            };
            let all = simulate_fixes(&track, &frame, &o);
            let mut sim = GnssSim::new(frame, o);
            let mut live = Vec::new();
            for chunk in track.chunks(7) {
                for &(t, x, y) in chunk {
                    sim.push(t, x, y, &mut live);
                }
            }
            assert_eq!(all, live);
            // 39 s at 5 Hz, less the dropouts.
            assert!(all.len() > 150 && all.len() < 196, "{}", all.len());
            assert!(all.windows(2).all(|w| w[1].t > w[0].t));
        }
    }
}
