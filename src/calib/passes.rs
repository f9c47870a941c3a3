//! Passes over a recording that is not held: the samples handed over in order, as often as a
//! stage asks, with what a stage needs of a sample's neighbours (the dynamics' derivative
//! windows) kept in a short sliding window.
//!
//! The source is anything that can be read again from its start: a spool of a streamed file
//! (the CLI's), or a slice. [`super::pipeline_passes`] fits a calibration over one.

use super::dynamics::{RESTART, each_derivative, turn_rate_rad_s};
use crate::sample::Sample;

/// A recording that can be read from its start again and again.
pub trait SamplePasses {
    /// Samples in the recording.
    fn len(&self) -> usize;

    /// Whether there are none.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Hands every sample to `f`, in order, a block at a time. A source that cannot give them
    /// all (a read failing) keeps the reason for its caller and gives what it could.
    fn pass(&mut self, f: &mut dyn FnMut(&[Sample]));
}

/// The samples of a slice, as passes (for the tests holding the passes to the whole fit).
pub struct SlicePasses<'a>(pub &'a [Sample]);

impl SamplePasses for SlicePasses<'_> {
    fn len(&self) -> usize {
        self.0.len()
    }

    fn pass(&mut self, f: &mut dyn FnMut(&[Sample])) {
        for block in self.0.chunks(1 << 16) {
            f(block);
        }
    }
}

/// Membership in `thin::runs(n, max)` by index, without listing the runs.
#[derive(Clone, Copy, Debug)]
pub(super) struct Thin {
    n: usize,
    period: usize,
    len: usize,
}

impl Thin {
    pub(super) fn new(n: usize, max: usize) -> Thin {
        let stride = n.div_ceil(max.max(1)).max(1);
        let (period, len) = if stride == 1 {
            (n.max(1), n)
        } else {
            (stride * super::thin::RUN, super::thin::RUN)
        };
        Thin { n, period, len }
    }

    /// Whether index `i` is in a run.
    #[inline]
    pub(super) fn contains(&self, i: usize) -> bool {
        i < self.n && i % self.period < self.len
    }

    /// The run index `i` is in (meaningful when it is in one).
    #[inline]
    pub(super) fn run_of(&self, i: usize) -> usize {
        i / self.period
    }
}

/// What the derivative window says of one sample (as [`super::dynamics::spin_dynamics`]).
#[derive(Clone, Copy, Debug)]
pub(super) struct Dyn {
    /// The window was whole and free of gaps.
    pub(super) known: bool,
    /// ḧ, nT/s² (zero where unknown).
    pub(super) second: [f64; 3],
    /// Turn rate about the centre, rad/s (NaN where unknown).
    pub(super) rate_rad_s: f64,
}

/// The derivative window's settings.
#[derive(Clone, Copy, Debug)]
pub(super) struct DynSetup {
    pub(super) dt_s: f64,
    pub(super) half: usize,
    pub(super) check_gaps: bool,
    pub(super) centre_nt: [f64; 3],
}

/// Samples per stretch the sliding window is computed over: a multiple of the sliding sums'
/// restart, so that each stretch starts at a restart and gives the serial digits.
const STRETCH: usize = RESTART * 128;

/// The callback of a pass with dynamics: sample `j` of the stage, the stretch it sits in (its
/// neighbours, for the filter's lead), its place there, and its window's figures.
pub(super) type DynFn<'a> = dyn FnMut(usize, &[Sample], usize, Option<&Dyn>) + 'a;

/// Feeds samples in order and calls back for each with its dynamics, a stretch at a time: the
/// stretches start where `spin_dynamics`'s cores start theirs (restart points of the sliding
/// sums), so every figure is the digits of the pass over the whole. Holds one stretch and the
/// window either side.
pub(super) struct DynFeeder {
    setup: DynSetup,
    buf: Vec<Sample>,
    /// Index of `buf[0]` among the samples fed.
    buf_start: usize,
    /// Where the next stretch starts.
    next: usize,
    fed: usize,
    found: Vec<Option<([f64; 3], [f64; 3])>>,
}

impl DynFeeder {
    pub(super) fn new(setup: DynSetup) -> DynFeeder {
        DynFeeder {
            setup,
            buf: Vec::with_capacity(STRETCH + 2 * setup.half + 2),
            buf_start: 0,
            next: 0,
            fed: 0,
            found: Vec::with_capacity(STRETCH + setup.half),
        }
    }

    fn stretch_end(&self) -> usize {
        if self.next == 0 {
            self.setup.half + STRETCH
        } else {
            self.next + STRETCH
        }
    }

    pub(super) fn push(&mut self, s: Sample, f: &mut DynFn) {
        self.buf.push(s);
        self.fed += 1;
        let end = self.stretch_end();
        if self.fed >= end + self.setup.half {
            self.stretch(end, f);
        }
    }

