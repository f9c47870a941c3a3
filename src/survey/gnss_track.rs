//! A GNSS track aligned with the magnetometer's samples: the receiver's fixes (in a local metric
//! frame, `survey::geo`) interpolated at each sample time, moved from the antenna to the sensor
//! by an along/across-track offset, shifted by the receiver's latency, with a σ per sample and a
//! gap wherever the fixes are further apart than a limit (a dropout is never bridged by a
//! straight line across a turn).

use serde::{Deserialize, Serialize};

/// GGA's fix quality.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FixQuality {
    Invalid,
    Autonomous,
    Dgps,
    Pps,
    RtkFixed,
    RtkFloat,
    DeadReckoning,
    Manual,
    Simulated,
}

impl FixQuality {
    /// From GGA's field 6.
    pub fn from_gga(code: u8) -> FixQuality {
        match code {
            1 => FixQuality::Autonomous,
            2 => FixQuality::Dgps,
            3 => FixQuality::Pps,
            4 => FixQuality::RtkFixed,
            5 => FixQuality::RtkFloat,
            6 => FixQuality::DeadReckoning,
            7 => FixQuality::Manual,
            8 => FixQuality::Simulated,
            _ => FixQuality::Invalid,
        }
    }

    /// GGA's code for it.
    pub fn gga_code(self) -> u8 {
        match self {
            FixQuality::Invalid => 0,
            FixQuality::Autonomous => 1,
            FixQuality::Dgps => 2,
            FixQuality::Pps => 3,
            FixQuality::RtkFixed => 4,
            FixQuality::RtkFloat => 5,
            FixQuality::DeadReckoning => 6,
            FixQuality::Manual => 7,
            FixQuality::Simulated => 8,
        }
    }

    /// A position (not "no fix", not dead reckoning or a typed-in one).
    pub fn has_position(self) -> bool {
        !matches!(
            self,
            FixQuality::Invalid | FixQuality::DeadReckoning | FixQuality::Manual
        )
    }

    /// RTK fixed or float: good enough to map by, whatever σ is stated.
    pub fn is_rtk(self) -> bool {
        matches!(self, FixQuality::RtkFixed | FixQuality::RtkFloat)
    }

    /// The σ a receiver of this quality typically has when it states none (GST absent), m.
    /// Autonomous and the like: a user range error of 1.5 m times HDOP.
    pub fn typical_sigma_m(self, hdop: Option<f64>) -> f64 {
        let h = hdop.filter(|h| h.is_finite() && *h > 0.0).unwrap_or(1.5);
        match self {
            FixQuality::RtkFixed => 0.02,
            FixQuality::RtkFloat => 0.3,
            FixQuality::Dgps => 0.5 * h,
            _ => 1.5 * h,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            FixQuality::Invalid => "none",
            FixQuality::Autonomous => "autonomous",
            FixQuality::Dgps => "dgps",
            FixQuality::Pps => "pps",
            FixQuality::RtkFixed => "rtk-fixed",
            FixQuality::RtkFloat => "rtk-float",
            FixQuality::DeadReckoning => "dead-reckoning",
            FixQuality::Manual => "manual",
            FixQuality::Simulated => "simulated",
        }
    }
}

/// One position fix of the receiver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fix {
    /// When it holds, on the magnetometer's clock, s (arrival, or the receiver's UTC).
    pub t: f64,
    /// The receiver's UTC, seconds of the day (None when it sent none).
    pub utc_s: Option<f64>,
    pub lat_deg: f64,
    pub lon_deg: f64,
    /// East and north in the local frame, m.
    pub x_m: f64,
    pub y_m: f64,
    pub quality: FixQuality,
    pub hdop: Option<f64>,
    /// Horizontal σ the receiver stated (GST: the root sum of the latitude and longitude σ), m.
    pub sigma_m: Option<f64>,
}

#[cfg(test)]
impl Fix {
    /// A fix for the tests: at `t` (also its UTC), at (`x_m`, `y_m`) in the local frame.
    pub(crate) fn test_at(
        t: f64,
        x_m: f64,
        y_m: f64,
        quality: FixQuality,
        hdop: Option<f64>,
        sigma_m: Option<f64>,
    ) -> Fix {
        Fix {
            t,
            utc_s: Some(t),
            lat_deg: 0.0,
            lon_deg: 0.0,
            x_m,
            y_m,
            quality,
            hdop,
            sigma_m,
        }
    }
}

impl Fix {
    /// The σ to carry: the stated one, else the quality's typical one.
    pub fn horizontal_sigma_m(&self) -> f64 {
        self.sigma_m
            .filter(|s| s.is_finite() && *s >= 0.0)
            .unwrap_or_else(|| self.quality.typical_sigma_m(self.hdop))
    }
}

