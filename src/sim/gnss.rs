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
    let mut rng = SmallRng::seed_from_u64(o.seed ^ 0x6e55);
    let (Some(first), Some(last)) = (track.first(), track.last()) else {
        return Vec::new();
    };
    let rate = if o.rate_hz.is_finite() && o.rate_hz > 0.0 {
        o.rate_hz
    } else {
        1.0
    };
    let dt = 1.0 / rate;
    let axis = o.grade.sigma_m() / std::f64::consts::SQRT_2;
    let white = Normal::new(0.0, axis.max(1e-9)).ok();
    let unit = Normal::new(0.0, 1.0).ok();
    let tau_s = 60.0;
    let phi = (-dt / tau_s).exp();
    let (mut ex, mut ey) = match (o.grade, unit) {
        (GnssGrade::Autonomous, Some(u)) => (axis * u.sample(&mut rng), axis * u.sample(&mut rng)),
        _ => (0.0, 0.0),
    };
    let mut next_drop = next_dropout(&mut rng, first.0, o);
    let mut out = Vec::new();
    let mut k = (first.0 * rate).ceil() as i64;
    let mut j = 0usize;
    loop {
        let t = k as f64 * dt;
        if t > last.0 {
            break;
        }
        k += 1;
        if let (GnssGrade::Autonomous, Some(u)) = (o.grade, unit) {
            let s = axis * (1.0 - phi * phi).sqrt();
            ex = phi * ex + s * u.sample(&mut rng);
            ey = phi * ey + s * u.sample(&mut rng);
        }
        if t >= next_drop {
            if t < next_drop + o.dropout_s {
                continue;
            }
            next_drop = next_dropout(&mut rng, t, o);
        }
        while j + 1 < track.len() && track[j + 1].0 <= t {
            j += 1;
        }
        let Some((x, y)) = interpolate(track, j, t) else {
            continue;
        };
        let (nx, ny) = match (o.grade, white) {
            (GnssGrade::Rtk, Some(w)) => (w.sample(&mut rng), w.sample(&mut rng)),
            _ => (ex, ey),
        };
        let (lat, lon) = frame.to_latlon(x + nx, y + ny);
        let Ok((fx, fy)) = frame.to_local(lat, lon) else {
            continue;
        };
        out.push(Fix {
            t,
            utc_s: Some(t),
            lat_deg: lat,
            lon_deg: lon,
            x_m: fx,
            y_m: fy,
            quality: match o.grade {
                GnssGrade::Rtk => FixQuality::RtkFixed,
                GnssGrade::Autonomous => FixQuality::Autonomous,
            },
            hdop: Some(match o.grade {
                GnssGrade::Rtk => 0.8,
                GnssGrade::Autonomous => 1.1,
            }),
            sigma_m: Some(o.grade.sigma_m()),
        });
    }
    out
}

fn next_dropout(rng: &mut SmallRng, after: f64, o: &GnssSimOptions) -> f64 {
    if o.dropout_every_s <= 0.0 || o.dropout_s <= 0.0 {
        return f64::INFINITY;
    }
    after + o.dropout_every_s * rng.random_range(0.5..1.5)
}

fn interpolate(track: &[(f64, f64, f64)], j: usize, t: f64) -> Option<(f64, f64)> {
    let a = track[j];
    let b = *track.get(j + 1).unwrap_or(&a);
    let w = if b.0 > a.0 {
        ((t - a.0) / (b.0 - a.0)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (x, y) = (a.1 + w * (b.1 - a.1), a.2 + w * (b.2 - a.2));
    (x.is_finite() && y.is_finite()).then_some((x, y))
}
