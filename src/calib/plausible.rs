//! The calibration's screening of readings ([`super::screen`]: non-finite, saturated, a glitch)
//! for the commands that judge readings without fitting them (`evaluate`, `apply`): one test,
//! so a reading `calibrate` throws out is never rated or written as if it were good.

use super::passes::Thin;
use super::report::LeftOutReason;
use super::screen::{PLAUSIBILITY_POINTS, Plausibility};
use crate::sample::Sample;

/// The test a fit screens its readings with, taken from the same thinned readings.
pub struct ReadingCheck(Plausibility);

impl ReadingCheck {
    /// The test of `samples` (the sensor's full-scale range when known, nT).
    pub fn of(samples: &[Sample], range_nt: Option<f64>) -> ReadingCheck {
        let mut picks = CheckPicks::new(samples.len());
        samples.iter().for_each(|s| picks.push(s));
        picks.finish(range_nt)
    }

    /// Why a reading is left out, or None when it is usable.
    pub fn verdict(&self, s: &Sample) -> Option<LeftOutReason> {
        self.0.verdict(s)
    }
}

/// The readings a [`ReadingCheck`] is taken from, fed in order (a streamed file): the same
/// thinned set [`ReadingCheck::of`] takes of the whole.
pub struct CheckPicks {
    thin: Thin,
    seen: usize,
    picks: Vec<[f64; 3]>,
}

impl CheckPicks {
    /// For `n` readings.
    pub fn new(n: usize) -> CheckPicks {
        CheckPicks {
            thin: Thin::new(n, PLAUSIBILITY_POINTS),
            seen: 0,
            picks: Vec::new(),
        }
    }

    pub fn push(&mut self, s: &Sample) {
        if self.thin.contains(self.seen) && s.is_finite() {
            self.picks.push(s.raw);
        }
        self.seen += 1;
    }

    pub fn finish(self, range_nt: Option<f64>) -> ReadingCheck {
        ReadingCheck(Plausibility::of_picks(self.picks, range_nt))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sentinel_and_a_saturated_reading_are_told_apart_from_a_spin() {
        let mut s: Vec<Sample> = (0..200)
            .map(|i| {
                let a = i as f64 * 0.1;
                Sample::new(i as f64, [45_000.0 * a.cos(), 45_000.0 * a.sin(), 100.0])
            })
            .collect();
        s[10].raw[0] = 1e300;
        s[20].raw[1] = 99_999.0;
        let check = ReadingCheck::of(&s, Some(99_000.0));
        let verdicts: Vec<_> = s
            .iter()
            .enumerate()
            .filter_map(|(i, r)| check.verdict(r).map(|v| (i, v)))
            .collect();
        assert_eq!(
            verdicts,
            vec![
                (10, LeftOutReason::Saturated),
                (20, LeftOutReason::Saturated)
            ]
        );
        let check = ReadingCheck::of(&s, None);
        assert_eq!(check.verdict(&s[10]), Some(LeftOutReason::Glitch));
        assert_eq!(check.verdict(&s[0]), None);
    }
}
