//! Segmentation: which samples were taken while walking a strip.
//!
//! (a) The study's strongest-axis rule: the sensor is held in a "scan" orientation along a strip
//! and turned to the opposite "idle" orientation between strips, so the axis with the largest
//! range tells the two apart (scan when it reads ≥ 0.6·|max|; a strip is a run of scan samples
//! bounded by ≥ 10 idle ones). Here it is made robust: percentile levels instead of min/max (one
//! glitch cannot move them), hysteresis around the midpoint (noise and wobble cannot chatter),
//! either sign of the scan orientation, short glitches bridged or dropped, and each strip's ends
//! trimmed to where the sensor stopped turning.
//! (b) Operator markers (`strip_start` / `strip_end`).
//! (c) Both, matched strip by strip, with every disagreement reported.

use crate::sample::Marker;
use serde::{Deserialize, Serialize};

/// A strip: samples `start..end` (end exclusive) of the recording.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct StripSpan {
    pub start: usize,
    pub end: usize,
}

impl StripSpan {
    pub fn len(&self) -> usize {
        self.end.saturating_sub(self.start)
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    fn overlap(&self, other: &StripSpan) -> usize {
        self.end
            .min(other.end)
            .saturating_sub(self.start.max(other.start))
    }
}

/// Which evidence decides where the strips are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum SegmentMethod {
    /// The strongest-axis (heading) rule.
    #[default]
    Heading,
    /// Operator markers only.
    Markers,
    /// Both; heading boundaries where they agree, disagreements reported.
    Both,
}

/// Which sign of the strongest axis is the scan orientation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ScanSign {
    /// The state whose runs are longer (strips are longer than turns).
    #[default]
    Auto,
    Positive,
    Negative,
}

/// Parameters of the heading rule.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeadingRule {
    /// `Some(f)`: the study's literal rule, scan when the axis reads ≥ f·|max| (no hysteresis,
    /// min/max levels, positive sign). `None`: the robust rule.
    pub study_threshold_frac: Option<f64>,
    /// Hysteresis half-width as a fraction of the half-range between the two levels.
    pub hysteresis_frac: f64,
    /// Percentile (0–50) used for the two levels instead of min and max.
    pub level_percentile: f64,
    /// A strip must be bounded by at least this many idle samples…
    pub min_idle_samples: usize,
    /// …and at least this long an idle spell, s (shorter idle glitches are bridged).
    pub min_idle_s: f64,
    /// Scan runs shorter than this are glitches, not strips, s.
    pub min_strip_s: f64,
    pub scan_sign: ScanSign,
    /// Trim each strip's ends to where the sensor's turn rate falls to the strip's own level.
    pub trim_turns: bool,
    /// Floor of the turn-rate threshold, °/s.
    pub min_turn_rate_deg_s: f64,
}

impl Default for HeadingRule {
    fn default() -> Self {
        HeadingRule {
            study_threshold_frac: None,
            hysteresis_frac: 0.2,
            level_percentile: 0.5,
            min_idle_samples: 10,
            min_idle_s: 0.15,
            min_strip_s: 1.0,
            scan_sign: ScanSign::Auto,
            trim_turns: true,
            min_turn_rate_deg_s: 10.0,
        }
    }
}

impl HeadingRule {
    /// The study's rule exactly as published (for comparison).
    pub fn study() -> Self {
        HeadingRule {
            study_threshold_frac: Some(0.6),
            hysteresis_frac: 0.0,
            level_percentile: 0.0,
            min_idle_samples: 10,
            min_idle_s: 0.0,
            min_strip_s: 0.0,
            scan_sign: ScanSign::Positive,
            trim_turns: false,
            min_turn_rate_deg_s: 0.0,
        }
    }
}

/// What the heading rule saw.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeadingAxis {
    /// 0, 1 or 2 for x, y, z.
    pub axis: usize,
    /// Level of the axis in the scan orientation, nT.
    pub scan_level_nt: f64,
    /// Level of the axis in the idle orientation, nT.
    pub idle_level_nt: f64,
}

