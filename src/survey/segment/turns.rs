//! Turn trimming: each strip's ends moved inward to where the sensor stopped turning, by the
//! timing of the turns around it (their shape fitted in [`super::turn_fit`]) or by the turn rate.

use super::strided::{median_dt, percentile_strided};
use super::turn_fit::fit_turn;
use super::types::StripSpan;

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = crate::sample::norm3(v);
    if n > 0.0 {
        [v[0] / n, v[1] / n, v[2] / n]
    } else {
        [0.0; 3]
    }
}

fn angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]).clamp(-1.0, 1.0);
    d.acos().to_degrees()
}

/// Turn rate between samples `a` and `b`, °/s.
fn turn_rate(vectors: &[[f64; 3]], times: &[f64], a: usize, b: usize) -> f64 {
    let dt = times[b] - times[a];
    if b <= a || dt <= 0.0 {
        return 0.0;
    }
    angle_deg(unit(vectors[a]), unit(vectors[b])) / dt
}

/// Moves a strip's ends inward past the samples where the sensor is still turning: by the
/// timing of the turns when the strongest axis (`axis`: index and idle level) shows complete
/// ones, else by the turn rate.
pub(crate) fn trim_turns(
    vectors: &[[f64; 3]],
    times: &[f64],
    s: StripSpan,
    floor_deg_s: f64,
    axis: Option<(usize, f64)>,
) -> StripSpan {
    if s.len() < 8 {
        return s;
    }
    let by_rate = trim_by_rate(vectors, times, s, floor_deg_s);
    let Some((axis, idle_level)) = axis else {
        return by_rate;
    };
    let (start, end) = turn_timing_bounds(vectors, times, s, axis, idle_level);
    StripSpan {
        start: start.unwrap_or(by_rate.start),
        end: end.unwrap_or(by_rate.end),
    }
}

/// Share of a bell-shaped (minimum-jerk) turn's duration spent between a third and two thirds
/// of its angle: progress 1/3 to 2/3 of 10τ³ − 15τ⁴ + 6τ⁵.
/// Human arm movements follow this profile (Flash & Hogan 1985); the simulator's turns too.
pub const TURN_MIDDLE_SHARE: f64 = 0.1817;

/// Linear time of a level crossing between samples j and j + 1.
fn cross_time(times: &[f64], f: &dyn Fn(usize) -> f64, j: usize, level: f64) -> f64 {
    let (a, b) = (f(j), f(j + 1));
    let u = if b != a {
        ((level - a) / (b - a)).clamp(0.0, 1.0)
    } else {
        0.5
    };
    times[j] + u * (times[j + 1] - times[j])
}

