//! Lines of a positioned survey: taken from a logger's line labels, or found from the track's
//! turns; each line's walking direction along the survey's main axis.

/// Line index (0-based, in walking order) of each point from the file's labels: a new line
/// wherever the label changes, so a label reused later (a re-walked line) is its own line.
pub fn lines_from_labels<T: PartialEq>(labels: &[T]) -> Vec<u32> {
    let mut out = Vec::with_capacity(labels.len());
    let mut line = 0u32;
    for (i, l) in labels.iter().enumerate() {
        if i > 0 && *l != labels[i - 1] {
            line += 1;
        }
        out.push(line);
    }
    out
}

/// Median of the step lengths between consecutive points, m (0 for fewer than two points).
pub fn median_step_m(xs: &[f64], ys: &[f64]) -> f64 {
    let steps: Vec<f64> = (1..xs.len())
        .map(|i| (xs[i] - xs[i - 1]).hypot(ys[i] - ys[i - 1]))
        .filter(|d| d.is_finite())
        .collect();
    if steps.is_empty() {
        0.0
    } else {
        crate::numeric::robust::median(&steps)
    }
}

/// Lines found from the track: a new line where the track jumps (more than 10 median steps:
/// the walk back of a parallel pattern; a jump onward along the line is a hole in it) or turns
/// back on itself (the track over a chord of a few times its jitter against the line's running
/// direction once the line is over [`MIN_RUN_M`] long: the turn of a zig-zag). See [`TurnSplitter`].
pub fn lines_from_turns(xs: &[f64], ys: &[f64]) -> Vec<u32> {
    let n = xs.len().min(ys.len());
    let mut split = TurnSplitter::new(median_step_m(&xs[..n], &ys[..n]));
    (0..n).map(|i| split.line_of(xs[i], ys[i])).collect()
}

/// [`lines_from_turns`] a point at a time, for a track too long to hold: the median step
/// comes from the caller (the bounded map takes it from a first pass's sketch).
///
/// A turn back is judged on a chord of the track, not on one step: at 10 fixes a second and
/// 1 m/s a step is 0.1 m, and a few centimetres of noise (RTK, a swaying pole) make some
/// steps point backwards, which cut strips into pieces. The chord runs from the latest point
/// at least [`TurnSplitter::chord_m`] behind to the new one: that length is a multiple of the
/// track's own jitter, measured as the points go by (from their second differences), so the
/// held and the bounded passes, fed the same points, find the same lines. An exact track
/// (synthetic, no jitter) is judged step by step, as before.
#[derive(Clone, Debug)]
pub struct TurnSplitter {
    jump_m: f64,
    line: u32,
    start: Option<[f64; 2]>,
    prev: Option<[f64; 2]>,
    /// The next point begins a new line (the caller said the track broke there).
    broken: bool,
    /// Earlier points, oldest first, the chord's start among them (see [`Self::chord_from`]).
    recent: std::collections::VecDeque<[f64; 2]>,
    jitter: Jitter,
}

/// A turn back is judged on a chord at least this many times the track's jitter (per-axis σ
/// of its noise): the chord's along-track noise is √2 σ, so noise alone reverses it at 5.7 σ.
const CHORD_JITTERS: f64 = 8.0;
/// ... and at least this long on a track that shows any noise, m: a measured track's noise is
/// rarely white (multipath, a pole swaying with the gait), and 0.3 m is still well inside a
/// strip (the turn is found within about half of it past the strip's end).
const MIN_NOISY_CHORD_M: f64 = 0.3;
/// A track whose jitter is below this is exact (synthetic, or on a grid), m.
const EXACT_JITTER_M: f64 = 1e-6;
/// A jump forward (within 60° of the line's direction) of up to this many jump lengths is a
/// hole in the line (a receiver's dropout, a logger's pause), not a new line.
const HOLE_JUMPS: f64 = 5.0;
/// A turn back is judged once the line has run this far from its start (its turn), m: its
/// running direction is then sure against a chord's. It was a metre, and a zig-zag of 1.0 m
/// strips (21 of them at 0.5 m spacing, mm of jitter) gave 19 lines: a strip's run from its
/// turn to the chord's start, a chord short of its end, is never quite a metre, so some turns
/// were not judged at all and two strips went as one (no word said).
const MIN_RUN_M: f64 = 0.5;
/// Most earlier points held for the chord (standing still, the chord never grows long enough:
/// nothing is judged, and no more than this is held).
const RECENT_MAX: usize = 256;