    /// The samples fed since the last whole stretch.
    pub(super) fn finish(&mut self, f: &mut DynFn) {
        while self.next < self.fed {
            let end = self.stretch_end().min(self.fed);
            self.stretch(end, f);
        }
    }

    /// Computes and hands over the samples `next..end`.
    fn stretch(&mut self, end: usize, f: &mut DynFn) {
        let half = self.setup.half;
        let a = self.next;
        let from = a.saturating_sub(half);
        let to = (end + half).min(self.fed);
        let slice = &self.buf[from - self.buf_start..to - self.buf_start];
        self.found.clear();
        self.found.resize(end - a, None);
        let found = &mut self.found;
        each_derivative(
            slice,
            self.setup.dt_s,
            half,
            self.setup.check_gaps,
            a - from..end - from,
            |i, d1, d2| found[i + from - a] = Some((d1, d2)),
        );
        for (k, got) in self.found.iter().enumerate() {
            let local = a + k - from;
            let d = match got {
                Some((d1, d2)) => Dyn {
                    known: true,
                    second: *d2,
                    rate_rad_s: turn_rate_rad_s(slice[local].raw, *d1, self.setup.centre_nt),
                },
                None => Dyn {
                    known: false,
                    second: [0.0; 3],
                    rate_rad_s: f64::NAN,
                },
            };
            f(a + k, slice, local, Some(&d));
        }
        self.next = end;
        let keep_from = end.saturating_sub(half).max(self.buf_start);
        self.buf.drain(..keep_from - self.buf_start);
        self.buf_start = keep_from;
    }
}

/// Values a rank is selected among in the last pass, at most: below this the values of the
/// rank's bin are kept and sorted.
const SELECT_CAP: usize = 1 << 16;

/// The bits of a finite f64 as a key ordered as the numbers are.
#[inline]
fn ordered_key(v: f64) -> u64 {
    let b = v.to_bits();
    if b >> 63 == 1 { !b } else { b | 1 << 63 }
}

/// One rank of the finite values, found exactly over passes: each pass narrows it to the
/// values sharing 16 more leading bits of the key, until few enough are left to keep.
#[derive(Clone, Debug)]
struct RankSearch {
    rank: usize,
    /// Leading bits fixed so far.
    fixed: u32,
    prefix: u64,
    /// Values below the prefix's bin.
    below: usize,
    counts: Vec<usize>,
    kept: Option<Vec<f64>>,
    found: Option<f64>,
}

impl RankSearch {
    fn new(rank: usize) -> RankSearch {
        RankSearch {
            rank,
            fixed: 0,
            prefix: 0,
            below: 0,
            counts: vec![0; 1 << 16],
            kept: None,
            found: None,
        }
    }

    #[inline]
    fn matches(&self, key: u64) -> bool {
        self.fixed == 0 || key >> (64 - self.fixed) == self.prefix
    }

    #[inline]
    fn push(&mut self, v: f64) {
        if self.found.is_some() {
            return;
        }
        let key = ordered_key(v);
        if !self.matches(key) {
            return;
        }
        match &mut self.kept {
            Some(kept) => kept.push(v),
            None => self.counts[((key << self.fixed) >> 48) as usize] += 1,
        }
    }

    /// After a pass: the rank's value, or None while another pass is needed.
    fn conclude(&mut self) -> Option<f64> {
        if let Some(v) = self.found {
            return Some(v);
        }
        if let Some(mut kept) = self.kept.take() {
            kept.sort_unstable_by(f64::total_cmp);
            let v = kept
                .get(self.rank - self.below)
                .copied()
                .unwrap_or(f64::NAN);
            self.found = Some(v);
            return self.found;
        }
        let mut below = self.below;
        let Some((bin, &count)) = self.counts.iter().enumerate().find(|(_, c)| {
            if below + **c > self.rank {
                true
            } else {
                below += **c;
                false
            }
        }) else {
            self.found = Some(f64::NAN);
            return self.found;
        };
        self.below = below;
        self.prefix = (self.prefix << 16) | bin as u64;
        self.fixed += 16;
        self.counts.iter_mut().for_each(|c| *c = 0);
        if self.fixed == 64 {
            // Every value of the bin is the same number.
            let key = self.prefix;
            let bits = if key >> 63 == 1 {
                key & !(1 << 63)
            } else {
                !key
            };
            self.found = Some(f64::from_bits(bits));
        } else if count <= SELECT_CAP {
            self.kept = Some(Vec::with_capacity(count));
        }
        self.found
    }
}

/// The median of the finite values fed, as `numeric::robust::median` takes it of them all,
/// found over passes in bounded memory: the first pass counts them, each further pass narrows
/// the middle rank(s) by 16 bits (usually two or three passes in all).
#[derive(Clone, Debug, Default)]
pub(super) struct MedianByPasses {
    n: usize,
    first: bool,
    /// Rank n/2 only, even for an even count.
    upper_only: bool,
    searches: Vec<RankSearch>,
    first_counts: Vec<usize>,
}