/// One way the heading rule and the markers disagree.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Disagreement {
    /// The markers mark a strip where the heading shows none.
    MarkerOnly { strip: StripSpan },
    /// The heading shows a strip that no markers bracket.
    HeadingOnly { strip: StripSpan },
    /// Both see the strip but its ends differ by more than the tolerance, s.
    Boundaries {
        heading: StripSpan,
        markers: StripSpan,
        start_diff_s: f64,
        end_diff_s: f64,
    },
}

impl std::fmt::Display for Disagreement {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Disagreement::MarkerOnly { strip } => write!(
                f,
                "markers show a strip at samples {}..{} that the heading does not",
                strip.start, strip.end
            ),
            Disagreement::HeadingOnly { strip } => write!(
                f,
                "heading shows a strip at samples {}..{} without markers",
                strip.start, strip.end
            ),
            Disagreement::Boundaries {
                heading,
                start_diff_s,
                end_diff_s,
                ..
            } => write!(
                f,
                "strip at samples {}..{}: markers differ by {:+.2} s at the start, {:+.2} s at the end",
                heading.start, heading.end, start_diff_s, end_diff_s
            ),
        }
    }
}

/// The strips found, and how they compare with the plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct Segmentation {
    pub strips: Vec<StripSpan>,
    pub planned: usize,
    pub method: SegmentMethod,
    pub axis: Option<HeadingAxis>,
    pub disagreements: Vec<Disagreement>,
    /// Plain-language remarks (odd markers, missing strips…).
    pub notes: Vec<String>,
}

impl Segmentation {
    pub fn found(&self) -> usize {
        self.strips.len()
    }
    /// One line for a report: "12 strips found, 12 planned".
    pub fn summary(&self) -> String {
        format!("{} strips found, {} planned", self.found(), self.planned)
    }
    /// Per-sample scan flags over `n` samples.
    pub fn scan_mask(&self, n: usize) -> Vec<bool> {
        let mut m = vec![false; n];
        for s in &self.strips {
            for v in m.iter_mut().take(s.end.min(n)).skip(s.start) {
                *v = true;
            }
        }
        m
    }
}

/// Value at fraction `q` (0..1) of a sample of `values` (every `stride`-th, to stay fast on
/// millions of samples).
fn percentile_strided(values: impl Iterator<Item = f64>, q: f64) -> f64 {
    let mut v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    let k = ((v.len() - 1) as f64 * q.clamp(0.0, 1.0)).round() as usize;
    let (_, m, _) = v.select_nth_unstable_by(k, f64::total_cmp);
    *m
}

fn stride_for(n: usize) -> usize {
    (n / 200_000).max(1)
}

/// The axis with the largest (robust) range, with its low and high levels.
pub fn strongest_axis(vectors: &[[f64; 3]], percentile: f64) -> Option<(usize, f64, f64)> {
    if vectors.len() < 2 {
        return None;
    }
    let stride = stride_for(vectors.len());
    let q = (percentile / 100.0).clamp(0.0, 0.5);
    let mut best: Option<(usize, f64, f64)> = None;
    for axis in 0..3 {
        let it = || vectors.iter().step_by(stride).map(move |v| v[axis]);
        let lo = percentile_strided(it(), q);
        let hi = percentile_strided(it(), 1.0 - q);
        if !(lo.is_finite() && hi.is_finite()) {
            continue;
        }
        if best.is_none_or(|(_, l, h)| hi - lo > h - l) {
            best = Some((axis, lo, hi));
        }
    }
    best
}

/// Scan/idle runs as (start, end, is_scan).
pub(crate) fn runs(flags: &[bool]) -> Vec<(usize, usize, bool)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < flags.len() {
        let s = flags[i];
        let mut j = i + 1;
        while j < flags.len() && flags[j] == s {
            j += 1;
        }
        out.push((i, j, s));
        i = j;
    }
    out
}

