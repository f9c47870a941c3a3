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

/// Mean quality over the spins for one strategy, and per spin.
#[derive(Clone, Debug, PartialEq)]
pub struct StrategyResult {
    pub strategy: Strategy,
    pub per_spin: Vec<Quality>,
    pub mean_ptp_nt: f64,
    pub mean_variance_nt2: f64,
    pub mean_ptp_avg_nt: f64,
    pub mean_variance_avg_nt2: f64,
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

fn summarise(strategy: Strategy, per_spin: Vec<Quality>) -> StrategyResult {
    let n = per_spin.len().max(1) as f64;
    let mean = |f: fn(&Quality) -> f64| per_spin.iter().map(f).sum::<f64>() / n;
    StrategyResult {
        strategy,
        mean_ptp_nt: mean(|q| q.ptp_nt),
        mean_variance_nt2: mean(|q| q.variance_nt2),
        mean_ptp_avg_nt: mean(|q| q.ptp_avg_nt),
        mean_variance_avg_nt2: mean(|q| q.variance_avg_nt2),
        per_spin,
    }
}

/// Runs all three strategies over `spins`. A spin that cannot be calibrated alone fails the lot,
/// with the spin's index in the error.
pub fn compare_strategies(
    spins: &[Vec<Sample>],
    options: &CalibOptions,
) -> Result<Vec<StrategyResult>, (usize, CalibError)> {
    let own: Vec<Correction> = spins
        .iter()
        .enumerate()
        .map(|(i, s)| {
            calibrate(s, options)
                .map(|r| r.correction)
                .map_err(|e| (i, e))
        })
        .collect::<Result<_, _>>()?;
    let w = options.window_s;
    let alone: Vec<Quality> = spins
        .iter()
        .zip(&own)
        .map(|(s, c)| quality_with(s, c, w))
        .collect();
    let best = alone
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.ptp_nt.total_cmp(&b.1.ptp_nt))
        .map_or(0, |(i, _)| i);
    let with_best: Vec<Quality> = spins
        .iter()
        .map(|s| quality_with(s, &own[best], w))
        .collect();
    let united_samples = unite(spins);
    let united = calibrate(&united_samples, options)
        .map_err(|e| (spins.len(), e))?
        .correction;
    let with_united: Vec<Quality> = spins.iter().map(|s| quality_with(s, &united, w)).collect();
    Ok(vec![
        summarise(Strategy::EachAlone, alone),
        summarise(Strategy::BestSpin, with_best),
        summarise(Strategy::United, with_united),
    ])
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
