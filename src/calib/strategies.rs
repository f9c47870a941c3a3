//! The study's three ways to choose calibration data (its Table 7): each spin calibrated alone,
//! the best spin's calibration used for all, or all spins united into one fit.

use super::calibration::Correction;
use super::error::CalibError;
use super::pipeline::calibrate;
use super::quality::Quality;
use super::report::CalibOptions;
use crate::sample::Sample;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Strategy {
    EachAlone,
    BestSpin,
    United,
}

impl Strategy {
    pub fn name(&self) -> &'static str {
        match self {
            Strategy::EachAlone => "each spin alone",
            Strategy::BestSpin => "best spin for all",
            Strategy::United => "united spins",
        }
    }
}

/// Mean quality over the spins for one strategy, and per spin (None: a spin refused alone,
/// under "each spin alone").
#[derive(Clone, Debug, PartialEq)]
pub struct StrategyResult {
    pub strategy: Strategy,
    pub per_spin: Vec<Option<Quality>>,
    pub mean_ptp_nt: f64,
    pub mean_variance_nt2: f64,
    pub mean_ptp_avg_nt: f64,
    pub mean_variance_avg_nt2: f64,
}

/// The strategies that could be evaluated, and why the others (or a spin alone) could not.
#[derive(Clone, Debug, PartialEq)]
pub struct StrategyComparison {
    pub results: Vec<StrategyResult>,
    /// Each spin's own calibration's refusal (None: it calibrated alone).
    pub alone_refused: Vec<Option<CalibError>>,
    /// Why no spin could be the best (every one was refused alone).
    pub best_refused: bool,
    /// Why the united spins were refused.
    pub united_refused: Option<CalibError>,
}

/// Quality of |B| of a recording corrected by `correction`.
pub fn quality_with(samples: &[Sample], correction: &Correction, window_s: f64) -> Quality {
    let finite: Vec<&Sample> = samples.iter().filter(|s| s.is_finite()).collect();
    let t: Vec<f64> = finite.iter().map(|s| s.t).collect();
    let m: Vec<f64> = finite
        .iter()
        .map(|s| correction.magnitude_nt(s.raw))
        .collect();
    Quality::of_magnitudes(&m, &t, window_s)
}

/// The same on a thinned copy of a long recording (at most about 200,000 samples in runs), for
/// comparisons that need the spread, not every sample.
pub fn quality_with_thinned(samples: &[Sample], correction: &Correction, window_s: f64) -> Quality {
    let some: Vec<Sample> = super::thin::runs(samples.len(), super::refine::MAX_REFINE_POINTS)
        .flat_map(|r| samples[r].iter().copied())
        .collect();
    quality_with(&some, correction, window_s)
}

fn summarise(strategy: Strategy, per_spin: Vec<Option<Quality>>) -> StrategyResult {
    let some: Vec<&Quality> = per_spin.iter().flatten().collect();
    let n = some.len().max(1) as f64;
    let mean = |f: fn(&Quality) -> f64| some.iter().map(|q| f(q)).sum::<f64>() / n;
    StrategyResult {
        strategy,
        mean_ptp_nt: mean(|q| q.ptp_nt),
        mean_variance_nt2: mean(|q| q.variance_nt2),
        mean_ptp_avg_nt: mean(|q| q.ptp_avg_nt),
        mean_variance_avg_nt2: mean(|q| q.variance_avg_nt2),
        per_spin,
    }
}

/// Runs the three strategies over `spins`. A spin refused alone is reported in its row (and
/// left out of "each spin alone"); "best spin" is chosen among those that calibrated, and
/// "united" fits all of them together (a partial spin may be completed by the others).
pub fn compare_strategies(spins: &[Vec<Sample>], options: &CalibOptions) -> StrategyComparison {
    let own: Vec<Result<Correction, CalibError>> = spins
        .iter()
        .map(|s| calibrate(s, options).map(|r| r.correction))
        .collect();
    let w = options.window_s;
    let alone: Vec<Option<Quality>> = spins
        .iter()
        .zip(&own)
        .map(|(s, c)| c.as_ref().ok().map(|c| quality_with(s, c, w)))
        .collect();
    let best = alone
        .iter()
        .enumerate()
        .filter_map(|(i, q)| q.as_ref().map(|q| (i, q)))
        .min_by(|a, b| a.1.ptp_nt.total_cmp(&b.1.ptp_nt))
        .map(|(i, _)| i);
    let mut results = Vec::new();
    let any_alone = alone.iter().any(Option::is_some);
    if any_alone {
        results.push(summarise(Strategy::EachAlone, alone));
    }
    if let Some(Ok(c)) = best.map(|b| &own[b]) {
        let with_best = spins.iter().map(|s| Some(quality_with(s, c, w))).collect();
        results.push(summarise(Strategy::BestSpin, with_best));
    }
    let united = calibrate(&unite(spins), options).map(|r| r.correction);
    if let Ok(c) = &united {
        let with_united = spins.iter().map(|s| Some(quality_with(s, c, w))).collect();
        results.push(summarise(Strategy::United, with_united));
    }
    StrategyComparison {
        results,
        alone_refused: own.iter().map(|c| c.as_ref().err().cloned()).collect(),
        best_refused: best.is_none(),
        united_refused: united.err(),
    }
}

/// Spins joined end to end; each later spin's clock continues after the one before, with a gap
/// of a second so derivatives never run across the join.
pub fn unite(spins: &[Vec<Sample>]) -> Vec<Sample> {
    if let [one] = spins {
        return one.clone();
    }
    let mut out: Vec<Sample> = Vec::with_capacity(spins.iter().map(Vec::len).sum());
    let mut offset = 0.0;
    for spin in spins {
        let Some(first_t) = spin.iter().map(|s| s.t).find(|t| t.is_finite()) else {
            continue;
        };
        let start = offset - first_t;
        out.extend(spin.iter().map(|s| Sample::new(s.t + start, s.raw)));
        let last = out
            .iter()
            .rev()
            .map(|s| s.t)
            .find(|t| t.is_finite())
            .unwrap_or(offset);
        offset = last + 1.0;
    }
    out
}