impl TurnSplitter {
    pub fn new(median_step_m: f64) -> Self {
        TurnSplitter {
            jump_m: (10.0 * median_step_m).max(1e-9),
            line: 0,
            start: None,
            prev: None,
            broken: false,
            recent: std::collections::VecDeque::new(),
            jitter: Jitter::default(),
        }
    }

    /// The next point begins a new line (a GNSS walk's dropout too long to bridge).
    pub fn break_line(&mut self) {
        self.broken = true;
    }

    /// The chord a turn is judged on, m: [`CHORD_JITTERS`] × the jitter so far, at least
    /// [`MIN_NOISY_CHORD_M`] once there is any (0 on an exact track: step by step).
    pub fn chord_m(&self) -> f64 {
        let j = self.jitter.sigma_m();
        if j > EXACT_JITTER_M {
            (CHORD_JITTERS * j).max(MIN_NOISY_CHORD_M)
        } else {
            0.0
        }
    }

    /// The line of the next point.
    pub fn line_of(&mut self, x: f64, y: f64) -> u32 {
        let here = [x, y];
        let (Some(p), Some(s)) = (self.prev, self.start) else {
            self.start = Some(here);
            self.prev = Some(here);
            self.recent.push_back(here);
            self.jitter.push(here);
            return self.line;
        };
        if std::mem::take(&mut self.broken) {
            // Nothing is judged across the break, the jitter's differences included.
            self.jitter.last = [None, None];
            self.jitter.push(here);
            self.new_line_at(here);
            return self.line;
        }
        self.jitter.push(here);
        let (dx, dy) = (x - p[0], y - p[1]);
        let d = norm(dx, dy);
        // A new line, and where its running direction is measured from.
        let new_line = if d > self.jump_m {
            // A jump: a new line unless it carries on along this one, not too far.
            let (ux, uy) = (p[0] - s[0], p[1] - s[1]);
            let run = norm(ux, uy);
            let onward = run > 1.0 && (dx * ux + dy * uy) / (d * run) > 0.5;
            (!(onward && d <= HOLE_JUMPS * self.jump_m)).then_some(here)
        } else {
            self.turns_back(here, s)
        };
        if let Some(from) = new_line {
            self.new_line_at(here);
            // A turn is found a chord past it: the new line's run counts from the turn (the
            // chord's start), or a short strip would end before its run passed
            // [`MIN_RUN_M`], its turn be missed, and every later strip join it.
            self.start = Some(from);
        } else {
            self.prev = Some(here);
            self.push_recent(here);
        }
        self.line
    }

    fn new_line_at(&mut self, here: [f64; 2]) {
        self.line += 1;
        self.start = Some(here);
        self.prev = Some(here);
        // The chord starts on this line: from a point of the last one, the line's running
        // direction (its start to the chord's start) would point back along the turn.
        self.recent.clear();
        self.recent.push_back(here);
    }

    fn push_recent(&mut self, here: [f64; 2]) {
        if self.recent.len() == RECENT_MAX {
            self.recent.pop_front();
        }
        self.recent.push_back(here);
    }

    /// The chord's start when the track from it to `here` goes back against the line's
    /// running direction (its start `s` to the chord's start), the line over [`MIN_RUN_M`].
    fn turns_back(&mut self, here: [f64; 2], s: [f64; 2]) -> Option<[f64; 2]> {
        let a = self.chord_from(here)?;
        let (cx, cy) = (here[0] - a[0], here[1] - a[1]);
        let c = norm(cx, cy);
        let (ux, uy) = (a[0] - s[0], a[1] - s[1]);
        let run = norm(ux, uy);
        (run > MIN_RUN_M && c > 0.0 && (cx * ux + cy * uy) / (c * run) < -0.5).then_some(a)
    }

    /// The latest earlier point at least [`Self::chord_m`] (and more than 0) from `here`; the
    /// points before it are dropped (the track moves on: the next chord starts no earlier).
    fn chord_from(&mut self, here: [f64; 2]) -> Option<[f64; 2]> {
        // Squared lengths: this runs for every point of a long track (hypot is slow).
        let need = self.chord_m().max(f64::MIN_POSITIVE);
        let need_sq = need * need;
        let far = |p: &[f64; 2]| {
            let (dx, dy) = (here[0] - p[0], here[1] - p[1]);
            dx * dx + dy * dy >= need_sq
        };
        while self.recent.len() >= 2 && self.recent.get(1).is_some_and(far) {
            self.recent.pop_front();
        }
        self.recent.front().copied().filter(far)
    }
}

