//! Torn lines that still have every field: a line that lost bytes inside its last field (a UART
//! overrun, a replug mid-line) reads `…,-3456.789,-24` where the sensor sent
//! `…,-3456.789,-24567.123`, parses, and would be a sample with z wrong by tens of thousands of
//! nT. Nothing in the line itself says so; the lines before it do: a sensor prints its fields
//! the same way every time. So the shape of the stream's lines is learned from its first good
//! lines and a line that departs from it is kept as a reject naming the field:
//!
//! - **Decimals**: a field printed with the same number of decimals on nearly every one of the
//!   first [`LEARN_LINES`] lines (all but [`LEARN_SLACK`] of them, so a few lines torn while the
//!   shape is learned do not hide it, and none with more) is judged by it; a line with fewer in
//!   that field is torn. A torn field can only lose digits, so a field with more decimals than
//!   learned (or in exponent form) shows that this writer varies after all, and the field is
//!   judged no more.
//! - **Whole numbers** (a sensor sending counts): no decimals to lose, so a field whose digits
//!   drop by two or more from the line before while its value jumps by more than
//!   [`JUMP_FACTOR`] times the largest step seen so far is torn.
//!
//! A writer whose decimals vary (the shortest round trip, trailing zeros dropped) shows it within
//! the first lines and is not judged: one value in ten ends in a zero, so about 26 of 256 lines
//! have fewer decimals, and fewer than the slack's 8 come about once in a million streams. The
//! departures cannot be used to find such a writer later: a bad link tears as many lines.
//! The lines the shape is learned from are judged too: the decoder holds them back (a quarter
//! of a second at the sensors' 1–3 kHz) and, once the shape is learned, they are judged by it
//! in order ([`LineShape::settle`]), against steps that the torn ones among them cannot
//! inflate. A stream that pauses or ends sooner has them judged by what it showed, if it
//! showed at least [`LEARN_MIN`] lines; what the rule does not see: a line torn among the
//! first lines of a stream that pauses or ends before [`LEARN_MIN`] (taken, as before).
//! A sensor that starts to print its lines otherwise (fewer decimals from now on, a count that
//! moved to another range) departs on every line: after [`CHANGED_AFTER`] in a row (kept as
//! rejects) its shape is learned again.

use crate::io::line::{FieldShape, MAX_FIELDS, field_shapes};

/// Good lines the shape is learned from before any line is judged by it.
pub(super) const LEARN_LINES: u32 = 256;
/// Fewest lines a stream that pauses or ends while the shape is learned must have shown for
/// its lines to be judged by what they showed (with a slack in proportion): fewer do not tell
/// a writer of the shortest round trip (one line in ten with a decimal fewer) from a fixed one.
pub(super) const LEARN_MIN: u32 = LEARN_LINES / 2;
/// Lines among those that may depart from a field's decimals (torn ones) for it to be judged.
pub(super) const LEARN_SLACK: u32 = 8;
/// A whole-number field is torn when its value jumps by more than this many times the largest
/// step seen (and its digits drop by two or more).
pub(super) const JUMP_FACTOR: f64 = 8.0;
/// Torn lines in a row after which the stream is taken to print its lines anew (and its shape
/// is learned again): the lines before stay kept as rejects.
pub(super) const CHANGED_AFTER: u32 = 8;
/// Decimals counted while learning (more are as "varies").
const MAX_DECIMALS: usize = 20;
/// How the largest step is forgotten per line, so one fast turn does not blind the rule for the
/// rest of the day.
const STEP_DECAY: f64 = 0.999;

/// The learned shape of one field.
#[derive(Clone, Copy, Debug, Default)]
struct Field {
    /// Decimals this field's lines have (once learned); `None`: they vary, or still learning.
    decimals: Option<u8>,
    /// Lines learned with each number of decimals (the last slot: exponent form or more).
    seen: [u32; MAX_DECIMALS + 2],
    /// The line before's value and digits.
    prev: Option<(f64, u8)>,
    /// Largest step between lines (decayed), in the stream's units.
    max_step: f64,
}

/// The shape of a stream's lines, learned from its first good lines.
#[derive(Clone, Debug, Default)]
pub(super) struct LineShape {
    /// Field count of the layout learned (a new layout is learned afresh).
    fields: usize,
    learned: u32,
    /// The shape is learned and judges each line as it comes.
    judging: bool,
    /// Torn lines in a row.
    streak: u32,
    per_field: [Field; MAX_FIELDS],
}

/// What a line that parsed is, by the stream's shape.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Verdict {
    /// A sample.
    Sample,
    /// Torn, for this reason.
    Torn(String),
    /// Learned from, not yet judged: the caller holds it until [`LineShape::settle`].
    Learning,
}

/// The names of the fields of a line of `count` fields.
fn name(count: usize, i: usize) -> &'static str {
    let names: &[&str] = if count == 4 {
        &["t", "x", "y", "z"]
    } else {
        &["x", "y", "z"]
    };
    names.get(i).copied().unwrap_or("?")
}

