//! A survey's times checked before anything is positioned by them.
//!
//! Positions along a strip come from time (y = (t − t_start) × pace), so one row stamped 1e15 s
//! would stretch a strip to 1e15 m and the grid (and the destagger's resampling) with it. The
//! rule: time is finite and non-decreasing within one typical step. A row that leaves the track
//! and comes back within a few rows (a wild stamp) is left out; a step that the rows after it
//! keep (a pause in recording, a clock reset, two recordings joined) splits the recording: the
//! times from there on are shifted so the walk goes on one typical step later, so the gap is
//! never walked. Both are returned with the sample index, for the caller to name by line.

/// Rows looked ahead to tell a wild stamp (the track comes back) from a break (it does not).
const LOOK_AHEAD: usize = 8;

/// Typical steps a forward step may be before it is a jump.
pub const JUMP_STEPS: f64 = 100.0;

/// A forward step shorter than this is never a jump, s (a dropout of a second is walked on).
pub const MIN_JUMP_S: f64 = 1.0;

/// What is wrong with one row's time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TimeFault {
    NotFinite,
    /// Ahead of the rows around it (`track_s` is the time of the track before it).
    Ahead {
        track_s: f64,
    },
    /// Behind the rows before it.
    Behind {
        track_s: f64,
    },
}

/// A row left out for its time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeOutlier {
    pub index: usize,
    pub t_s: f64,
    pub fault: TimeFault,
}

/// A step the rows after it keep: from sample `index` on, times are shifted by `shift_s`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeBreak {
    pub index: usize,
    /// The time of the track before the break and of the row at it, s.
    pub from_s: f64,
    pub to_s: f64,
    pub shift_s: f64,
}

/// The verdict on a recording's times.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct TimeCheck {
    /// The typical (median) step, s (0 when the times do not advance).
    pub step_s: f64,
    pub outliers: Vec<TimeOutlier>,
    pub breaks: Vec<TimeBreak>,
}

impl TimeCheck {
    /// True when the times are fine as they are.
    pub fn is_clean(&self) -> bool {
        self.outliers.is_empty() && self.breaks.is_empty()
    }
}

/// Steps the typical step is the median of, at most (about: evenly taken).
const TYPICAL_STEPS: usize = 100_000;

/// The stride between the steps the typical step of `len` times is taken from.
fn step_stride(len: usize) -> usize {
    (len.saturating_sub(1) / TYPICAL_STEPS).max(1)
}

fn step_median(mut steps: Vec<f64>) -> f64 {
    if steps.is_empty() {
        return 0.0;
    }
    crate::numeric::median_in_place(&mut steps)
}

/// The median of the positive finite steps (of at most ~100,000 of them, evenly taken).
pub fn typical_step_s(times: &[f64]) -> f64 {
    let n = times.len().saturating_sub(1);
    let steps: Vec<f64> = (0..n)
        .step_by(step_stride(times.len()))
        .map(|i| times[i + 1] - times[i])
        .filter(|d| d.is_finite() && *d > 0.0)
        .collect();
    step_median(steps)
}

/// [`typical_step_s`] of times that go by one at a time (a streamed file's, once its length
/// is known): the same steps picked, so the same median, holding only the ~100,000 picked.
#[derive(Clone, Debug)]
pub struct StepPicks {
    len: usize,
    stride: usize,
    /// Times seen so far, and the last of them.
    seen: usize,
    last_t: f64,
    steps: Vec<f64>,
}

impl StepPicks {
    /// Picks for `len` times.
    pub fn new(len: usize) -> StepPicks {
        StepPicks {
            len,
            stride: step_stride(len),
            seen: 0,
            last_t: f64::NAN,
            steps: Vec::new(),
        }
    }

    /// The next time, in row order.
    #[inline]
    pub fn push(&mut self, t: f64) {
        // The step from time i to i + 1 is picked when i is on the stride.
        if let Some(i) = self.seen.checked_sub(1)
            && i % self.stride == 0
            && self.seen < self.len
        {
            let d = t - self.last_t;
            if d.is_finite() && d > 0.0 {
                self.steps.push(d);
            }
        }
        self.last_t = t;
        self.seen += 1;
    }

