//! Screening a track's fixes (or a positioned file's points) before anything is placed by
//! them: a fix whose time goes back, and a fix that jumps impossibly far from its neighbours (a
//! receiver's glitch, a multipath jump, a corrupt row), are left out and said, never mapped.
//!
//! - **Time order**: the fixes kept are the longest run of them in time order (a longest
//!   non-decreasing subsequence), so one stray row with an old time costs that row, and one row
//!   with a time far ahead costs that row too, not every row after it.
//! - **Jumps**: the track is cut into runs wherever two consecutive fixes lie further apart
//!   than anything can move in the time between them ([`MAX_SPEED_M_S`], plus
//!   [`MAX_JUMP_SLACK_M`] any receiver may wander). A short run that the track leaves and comes
//!   back from (its neighbours agree with each other), or a short run at either end, is a
//!   glitch: screened. Neighbours are judged against each other, never against a centre, so a
//!   walk whose fixes all lie far away is one track like any other, and a true gap (a minute
//!   without a fix, the walker moved on) is no jump. A jump that no short run explains stays,
//!   and is returned for the caller to refuse or to say.
//!
//! Pure: indices in, indices and reasons out; the caller names them by line.

use super::gnss_track::Fix;

/// Faster than any survey on foot or in a vehicle moves, m/s: two fixes further apart than
/// this in the time between them (plus [`MAX_JUMP_SLACK_M`]) cannot both be right.
pub const MAX_SPEED_M_S: f64 = 100.0;
/// What any receiver may jump by between two fixes whatever the time between them, m.
pub const MAX_JUMP_SLACK_M: f64 = 50.0;
/// The fewest fixes a group screened as a glitch may have: a group this small is a glitch
/// whatever the length of the track (the live receiver takes this many in a row as a move).
pub const MIN_GROUP: usize = 10;
/// Runs looked back over for a jump's far side (bounds the work on a pathological track).
const LOOKBACK_RUNS: usize = 256;

/// Why a fix (or point) is screened.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ScreenReason {
    /// No finite time.
    NoTime,
    /// Its time is before `earlier_t_s`, the time of the fix kept before it (`earlier`).
    TimeBack {
        t_s: f64,
        earlier: usize,
        earlier_t_s: f64,
    },
    /// Its time is after `later_t_s`, the time of the fix kept after it (`later`).
    TimeAhead {
        t_s: f64,
        later: usize,
        later_t_s: f64,
    },
    /// It lies `distance_m` from its nearest kept neighbour `neighbour`, `dt_s` apart (None:
    /// a track without times).
    Jump {
        distance_m: f64,
        dt_s: Option<f64>,
        neighbour: usize,
    },
}

impl ScreenReason {
    pub fn is_time(&self) -> bool {
        !matches!(self, ScreenReason::Jump { .. })
    }

    /// In words, the fixes named by `name` (their line: `line 12`).
    pub fn describe(&self, name: &dyn Fn(usize) -> String) -> String {
        match *self {
            ScreenReason::NoTime => "no finite time".into(),
            ScreenReason::TimeBack {
                t_s,
                earlier,
                earlier_t_s,
            } => format!(
                "time {t_s:.1} s goes back from {earlier_t_s:.1} s at {}",
                name(earlier)
            ),
            ScreenReason::TimeAhead {
                t_s,
                later,
                later_t_s,
            } => format!(
                "time {t_s:.1} s is after {later_t_s:.1} s at {}, later in the file",
                name(later)
            ),
            ScreenReason::Jump {
                distance_m,
                dt_s,
                neighbour,
            } => match dt_s {
                Some(dt) => format!(
                    "{distance_m:.0} m from the fix at {} in {dt:.2} s",
                    name(neighbour)
                ),
                None => format!("{distance_m:.0} m from the point at {}", name(neighbour)),
            },
        }
    }
}

/// One fix screened: its index in the caller's slice, and why.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Screened {
    pub index: usize,
    pub reason: ScreenReason,
}

