//! Stamps coarser than the sampler: a steady converter stamped by a coarser clock (millisecond
//! stamps on a 3 kHz sampler: each stamp shared by three rows, most steps zero).
//!
//! Such stamps cannot give a turn rate sample by sample, but they still give the sampler's
//! rate: over the recording, `n` samples took the time from the first stamp to the last. When
//! the stamps only go forward, every positive step is one tick of the clock, and the count of
//! samples per tick is steady along the recording (each sixteenth of it runs at the whole's
//! rate, to within what one tick at either end can hide), each sample's spacing is the
//! elapsed time over the samples (the tick times the share of positive steps), and the samples
//! are re-stamped evenly at it before anything else. Where the rate is not steady (a sampler
//! that drops or bunches samples, a stamp that jumps by several ticks, a step back), that
//! would be a guess: the stamps are left as they are, and what uses them judges them.

use super::passes::SamplePasses;
use crate::sample::Sample;

/// A share of zero steps from which the stamps count as coarse: 5 % (a 1 ms clock on a sampler
/// above ~1,050 Hz). Below it the stamps are fine enough to be used with the few repeats left
/// out, as over gaps.
pub const COARSE_ZERO_SHARE: f64 = 0.05;

/// Parts of the recording whose rates are compared with the whole's.
const PARTS: usize = 16;

/// Each part's rate may differ from the whole's by this share, beyond the two ticks its ends
/// can hide (a crystal's drift is parts per million; a sampler that drops samples is off by
/// far more).
const RATE_TOLERANCE: f64 = 0.01;

/// Coarse stamps of a steady sampler, and the spacing its rate gives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SteadyCoarse {
    /// The first stamp, s.
    pub t0_s: f64,
    /// Each sample's spacing, s: the elapsed time over the samples' steps.
    pub spacing_s: f64,
    /// The clock's tick: the typical positive step, s.
    pub tick_s: f64,
    /// Steps between rows, and those of them zero.
    pub steps: usize,
    pub zero_steps: usize,
}

impl SteadyCoarse {
    /// The samples re-stamped evenly at the rate's spacing from the first stamp.
    pub fn restamp(&self, samples: &[Sample]) -> Vec<Sample> {
        samples
            .iter()
            .enumerate()
            .map(|(i, s)| Sample::new(self.time_of(i), s.raw))
            .collect()
    }

    /// The time of sample `i` (0-based over the recording).
    pub fn time_of(&self, i: usize) -> f64 {
        self.t0_s + i as f64 * self.spacing_s
    }

    /// The report's note.
    pub fn note(&self) -> String {
        format!(
            "the time stamps are coarse ({} of {} steps are zero, the rest one tick of {}): each sample's spacing was taken from the rate, {} samples over {:.3} s ({:.1} Hz, {:.3} ms apart), not from the stamps",
            self.zero_steps,
            self.steps,
            seconds_text(self.tick_s),
            self.steps + 1,
            self.spacing_s * self.steps as f64,
            1.0 / self.spacing_s,
            self.spacing_s * 1e3
        )
    }
}

/// A tick in words: "1 ms", "10 ms", "1 s".
fn seconds_text(s: f64) -> String {
    if s < 1.0 {
        format!("{} ms", trimmed(s * 1e3))
    } else {
        format!("{} s", trimmed(s))
    }
}

