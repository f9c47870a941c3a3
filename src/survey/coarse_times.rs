//! A survey's time stamps coarser than its sampler (a logger stamping whole seconds at 50 Hz:
//! fifty rows share each stamp). A walk is placed along its strips by time, so such stamps
//! put fifty samples on one spot and leave a metre empty after it: a map of the wrong place
//! and amplitude that looks like any other.
//!
//! They are judged the way `calibrate` judges them ([`crate::calib::coarse_stamps`]): coarse
//! when at least [`COARSE_ZERO_SHARE`] of the steps are zero; then re-stamped evenly when the
//! sampler was steady. A survey is often too short for that judge's test (sixteen parts of
//! twenty ticks each: over five minutes of whole-second stamps), so a steady count of samples
//! per tick is taken as well: every stamp but the first and last (the recording starts and ends
//! mid-tick) shared by the same count of rows, within one, and every positive step one tick.
//! Anything else cannot be placed by its stamps and is refused, as are stamps all equal.

use crate::calib::coarse_stamps::{COARSE_ZERO_SHARE, SteadyCoarse, steady_coarse_stamps};
use crate::sample::Sample;

/// What a survey's stamps are.
#[derive(Clone, Debug, PartialEq)]
pub enum Stamps {
    /// Fine enough to place samples by (few steps zero).
    Fine,
    /// Coarse stamps of a steady sampler: to be re-stamped at its spacing.
    Steady(SteadyCoarse),
    /// Every row has the same stamp.
    AllEqual { t_s: f64 },
    /// Coarse, and the samples per stamp are not steady (or the stamps step back or jump).
    Uneven { steps: usize, zero_steps: usize },
}

/// The share by which the count of rows under one stamp may differ from the typical count
/// (beyond the one row a tick's phase can move): a sampler's crystal is steady to far less.
const COUNT_TOLERANCE: f64 = 0.02;

/// Judges the stamps of `samples` (in their order).
pub fn judge_stamps(samples: &[Sample]) -> Stamps {
    let steps = samples.len().saturating_sub(1);
    if steps == 0 {
        return Stamps::Fine;
    }
    let t0 = samples[0].t;
    if samples.iter().all(|s| s.t == t0) {
        return Stamps::AllEqual { t_s: t0 };
    }
    let zero_steps = samples.windows(2).filter(|w| w[1].t == w[0].t).count();
    if (zero_steps as f64) < COARSE_ZERO_SHARE * steps as f64 {
        return Stamps::Fine;
    }
    if let Some(c) = steady_coarse_stamps(samples) {
        return Stamps::Steady(c);
    }
    match steady_count_per_tick(samples, steps, zero_steps) {
        Some(c) => Stamps::Steady(c),
        None => Stamps::Uneven { steps, zero_steps },
    }
}

/// The spacing of a sampler whose every whole tick holds the same count of rows, from the
/// first whole tick's first row to the last tick's first row (both rows that began a tick).
fn steady_count_per_tick(
    samples: &[Sample],
    steps: usize,
    zero_steps: usize,
) -> Option<SteadyCoarse> {
    // The index of each row that starts a new stamp (the first row starts one too).
    let mut starts = vec![0usize];
    let mut positive = Vec::new();
    for (i, w) in samples.windows(2).enumerate() {
        let step = w[1].t - w[0].t;
        if !step.is_finite() || step < 0.0 {
            return None;
        }
        if step > 0.0 {
            starts.push(i + 1);
            positive.push(step);
        }
    }
    // At least two whole ticks between the partial ones at either end.
    if starts.len() < 4 {
        return None;
    }
    positive.sort_by(f64::total_cmp);
    let tick_s = positive[positive.len() / 2];
    if positive
        .iter()
        .any(|&s| s > 1.5 * tick_s || s < 0.5 * tick_s)
    {
        return None;
    }
    let counts: Vec<usize> = starts.windows(2).skip(1).map(|w| w[1] - w[0]).collect();
    let mut sorted = counts.clone();
    sorted.sort_unstable();
    let typical = sorted[sorted.len() / 2] as f64;
    let allowed = 1.0 + COUNT_TOLERANCE * typical;
    if counts.iter().any(|&c| (c as f64 - typical).abs() > allowed) {
        return None;
    }
    let (first, last) = (starts[1], starts[starts.len() - 1]);
    let spacing_s = (samples[last].t - samples[first].t) / (last - first) as f64;
    if !(spacing_s.is_finite() && spacing_s > 0.0) {
        return None;
    }
    Some(SteadyCoarse {
        t0_s: samples[first].t - first as f64 * spacing_s,
        spacing_s,
        tick_s,
        steps,
        zero_steps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stamped(n: usize, rate_hz: f64, tick_s: f64, t_start_s: f64) -> Vec<Sample> {
        (0..n)
            .map(|i| {
                let t = t_start_s + i as f64 / rate_hz;
                Sample::new((t / tick_s + 1e-9).floor() * tick_s, [0.0; 3])
            })
            .collect()
    }

    #[test]
    fn whole_seconds_of_a_short_50_hz_walk_give_its_spacing() {
        let s = stamped(4700, 50.0, 1.0, 0.37);
        let Stamps::Steady(c) = judge_stamps(&s) else {
            panic!("{:?}", judge_stamps(&s));
        };
        assert!((c.spacing_s - 0.02).abs() < 1e-6, "{}", c.spacing_s);
        // Each re-stamped time is within a spacing of the true one.
        for (i, x) in c.restamp(&s).iter().enumerate() {
            let truth = 0.37 + i as f64 / 50.0;
            assert!((x.t - truth).abs() < 0.021, "{i}: {} vs {truth}", x.t);
        }
    }

    #[test]
    fn equal_uneven_and_fine_stamps_are_told_apart() {
        let zeros: Vec<Sample> = (0..100).map(|_| Sample::new(0.0, [0.0; 3])).collect();
        assert_eq!(judge_stamps(&zeros), Stamps::AllEqual { t_s: 0.0 });
        let fine: Vec<Sample> = (0..100)
            .map(|i| Sample::new(i as f64 * 0.02, [0.0; 3]))
            .collect();
        assert_eq!(judge_stamps(&fine), Stamps::Fine);
        // 50 rows a second, then 30: no one spacing.
        let mut s = stamped(1000, 50.0, 1.0, 0.0);
        let t = s.last().map_or(0.0, |x| x.t) + 1.0;
        s.extend(
            stamped(600, 30.0, 1.0, 0.0)
                .into_iter()
                .map(|x| Sample::new(t + x.t, x.raw)),
        );
        assert!(
            matches!(judge_stamps(&s), Stamps::Uneven { .. }),
            "{:?}",
            judge_stamps(&s)
        );
    }
}