    /// The typical step of the times pushed, s (as [`typical_step_s`] of them all).
    pub fn typical_step_s(self) -> f64 {
        step_median(self.steps)
    }
}

/// Checks `times` (seconds, in row order): the rows to leave out and the breaks to close.
pub fn check_times(times: &[f64]) -> TimeCheck {
    check_times_by(times, typical_step_s(times))
}

/// [`check_times`] judged by a typical step `step_s` given: a window over a streamed file is
/// judged by the whole file's step (a file whose rate falls mid-way is judged by its typical
/// step everywhere, as when it is read whole), not by the window's own.
pub fn check_times_by(times: &[f64], step_s: f64) -> TimeCheck {
    check_times_with(times, step_s, ForwardBreaks::Close)
}

/// [`check_times`] of a survey placed by GNSS, whose times are its link to the fixes: a break
/// forward (a dropout the rows after keep) is noted but not closed (its `shift_s` is the one
/// before it), so the times after it stay as recorded; a break back (a clock reset, two
/// recordings joined, a time of day turning over at midnight) is closed as always.
pub fn check_times_keeping_gaps(times: &[f64]) -> TimeCheck {
    check_times_with(times, typical_step_s(times), ForwardBreaks::Keep)
}

/// Whether a break forward is closed (the times after it shifted back) or kept.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum ForwardBreaks {
    Close,
    Keep,
}

fn check_times_with(times: &[f64], step_s: f64, forward: ForwardBreaks) -> TimeCheck {
    let back_tolerance_s = step_s;
    let jump_s = (JUMP_STEPS * step_s).max(MIN_JUMP_S);
    let mut check = TimeCheck {
        step_s,
        ..TimeCheck::default()
    };
    let Some(start) = track_start(times, back_tolerance_s, jump_s) else {
        return check;
    };
    for (i, &t) in times.iter().enumerate().take(start) {
        let fault = if t.is_finite() {
            TimeFault::Ahead {
                track_s: times[start],
            }
        } else {
            TimeFault::NotFinite
        };
        check.outliers.push(TimeOutlier {
            index: i,
            t_s: t,
            fault,
        });
    }
    // `track` is the latest time on the track, in the shifted times (raw + `shift`).
    let mut track = times[start];
    let mut shift = 0.0;
    let mut i = start + 1;
    while i < times.len() {
        let t = times[i] + shift;
        let behind = t < track - back_tolerance_s;
        let ahead = t - track > jump_s;
        if t.is_finite() && !behind && !ahead {
            track = track.max(t);
            i += 1;
            continue;
        }
        if let Some(resume) = track_resumes(times, i, shift, track, back_tolerance_s) {
            for (k, &tk) in times.iter().enumerate().take(resume).skip(i) {
                check.outliers.push(TimeOutlier {
                    index: k,
                    t_s: tk,
                    fault: fault_of(tk + shift, track, back_tolerance_s, shift),
                });
            }
            i = resume;
        } else if rows_follow(times, i, back_tolerance_s, jump_s) {
            // The rows after keep the new time: go on one typical step after the track, or,
            // a gap forward kept, from the new time itself.
            let from_s = track - shift;
            if forward == ForwardBreaks::Keep && t > track {
                track = t;
            } else {
                shift += (track + step_s) - t;
                track += step_s;
            }
            check.breaks.push(TimeBreak {
                index: i,
                from_s,
                to_s: times[i],
                shift_s: shift,
            });
            i += 1;
        } else {
            // Neither the track nor the rows after go on from it: this row alone is wrong.
            check.outliers.push(TimeOutlier {
                index: i,
                t_s: times[i],
                fault: fault_of(t, track, back_tolerance_s, shift),
            });
            i += 1;
        }
    }
    check
}