/// The length of (x, y): `hypot` without its care for overflow, which a track's metres never
/// need and which costs most of the splitter's time a point.
fn norm(x: f64, y: f64) -> f64 {
    (x * x + y * y).sqrt()
}

/// The track's jitter measured as it goes by: the per-axis σ of white noise that would give
/// the median length of its second differences (|p₂ − 2p₁ + p₀| is Rayleigh of scale √6 σ;
/// a median over a batch is untouched by the few turns and jumps in it). The latest full
/// batch's figure, or the batch so far before there is one.
#[derive(Clone, Debug, Default)]
struct Jitter {
    last: [Option<[f64; 2]>; 2],
    batch: Vec<f64>,
    sigma_m: f64,
}

/// Second differences in a batch.
const JITTER_BATCH: usize = 32;
/// Fewest second differences to measure the jitter from before the first batch is full.
const JITTER_FIRST: usize = 8;
/// The median of a Rayleigh distribution of scale √6 σ, in σ: √6 · √(2 ln 2).
const RAYLEIGH_MEDIAN_SIGMAS: f64 = 2.884_4;

impl Jitter {
    fn push(&mut self, p: [f64; 2]) {
        if let [Some(p1), Some(p0)] = self.last {
            let s = norm(p[0] - 2.0 * p1[0] + p0[0], p[1] - 2.0 * p1[1] + p0[1]);
            if s.is_finite() {
                self.batch.push(s);
            }
            let n = self.batch.len();
            if n >= JITTER_BATCH
                || (n >= JITTER_FIRST && self.sigma_m == 0.0 && n.is_multiple_of(4))
            {
                // The batch's middle in place (its order is not needed after).
                let (_, mid, _) = self.batch.select_nth_unstable_by(n / 2, f64::total_cmp);
                self.sigma_m = *mid / RAYLEIGH_MEDIAN_SIGMAS;
                if n >= JITTER_BATCH {
                    self.batch.clear();
                }
            }
        }
        self.last = [Some(p), self.last[0]];
    }

    fn sigma_m(&self) -> f64 {
        self.sigma_m
    }
}

/// The span of each line in the point order: `(first, end)` index pairs.
pub fn line_spans(lines: &[u32]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut a = 0;
    for i in 1..=lines.len() {
        if i == lines.len() || lines[i] != lines[a] {
            spans.push((a, i));
            a = i;
        }
    }
    spans
}

/// Where a line turns back on itself, if it does: its point farthest from its first (the
/// apex), when the track after it comes back over a metre and at least half the way out,
/// against the way it went. Two strips of a zig-zag taken as one line look like this (a turn
/// the splitter missed, a logger's line label not changed between strips); one strip and its
/// side step to the next do not (the step goes across, not back).
pub fn turned_back(xs: &[f64], ys: &[f64], span: (usize, usize)) -> Option<usize> {
    let (a, b) = span;
    if b < a + 3 || b > xs.len().min(ys.len()) {
        return None;
    }
    let dist = |i: usize, j: usize| (xs[j] - xs[i]).hypot(ys[j] - ys[i]);
    let apex = (a..b)
        .filter(|&i| dist(a, i).is_finite())
        .max_by(|&i, &j| dist(a, i).total_cmp(&dist(a, j)))?;
    let (out_m, back_m) = (dist(a, apex), dist(apex, b - 1));
    if !(back_m >= 1.0 && back_m >= 0.5 * out_m) {
        return None;
    }
    let (ox, oy) = (xs[apex] - xs[a], ys[apex] - ys[a]);
    let (rx, ry) = (xs[b - 1] - xs[apex], ys[b - 1] - ys[apex]);
    ((ox * rx + oy * ry) / (out_m * back_m) < -0.5).then_some(apex)
}

/// The warning for lines that turn back on themselves ([`turned_back`]), 0-based `lines`
/// named 1-based; None when there are none.
pub fn turned_back_warning(lines: &[usize]) -> Option<String> {
    const LISTED: usize = 8;
    if lines.is_empty() {
        return None;
    }
    let mut named: Vec<String> = lines
        .iter()
        .take(LISTED)
        .map(|l| (l + 1).to_string())
        .collect();
    if lines.len() > LISTED {
        named.push(format!("… ({} in all)", lines.len()));
    }
    Some(format!(
        "line(s) {} turn back on themselves (out and back at least half the way): each may be \
         two strips taken as one, and the map's lines and spacing wrong there",
        named.join(", ")
    ))
}