/// A jump no short run explains: two consecutive kept fixes (indices) too far apart.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KeptJump {
    pub from: usize,
    pub to: usize,
    pub distance_m: f64,
    pub dt_s: Option<f64>,
    /// Fixes kept before and after it.
    pub before: usize,
    pub after: usize,
}

/// What the screening found, in index order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Screening {
    /// The fixes looked at (with a position).
    pub looked_at: usize,
    pub screened: Vec<Screened>,
    pub kept_jumps: Vec<KeptJump>,
}

impl Screening {
    /// Screened for their time (out of order, or none).
    pub fn by_time(&self) -> impl Iterator<Item = &Screened> {
        self.screened.iter().filter(|s| s.reason.is_time())
    }

    /// Screened as jumps.
    pub fn by_jump(&self) -> impl Iterator<Item = &Screened> {
        self.screened.iter().filter(|s| !s.reason.is_time())
    }

    /// Whether fix `i` is screened (`screened` is in index order).
    pub fn is_screened(&self, i: usize) -> bool {
        self.screened.binary_search_by_key(&i, |s| s.index).is_ok()
    }

    /// `fixes` without the screened ones.
    pub fn kept<T: Copy>(&self, items: &[T]) -> Vec<T> {
        let mut out = Vec::with_capacity(items.len());
        let mut s = self.screened.iter().peekable();
        for (i, x) in items.iter().enumerate() {
            if s.peek().is_some_and(|s| s.index == i) {
                s.next();
                continue;
            }
            out.push(*x);
        }
        out
    }
}

/// Screens a receiver's fixes in the order they came (file order): a fix whose time goes back,
/// then a fix that jumps impossibly far from its neighbours. Fixes without a position are left
/// as they are (nothing is placed by them).
pub fn screen_fixes(fixes: &[Fix]) -> Screening {
    let good: Vec<usize> = (0..fixes.len())
        .filter(|&i| {
            let f = &fixes[i];
            f.quality.has_position() && f.x_m.is_finite() && f.y_m.is_finite()
        })
        .collect();
    let mut screened = Vec::new();
    let timed: Vec<usize> = good
        .iter()
        .copied()
        .filter(|&i| {
            let ok = fixes[i].t.is_finite();
            if !ok {
                screened.push(Screened {
                    index: i,
                    reason: ScreenReason::NoTime,
                });
            }
            ok
        })
        .collect();
    let ts: Vec<f64> = timed.iter().map(|&i| fixes[i].t).collect();
    let in_order = longest_in_order(&ts);
    screened.extend(out_of_order(&ts, &in_order).into_iter().map(|mut s| {
        s.index = timed[s.index];
        s.reason = match s.reason {
            ScreenReason::TimeBack {
                t_s,
                earlier,
                earlier_t_s,
            } => ScreenReason::TimeBack {
                t_s,
                earlier: timed[earlier],
                earlier_t_s,
            },
            ScreenReason::TimeAhead {
                t_s,
                later,
                later_t_s,
            } => ScreenReason::TimeAhead {
                t_s,
                later: timed[later],
                later_t_s,
            },
            r => r,
        };
        s
    }));
    let ordered: Vec<usize> = in_order.iter().map(|&k| timed[k]).collect();
    let mut runs = Runs::new(Limit::Speed);
    for &i in &ordered {
        runs.push(fixes[i].x_m, fixes[i].y_m, Some(fixes[i].t));
    }
    let group = MIN_GROUP.max(ordered.len() / 4);
    let jumps = runs.screen(group);
    screened.extend(jumps.screened(&ordered));
    screened.sort_by_key(|s| s.index);
    Screening {
        looked_at: good.len(),
        screened,
        kept_jumps: jumps.kept_jumps(&ordered),
    }
}