impl LineShape {
    /// Fields of the lines whose shape is learned (or being learned); a line of another count
    /// starts it afresh, so lines held for the old one are settled first.
    pub(super) fn fields(&self) -> usize {
        self.fields
    }

    /// Enough lines are learned to judge those held ([`LineShape::settle`]).
    pub(super) fn learned_enough(&self) -> bool {
        self.learned >= LEARN_LINES && !self.judging
    }

    /// Judges a line that parsed (`values`: its fields' numbers in order, the time first when it
    /// has one). While the shape is learned, the line is learned from and held by the caller.
    pub(super) fn judge(&mut self, line: &[u8], values: &[f64]) -> Verdict {
        let mut shapes = [FieldShape::default(); MAX_FIELDS];
        let count = field_shapes(line, &mut shapes);
        if count != values.len() || count == 0 {
            return Verdict::Sample;
        }
        if count != self.fields {
            *self = LineShape {
                fields: count,
                ..LineShape::default()
            };
        }
        let shapes = &shapes[..count];
        if !self.judging {
            self.learn(shapes, values);
            return Verdict::Learning;
        }
        if let Some(reason) = self.torn(shapes, values) {
            self.streak += 1;
            if self.streak < CHANGED_AFTER {
                return Verdict::Torn(reason);
            }
            // Lines in a row depart alike: not tears (they come alone, between whole lines) but
            // a sensor that prints anew (a setting, a range changed). Learned afresh.
            *self = LineShape {
                fields: count,
                ..LineShape::default()
            };
            self.learn(shapes, values);
            return Verdict::Learning;
        }
        self.streak = 0;
        self.follow(shapes, values);
        Verdict::Sample
    }

    /// Judges the lines held while the shape was learned (`lines`: each line and its values,
    /// in order): a reason for each torn one. Called once [`LineShape::learned_enough`], or
    /// sooner when the stream pauses or ends: with fewer than [`LEARN_MIN`] lines learned,
    /// none is judged (and the learning goes on). The steps they are judged against are the
    /// largest between them but for as many as the torn ones among them can make (a torn
    /// line jumps there and back), so those do not hide themselves.
    pub(super) fn settle(&mut self, lines: &[(&[u8], &[f64])]) -> Vec<Option<String>> {
        if self.judging || self.learned < LEARN_MIN {
            return vec![None; lines.len()];
        }
        let slack = LEARN_SLACK * self.learned / LEARN_LINES;
        for f in &mut self.per_field[..self.fields] {
            f.decimals = fixed_decimals(&f.seen, self.learned, slack);
        }
        self.judging = true;
        let mut shaped = Vec::with_capacity(lines.len());
        for &(line, values) in lines {
            let mut shapes = [FieldShape::default(); MAX_FIELDS];
            let count = field_shapes(line, &mut shapes);
            // Lines the shape did not learn from (another count) are no business of it.
            shaped
                .push((count == self.fields && values.len() == count).then_some((shapes, values)));
        }
        for (i, f) in self.per_field[..self.fields].iter_mut().enumerate() {
            let mut steps: Vec<f64> = shaped
                .iter()
                .flatten()
                .map(|(_, v)| v[i])
                .collect::<Vec<_>>()
                .windows(2)
                .map(|w| (w[1] - w[0]).abs())
                .filter(|d| d.is_finite())
                .collect();
            steps.sort_by(|a, b| b.total_cmp(a));
            f.max_step = steps
                .get((2 * slack) as usize)
                .or(steps.last())
                .copied()
                .unwrap_or(0.0);
            f.prev = None;
        }
        let mut verdicts = Vec::with_capacity(lines.len());
        let mut taken_any = false;
        for k in 0..shaped.len() {
            let Some((shapes, values)) = shaped[k] else {
                verdicts.push(None);
                continue;
            };
            let shapes = &shapes[..self.fields];
            if !taken_any {
                // Before any line is taken, the next line stands for the line before: a tear
                // only loses digits, so a whole line is not read as torn against a torn one.
                let next = shaped[k + 1..].iter().flatten().next();
                for (i, f) in self.per_field[..self.fields].iter_mut().enumerate() {
                    f.prev = next.map(|(s, v)| (v[i], s[i].int_digits));
                }
            }
            let reason = self.torn(shapes, values);
            if reason.is_none() {
                taken_any = true;
                self.follow(shapes, values);
            }
            verdicts.push(reason);
        }
        verdicts
    }

    fn learn(&mut self, shapes: &[FieldShape], values: &[f64]) {
        for (f, s) in self.per_field.iter_mut().zip(shapes) {
            let slot = s
                .decimals
                .map_or(MAX_DECIMALS + 1, |d| (d as usize).min(MAX_DECIMALS + 1));
            f.seen[slot] += 1;
        }
        self.learned += 1;
        self.step(shapes, values);
    }

