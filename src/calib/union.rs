//! Several spins united into one fit: each is fitted alone too, and their offsets and shapes
//! compared. Spins of one sensor in one state differ by no more than its offset stability
//! (and drift over the time between them) and their own fits' noise; spins recorded across a
//! power cycle, a temperature change or a moved iron part differ by far more, and their union
//! fits markedly worse than each alone. Such a union is named, spin by spin, and refused unless
//! forced.

use super::calibration::Correction;
use super::error::CalibError;
use super::fit::from_rows;
use super::pipeline::calibrate;
use super::report::{CalibOptions, CalibReport};
use super::strategies::quality_with_thinned;
use crate::sample::{Sample, norm3};

/// Samples each fit's own offset is taken to rest on, at most (consecutive samples are not
/// independent: the fit's error is set by the spin's few hundred distinct orientations).
const INDEPENDENT_SAMPLES: f64 = 1000.0;
/// Offsets are compared to this many of their standard errors (added to the stability).
const OFFSET_SIGMAS: f64 = 4.0;
/// A spin whose residual under the united fit grows (in quadrature) by more than this many
/// times what the sensor explains fits markedly worse united.
const WORSE_UNITED: f64 = 5.0;

/// What one spin told against the others.
#[derive(Clone, Debug, PartialEq)]
pub enum Finding {
    /// Its offset differs from the reference spin's by `by_nt` (more than `tolerance_nt`).
    Offset {
        spin: usize,
        reference: usize,
        by_nt: f64,
        tolerance_nt: f64,
    },
    /// Its shape (scale, skew) differs: the corrections disagree by `by_nt` at the field.
    Shape {
        spin: usize,
        reference: usize,
        by_nt: f64,
        tolerance_nt: f64,
    },
    /// Under the united fit its residual is `united_nt` against `alone_nt` alone.
    FitsWorse {
        spin: usize,
        alone_nt: f64,
        united_nt: f64,
    },
    /// It cannot be fitted alone (a part of a spin), and under the united fit its residual is
    /// `united_nt` against `others_nt` for the best of the others: it lies off their shell.
    Apart {
        spin: usize,
        united_nt: f64,
        others_nt: f64,
    },
}

impl Finding {
    /// The sentence, naming spins by `names` (file names, "spin 2").
    pub fn sentence(&self, names: &[String]) -> String {
        let name = |i: &usize| names.get(*i).cloned().unwrap_or(format!("spin {}", i + 1));
        match self {
            Finding::Offset {
                spin,
                reference,
                by_nt,
                tolerance_nt,
            } => format!(
                "{}'s offset differs from {}'s by {} nT (this sensor's stability and the fits' noise explain {} nT): recorded in another sensor state (power cycle, temperature, a moved iron part)? calibrate them separately",
                name(spin),
                name(reference),
                grouped(*by_nt),
                grouped(*tolerance_nt)
            ),
            Finding::Shape {
                spin,
                reference,
                by_nt,
                tolerance_nt,
            } => format!(
                "{}'s scale and skew differ from {}'s by {} nT at the field (the fits' noise explains {} nT): recorded in another sensor state or near moved iron? calibrate them separately",
                name(spin),
                name(reference),
                grouped(*by_nt),
                grouped(*tolerance_nt)
            ),
            Finding::FitsWorse {
                spin,
                alone_nt,
                united_nt,
            } => format!(
                "{} fits markedly worse united ({:.1} nT std) than alone ({:.1} nT): calibrate the spins separately",
                name(spin),
                united_nt,
                alone_nt
            ),
            Finding::Apart {
                spin,
                united_nt,
                others_nt,
            } => format!(
                "{} lies off the others' shell ({} nT std under the united fit against {:.1} nT for the others) and cannot be fitted alone: recorded in another sensor state (power cycle, temperature, a moved iron part)? calibrate it separately, from a fuller spin",
                name(spin),
                grouped(*united_nt),
                others_nt
            ),
        }
    }
}

/// Each spin fitted alone, and what the comparison found.
#[derive(Clone, Debug)]
pub struct SpinComparison {
    /// Each spin's own fit, or why it could not be fitted alone (a partial spin that only the
    /// union completes is not a fault).
    pub alone: Vec<Result<CalibReport, CalibError>>,
    /// The std of corrected |B| of each spin under the united fit, nT.
    pub united_std_nt: Vec<f64>,
    pub findings: Vec<Finding>,
}

impl SpinComparison {
    /// True when the spins should not be united.
    pub fn differs(&self) -> bool {
        !self.findings.is_empty()
    }

    pub fn sentences(&self, names: &[String]) -> Vec<String> {
        self.findings.iter().map(|f| f.sentence(names)).collect()
    }
}