/// Two fixes in a row at one time further apart than this are two epochs stamped alike, not one
/// epoch sent twice: an RTK fix's jitter is centimetres, a walker moves 0.2 m between 5 Hz
/// epochs.
pub const SAME_TIME_APART_M: f64 = 0.1;
/// A share of fixes stamped alike above which the times cannot place the walk: refused.
pub const MAX_REPEATED_TIME_SHARE: f64 = 0.1;

/// The fixes (indices) at the time of the positioned fix before them but over
/// [`SAME_TIME_APART_M`] from it: epochs a receiver stamped alike (times in whole seconds at
/// 5 Hz), which placing by time cannot tell apart: the samples between them would be laid
/// on a jump.
/// Each with the fix before it that it repeats the time of: (index, previous index).
pub fn repeated_times(fixes: &[Fix]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut last: Option<usize> = None;
    for (i, f) in fixes.iter().enumerate() {
        if !(f.quality.has_position() && f.x_m.is_finite() && f.y_m.is_finite()) {
            continue;
        }
        if let Some(k) = last {
            let p = &fixes[k];
            if p.t == f.t && (f.x_m - p.x_m).hypot(f.y_m - p.y_m) > SAME_TIME_APART_M {
                out.push((i, k));
            }
        }
        last = Some(i);
    }
    out
}

/// Screens a positioned file's points (x, y in file order, no time taken: a survey's export is
/// often edited, merged from days, its times not one clock): a group of at most [`MIN_GROUP`]
/// points further than [`MAX_JUMP_SLACK_M`] from both its neighbours, which are near each
/// other, or such a group at either end of the file. A jump no short group explains (two
/// surveys in one file, a line walked back from its far end) stays. The same [`Runs`] fed a
/// row at a time screens a file streamed.
pub fn screen_points(x: &[f64], y: &[f64]) -> Screening {
    let n = x.len().min(y.len());
    let mut runs = Runs::new(Limit::Distance(MAX_JUMP_SLACK_M));
    for i in 0..n {
        runs.push(x[i], y[i], None);
    }
    let jumps = runs.screen(MIN_GROUP);
    let all: Vec<usize> = (0..n).collect();
    Screening {
        looked_at: n,
        screened: jumps.screened(&all),
        kept_jumps: jumps.kept_jumps(&all),
    }
}

/// The indices of the longest non-decreasing run of `ts` (ties: the earliest such run), in
/// order. O(n log n).
pub fn longest_in_order(ts: &[f64]) -> Vec<usize> {
    // tails[l]: the index ending the best run of length l + 1 found so far.
    let mut tails: Vec<usize> = Vec::new();
    let mut prev: Vec<Option<usize>> = vec![None; ts.len()];
    for i in 0..ts.len() {
        let l = tails.partition_point(|&j| ts[j] <= ts[i]);
        prev[i] = l.checked_sub(1).map(|q| tails[q]);
        if l == tails.len() {
            tails.push(i);
        } else {
            tails[l] = i;
        }
    }
    let mut out = Vec::with_capacity(tails.len());
    let mut at = tails.last().copied();
    while let Some(i) = at {
        out.push(i);
        at = prev[i];
    }
    out.reverse();
    out
}

/// The indices not in `kept` (ascending), each with why: its time before the kept one before
/// it, or after the kept one after it.
fn out_of_order(ts: &[f64], kept: &[usize]) -> Vec<Screened> {
    let mut out = Vec::new();
    let mut k = 0;
    for i in 0..ts.len() {
        if kept.get(k) == Some(&i) {
            k += 1;
            continue;
        }
        let before = k.checked_sub(1).map(|q| kept[q]);
        let after = kept.get(k).copied();
        let reason = match (before, after) {
            (Some(b), _) if ts[b] > ts[i] => ScreenReason::TimeBack {
                t_s: ts[i],
                earlier: b,
                earlier_t_s: ts[b],
            },
            (_, Some(a)) => ScreenReason::TimeAhead {
                t_s: ts[i],
                later: a,
                later_t_s: ts[a],
            },
            // Not reached: a time between its kept neighbours' would be in the longest run.
            _ => ScreenReason::NoTime,
        };
        out.push(Screened { index: i, reason });
    }
    out
}