fn trimmed(v: f64) -> String {
    let t = format!("{v:.3}");
    t.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// Judges `n` times fed in order ([`CoarseJudge::push`]), as a slice or a stream.
#[derive(Clone, Debug)]
pub struct CoarseJudge {
    n: usize,
    seen: usize,
    t0: f64,
    last: f64,
    sound: bool,
    zero_steps: usize,
    /// Positive steps, for the tick (kept up to a bound: the median of the first ones).
    positive: Vec<f64>,
    largest_step_s: f64,
    /// (first index, first time, last time) of each part.
    parts: Vec<(usize, f64, f64)>,
}

/// Positive steps kept to take the tick from.
const TICK_STEPS: usize = 4096;

impl CoarseJudge {
    pub fn new(n: usize) -> CoarseJudge {
        CoarseJudge {
            n,
            seen: 0,
            t0: f64::NAN,
            last: f64::NAN,
            sound: true,
            zero_steps: 0,
            positive: Vec::new(),
            largest_step_s: 0.0,
            parts: Vec::with_capacity(PARTS),
        }
    }

    pub fn push(&mut self, t: f64) {
        let i = self.seen;
        self.seen += 1;
        if !self.sound {
            return;
        }
        if !t.is_finite() {
            self.sound = false;
            return;
        }
        if i == 0 {
            self.t0 = t;
        } else {
            let step = t - self.last;
            if step < 0.0 {
                self.sound = false;
                return;
            }
            if step == 0.0 {
                self.zero_steps += 1;
            } else {
                if self.positive.len() < TICK_STEPS {
                    self.positive.push(step);
                }
                self.largest_step_s = self.largest_step_s.max(step);
            }
        }
        self.last = t;
        let part = i * PARTS / self.n.max(1);
        if part >= self.parts.len() {
            self.parts.push((i, t, t));
        } else if let Some(p) = self.parts.last_mut() {
            p.2 = t;
        }
    }

    /// Coarse stamps of a steady sampler, or `None` (stamps fine enough, or a rate that is not
    /// steady, or times that step back or are not numbers).
    pub fn finish(self) -> Option<SteadyCoarse> {
        let steps = self.seen.checked_sub(1)?;
        if !self.sound || self.seen != self.n || steps < 2 * PARTS {
            return None;
        }
        if (self.zero_steps as f64) < COARSE_ZERO_SHARE * steps as f64 {
            return None;
        }
        let mut positive = self.positive;
        positive.sort_by(f64::total_cmp);
        let tick_s = *positive.get(positive.len() / 2)?;
        // A step of two ticks or more is samples lost or a pause: the count is no clock there.
        if self.largest_step_s > 1.5 * tick_s {
            return None;
        }
        let elapsed_s = self.last - self.t0;
        // The times were checked finite as they came.
        if elapsed_s <= 0.0 {
            return None;
        }
        let spacing_s = elapsed_s / steps as f64;
        // Each part's rate, its ends known to a tick each, against the whole's.
        let bounds: Vec<usize> = self
            .parts
            .iter()
            .map(|p| p.0)
            .chain(std::iter::once(self.n))
            .collect();
        for (k, &(first, t_first, t_last)) in self.parts.iter().enumerate() {
            let count = bounds[k + 1] - first;
            let span_s = t_last - t_first;
            if count < 2 || span_s < 20.0 * tick_s {
                return None;
            }
            let rate_ratio = (count - 1) as f64 * spacing_s / span_s;
            if (rate_ratio - 1.0).abs() > 2.0 * tick_s / span_s + RATE_TOLERANCE {
                return None;
            }
        }
        Some(SteadyCoarse {
            t0_s: self.t0,
            spacing_s,
            tick_s,
            steps,
            zero_steps: self.zero_steps,
        })
    }
}

/// [`CoarseJudge`] of a slice's times.
pub fn steady_coarse_stamps(samples: &[Sample]) -> Option<SteadyCoarse> {
    let mut j = CoarseJudge::new(samples.len());
    samples.iter().for_each(|s| j.push(s.t));
    j.finish()
}

/// A recording's passes re-stamped evenly at a [`SteadyCoarse`] spacing (the streamed fit's
/// counterpart of [`SteadyCoarse::restamp`]: the same times, sample for sample).
pub struct Restamped<'a> {
    pub inner: &'a mut dyn SamplePasses,
    pub coarse: SteadyCoarse,
}