impl MedianByPasses {
    pub(super) fn new() -> MedianByPasses {
        MedianByPasses {
            n: 0,
            first: true,
            upper_only: false,
            searches: Vec::new(),
            first_counts: vec![0; 1 << 16],
        }
    }

    /// The value of rank n/2 alone (the upper middle of an even count), as
    /// `select_nth_unstable(n / 2)` picks it.
    pub(super) fn upper_middle() -> MedianByPasses {
        MedianByPasses {
            upper_only: true,
            ..MedianByPasses::new()
        }
    }

    #[inline]
    pub(super) fn push(&mut self, v: f64) {
        if !v.is_finite() {
            return;
        }
        if self.first {
            self.n += 1;
            self.first_counts[(ordered_key(v) >> 48) as usize] += 1;
        } else {
            self.searches.iter_mut().for_each(|s| s.push(v));
        }
    }

    /// After a pass: the median, or None while another pass is needed.
    pub(super) fn conclude(&mut self) -> Option<f64> {
        if self.first {
            self.first = false;
            if self.n == 0 {
                return Some(f64::NAN);
            }
            let mid = self.n / 2;
            let ranks = if self.n % 2 == 1 || self.upper_only {
                vec![mid]
            } else {
                vec![mid - 1, mid]
            };
            let counts = std::mem::take(&mut self.first_counts);
            self.searches = ranks
                .into_iter()
                .map(|r| {
                    let mut s = RankSearch::new(r);
                    s.counts.clone_from(&counts);
                    s
                })
                .collect();
        }
        let found: Vec<Option<f64>> = self.searches.iter_mut().map(|s| s.conclude()).collect();
        match found.as_slice() {
            [Some(v)] => Some(*v),
            [Some(lower), Some(upper)] => Some(0.5 * (lower + upper)),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numeric::robust::median;

    #[test]
    fn the_median_over_passes_is_the_median_of_all() {
        let sets: Vec<Vec<f64>> = vec![
            vec![],
            vec![3.0],
            vec![2.0, -1.0],
            (0..100_001)
                .map(|i| ((i * 7919) % 1013) as f64 * 0.01)
                .collect(),
            // Most values in one narrow bin, and some equal: more than one narrowing.
            (0..300_000)
                .map(|i| 1.0 + 1e-12 * ((i * 31) % 977) as f64)
                .chain([f64::NAN, -4.0, 1e9])
                .collect(),
            vec![5.0; 200_000],
        ];
        for v in sets {
            let want = median(&v);
            let mut m = MedianByPasses::new();
            let mut passes = 0;
            let got = loop {
                v.iter().for_each(|&x| m.push(x));
                passes += 1;
                if let Some(x) = m.conclude() {
                    break x;
                }
                assert!(passes < 6);
            };
            assert_eq!(got.to_bits(), want.to_bits(), "{} values", v.len());
        }
    }

    #[test]
    fn thin_membership_is_the_runs() {
        for (n, max) in [(0, 10), (10, 100), (1_000_003, 50_000), (250_000, 200_000)] {
            let t = Thin::new(n, max);
            let want: Vec<usize> = super::super::thin::thinned(n, max).collect();
            let got: Vec<usize> = (0..n + 5).filter(|&i| t.contains(i)).collect();
            assert_eq!(got, want, "{n} {max}");
        }
    }

    #[test]
    fn dynamics_fed_in_order_are_the_digits_of_the_whole() {
        let fs = 1000.0;
        let s = super::super::dynamics::wandering_spin_with_gap(40_011, fs, 17_000);
        let centre = [10.0, -20.0, 5.0];
        for (n, half, check) in [
            (40_011, 3, true),
            (40_011, 16, false),
            (20, 3, true),
            (5, 3, true),
        ] {
            let whole =
                super::super::dynamics::spin_dynamics(&s[..n], 1.0 / fs, half, check, centre);
            let mut feeder = DynFeeder::new(DynSetup {
                dt_s: 1.0 / fs,
                half,
                check_gaps: check,
                centre_nt: centre,
            });
            let mut next = 0;
            let mut f = |j: usize, slice: &[Sample], local: usize, d: Option<&Dyn>| {
                let d = d.unwrap();
                assert_eq!(j, next);
                assert_eq!(slice[local], s[j]);
                assert_eq!(d.known, whole.known[j], "{half} {j}");
                assert_eq!(d.second, whole.second[j], "{half} {j}");
                assert_eq!(d.rate_rad_s.to_bits(), whole.rate_rad_s[j].to_bits());
                next += 1;
            };
            for x in &s[..n] {
                feeder.push(*x, &mut f);
            }
            feeder.finish(&mut f);
            assert_eq!(next, n);
        }
    }
}