/// When two points in a row can both be right.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Limit {
    /// No faster than [`MAX_SPEED_M_S`] between their times, give or take [`MAX_JUMP_SLACK_M`].
    Speed,
    /// No further apart than this, m.
    Distance(f64),
}

/// A point as the screening sees it: its time (NaN: none), x and y.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Pt {
    t: f64,
    x: f64,
    y: f64,
}

impl Limit {
    fn near(self, a: Pt, b: Pt) -> bool {
        let d = (b.x - a.x).hypot(b.y - a.y);
        match self {
            Limit::Speed => d <= MAX_SPEED_M_S * (b.t - a.t).abs() + MAX_JUMP_SLACK_M,
            Limit::Distance(far_m) => d <= far_m,
        }
    }
}

/// A run of points each near the one before: its indices `start..end`, its first and last.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Run {
    start: usize,
    end: usize,
    first: Pt,
    last: Pt,
}

/// Points fed in order (a track held, or a file streamed a row at a time), cut into runs at
/// each pair not near each other: all the screening keeps of them (a few per jump).
#[derive(Clone, Debug)]
pub struct Runs {
    limit: Limit,
    runs: Vec<Run>,
}

/// What [`Runs::screen`] chose: the points screened (index ranges, each with its nearest kept
/// neighbour) and the jumps left between kept runs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JumpScreen {
    /// The points screened, a range of them at a time.
    pub ranges: Vec<ScreenedRange>,
    /// The jumps left between kept runs: [`KeptJump`]s with the points numbered in the order
    /// fed.
    pub jumps: Vec<KeptJump>,
}

/// Points `start..end` (in the order fed) screened together, named by the first: its
/// distance from the kept point `neighbour`, and the time between them (None without times).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScreenedRange {
    pub start: usize,
    pub end: usize,
    pub neighbour: usize,
    pub distance_m: f64,
    pub dt_s: Option<f64>,
}

impl JumpScreen {
    /// Whether point `i` is screened.
    pub fn is_screened(&self, i: usize) -> bool {
        let k = self.ranges.partition_point(|r| r.end <= i);
        self.ranges.get(k).is_some_and(|r| r.start <= i)
    }

    /// Points screened.
    pub fn count(&self) -> usize {
        self.ranges.iter().map(|r| r.end - r.start).sum()
    }

    /// The screened points as [`Screened`], point k named `order[k]`.
    fn screened(&self, order: &[usize]) -> Vec<Screened> {
        let mut out = Vec::new();
        for r in &self.ranges {
            for k in r.start..r.end {
                out.push(Screened {
                    index: order[k],
                    reason: ScreenReason::Jump {
                        distance_m: r.distance_m,
                        dt_s: r.dt_s,
                        neighbour: order[r.neighbour],
                    },
                });
            }
        }
        out
    }

    fn kept_jumps(&self, order: &[usize]) -> Vec<KeptJump> {
        self.jumps
            .iter()
            .map(|j| KeptJump {
                from: order[j.from],
                to: order[j.to],
                ..*j
            })
            .collect()
    }
}

impl Runs {
    pub fn new(limit: Limit) -> Self {
        Runs {
            limit,
            runs: Vec::new(),
        }
    }

    /// The next point (numbered from 0 in the order fed); `t_s` None when there is no time.
    pub fn push(&mut self, x: f64, y: f64, t_s: Option<f64>) {
        let p = Pt {
            t: t_s.unwrap_or(f64::NAN),
            x,
            y,
        };
        match self.runs.last_mut() {
            Some(r) if self.limit.near(r.last, p) => {
                r.end += 1;
                r.last = p;
            }
            last => {
                let start = last.map_or(0, |r| r.end);
                self.runs.push(Run {
                    start,
                    end: start + 1,
                    first: p,
                    last: p,
                });
            }
        }
    }