/// Strip ends from the timing of the turns around it. The middle of a turn is measured well even
/// under wobble (the sensor turns fast there): the times it passes a third and two thirds of the
/// turn give the turn's midpoint and, by [`TURN_MIDDLE_SHARE`], its duration; a least-squares
/// fit of the turn's shape refines both. So where a turn began (strip end) and ended (strip
/// start) is found although wobble hides it. The turn's progress is the angle the field has
/// turned about the axis of the turn, from the strip's steady direction towards the idle one.
/// `None` for a side without a complete turn.
fn turn_timing_bounds(
    vectors: &[[f64; 3]],
    times: &[f64],
    s: StripSpan,
    axis: usize,
    idle_level: f64,
) -> (Option<usize>, Option<usize>) {
    let q1 = s.start + s.len() / 4;
    let q3 = s.end - s.len() / 4;
    let stride = ((q3 - q1) / 4000).max(1);
    let scan_level = percentile_strided((q1..q3).step_by(stride).map(|i| vectors[i][axis]), 0.5);
    let span = idle_level - scan_level;
    if !(span.abs() > 0.0 && scan_level.is_finite()) {
        return (None, None);
    }
    let n = vectors.len().min(times.len());
    let dt = median_dt(&times[s.start..s.end]);
    let reach = ((5.0 / dt) as usize).max(10);
    let u_scan = median_direction(vectors, q1, q3);
    // The idle direction just outside each end: where the axis is (nearly) at the idle level.
    let idle_dir = |lo: usize, hi: usize| -> Option<[f64; 3]> {
        let mut acc = [0.0; 3];
        let mut c = 0usize;
        for v in &vectors[lo.min(n)..hi.min(n)] {
            let f = (v[axis] - scan_level) / span;
            if f >= 0.9 {
                let u = unit(*v);
                acc = [acc[0] + u[0], acc[1] + u[1], acc[2] + u[2]];
                c += 1;
            }
        }
        (c >= 3).then(|| unit(acc))
    };
    let end = idle_dir(s.end, s.end + reach).and_then(|u_idle| {
        let prog = turn_progress(vectors, u_scan, u_idle)?;
        side_bound(times, &prog, s.end - 1, q3, (s.end + reach).min(n), true)
            .filter(|e| *e > q3 && *e <= s.end)
    });
    let start = idle_dir(s.start.saturating_sub(reach), s.start).and_then(|u_idle| {
        let prog = turn_progress(vectors, u_scan, u_idle)?;
        side_bound(
            times,
            &prog,
            s.start,
            q1,
            s.start.saturating_sub(reach),
            false,
        )
        .filter(|a| *a >= s.start && *a < q1)
    });
    (start, end)
}

/// Component-wise median of the unit vectors of `lo..hi`, normalised.
fn median_direction(vectors: &[[f64; 3]], lo: usize, hi: usize) -> [f64; 3] {
    let stride = ((hi - lo) / 4000).max(1);
    let m =
        |k: usize| percentile_strided((lo..hi).step_by(stride).map(|i| unit(vectors[i])[k]), 0.5);
    unit([m(0), m(1), m(2)])
}

/// Progress of a turn from `u_scan` to `u_idle`, 0 to 1: the angle the field direction has
/// turned about the turn's axis (along u_scan + u_idle, the vertical for a level turn), over π.
fn turn_progress(
    vectors: &[[f64; 3]],
    u_scan: [f64; 3],
    u_idle: [f64; 3],
) -> Option<impl Fn(usize) -> f64 + '_> {
    let d = [
        u_scan[0] - u_idle[0],
        u_scan[1] - u_idle[1],
        u_scan[2] - u_idle[2],
    ];
    let sum = [
        u_scan[0] + u_idle[0],
        u_scan[1] + u_idle[1],
        u_scan[2] + u_idle[2],
    ];
    if crate::sample::norm3(d) < 0.2 || crate::sample::norm3(sum) < 1e-6 {
        return None;
    }
    let h = unit(d);
    let a = unit(sum);
    let k = [
        a[1] * h[2] - a[2] * h[1],
        a[2] * h[0] - a[0] * h[2],
        a[0] * h[1] - a[1] * h[0],
    ];
    Some(move |i: usize| {
        let u = unit(vectors[i]);
        let p1 = u[0] * h[0] + u[1] * h[1] + u[2] * h[2];
        let p2 = u[0] * k[0] + u[1] * k[1] + u[2] * k[2];
        p2.atan2(p1).abs() / std::f64::consts::PI
    })
}