/// How fixes are carried to the sensor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackOptions {
    /// The sensor is this far ahead of the antenna along the walking direction, m.
    pub offset_along_m: f64,
    /// ... and this far to the right of it, m.
    pub offset_across_m: f64,
    /// A fix describes where the antenna was this long before it arrived, s.
    pub latency_s: f64,
    /// Fixes further apart than this are a dropout: the samples between them have no position.
    pub max_gap_s: f64,
    /// A fix positions the survey when it is RTK, or its σ is at most this, m.
    pub max_sigma_m: f64,
}

impl Default for TrackOptions {
    fn default() -> Self {
        TrackOptions {
            offset_along_m: 0.0,
            offset_across_m: 0.0,
            latency_s: 0.0,
            max_gap_s: 2.5,
            max_sigma_m: 0.1,
        }
    }
}

/// Where the sensor was at one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackPoint {
    pub x_m: f64,
    pub y_m: f64,
    pub sigma_m: f64,
    /// Both fixes around it are good enough to map by (RTK, or σ ≤ the limit).
    pub mappable: bool,
}

/// The sensor's position at each of `times` (ascending or not), `None` where the fixes do not
/// cover it (before the first, after the last, or inside a dropout longer than the limit).
pub fn positions_at(fixes: &[Fix], times: &[f64], o: &TrackOptions) -> Vec<Option<TrackPoint>> {
    let placer = Placer::new(fixes, o);
    times.iter().map(|&t| placer.at(t)).collect()
}

/// The good fixes (a position, finite coordinates) and their times on the samples' clock, found
/// once: a sample at a time is placed as [`positions_at`] places a slice of them (a streamed
/// walk places each sample as it goes by).
#[derive(Clone, Debug)]
pub struct Placer<'a> {
    good: Vec<&'a Fix>,
    ts: Vec<f64>,
    o: TrackOptions,
}

impl<'a> Placer<'a> {
    pub fn new(fixes: &'a [Fix], o: &TrackOptions) -> Self {
        let good: Vec<&Fix> = fixes
            .iter()
            .filter(|f| f.quality.has_position() && f.x_m.is_finite() && f.y_m.is_finite())
            .collect();
        let ts: Vec<f64> = good.iter().map(|f| f.t - o.latency_s).collect();
        Placer { good, ts, o: *o }
    }

    /// The good fixes, in order.
    pub fn good(&self) -> &[&'a Fix] {
        &self.good
    }

    /// Their times on the samples' clock (less the latency), s.
    pub fn times(&self) -> &[f64] {
        &self.ts
    }

    /// Where the sensor was at `t`, as [`positions_at`] says.
    pub fn at(&self, t: f64) -> Option<TrackPoint> {
        position_at(&self.good, &self.ts, t, &self.o)
    }
}

fn position_at(good: &[&Fix], ts: &[f64], t: f64, o: &TrackOptions) -> Option<TrackPoint> {
    if good.len() < 2 || !t.is_finite() {
        return None;
    }
    let k = ts.partition_point(|&x| x <= t);
    if k == 0 || k >= ts.len() {
        // Exactly on the last fix still counts.
        if k == ts.len() && (t - ts[k - 1]).abs() < 1e-9 {
            return position_between(good, ts, k - 2, t, o);
        }
        return None;
    }
    position_between(good, ts, k - 1, t, o)
}

fn position_between(
    good: &[&Fix],
    ts: &[f64],
    i: usize,
    t: f64,
    o: &TrackOptions,
) -> Option<TrackPoint> {
    let (a, b) = (good[i], good[i + 1]);
    let span = ts[i + 1] - ts[i];
    if span.is_nan() || span <= 0.0 || span > o.max_gap_s {
        return None;
    }
    let w = ((t - ts[i]) / span).clamp(0.0, 1.0);
    let x = a.x_m + w * (b.x_m - a.x_m);
    let y = a.y_m + w * (b.y_m - a.y_m);
    let (hx, hy) = heading_around(good, ts, i, o.max_gap_s);
    // Right of the heading (hx, hy) is (hy, −hx).
    let dx = o.offset_along_m * hx + o.offset_across_m * hy;
    let dy = o.offset_along_m * hy - o.offset_across_m * hx;
    let sa = a.horizontal_sigma_m();
    let sb = b.horizontal_sigma_m();
    let sigma = (1.0 - w) * sa + w * sb;
    let ok = |f: &Fix| f.quality.is_rtk() || f.horizontal_sigma_m() <= o.max_sigma_m;
    Some(TrackPoint {
        x_m: x + dx,
        y_m: y + dy,
        sigma_m: sigma,
        mappable: ok(a) && ok(b),
    })
}

