//! The heading rule: which samples were taken walking a strip (scan) and which turning or
//! stepping between strips (idle), from the axis of the field with the largest range.

use super::strided::{median_dt, percentile_strided, stride_for};
use super::turns::trim_turns;
use super::types::{HeadingAxis, HeadingRule, ScanSign, StripSpan};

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

/// The high/low rule for one axis: the study's threshold or a hysteresis band. One sample at a
/// time, so a live tracker can classify only the samples that came since it last looked.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct HighRule {
    axis: usize,
    /// The study's threshold (no state), when the rule has one.
    threshold: Option<f64>,
    mid: f64,
    up: f64,
    down: f64,
}

impl HighRule {
    pub(crate) fn new(axis: usize, lo: f64, hi: f64, rule: &HeadingRule) -> Self {
        let mid = 0.5 * (lo + hi);
        let half = 0.5 * (hi - lo) * rule.hysteresis_frac.clamp(0.0, 0.95);
        HighRule {
            axis,
            threshold: rule
                .study_threshold_frac
                .map(|frac| frac * lo.abs().max(hi.abs())),
            mid,
            up: mid + half,
            down: mid - half,
        }
    }

    /// The state before the first sample: the side of the middle it lies on.
    pub(crate) fn initial(&self, v: &[f64; 3]) -> bool {
        v[self.axis] > self.mid
    }

    /// The state at `v` after `state`.
    pub(crate) fn next(&self, state: bool, v: &[f64; 3]) -> bool {
        let x = v[self.axis];
        match self.threshold {
            Some(thr) => x >= thr,
            None if state && x < self.down => false,
            None if !state && x > self.up => true,
            None => state,
        }
    }
}

/// Per-sample "axis is in the high state", by the study's threshold or with hysteresis.
pub(crate) fn classify_high(
    vectors: &[[f64; 3]],
    axis: usize,
    lo: f64,
    hi: f64,
    rule: &HeadingRule,
) -> Vec<bool> {
    let r = HighRule::new(axis, lo, hi, rule);
    let mut state = vectors.first().is_some_and(|v| r.initial(v));
    vectors
        .iter()
        .map(|v| {
            state = r.next(state, v);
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

/// True when the median length of high runs exceeds that of low runs, from the runs (start,
/// end, is_high) of consecutive samples.
pub(crate) fn high_runs_are_longer_in(r: &[(usize, usize, bool)]) -> bool {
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
        let len = |want: bool| -> usize {
            r.iter()
                .filter(|(_, _, s)| *s == want)
                .map(|(a, b, _)| b - a)
                .sum()
        };
        let (high, all) = (len(true), len(true) + len(false));
        high * 2 >= all
    } else {
        h > l
    }
}

/// Strips from per-sample scan flags: idle spells shorter than `min_idle` between scan runs are
/// bridged; scan runs shorter than `min_strip` are dropped. The first and last runs need not be
/// bounded by idle samples (a recording may start or end mid-strip).
pub fn strips_from_flags(scan: &[bool], min_idle: usize, min_strip: usize) -> Vec<StripSpan> {
    strips_from_runs(&runs(scan), min_idle, min_strip)
}

/// [`strips_from_flags`] from the runs (start, end, is_scan) of the flags.
pub(crate) fn strips_from_runs(
    scan_runs: &[(usize, usize, bool)],
    min_idle: usize,
    min_strip: usize,
) -> Vec<StripSpan> {
    let mut merged: Vec<StripSpan> = Vec::new();
    // Scan blips shorter than an idle spell are glitches inside an idle spell: drop them first,
    // so that they cannot bridge onto a neighbouring strip.
    for &(a, b, s) in scan_runs {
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

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// Scan at +20,000 nT on x for `scan` samples, idle at −20,000 for `idle`, repeated.
    pub(in crate::survey::segment) fn square(
        strips: usize,
        scan: usize,
        idle: usize,
    ) -> (Vec<[f64; 3]>, Vec<f64>) {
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
    fn empty_and_flat_inputs_give_no_strips() {
        let (s, a) = segment_by_heading(&[], &[], &HeadingRule::default(), 0);
        assert!(s.is_empty() && a.is_none());
        let v = vec![[1.0, 2.0, 3.0]; 100];
        let t: Vec<f64> = (0..100).map(|i| i as f64).collect();
        let (s, _) = segment_by_heading(&v, &t, &HeadingRule::default(), 0);
        assert!(s.is_empty());
    }
}