/// Median sample spacing of `times`, s (1 when unknown).
fn median_dt(times: &[f64]) -> f64 {
    let stride = stride_for(times.len());
    let d = percentile_strided(
        times
            .windows(2)
            .step_by(stride)
            .map(|w| w[1] - w[0])
            .filter(|d| *d > 0.0),
        0.5,
    );
    if d.is_finite() && d > 0.0 { d } else { 1.0 }
}

/// The heading rule over a whole recording. `vectors` are the (corrected or raw) field vectors,
/// `times` their times, `planned` the strips planned (0: unknown; it helps to tell scan from
/// idle when both are held as long, as in a parallel pattern). Returns the strips and the axis
/// used.
pub fn segment_by_heading(
    vectors: &[[f64; 3]],
    times: &[f64],
    rule: &HeadingRule,
    planned: usize,
) -> (Vec<StripSpan>, Option<HeadingAxis>) {
    let n = vectors.len().min(times.len());
    let vectors = &vectors[..n];
    let times = &times[..n];
    let Some((axis, lo, hi)) = strongest_axis(vectors, rule.level_percentile) else {
        return (Vec::new(), None);
    };
    if hi - lo <= 0.0 {
        return (Vec::new(), None);
    }
    let high = classify_high(vectors, axis, lo, hi, rule);
    let dt = median_dt(times);
    let min_idle = rule
        .min_idle_samples
        .max((rule.min_idle_s / dt).ceil() as usize)
        .max(1);
    let min_strip = ((rule.min_strip_s / dt).ceil() as usize).max(1);
    let strips_if = |scan_high: bool| {
        let scan: Vec<bool> = high.iter().map(|h| *h == scan_high).collect();
        strips_from_flags(&scan, min_idle, min_strip)
    };
    let (scan_is_high, mut strips) = match rule.scan_sign {
        ScanSign::Positive => (true, strips_if(true)),
        ScanSign::Negative => (false, strips_if(false)),
        ScanSign::Auto => {
            let (h, l) = (strips_if(true), strips_if(false));
            let pick = auto_scan_is_high(&h, &l, planned);
            (pick, if pick { h } else { l })
        }
    };
    let (scan_level_nt, idle_level_nt) = if scan_is_high { (hi, lo) } else { (lo, hi) };
    if rule.trim_turns {
        for s in &mut strips {
            *s = trim_turns(
                vectors,
                times,
                *s,
                rule.min_turn_rate_deg_s,
                Some((axis, idle_level_nt)),
            );
        }
        strips.retain(|s| s.len() >= 2);
    }
    (
        strips,
        Some(HeadingAxis {
            axis,
            scan_level_nt,
            idle_level_nt,
        }),
    )
}

/// Per-sample "axis is in the high state", by the study's threshold or with hysteresis.
pub(crate) fn classify_high(
    vectors: &[[f64; 3]],
    axis: usize,
    lo: f64,
    hi: f64,
    rule: &HeadingRule,
) -> Vec<bool> {
    if let Some(frac) = rule.study_threshold_frac {
        let thr = frac * lo.abs().max(hi.abs());
        return vectors.iter().map(|v| v[axis] >= thr).collect();
    }
    let mid = 0.5 * (lo + hi);
    let half = 0.5 * (hi - lo) * rule.hysteresis_frac.clamp(0.0, 0.95);
    let (up, down) = (mid + half, mid - half);
    let mut state = vectors.first().is_some_and(|v| v[axis] > mid);
    vectors
        .iter()
        .map(|v| {
            let x = v[axis];
            if state && x < down {
                state = false;
            } else if !state && x > up {
                state = true;
            }
            state
        })
        .collect()
}