    /// The runs chosen for the least cost: each point screened costs 1, each jump left costs
    /// `group + 1`; a group of runs is screened only when the runs either side of it are near
    /// each other (it is left and come back from) or it is at an end, and only up to `group`
    /// points.
    pub fn screen(&self, group: usize) -> JumpScreen {
        let runs = &self.runs;
        let m = runs.len();
        if m < 2 {
            return JumpScreen::default();
        }
        let n = runs[m - 1].end;
        let near = |a: &Run, b: &Run| self.limit.near(a.last, b.first);
        let jump_cost = group + 1;
        // cost[b]: least cost of a choice whose last kept run is b; from[b]: the one before.
        let mut cost = vec![usize::MAX; m];
        let mut from: Vec<Option<usize>> = vec![None; m];
        for b in 0..m {
            if runs[b].start <= group {
                cost[b] = runs[b].start;
            }
            for a in (b.saturating_sub(LOOKBACK_RUNS)..b).rev() {
                let between = runs[b].start - runs[a].end;
                if between > group {
                    break;
                }
                if cost[a] == usize::MAX {
                    continue;
                }
                let bridged = near(&runs[a], &runs[b]);
                let c = if a + 1 == b {
                    cost[a] + if bridged { 0 } else { jump_cost }
                } else if bridged {
                    cost[a] + between
                } else {
                    continue;
                };
                if c < cost[b] {
                    cost[b] = c;
                    from[b] = Some(a);
                }
            }
        }
        let best = (0..m)
            .filter(|&e| cost[e] != usize::MAX && n - runs[e].end <= group)
            .min_by_key(|&e| cost[e] + (n - runs[e].end));
        let Some(mut e) = best else {
            return JumpScreen::default();
        };
        let mut chosen = vec![false; m];
        loop {
            chosen[e] = true;
            match from[e] {
                Some(a) => e = a,
                None => break,
            }
        }
        let gap = |a: Pt, b: Pt| {
            (
                (b.x - a.x).hypot(b.y - a.y),
                (a.t.is_finite() && b.t.is_finite()).then(|| (b.t - a.t).abs()),
            )
        };
        let kept_total: usize = (0..m)
            .filter(|&r| chosen[r])
            .map(|r| runs[r].end - runs[r].start)
            .sum();
        let mut out = JumpScreen::default();
        let mut last_kept: Option<&Run> = None;
        let mut kept_so_far = 0;
        for r in 0..m {
            let run = &runs[r];
            if chosen[r] {
                if let Some(l) = last_kept
                    && !near(l, run)
                {
                    let (d, dt) = gap(l.last, run.first);
                    out.jumps.push(KeptJump {
                        from: l.end - 1,
                        to: run.start,
                        distance_m: d,
                        dt_s: dt,
                        before: kept_so_far,
                        after: kept_total - kept_so_far,
                    });
                }
                kept_so_far += run.end - run.start;
                last_kept = Some(run);
                continue;
            }
            // Its nearest kept neighbour: the last kept point before it, else the first after.
            let (nb, d, dt) = match last_kept {
                Some(l) => {
                    let (d, dt) = gap(l.last, run.first);
                    (l.end - 1, d, dt)
                }
                None => {
                    let next = (r + 1..m).find(|&q| chosen[q]).map(|q| &runs[q]);
                    match next {
                        Some(q) => {
                            let (d, dt) = gap(run.last, q.first);
                            (q.start, d, dt)
                        }
                        None => continue,
                    }
                }
            };
            match out.ranges.last_mut() {
                // A group of runs screened together is one range, named by its first point.
                Some(g) if g.end == run.start => g.end = run.end,
                _ => out.ranges.push(ScreenedRange {
                    start: run.start,
                    end: run.end,
                    neighbour: nb,
                    distance_m: d,
                    dt_s: dt,
                }),
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn epochs_stamped_alike_in_other_places_are_counted_and_one_epoch_sent_twice_is_not() {
        let rtk = |t: f64, x: f64| Fix::test_at(t, x, 0.0, FixQuality::RtkFixed, None, None);
        // 5 Hz at 1 m/s stamped in whole seconds: four of every five repeat a time.
        let whole: Vec<Fix> = (0..50)
            .map(|i| rtk((f64::from(i) / 5.0).floor(), f64::from(i) * 0.2))
            .collect();
        assert_eq!(repeated_times(&whole).len(), 40);
        assert_eq!(repeated_times(&whole)[0], (1, 0));
        // The same epoch twice (a GGA sent again), 1 cm apart: not a repeat.
        let twice = vec![rtk(0.0, 0.0), rtk(0.0, 0.01), rtk(0.2, 0.2)];
        assert!(repeated_times(&twice).is_empty());
    }
    use crate::survey::gnss_track::FixQuality;

    fn fix(t: f64, x: f64, y: f64) -> Fix {
        Fix::test_at(t, x, y, FixQuality::RtkFixed, Some(0.8), Some(0.02))
    }

    /// A zig-zag walk at 1 m/s, 5 fixes a second, `n` fixes, about (x0, y0).
    fn walk(n: usize, x0: f64, y0: f64) -> Vec<Fix> {
        (0..n)
            .map(|k| {
                let t = 0.2 * k as f64;
                let strip = (t / 20.0).floor();
                let along = t % 20.0;
                let y = if strip as i64 % 2 == 0 {
                    along
                } else {
                    20.0 - along
                };
                fix(t, x0 + strip, y0 + y)
            })
            .collect()
    }

    fn indices(s: &Screening) -> Vec<usize> {
        s.screened.iter().map(|s| s.index).collect()
    }

    #[test]
    fn a_clean_walk_and_one_far_away_are_left_whole() {
        assert_eq!(
            screen_fixes(&walk(600, 0.0, 0.0)),
            Screening {
                looked_at: 600,
                ..Screening::default()
            }
        );
        // A real offset: every fix 10 km away is one track like any other.
        let far = screen_fixes(&walk(600, 10_000.0, -7_000.0));
        assert!(
            far.screened.is_empty() && far.kept_jumps.is_empty(),
            "{far:?}"
        );
    }

    #[test]
    fn one_fix_ten_km_away_is_screened_wherever_it_is() {
        for at in [0, 1, 250, 598, 599] {
            let mut f = walk(600, 0.0, 0.0);
            f[at].y_m += 10_000.0;
            let s = screen_fixes(&f);
            assert_eq!(indices(&s), vec![at], "at {at}: {s:?}");
            assert!(s.kept_jumps.is_empty());
            let ScreenReason::Jump {
                distance_m, dt_s, ..
            } = s.screened[0].reason
            else {
                panic!("{s:?}")
            };
            assert!((distance_m - 10_000.0).abs() < 30.0, "{s:?}");
            assert!(dt_s.is_some_and(|dt| (dt - 0.2).abs() < 1e-9), "{s:?}");
        }
    }

    #[test]
    fn a_burst_of_scattered_glitches_is_screened_as_one_group() {
        let mut f = walk(600, 0.0, 0.0);
        for (k, i) in (300..306).enumerate() {
            f[i].x_m += 5_000.0 * (k as f64 + 1.0);
        }
        let s = screen_fixes(&f);
        assert_eq!(indices(&s), (300..306).collect::<Vec<_>>(), "{s:?}");
    }

    #[test]
    fn a_true_gap_and_a_drive_to_the_next_field_are_no_jumps() {
        let mut f = walk(600, 0.0, 0.0);
        // A minute without a fix: the walker moved 60 m on.
        f.retain(|x| !(40.0..100.0).contains(&x.t));
        for x in f.iter_mut().filter(|x| x.t >= 100.0) {
            x.x_m += 60.0;
        }
        // Then 5 minutes' drive at 25 m/s, 7.5 km, fixes along it every 10 s.
        let t_end = f.last().unwrap().t;
        for k in 1..=30 {
            f.push(fix(t_end + 10.0 * k as f64, 60.0 + 250.0 * k as f64, 0.0));
        }
        let s = screen_fixes(&f);
        assert!(s.screened.is_empty() && s.kept_jumps.is_empty(), "{s:?}");
    }

    #[test]
    fn two_halves_of_a_walk_ten_km_apart_are_a_jump_left_for_the_caller() {
        let mut f = walk(600, 0.0, 0.0);
        for x in f.iter_mut().skip(300) {
            x.y_m += 10_000.0;
        }
        let s = screen_fixes(&f);
        assert!(s.screened.is_empty(), "{s:?}");
        assert_eq!(s.kept_jumps.len(), 1);
        let j = s.kept_jumps[0];
        assert_eq!((j.from, j.to, j.before, j.after), (299, 300, 300, 300));
    }

    #[test]
    fn a_stray_row_with_an_old_time_or_one_far_ahead_costs_that_row_only() {
        let mut f = walk(100, 0.0, 0.0);
        f[40].t = 3.0;
        f[60].t = 500.0;
        let s = screen_fixes(&f);
        assert_eq!(indices(&s), vec![40, 60], "{s:?}");
        assert_eq!(
            s.screened[0].reason,
            ScreenReason::TimeBack {
                t_s: 3.0,
                earlier: 39,
                earlier_t_s: f[39].t
            }
        );
        assert!(matches!(
            s.screened[1].reason,
            ScreenReason::TimeAhead { later: 61, .. }
        ));
        let name = |i: usize| format!("line {}", i + 2);
        assert_eq!(
            s.screened[0].reason.describe(&name),
            "time 3.0 s goes back from 7.8 s at line 41"
        );
    }

    #[test]
    fn shuffled_rows_are_mostly_out_of_order() {
        let mut f = walk(200, 0.0, 0.0);
        // A fixed shuffle (a multiplicative step through the rows).
        let shuffled: Vec<Fix> = (0..200).map(|k| f[(k * 37) % 200]).collect();
        f = shuffled;
        let s = screen_fixes(&f);
        assert!(s.by_time().count() > 150, "{}", s.by_time().count());
    }

    #[test]
    fn a_positioned_file_with_one_point_5_km_away_screens_that_point() {
        let f = walk(2000, 500_000.0, 6_600_000.0);
        let mut x: Vec<f64> = f.iter().map(|p| p.x_m).collect();
        let y: Vec<f64> = f.iter().map(|p| p.y_m).collect();
        let s = screen_points(&x, &y);
        assert!(s.screened.is_empty() && s.kept_jumps.is_empty(), "{s:?}");
        x[777] += 5_000.0;
        let s = screen_points(&x, &y);
        assert_eq!(indices(&s), vec![777], "{s:?}");
        assert_eq!(
            s.screened[0]
                .reason
                .describe(&|i| format!("line {}", i + 2)),
            "5000 m from the point at line 778"
        );
        // Two surveys 500 m apart in one file: no glitch, a jump said.
        let mut x2 = x.clone();
        x2[777] -= 5_000.0;
        for v in x2.iter_mut().skip(1000) {
            *v += 500.0;
        }
        let s = screen_points(&x2, &y);
        assert!(s.screened.is_empty(), "{s:?}");
        assert_eq!(s.kept_jumps.len(), 1);
    }

    #[test]
    fn one_way_lines_returning_far_are_not_screened() {
        // 30 lines of 300 points 0.2 m apart, each walked from y = 0 (a 60 m return).
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for l in 0..30 {
            for k in 0..300 {
                x.push(l as f64);
                y.push(0.2 * k as f64);
            }
        }
        let s = screen_points(&x, &y);
        assert!(
            s.screened.is_empty(),
            "{:?}",
            &s.screened[..3.min(s.screened.len())]
        );
    }
}