/// Fits each spin alone and compares it with the others and with the united fit.
/// `gaps_s[i]` is the time between spin i − 1 and spin i when known (0 otherwise).
pub fn compare_spins(
    spins: &[Vec<Sample>],
    gaps_s: &[f64],
    united: &Correction,
    options: &CalibOptions,
) -> SpinComparison {
    let alone_options = CalibOptions {
        accept_poor_fit: true,
        ..options.clone()
    };
    let alone: Vec<Result<CalibReport, CalibError>> =
        spins.iter().map(|s| calibrate(s, &alone_options)).collect();
    let w = options.window_s;
    let united_std_nt: Vec<f64> = spins
        .iter()
        .map(|s| quality_with_thinned(s, united, w).std_nt)
        .collect();
    let mut findings = Vec::new();
    let fitted: Vec<(usize, &CalibReport)> = alone
        .iter()
        .enumerate()
        .filter_map(|(i, r)| r.as_ref().ok().map(|r| (i, r)))
        .collect();
    if let Some(&(reference, first)) = fitted.first() {
        for &(spin, r) in &fitted[1..] {
            let elapsed_s: f64 = gaps_s
                .get(reference + 1..=spin)
                .map_or(0.0, |g| g.iter().sum());
            let tolerance_nt = options.offset_stability_nt
                + options.offset_drift_nt_per_h * elapsed_s.max(0.0) / 3600.0
                + OFFSET_SIGMAS * (offset_error_nt(first) + offset_error_nt(r));
            let by_nt = offset_difference_nt(first, r);
            if by_nt > tolerance_nt {
                findings.push(Finding::Offset {
                    spin,
                    reference,
                    by_nt,
                    tolerance_nt,
                });
                continue;
            }
            let shape_nt = shape_difference_nt(first, r);
            let shape_tolerance = options.offset_stability_nt
                + OFFSET_SIGMAS * (offset_error_nt(first) + offset_error_nt(r));
            if shape_nt > shape_tolerance {
                findings.push(Finding::Shape {
                    spin,
                    reference,
                    by_nt: shape_nt,
                    tolerance_nt: shape_tolerance,
                });
            }
        }
    }
    findings.extend(apart_spins(&alone, &united_std_nt, &fitted));
    // Where neither offset nor shape was named, a union that fits one spin markedly worse.
    if findings.is_empty() {
        for &(spin, r) in &fitted {
            let alone_nt = r.fit_quality.residual_nt.max(r.quality_after.std_nt);
            let united_nt = united_std_nt[spin];
            let grown = (united_nt.powi(2) - alone_nt.powi(2)).max(0.0).sqrt();
            if grown > WORSE_UNITED * r.fit_quality.explained_nt && united_nt > 1.5 * alone_nt {
                findings.push(Finding::FitsWorse {
                    spin,
                    alone_nt,
                    united_nt,
                });
            }
        }
    }
    SpinComparison {
        alone,
        united_std_nt,
        findings,
    }
}

/// How many times the best other spin's residual a spin that cannot be fitted alone may have
/// under the united fit. A part of a spin that only the union completes lies on the same shell
/// (its residual is the others'); one from another sensor state lies off it by its offset
/// change (hundreds to thousands of times the noise).
const APART_FACTOR: f64 = 3.0;

/// The spins that could not be fitted alone and lie off the shell the others define: the
/// cross-file checks cannot compare their own fits, so their residual under the union decides.
fn apart_spins(
    alone: &[Result<CalibReport, CalibError>],
    united_std_nt: &[f64],
    fitted: &[(usize, &CalibReport)],
) -> Vec<Finding> {
    let explained_nt = fitted
        .iter()
        .map(|(_, r)| r.fit_quality.explained_nt)
        .fold(0.0, f64::max);
    let mut out = Vec::new();
    for (spin, r) in alone.iter().enumerate() {
        if r.is_ok() {
            continue;
        }
        let others_nt = united_std_nt
            .iter()
            .enumerate()
            .filter(|&(i, _)| i != spin)
            .map(|(_, &v)| v)
            .fold(f64::INFINITY, f64::min);
        let united_nt = united_std_nt[spin];
        if others_nt.is_finite()
            && united_nt > APART_FACTOR * others_nt
            && united_nt > others_nt + WORSE_UNITED * explained_nt
        {
            out.push(Finding::Apart {
                spin,
                united_nt,
                others_nt,
            });
        }
    }
    out
}

/// The standard error of a fit's offset, per axis, nT: its residual over √(N/3) of its
/// independent samples.
fn offset_error_nt(r: &CalibReport) -> f64 {
    let n = (r.samples_used as f64).clamp(1.0, INDEPENDENT_SAMPLES);
    r.quality_after.std_nt * (3.0 / n).sqrt()
}

fn offset_difference_nt(a: &CalibReport, b: &CalibReport) -> f64 {
    let (p, q) = (a.correction.offset_nt, b.correction.offset_nt);
    norm3([p[0] - q[0], p[1] - q[1], p[2] - q[2]])
}

/// Largest difference of the two corrections' shapes at the field, nT: the largest singular
/// value of M_b M_a⁻¹ − I (scale removed), times the field.
fn shape_difference_nt(a: &CalibReport, b: &CalibReport) -> f64 {
    let ma = from_rows(&a.correction.matrix) / a.field_nt;
    let mb = from_rows(&b.correction.matrix) / b.field_nt;
    let Some(inv) = ma.try_inverse() else {
        return f64::INFINITY;
    };
    let d = mb * inv - nalgebra::Matrix3::identity();
    d.singular_values().max() * a.field_nt
}

/// The time between the end of each spin and the start of the next, s, when the clocks say
/// (0 when they do not: spins that each start at 0).
pub fn gaps_between_s(spins: &[Vec<Sample>]) -> Vec<f64> {
    let first = |s: &Vec<Sample>| s.iter().map(|x| x.t).find(|t| t.is_finite());
    let last = |s: &Vec<Sample>| s.iter().rev().map(|x| x.t).find(|t| t.is_finite());
    let mut gaps = vec![0.0; spins.len()];
    for i in 1..spins.len() {
        if let (Some(end), Some(start)) = (last(&spins[i - 1]), first(&spins[i]))
            && start > end
        {
            gaps[i] = start - end;
        }
    }
    gaps
}

/// 16020 → "16,020".
fn grouped(v: f64) -> String {
    let s = format!("{:.0}", v.abs());
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    if v < 0.0 { format!("-{out}") } else { out }
}