/// The fault of a row at `t` off a track at `track_s` (both shifted by `shift_s`; the fault
/// names the track's time as recorded).
fn fault_of(t: f64, track_s: f64, back_tolerance_s: f64, shift_s: f64) -> TimeFault {
    let recorded = track_s - shift_s;
    if !t.is_finite() {
        TimeFault::NotFinite
    } else if t < track_s - back_tolerance_s {
        TimeFault::Behind { track_s: recorded }
    } else {
        TimeFault::Ahead { track_s: recorded }
    }
}

/// The first row after `i` (within the look-ahead) that is back on the track at `track_s`:
/// not behind it, and before the row at `i` when that one jumped ahead. Times are compared
/// shifted by `shift_s`, as the track is.
fn track_resumes(
    times: &[f64],
    i: usize,
    shift_s: f64,
    track_s: f64,
    back_tolerance_s: f64,
) -> Option<usize> {
    let t_i = times[i] + shift_s;
    let end = (i + 1 + LOOK_AHEAD).min(times.len());
    (i + 1..end).find(|&j| {
        let t = times[j] + shift_s;
        let on_track = t.is_finite() && t >= track_s - back_tolerance_s;
        let below_jump = !(t_i.is_finite() && t_i > track_s) || t < t_i - back_tolerance_s;
        on_track && below_jump
    })
}

/// True when most of the (finite) rows after `i`, within the look-ahead, go on from its time:
/// not behind it, and not jumping from it. A row without rows after it is not followed.
fn rows_follow(times: &[f64], i: usize, back_tolerance_s: f64, jump_s: f64) -> bool {
    let t_i = times[i];
    if !t_i.is_finite() {
        return false;
    }
    let end = (i + 1 + LOOK_AHEAD).min(times.len());
    let after: Vec<(usize, f64)> = (i + 1..end)
        .map(|j| (j, times[j]))
        .filter(|(_, t)| t.is_finite())
        .collect();
    let follow = after
        .iter()
        .filter(|&&(j, t)| t >= t_i - back_tolerance_s && t - t_i <= jump_s * (j - i) as f64)
        .count();
    !after.is_empty() && 2 * follow > after.len()
}