/// The survey's along-track unit vector: the mean of the lines' directions, each flipped onto
/// the first's half-plane (so up and down lines add), weighted by length.
pub fn main_axis(xs: &[f64], ys: &[f64], spans: &[(usize, usize)]) -> [f64; 2] {
    let mut sum = [0.0, 0.0];
    let mut first: Option<[f64; 2]> = None;
    for &(a, b) in spans {
        if b - a < 2 {
            continue;
        }
        let d = [xs[b - 1] - xs[a], ys[b - 1] - ys[a]];
        if !(d[0].is_finite() && d[1].is_finite()) {
            continue;
        }
        let f = *first.get_or_insert(d);
        let s = if d[0] * f[0] + d[1] * f[1] < 0.0 {
            -1.0
        } else {
            1.0
        };
        sum[0] += s * d[0];
        sum[1] += s * d[1];
    }
    let n = sum[0].hypot(sum[1]);
    if n > 0.0 {
        // Point the axis north (or east when the lines run east-west) so "up" reads naturally.
        let (ax, ay) = (sum[0] / n, sum[1] / n);
        if ay < 0.0 || (ay == 0.0 && ax < 0.0) {
            [-ax, -ay]
        } else {
            [ax, ay]
        }
    } else {
        [0.0, 1.0]
    }
}

/// True for a line walked along `axis` (its end further along than its start).
pub fn goes_up(xs: &[f64], ys: &[f64], span: (usize, usize), axis: [f64; 2]) -> bool {
    let (a, b) = span;
    let d = [xs[b - 1] - xs[a], ys[b - 1] - ys[a]];
    d[0] * axis[0] + d[1] * axis[1] >= 0.0
}

#[cfg(test)]
mod noisy_tests;

#[cfg(test)]
mod tests {
    use super::*;

    pub(super) fn zigzag(lines: usize, per: usize) -> (Vec<f64>, Vec<f64>) {
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        for l in 0..lines {
            for k in 0..per {
                let y = k as f64 * 0.1;
                xs.push(l as f64);
                ys.push(if l % 2 == 0 {
                    y
                } else {
                    (per - 1) as f64 * 0.1 - y
                });
            }
        }
        (xs, ys)
    }

    #[test]
    fn zigzag_turns_are_lines() {
        let (xs, ys) = zigzag(5, 101);
        let lines = lines_from_turns(&xs, &ys);
        let spans = line_spans(&lines);
        assert_eq!(spans.len(), 5, "{spans:?}");
        assert!(spans.iter().all(|(a, b)| b - a == 101), "{spans:?}");
        let axis = main_axis(&xs, &ys, &spans);
        assert!((axis[1] - 1.0).abs() < 1e-9);
        assert!(goes_up(&xs, &ys, spans[0], axis));
        assert!(!goes_up(&xs, &ys, spans[1], axis));
    }

    /// A zig-zag of short strips (`length_m`, 0.1 m steps, 0.5 m apart) with a few mm of
    /// jitter (a fixed pseudo-random sequence): a metre strip is still a line (a turn is
    /// judged once a line runs over [`MIN_RUN_M`]).
    fn short_noisy_zigzag(strips: usize, length_m: f64, jitter_m: f64) -> (Vec<f64>, Vec<f64>) {
        let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut noise = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0 * jitter_m
        };
        let per = (length_m / 0.1).round() as usize + 1;
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        for l in 0..strips {
            for k in 0..per {
                let y = k as f64 * 0.1;
                xs.push(l as f64 * 0.5 + noise());
                ys.push(if l % 2 == 0 { y } else { length_m - y } + noise());
            }
        }
        (xs, ys)
    }

    #[test]
    fn short_strips_with_jitter_are_lines() {
        for length_m in [0.8, 1.0, 1.2, 1.5, 2.0] {
            let (xs, ys) = short_noisy_zigzag(21, length_m, 0.005);
            let spans = line_spans(&lines_from_turns(&xs, &ys));
            assert_eq!(spans.len(), 21, "{length_m} m strips: {spans:?}");
        }
    }

    #[test]
    fn parallel_returns_are_lines() {
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        for l in 0..3 {
            for k in 0..50 {
                xs.push(l as f64);
                ys.push(k as f64 * 0.1);
            }
        }
        assert_eq!(line_spans(&lines_from_turns(&xs, &ys)).len(), 3);
    }

    #[test]
    fn labels_make_runs() {
        assert_eq!(
            lines_from_labels(&[10, 10, 20, 20, 10]),
            vec![0, 0, 1, 1, 2]
        );
    }
}