/// Which state is scan, from the strips each choice would give. Strips are walked, turns and
/// steps are short: when one state's spells are clearly longer (×1.5), it is scan. When both are
/// alike (a parallel pattern walks back in idle), the choice whose count is nearer the plan.
fn auto_scan_is_high(high: &[StripSpan], low: &[StripSpan], planned: usize) -> bool {
    let med = |v: &[StripSpan]| {
        let mut l: Vec<usize> = v.iter().map(|s| s.len()).collect();
        l.sort_unstable();
        l.get(l.len() / 2).copied().unwrap_or(0) as f64
    };
    let (mh, ml) = (med(high), med(low));
    if mh >= 1.5 * ml || ml >= 1.5 * mh || planned == 0 {
        return mh >= ml;
    }
    let (dh, dl) = (high.len().abs_diff(planned), low.len().abs_diff(planned));
    if dh == dl { mh >= ml } else { dh < dl }
}

/// True when the median length of high runs exceeds that of low runs.
pub(crate) fn high_runs_are_longer(high: &[bool]) -> bool {
    let r = runs(high);
    let med = |want: bool| {
        let mut v: Vec<usize> = r
            .iter()
            .filter(|(_, _, s)| *s == want)
            .map(|(a, b, _)| b - a)
            .collect();
        if v.is_empty() {
            return 0;
        }
        v.sort_unstable();
        v[v.len() / 2]
    };
    let (h, l) = (med(true), med(false));
    if h == l {
        high.iter().filter(|x| **x).count() * 2 >= high.len()
    } else {
        h > l
    }
}

/// Strips from per-sample scan flags: idle spells shorter than `min_idle` between scan runs are
/// bridged; scan runs shorter than `min_strip` are dropped. The first and last runs need not be
/// bounded by idle samples (a recording may start or end mid-strip).
pub fn strips_from_flags(scan: &[bool], min_idle: usize, min_strip: usize) -> Vec<StripSpan> {
    let mut merged: Vec<StripSpan> = Vec::new();
    // Scan blips shorter than an idle spell are glitches inside an idle spell: drop them first,
    // so that they cannot bridge onto a neighbouring strip.
    for (a, b, s) in runs(scan) {
        if !s || (b - a < min_idle && b - a < min_strip) {
            continue;
        }
        match merged.last_mut() {
            Some(last) if a - last.end < min_idle => last.end = b,
            _ => merged.push(StripSpan { start: a, end: b }),
        }
    }
    merged.retain(|s| s.len() >= min_strip);
    merged
}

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