/// The first row the track can start from: a finite time that most of the rows after it follow
/// (so a wild first stamp is not taken as the start).
fn track_start(times: &[f64], back_tolerance_s: f64, jump_s: f64) -> Option<usize> {
    let first_finite = times.iter().position(|t| t.is_finite())?;
    let candidates = (first_finite..times.len().min(first_finite + LOOK_AHEAD))
        .filter(|&i| times[i].is_finite());
    for i in candidates {
        let t = times[i];
        let after: Vec<f64> = times[i + 1..]
            .iter()
            .copied()
            .filter(|x| x.is_finite())
            .take(LOOK_AHEAD)
            .collect();
        let follow = after
            .iter()
            .filter(|&&x| x >= t - back_tolerance_s && x - t <= jump_s * LOOK_AHEAD as f64)
            .count();
        if 2 * follow >= after.len() {
            return Some(i);
        }
    }
    Some(first_finite)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(n: usize, dt: f64) -> Vec<f64> {
        (0..n).map(|i| i as f64 * dt).collect()
    }

    /// The picks of a stream are the steps the whole check takes its median of, for files
    /// shorter and longer than the ~100,000 steps picked, with a rate that changes mid-way.
    #[test]
    fn step_picks_give_the_whole_typical_step() {
        for len in [0, 1, 2, 3, 1000, 100_001, 100_002, 250_007, 1_000_003] {
            let times: Vec<f64> = (0..len)
                .map(|i| {
                    let i = i as f64;
                    if i < len as f64 * 0.6 {
                        i * 1e-3
                    } else {
                        i * 0.1
                    }
                })
                .collect();
            let mut picks = StepPicks::new(len);
            times.iter().for_each(|&t| picks.push(t));
            let streamed = picks.typical_step_s();
            assert_eq!(
                streamed.to_bits(),
                typical_step_s(&times).to_bits(),
                "{len}"
            );
        }
    }

    #[test]
    fn clean_times_are_clean() {
        let c = check_times(&ramp(1000, 0.01));
        assert!(c.is_clean());
        assert!((c.step_s - 0.01).abs() < 1e-12);
        let mut repeated = ramp(100, 0.01);
        repeated[50] = repeated[49];
        assert!(
            check_times(&repeated).is_clean(),
            "a repeated stamp is not a fault"
        );
    }

    #[test]
    fn a_wild_row_is_left_out_whichever_way_it_goes() {
        for wild in [1e4, 1e15, -1e15, -3.0, f64::NAN, f64::INFINITY] {
            let mut t = ramp(1000, 0.01);
            t[500] = wild;
            let c = check_times(&t);
            assert_eq!(c.outliers.len(), 1, "{wild}: {c:?}");
            assert_eq!(c.outliers[0].index, 500);
            assert!(c.breaks.is_empty(), "{wild}");
        }
    }

    #[test]
    fn a_wild_first_row_is_left_out() {
        let mut t = ramp(100, 0.01);
        t[0] = 1e9;
        let c = check_times(&t);
        assert_eq!(c.outliers.len(), 1);
        assert_eq!(c.outliers[0].index, 0);
    }

    /// Placed by GNSS, a gap forward stays (its shift is nought, and so is a later row's),
    /// while a step back after it is closed as always.
    #[test]
    fn keeping_gaps_a_gap_forward_stays_and_a_step_back_is_closed() {
        let mut t = ramp(1000, 0.01);
        for x in &mut t[400..] {
            *x += 5.0;
        }
        for x in &mut t[700..] {
            *x -= 100.0;
        }
        let c = check_times_keeping_gaps(&t);
        assert!(c.outliers.is_empty(), "{c:?}");
        assert_eq!(c.breaks.len(), 2, "{c:?}");
        assert_eq!((c.breaks[0].index, c.breaks[0].shift_s), (400, 0.0));
        assert_eq!(c.breaks[1].index, 700);
        // The row at 700 goes on one step after row 699, as recorded (gap kept).
        assert!(
            (t[700] + c.breaks[1].shift_s - (t[699] + 0.01)).abs() < 1e-9,
            "{c:?}"
        );
        // Closing both moves the rows after the gap back by it.
        let closed = check_times(&t);
        assert!((closed.breaks[0].shift_s + 5.0).abs() < 1e-9, "{closed:?}");
    }

    #[test]
    fn a_kept_step_is_a_break_that_is_closed() {
        let mut t = ramp(1000, 0.01);
        for x in &mut t[600..] {
            *x += 5000.0;
        }
        let c = check_times(&t);
        assert!(c.outliers.is_empty());
        assert_eq!(c.breaks.len(), 1);
        let b = c.breaks[0];
        assert_eq!(b.index, 600);
        // After the shift the row at 600 is one step after row 599.
        assert!((t[600] + b.shift_s - (t[599] + 0.01)).abs() < 1e-9, "{b:?}");
        let mut back = ramp(1000, 0.01);
        for x in &mut back[300..] {
            *x -= 100.0;
        }
        let c = check_times(&back);
        assert_eq!(c.breaks.len(), 1);
        assert_eq!(c.breaks[0].index, 300);
        assert!(c.breaks[0].shift_s > 0.0);
    }

    #[test]
    fn a_wild_row_just_before_a_kept_step_is_left_out_and_the_step_closed() {
        let mut t = ramp(1000, 0.02);
        for x in &mut t[135..] {
            *x -= 30.0;
        }
        t[134] = 1e300;
        let c = check_times(&t);
        let out: Vec<usize> = c.outliers.iter().map(|o| o.index).collect();
        let at: Vec<usize> = c.breaks.iter().map(|b| b.index).collect();
        assert_eq!((out, at), (vec![134], vec![135]), "{c:?}");
    }

    #[test]
    fn a_short_dropout_is_walked_on() {
        let mut t = ramp(1000, 0.01);
        for x in &mut t[600..] {
            *x += 0.5;
        }
        assert!(check_times(&t).is_clean());
    }
}