impl SamplePasses for Restamped<'_> {
    fn len(&self) -> usize {
        self.inner.len()
    }

    fn pass(&mut self, f: &mut dyn FnMut(&[Sample])) {
        let c = self.coarse;
        let mut next = 0usize;
        let mut block_out = Vec::new();
        self.inner.pass(&mut |block| {
            block_out.clear();
            block_out.extend(
                block
                    .iter()
                    .enumerate()
                    .map(|(k, s)| Sample::new(c.time_of(next + k), s.raw)),
            );
            next += block.len();
            f(&block_out);
        });
    }
}

/// [`CoarseJudge`] of a recording's passes (one pass over its times).
pub fn steady_coarse_in_passes(src: &mut dyn SamplePasses) -> Option<SteadyCoarse> {
    let mut j = CoarseJudge::new(src.len());
    src.pass(&mut |block| block.iter().for_each(|s| j.push(s.t)));
    j.finish()
}

/// Says in `report` that the samples were re-stamped (when they were), and that a smear undone
/// took its turn rates at the rate's spacing.
pub(super) fn say_restamped(report: &mut super::CalibReport, coarse: Option<&SteadyCoarse>) {
    let Some(c) = coarse else {
        return;
    };
    report.warnings.push(c.note());
    if report.turn_rates != super::TurnRatesFrom::NotUsed {
        report.turn_rates = super::TurnRatesFrom::Rate;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stamped(n: usize, rate_hz: f64, tick_s: f64) -> Vec<Sample> {
        (0..n)
            .map(|i| {
                let t = i as f64 / rate_hz;
                Sample::new((t / tick_s + 1e-9).floor() * tick_s, [i as f64, 0.0, 0.0])
            })
            .collect()
    }

    #[test]
    fn millisecond_stamps_on_a_3_khz_sampler_give_its_spacing() {
        let s = stamped(30_000, 3000.0, 1e-3);
        let c = steady_coarse_stamps(&s).expect("coarse and steady");
        assert!((c.spacing_s * 3000.0 - 1.0).abs() < 1e-3, "{}", c.spacing_s);
        assert!((c.tick_s - 1e-3).abs() < 1e-9);
        assert_eq!(c.steps, 29_999);
        assert!(c.zero_steps > 19_000, "{}", c.zero_steps);
        let r = c.restamp(&s);
        assert_eq!(r[0].t, 0.0);
        assert!((r[3000].t - 1.0).abs() < 1e-3, "{}", r[3000].t);
        assert!(c.note().contains("taken from the rate"), "{}", c.note());
        assert!(c.note().contains("1 ms"), "{}", c.note());
    }

    #[test]
    fn fine_stamps_are_left_alone() {
        let s: Vec<Sample> = (0..10_000)
            .map(|i| Sample::new(i as f64 / 3000.0, [0.0; 3]))
            .collect();
        assert_eq!(steady_coarse_stamps(&s), None);
        // Millisecond stamps on a 500 Hz sampler: never zero.
        assert_eq!(steady_coarse_stamps(&stamped(10_000, 500.0, 1e-3)), None);
    }

    /// A sampler that ran at 3 kHz for half the file and 2 kHz for the rest: no one spacing.
    #[test]
    fn an_irregular_rate_is_no_clock() {
        let mut s = stamped(15_000, 3000.0, 1e-3);
        let t_half = s.last().unwrap().t;
        s.extend(
            stamped(10_000, 2000.0, 1e-3)
                .into_iter()
                .map(|x| Sample::new(t_half + 1e-3 + x.t, x.raw)),
        );
        assert_eq!(steady_coarse_stamps(&s), None);
    }

    /// Samples lost (a stamp jumping by 20 ticks) or a step back: not sound.
    #[test]
    fn a_jump_or_a_step_back_is_no_clock() {
        let mut s = stamped(30_000, 3000.0, 1e-3);
        for x in &mut s[10_000..] {
            x.t += 0.02;
        }
        assert_eq!(steady_coarse_stamps(&s), None);
        let mut s = stamped(30_000, 3000.0, 1e-3);
        s.swap(5000, 5010);
        assert_eq!(steady_coarse_stamps(&s), None);
    }
}