/// One strip end from a turn's progress `prog` (0 on the strip, 1 in idle). `run` is the run's
/// boundary sample (mid-turn), `inner` how far inward to look, `outer` how far outward;
/// `is_end`: the turn follows the strip (else precedes it).
fn side_bound(
    times: &[f64],
    prog: &dyn Fn(usize) -> f64,
    run: usize,
    inner: usize,
    outer: usize,
    is_end: bool,
) -> Option<usize> {
    let (lo_level, hi_level) = (1.0 / 3.0, 2.0 / 3.0);
    // Crossing of the lower level, looking inward from the run's boundary.
    let mut j = run;
    let t_lo = if is_end {
        while j > inner && prog(j) >= lo_level {
            j -= 1;
        }
        if prog(j) >= lo_level {
            return None;
        }
        cross_time(times, prog, j, lo_level)
    } else {
        while j < inner && prog(j) >= lo_level {
            j += 1;
        }
        if prog(j) >= lo_level || j == 0 {
            return None;
        }
        cross_time(times, prog, j - 1, lo_level)
    };
    // Crossing of the upper level, looking outward.
    let mut k = run;
    let t_hi = if is_end {
        while k + 1 < outer && prog(k + 1) < hi_level {
            k += 1;
        }
        if k + 1 >= outer || prog(k + 1) < hi_level {
            return None;
        }
        cross_time(times, prog, k, hi_level)
    } else {
        while k > outer && k > 0 && prog(k - 1) < hi_level {
            k -= 1;
        }
        if k == 0 || k <= outer || prog(k - 1) < hi_level {
            return None;
        }
        cross_time(times, prog, k - 1, hi_level)
    };
    let tt = (t_hi - t_lo).abs() / TURN_MIDDLE_SHARE;
    let ts = 0.5 * (t_lo + t_hi) - 0.5 * tt;
    let n = times.len();
    let wa = times.partition_point(|t| *t < ts - 0.3 * tt);
    let wb = times.partition_point(|t| *t < ts + 1.3 * tt).min(n);
    // A turn over a handful of samples has no shape to fit: the crossings say it all.
    let dt = (times[times.len() - 1] - times[0]) / (times.len().max(2) - 1) as f64;
    let tb = if tt > 8.0 * dt {
        let (ts, tt) = fit_turn(times, prog, wa, wb, ts, tt, is_end).unwrap_or((ts, tt));
        if is_end { ts } else { ts + tt }
    } else {
        0.5 * (t_lo + t_hi)
    };
    Some(times.partition_point(|t| *t < tb))
}

/// Moves a strip's ends inward past the samples where the sensor is still turning: where the
/// turn rate is above three times the strip's own (wobble) rate and above `floor_deg_s`.
fn trim_by_rate(vectors: &[[f64; 3]], times: &[f64], s: StripSpan, floor_deg_s: f64) -> StripSpan {
    let dt = median_dt(&times[s.start..s.end]);
    let lag = ((0.01 / dt).round() as usize).max(1);
    let q1 = s.start + s.len() / 4;
    let q3 = s.end - s.len() / 4;
    let stride = ((q3 - q1) / 2000).max(1);
    let wobble = percentile_strided(
        (q1..q3).step_by(stride).map(|i| {
            turn_rate(
                vectors,
                times,
                i.saturating_sub(lag).max(s.start),
                (i + lag).min(s.end - 1),
            )
        }),
        0.95,
    );
    let thr = (3.0 * wobble).max(floor_deg_s);
    let mut a = s.start;
    // Look inward from each end, so a sample is judged by the motion inside the strip.
    while a < q1 && turn_rate(vectors, times, a, (a + lag).min(s.end - 1)) > thr {
        a += 1;
    }
    // The end of a turn decelerates; wobble does not change much within a few lags. Keep
    // trimming while the rate still falls steeply, so the boundary lands where the turn ended
    // rather than where it crossed the threshold.
    let rate_in = |a: usize| turn_rate(vectors, times, a, (a + lag).min(s.end - 1));
    while a < q1 && rate_in(a) > 1.25 * rate_in(a + lag) + 0.5 {
        a += 1;
    }
    let mut b = s.end;
    while b > q3
        && turn_rate(
            vectors,
            times,
            (b - 1).saturating_sub(lag).max(s.start),
            b - 1,
        ) > thr
    {
        b -= 1;
    }
    let rate_back = |b: usize| {
        turn_rate(
            vectors,
            times,
            (b - 1).saturating_sub(lag).max(s.start),
            b - 1,
        )
    };
    while b > q3 && rate_back(b) > 1.25 * rate_back(b.saturating_sub(lag)) + 0.5 {
        b -= 1;
    }
    StripSpan { start: a, end: b }
}