/// Progress of a minimum-jerk turn at time share τ: 10τ³ − 15τ⁴ + 6τ⁵.
fn turn_shape(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

/// Refines a turn's start `ts` and duration `tt` by least squares of its progress to the turn's
/// shape plus an offset (the slow hand wobble under the turn), over the samples `a..b`.
/// `rising`: the progress goes from scan (0) to idle (1).
fn fit_turn(
    times: &[f64],
    f: &dyn Fn(usize) -> f64,
    a: usize,
    b: usize,
    ts: f64,
    tt: f64,
    rising: bool,
) -> Option<(f64, f64)> {
    use nalgebra::{Matrix4, Vector4};
    if b <= a + 8 || tt.is_nan() || tt <= 0.0 {
        return None;
    }
    let tc = 0.5 * (times[a] + times[b - 1]);
    let model = |p: &[f64; 4], t: f64| {
        let g = turn_shape((t - p[0]) / p[1]);
        (if rising { g } else { 1.0 - g }) + p[2] + p[3] * (t - tc)
    };
    // At most ~400 points: a turn has no detail finer than that, and kHz rates stay cheap.
    let stride = ((b - a) / 400).max(1);
    let pts: Vec<(f64, f64)> = (a..b).step_by(stride).map(|i| (times[i], f(i))).collect();
    let cost = |p: &[f64; 4]| -> f64 { pts.iter().map(|&(t, v)| (v - model(p, t)).powi(2)).sum() };
    let mut p = [ts, tt, 0.0, 0.0];
    let mut c = cost(&p);
    let mut lambda = 1e-3;
    for _ in 0..30 {
        let h = [1e-4 * tt, 1e-4 * tt, 1e-6, 1e-6];
        let mut jtj = Matrix4::<f64>::zeros();
        let mut jtr = Vector4::<f64>::zeros();
        for &(t, v) in &pts {
            let r = v - model(&p, t);
            let mut j = [0.0; 4];
            for k in 0..4 {
                let mut q = p;
                q[k] += h[k];
                j[k] = (model(&q, t) - model(&p, t)) / h[k];
            }
            for r1 in 0..4 {
                jtr[r1] += j[r1] * r;
                for c1 in 0..4 {
                    jtj[(r1, c1)] += j[r1] * j[c1];
                }
            }
        }
        // The slope stays at 0: free, it trades against the duration and biases both ends
        // (measured on the simulator: 3.5 samples at 250 Hz); the offset alone helps.
        for k in 3..4 {
            for c1 in 0..4 {
                jtj[(k, c1)] = 0.0;
                jtj[(c1, k)] = 0.0;
            }
            jtj[(k, k)] = 1.0;
            jtr[k] = 0.0;
        }
        let mut improved = false;
        for _ in 0..8 {
            let mut m = jtj;
            for d in 0..4 {
                m[(d, d)] *= 1.0 + lambda;
            }
            let Some(step) = m.lu().solve(&jtr) else {
                lambda *= 10.0;
                continue;
            };
            let q = [
                p[0] + step[0],
                (p[1] + step[1]).max(1e-3),
                p[2] + step[2],
                p[3] + step[3],
            ];
            let cq = cost(&q);
            if cq < c {
                let done = (c - cq) < 1e-12 * c.max(1e-300);
                p = q;
                c = cq;
                lambda = (lambda * 0.3).max(1e-9);
                improved = true;
                if done {
                    return Some((p[0], p[1]));
                }
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    // A fit that wandered far from the crossings' estimate is not trusted.
    ((p[0] - ts).abs() < 0.5 * tt && (p[1] / tt - 1.0).abs() < 0.5).then_some((p[0], p[1]))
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
    let frac = |i: usize| (vectors[i][axis] - scan_level) / span;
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
    let _ = frac;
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

/// Whether a marker label opens or closes a strip.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MarkerKind {
    Start,
    End,
}

/// Reads a marker label: `strip_start`, `start`, `s`, `begin` open; `strip_end`, `end`, `e`,
/// `stop` close (case and separators do not matter). Anything else is not a strip marker.
pub fn marker_kind(label: &str) -> Option<MarkerKind> {
    let l = label.trim().to_ascii_lowercase();
    if l == "s" || l.contains("start") || l.contains("begin") {
        Some(MarkerKind::Start)
    } else if l == "e" || l.contains("end") || l.contains("stop") {
        Some(MarkerKind::End)
    } else {
        None
    }
}

/// Strips from operator markers over `n` samples, with notes on anything odd.
pub fn segment_by_markers(markers: &[Marker], n: usize) -> (Vec<StripSpan>, Vec<String>) {
    let mut strips = Vec::new();
    let mut notes = Vec::new();
    let mut open: Option<&Marker> = None;
    let mut sorted: Vec<&Marker> = markers.iter().collect();
    sorted.sort_by_key(|m| m.index);
    for m in sorted {
        match marker_kind(&m.label) {
            Some(MarkerKind::Start) => {
                if let Some(o) = open {
                    notes.push(format!(
                        "marker '{}' at t = {:.2} s opens a strip while the one from t = {:.2} s is open; closed it there",
                        m.label, m.t, o.t
                    ));
                    push_span(&mut strips, o.index, m.index, n);
                }
                open = Some(m);
            }
            Some(MarkerKind::End) => match open.take() {
                Some(o) => push_span(&mut strips, o.index, m.index, n),
                None => notes.push(format!(
                    "marker '{}' at t = {:.2} s closes a strip that was never opened; ignored",
                    m.label, m.t
                )),
            },
            None => notes.push(format!(
                "marker '{}' at t = {:.2} s is not a strip marker; ignored",
                m.label, m.t
            )),
        }
    }
    if let Some(o) = open {
        notes.push(format!(
            "strip opened at t = {:.2} s was never closed; it runs to the end of the recording",
            o.t
        ));
        push_span(&mut strips, o.index, n, n);
    }
    (strips, notes)
}

fn push_span(strips: &mut Vec<StripSpan>, a: usize, b: usize, n: usize) {
    let s = StripSpan {
        start: a.min(n),
        end: b.min(n),
    };
    if !s.is_empty() {
        strips.push(s);
    }
}

/// Matches heading strips with marker strips by overlap. Matched strips take the heading's
/// boundaries (the keypress lags the turn); unmatched ones are kept and reported.
pub fn reconcile(
    heading: &[StripSpan],
    markers: &[StripSpan],
    times: &[f64],
    tolerance_s: f64,
) -> (Vec<StripSpan>, Vec<Disagreement>) {
    let t = |i: usize| {
        times
            .get(i.min(times.len().saturating_sub(1)))
            .copied()
            .unwrap_or(0.0)
    };
    let mut used = vec![false; markers.len()];
    let mut out = Vec::new();
    let mut dis = Vec::new();
    for h in heading {
        let best = markers
            .iter()
            .enumerate()
            .filter(|(k, m)| !used[*k] && m.overlap(h) > 0)
            .max_by_key(|(_, m)| m.overlap(h));
        match best {
            Some((k, m)) => {
                used[k] = true;
                let ds = t(m.start) - t(h.start);
                let de = t(m.end.saturating_sub(1)) - t(h.end.saturating_sub(1));
                if ds.abs() > tolerance_s || de.abs() > tolerance_s {
                    dis.push(Disagreement::Boundaries {
                        heading: *h,
                        markers: *m,
                        start_diff_s: ds,
                        end_diff_s: de,
                    });
                }
                out.push(*h);
            }
            None => {
                dis.push(Disagreement::HeadingOnly { strip: *h });
                out.push(*h);
            }
        }
    }
    for (k, m) in markers.iter().enumerate() {
        if !used[k] {
            dis.push(Disagreement::MarkerOnly { strip: *m });
            out.push(*m);
        }
    }
    out.sort_by_key(|s| s.start);
    (out, dis)
}

/// Segments a recording by the chosen method and compares the count with the plan.
pub fn segment(
    vectors: &[[f64; 3]],
    times: &[f64],
    markers: &[Marker],
    method: SegmentMethod,
    rule: &HeadingRule,
    planned: usize,
) -> Segmentation {
    let n = vectors.len().min(times.len());
    let mut seg = Segmentation {
        planned,
        method,
        ..Segmentation::default()
    };
    match method {
        SegmentMethod::Heading => {
            let (s, axis) = segment_by_heading(vectors, times, rule, planned);
            seg.strips = s;
            seg.axis = axis;
        }
        SegmentMethod::Markers => {
            let (s, notes) = segment_by_markers(markers, n);
            seg.strips = s;
            seg.notes = notes;
            if markers.is_empty() {
                seg.notes
                    .push("no markers in the recording: no strips by markers".into());
            }
        }
        SegmentMethod::Both => {
            let (h, axis) = segment_by_heading(vectors, times, rule, planned);
            let (m, notes) = segment_by_markers(markers, n);
            seg.axis = axis;
            seg.notes = notes;
            if m.is_empty() {
                seg.notes
                    .push("no strip markers: strips from the heading alone".into());
                seg.strips = h;
            } else {
                let (s, d) = reconcile(&h, &m, &times[..n], 0.5);
                seg.strips = s;
                seg.disagreements = d;
            }
        }
    }
    if seg.found() != planned {
        seg.notes.push(format!(
            "{} strips found but {} planned",
            seg.found(),
            planned
        ));
    }
    seg
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Scan at +20,000 nT on x for `scan` samples, idle at −20,000 for `idle`, repeated.
    fn square(strips: usize, scan: usize, idle: usize) -> (Vec<[f64; 3]>, Vec<f64>) {
        let mut v = Vec::new();
        for _ in 0..idle {
            v.push([-20_000.0, 1000.0, 40_000.0]);
        }
        for _ in 0..strips {
            for _ in 0..scan {
                v.push([20_000.0, -1000.0, 40_000.0]);
            }
            for _ in 0..idle {
                v.push([-20_000.0, 1000.0, 40_000.0]);
            }
        }
        let t = (0..v.len()).map(|i| i as f64 * 0.01).collect();
        (v, t)
    }

    #[test]
    fn study_rule_finds_square_strips() {
        let (v, t) = square(3, 500, 50);
        let (s, axis) = segment_by_heading(&v, &t, &HeadingRule::study(), 3);
        assert_eq!(s.len(), 3);
        assert_eq!(axis.unwrap().axis, 0);
        assert_eq!(
            s[0],
            StripSpan {
                start: 50,
                end: 550
            }
        );
    }

    #[test]
    fn robust_rule_takes_either_sign_and_bridges_glitches() {
        let (mut v, t) = square(4, 500, 50);
        for x in &mut v {
            x[0] = -x[0];
        }
        // a 3-sample glitch to idle inside strip 2 and a lone spike inside an idle spell
        v[700][0] = 20_000.0;
        v[701][0] = 20_000.0;
        v[702][0] = 20_000.0;
        v[560][0] = -20_000.0;
        let (s, axis) = segment_by_heading(&v, &t, &HeadingRule::default(), 0);
        assert_eq!(s.len(), 4, "{s:?}");
        assert!(axis.unwrap().scan_level_nt < 0.0);
        assert_eq!(
            s[1],
            StripSpan {
                start: 600,
                end: 1100
            }
        );
    }

    #[test]
    fn markers_make_strips_and_notes() {
        let mk = |t: f64, label: &str| Marker {
            t,
            index: (t * 100.0) as usize,
            label: label.into(),
        };
        let m = vec![
            mk(1.0, "strip_start"),
            mk(5.0, "strip_end"),
            mk(6.0, "end"),
            mk(7.0, "START"),
        ];
        let (s, notes) = segment_by_markers(&m, 1000);
        assert_eq!(
            s,
            vec![
                StripSpan {
                    start: 100,
                    end: 500
                },
                StripSpan {
                    start: 700,
                    end: 1000
                }
            ]
        );
        assert_eq!(notes.len(), 2, "{notes:?}");
    }

    #[test]
    fn both_reports_disagreements() {
        let (v, t) = square(3, 500, 50);
        let mk = |i: usize, label: &str| Marker {
            t: t[i],
            index: i,
            label: label.into(),
        };
        // markers agree on strip 1, lag by 1 s on strip 2, miss strip 3
        let m = vec![
            mk(50, "strip_start"),
            mk(550, "strip_end"),
            mk(700, "strip_start"),
            mk(1100, "strip_end"),
        ];
        let seg = segment(&v, &t, &m, SegmentMethod::Both, &HeadingRule::default(), 3);
        assert_eq!(seg.found(), 3);
        assert_eq!(seg.disagreements.len(), 2, "{:?}", seg.disagreements);
        assert!(matches!(
            seg.disagreements[0],
            Disagreement::Boundaries { .. }
        ));
        assert!(matches!(
            seg.disagreements[1],
            Disagreement::HeadingOnly { .. }
        ));
    }

    #[test]
    fn empty_and_flat_inputs_give_no_strips() {
        let (s, a) = segment_by_heading(&[], &[], &HeadingRule::default(), 0);
        assert!(s.is_empty() && a.is_none());
        let v = vec![[1.0, 2.0, 3.0]; 100];
        let t: Vec<f64> = (0..100).map(|i| i as f64).collect();
        let (s, _) = segment_by_heading(&v, &t, &HeadingRule::default(), 0);
        assert!(s.is_empty());
    }
}