    /// Notes the line's values as the line before the next one, and the steps.
    fn step(&mut self, shapes: &[FieldShape], values: &[f64]) {
        for ((f, s), &v) in self.per_field.iter_mut().zip(shapes).zip(values) {
            if let Some((p, _)) = f.prev {
                let d = (v - p).abs();
                if d.is_finite() {
                    f.max_step = (f.max_step * STEP_DECAY).max(d);
                }
            }
            f.prev = Some((v, s.int_digits));
        }
    }

    /// A line that is not torn: a field showing more decimals than learned is judged no more.
    fn follow(&mut self, shapes: &[FieldShape], values: &[f64]) {
        for (f, s) in self.per_field.iter_mut().zip(shapes) {
            if let Some(d) = f.decimals
                && s.decimals.is_none_or(|got| got > d)
            {
                f.decimals = None;
            }
        }
        self.step(shapes, values);
    }

    /// Why the line is torn, naming the first field that says so.
    fn torn(&self, shapes: &[FieldShape], values: &[f64]) -> Option<String> {
        let count = shapes.len();
        for (i, ((f, s), &v)) in self.per_field.iter().zip(shapes).zip(values).enumerate() {
            let Some(want) = f.decimals else {
                continue;
            };
            let Some(got) = s.decimals else {
                continue;
            };
            if got < want {
                let plural = |n: u8| if n == 1 { "" } else { "s" };
                return Some(format!(
                    "torn line: field {} has {got} decimal{} where this sensor's lines have {want}",
                    name(count, i),
                    plural(got)
                ));
            }
            // A byte lost inside the integer part (or the sign) keeps the decimals: the value
            // jumps far beyond the stream's steps, to what the sent value (near the line
            // before's) reads with a digit or its sign gone. A count must lose two digits, one
            // being common enough between counts.
            let lost = if want == 0 { 2 } else { 1 };
            if let Some((p, p_digits)) = f.prev
                && (v - p).abs() > JUMP_FACTOR * f.max_step
                && let Some(what) = lost_inside(v, s.int_digits, p, p_digits, f.max_step, lost)
            {
                return Some(format!(
                    "torn line: field {} has {what} (a jump of {} where steps are up to {})",
                    name(count, i),
                    (v - p).abs(),
                    f.max_step
                ));
            }
        }
        None
    }
}

/// The decimals of a field's `learned` lines, if all but `slack` had the same number and none
/// had more (a torn field only loses digits).
fn fixed_decimals(seen: &[u32; MAX_DECIMALS + 2], learned: u32, slack: u32) -> Option<u8> {
    let (mode, &most) = seen[..=MAX_DECIMALS]
        .iter()
        .enumerate()
        .max_by_key(|&(d, &n)| (n, d))?;
    let more: u32 = seen[mode + 1..].iter().sum();
    (more == 0 && most + slack >= learned).then_some(mode as u8)
}

/// What a byte lost inside the integer part or the sign of a value sent near `p` (within the
/// steps seen, `step`) left as `v` (its decimals kept): `Some(what)` when `v` reads as such a
/// value with its sign gone, or with `lost` or more of its integer digits gone (the digits
/// left in order); `None` when no such value reads as `v` (a jump to digits the sent value
/// cannot have held, as `7.000` after `5599.000`, is no tear).
fn lost_inside(v: f64, digits: u8, p: f64, p_digits: u8, step: f64, lost: u8) -> Option<String> {
    // Rounding of the values' last digits: within this, two values are one.
    let slack = step + 1e-9 * p.abs().max(1.0);
    if p < 0.0 && v >= 0.0 && (v + p).abs() <= slack {
        return Some("the other sign than the line before".into());
    }
    if (v < 0.0) != (p < 0.0) || u16::from(digits) + u16::from(lost) > u16::from(p_digits) {
        return None;
    }
    // The sent value is `whole + frac`: the decimals are `v`'s, the integer part any near `p`.
    let (a, b) = (v.abs(), p.abs());
    let frac = a.fract();
    let low = (b - slack - frac).ceil().max(0.0);
    let high = (b + slack - frac).floor();
    // None also for a NaN bound (a value out of reach of the arithmetic).
    if high.partial_cmp(&low).is_none_or(std::cmp::Ordering::is_lt) {
        return None;
    }
    let kept = format!("{}", a.trunc() as u64);
    // A jump beyond the steps with more candidates than this is taken as a tear (a stream this
    // coarse is rare, and a sign or digit count already departs).
    const MAX_CANDIDATES: f64 = 4096.0;
    let could = high - low >= MAX_CANDIDATES
        || (low as u64..=high as u64).any(|whole| {
            let sent = format!("{whole}");
            sent.len() > kept.len() && is_subsequence(kept.as_bytes(), sent.as_bytes())
        });
    could.then(|| format!("{digits} digits where the line before had {p_digits}"))
}

/// `short` is `long` with some bytes left out, the rest in order.
fn is_subsequence(short: &[u8], long: &[u8]) -> bool {
    let mut rest = long.iter();
    short.iter().all(|c| rest.any(|l| l == c))
}
