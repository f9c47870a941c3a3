//! Thinning a long recording for the figures that do not need every sample (medians, the
//! refinement's points, coverage, histogram edges).
//!
//! A thinned set is taken in runs of consecutive samples rather than one sample every few: a
//! run shares cache lines and memory pages, so a thinned pass costs a fraction of a full one,
//! where single samples a stride apart each cost a cache miss (and, under a hypervisor, often a
//! page walk). A run of 64 samples is a few tens of milliseconds of a spin: the runs, spread
//! evenly over the recording, sample its orientations as evenly as single samples would.

use std::ops::Range;

/// Consecutive samples per run.
pub const RUN: usize = 64;

/// Runs of consecutive indices, spread evenly over `0..n`, that hold about `max` indices (at
/// most `max` plus one run); the whole of `0..n` when `n ≤ max`.
pub fn runs(n: usize, max: usize) -> impl Iterator<Item = Range<usize>> + Clone {
    let stride = n.div_ceil(max.max(1)).max(1);
    let (period, len) = if stride == 1 {
        (n.max(1), n)
    } else {
        (stride * RUN, RUN)
    };
    (0..n).step_by(period).map(move |a| a..(a + len).min(n))
}

/// The indices of [`runs`], in order.
pub fn thinned(n: usize, max: usize) -> impl Iterator<Item = usize> + Clone {
    runs(n, max).flatten()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_recordings_are_kept_whole() {
        assert_eq!(
            thinned(10, 100).collect::<Vec<_>>(),
            (0..10).collect::<Vec<_>>()
        );
        assert_eq!(thinned(100, 100).count(), 100);
        assert_eq!(thinned(0, 100).count(), 0);
    }

    #[test]
    fn long_recordings_keep_about_max_in_runs_spread_to_the_end() {
        for (n, max) in [
            (2_000_000, 200_000),
            (250_000, 200_000),
            (1_000_003, 50_000),
        ] {
            let idx: Vec<usize> = thinned(n, max).collect();
            assert!(idx.len() <= max + RUN, "{n} {max}: {}", idx.len());
            assert!(idx.len() * 3 >= max, "{n} {max}: {}", idx.len());
            assert!(idx.windows(2).all(|w| w[0] < w[1]));
            assert!(
                *idx.last().unwrap() >= n - n / 10,
                "{n}: ends at {:?}",
                idx.last()
            );
            assert!(runs(n, max).all(|r| r.len() <= RUN && r.end <= n));
        }
    }
}