/// Unit walking direction at the interval `i..i+1`, from fixes up to about a second either side
/// (a single 2 cm step would point anywhere); (0, 0) when standing still.
fn heading_around(good: &[&Fix], ts: &[f64], i: usize, max_gap_s: f64) -> (f64, f64) {
    let mut lo = i;
    while lo > 0 && ts[i] - ts[lo - 1] <= 1.0 && ts[lo] - ts[lo - 1] <= max_gap_s {
        lo -= 1;
    }
    let mut hi = i + 1;
    while hi + 1 < ts.len() && ts[hi + 1] - ts[i + 1] <= 1.0 && ts[hi + 1] - ts[hi] <= max_gap_s {
        hi += 1;
    }
    let (dx, dy) = (good[hi].x_m - good[lo].x_m, good[hi].y_m - good[lo].y_m);
    let d = dx.hypot(dy);
    if d < 1e-6 {
        (0.0, 0.0)
    } else {
        (dx / d, dy / d)
    }
}

/// Speed between consecutive fixes, m/s, at the midpoint times (for checks against a log's own
/// speed over ground).
pub fn speeds_m_s(fixes: &[Fix]) -> Vec<(f64, f64)> {
    fixes
        .windows(2)
        .filter(|w| w[1].t > w[0].t)
        .map(|w| {
            let d = (w[1].x_m - w[0].x_m).hypot(w[1].y_m - w[0].y_m);
            (0.5 * (w[0].t + w[1].t), d / (w[1].t - w[0].t))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fix(t: f64, x: f64, y: f64, q: FixQuality, sigma: Option<f64>) -> Fix {
        Fix::test_at(t, x, y, q, Some(0.9), sigma)
    }

    fn walk_north(dt: f64, until: f64, q: FixQuality) -> Vec<Fix> {
        (0..=((until / dt) as usize))
            .map(|k| {
                let t = k as f64 * dt;
                fix(t, 2.0, t, q, None)
            })
            .collect()
    }

    #[test]
    fn interpolates_and_leaves_gaps_at_dropouts() {
        let mut f = walk_north(0.2, 10.0, FixQuality::RtkFixed);
        f.retain(|x| !(4.0..=7.5).contains(&x.t));
        let p = positions_at(&f, &[1.1, 3.7, 5.0, 8.0, 10.5], &TrackOptions::default());
        let a = p[0].unwrap();
        assert!((a.y_m - 1.1).abs() < 1e-9 && (a.x_m - 2.0).abs() < 1e-9 && a.mappable);
        assert!(p[1].is_some() && p[2].is_none() && p[3].is_some() && p[4].is_none());
        assert!((a.sigma_m - 0.02).abs() < 1e-12);
    }

    #[test]
    fn offset_moves_along_and_right_of_the_walk_and_latency_shifts_time() {
        let f = walk_north(0.1, 10.0, FixQuality::RtkFixed);
        let o = TrackOptions {
            offset_along_m: 0.5,
            offset_across_m: 0.25,
            latency_s: 0.3,
            ..TrackOptions::default()
        };
        let p = positions_at(&f, &[5.0], &o)[0].unwrap();
        // Walking north: ahead is +y, right is +x; the fix stamped 5.3 s was taken at 5.0 s.
        assert!((p.y_m - (5.3 + 0.5)).abs() < 1e-9, "{p:?}");
        assert!((p.x_m - 2.25).abs() < 1e-9, "{p:?}");
    }

    #[test]
    fn autonomous_fixes_are_not_mappable_unless_their_sigma_is_small() {
        let f = walk_north(1.0, 5.0, FixQuality::Autonomous);
        let p = positions_at(&f, &[2.5], &TrackOptions::default())[0].unwrap();
        assert!(!p.mappable && (p.sigma_m - 1.35).abs() < 1e-9);
        let g: Vec<Fix> = f
            .iter()
            .map(|x| Fix {
                sigma_m: Some(0.05),
                ..*x
            })
            .collect();
        assert!(
            positions_at(&g, &[2.5], &TrackOptions::default())[0]
                .unwrap()
                .mappable
        );
        let none: Vec<Fix> = f
            .iter()
            .map(|x| Fix {
                quality: FixQuality::Invalid,
                ..*x
            })
            .collect();
        assert!(positions_at(&none, &[2.5], &TrackOptions::default())[0].is_none());
    }

    #[test]
    fn speeds_follow_the_positions() {
        let f = walk_north(0.5, 4.0, FixQuality::RtkFixed);
        assert!(speeds_m_s(&f).iter().all(|(_, v)| (v - 1.0).abs() < 1e-9));
    }
}
