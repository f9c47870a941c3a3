//! A base station's record judged before it corrects a survey. Seen on main: a base row of
//! 99999 (a logger's no-data sentinel) was subtracted as diurnal variation and made a
//! −49,525 nT phantom target; a base in µT (≈ 45) was taken for one in nT; a base of another
//! day, or one that stopped half-way, was held flat over the survey without a word; times that
//! ran backwards were sorted into place.
//!
//! Here: the times must increase (else refused by line); the record's median must be an Earth
//! field in nT (the band `calib::units` judges readings by; else refused with the unit it
//! points to); rows a base station's field cannot have moved to are left out by line; and the
//! survey's times are held against the record's span ([`BaseCoverage`]).
//!
//! Pure: rows in, a station and verdicts out.

use super::process::{BaseStation, median};
use crate::calib::units::{likely_unit, plausible_range_nt};
use crate::profile::Units;

/// One row of a base-station file: its file line, time (s) and total field (nT as read).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaseRow {
    pub line: usize,
    pub t: f64,
    pub total_nt: f64,
}

/// How far a row may lie from the record's median, nT: the diurnal variation is tens of nT on a
/// quiet day, and a great storm moves the field by hundreds, at high latitudes by up to about
/// 2,000 nT. Further off is not the field (a logger's 99999, a 0, a glitch).
pub const BASE_RANGE_NT: f64 = 2_000.0;

/// A base station's field moves a few nT a minute, in a storm tens: a row that departs from
/// the median of its neighbours by more than this floor (a car passing the station is a local
/// disturbance, not diurnal either) plus [`BASE_MAX_RATE_NT_PER_MIN`] over the neighbours'
/// span is a spike.
pub const BASE_SPIKE_FLOOR_NT: f64 = 50.0;

/// The fastest change of the field at a base station allowed for, nT per minute (storm time).
pub const BASE_MAX_RATE_NT_PER_MIN: f64 = 20.0;

/// Neighbours on each side a row is judged against.
const SPIKE_HALF_ROWS: usize = 2;

/// Why a row is left out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BaseLeftOut {
    /// Further than [`BASE_RANGE_NT`] from the record's median (nT off).
    FarFromMedian(f64),
    /// Off its neighbours' median by `off_nt`, more than the `allowed_nt` the field can move.
    Spike { off_nt: f64, allowed_nt: f64 },
}

impl BaseLeftOut {
    pub fn describe(&self) -> String {
        match self {
            BaseLeftOut::FarFromMedian(off) => format!(
                "{off:.0} nT off the record's median, further than a base station's field moves ({BASE_RANGE_NT:.0} nT at most)"
            ),
            BaseLeftOut::Spike { off_nt, allowed_nt } => format!(
                "a spike: {off_nt:.0} nT off its neighbours, where the field moves at most {allowed_nt:.0} nT"
            ),
        }
    }
}

/// A row left out, by its line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LeftOutRow {
    pub line: usize,
    pub total_nt: f64,
    pub why: BaseLeftOut,
}

/// Why a base-station record cannot correct a survey.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BaseRefused {
    #[error(
        "--base time {t} s is not after {prev_t} s of line {prev_line}: a base station's times must increase"
    )]
    NotIncreasing {
        line: usize,
        t: f64,
        prev_line: usize,
        prev_t: f64,
    },
    #[error("{}", units_sentence(*.median, *.likely, *.range_nt))]
    Units {
        median: f64,
        likely: Option<Units>,
        range_nt: (f64, f64),
    },
    #[error("--base has no row left to correct by ({left_out} left out)")]
    NothingLeft { left_out: usize },
    #[error(
        "--base covers t {from_s}–{to_s} s and the survey runs t {survey_from_s}–{survey_to_s} s: no survey sample lies in it (another day's record, or another clock?)"
    )]
    NoOverlap {
        from_s: f64,
        to_s: f64,
        survey_from_s: f64,
        survey_to_s: f64,
    },
}

impl BaseRefused {
    /// The file line the refusal is of, if it is of one.
    pub fn line(&self) -> Option<usize> {
        match self {
            BaseRefused::NotIncreasing { line, .. } => Some(*line),
            _ => None,
        }
    }
}

fn units_sentence(median: f64, likely: Option<Units>, (lo, hi): (f64, f64)) -> String {
    let hint = match likely {
        Some(u) => {
            let k = u.to_nt_factor(None).unwrap_or(1.0);
            format!("in {u}? convert its total to nT (× {k})")
        }
        None => "convert its total to nT".into(),
    };
    format!(
        "--base reads a total field of {median:.4} (its rows' median), not an Earth field of {lo:.0}–{hi:.0} nT: the base's total is read in nT; {hint}"
    )
}

/// A record screened: the station made of the rows kept, and the rows left out.
#[derive(Clone, Debug, PartialEq)]
pub struct ScreenedBase {
    pub station: BaseStation,
    pub left_out: Vec<LeftOutRow>,
}

/// Judges the rows of a base-station file (in file order, finite numbers).
pub fn screen_base(rows: &[BaseRow]) -> Result<ScreenedBase, BaseRefused> {
    for w in rows.windows(2) {
        if w[1].t <= w[0].t {
            return Err(BaseRefused::NotIncreasing {
                line: w[1].line,
                t: w[1].t,
                prev_line: w[0].line,
                prev_t: w[0].t,
            });
        }
    }
    let totals: Vec<f64> = rows.iter().map(|r| r.total_nt).collect();
    let m = median(&totals);
    let range_nt = plausible_range_nt(None);
    if !(range_nt.0..=range_nt.1).contains(&m) {
        return Err(BaseRefused::Units {
            median: m,
            likely: likely_unit(m, range_nt),
            range_nt,
        });
    }
    let mut left_out = Vec::new();
    let near: Vec<BaseRow> = rows
        .iter()
        .copied()
        .filter(|r| {
            let off = (r.total_nt - m).abs();
            let far = off > BASE_RANGE_NT;
            if far {
                left_out.push(LeftOutRow {
                    line: r.line,
                    total_nt: r.total_nt,
                    why: BaseLeftOut::FarFromMedian(off),
                });
            }
            !far
        })
        .collect();
    let mut kept = Vec::with_capacity(near.len());
    for (i, r) in near.iter().enumerate() {
        let a = i.saturating_sub(SPIKE_HALF_ROWS);
        let b = (i + SPIKE_HALF_ROWS + 1).min(near.len());
        let window: Vec<f64> = near[a..b].iter().map(|n| n.total_nt).collect();
        let span_min = (near[b - 1].t - near[a].t) / 60.0;
        let allowed_nt = BASE_SPIKE_FLOOR_NT + BASE_MAX_RATE_NT_PER_MIN * span_min;
        let off_nt = (r.total_nt - median(&window)).abs();
        if off_nt > allowed_nt {
            left_out.push(LeftOutRow {
                line: r.line,
                total_nt: r.total_nt,
                why: BaseLeftOut::Spike { off_nt, allowed_nt },
            });
        } else {
            kept.push((r.t, r.total_nt));
        }
    }
    left_out.sort_by_key(|l| l.line);
    if kept.is_empty() {
        return Err(BaseRefused::NothingLeft {
            left_out: left_out.len(),
        });
    }
    Ok(ScreenedBase {
        station: BaseStation::new(kept),
        left_out,
    })
}

/// The survey's times against a base record's span, fed in any order: how many samples lie
/// outside it (by more than the record's own step, across which it interpolates anyway).
#[derive(Clone, Debug, PartialEq)]
pub struct BaseCoverage {
    from_s: f64,
    to_s: f64,
    tolerance_s: f64,
    samples: usize,
    before: Span,
    after: Span,
}

/// The samples on one side of the record: how many, and their times' extent.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Span {
    n: usize,
    min_s: f64,
    max_s: f64,
}

impl Span {
    const EMPTY: Span = Span {
        n: 0,
        min_s: f64::INFINITY,
        max_s: f64::NEG_INFINITY,
    };
    fn push(&mut self, t: f64) {
        self.n += 1;
        self.min_s = self.min_s.min(t);
        self.max_s = self.max_s.max(t);
    }
}

impl BaseCoverage {
    /// For `base` (not empty: [`screen_base`] keeps at least one row).
    pub fn new(base: &BaseStation) -> BaseCoverage {
        let (from_s, to_s) = match (base.t.first(), base.t.last()) {
            (Some(a), Some(b)) => (*a, *b),
            _ => (f64::NAN, f64::NAN),
        };
        let steps: Vec<f64> = base.t.windows(2).map(|w| w[1] - w[0]).collect();
        let tolerance_s = if steps.is_empty() {
            0.0
        } else {
            median(&steps)
        };
        BaseCoverage {
            from_s,
            to_s,
            tolerance_s,
            samples: 0,
            before: Span::EMPTY,
            after: Span::EMPTY,
        }
    }

    /// One survey sample's time (a non-finite one is not counted).
    pub fn push(&mut self, t: f64) {
        if !t.is_finite() {
            return;
        }
        self.samples += 1;
        if t < self.from_s - self.tolerance_s {
            self.before.push(t);
        } else if t > self.to_s + self.tolerance_s {
            self.after.push(t);
        }
    }

    /// Refused when no sample lies in the record; the warning for those outside it, if any
    /// (their correction is the record's nearest value held, not a measurement).
    pub fn verdict(&self) -> Result<Option<String>, BaseRefused> {
        let outside = self.before.n + self.after.n;
        if outside == 0 {
            return Ok(None);
        }
        if outside == self.samples {
            let (a, b) = (self.before, self.after);
            return Err(BaseRefused::NoOverlap {
                from_s: self.from_s,
                to_s: self.to_s,
                survey_from_s: a.min_s.min(b.min_s),
                survey_to_s: a.max_s.max(b.max_s),
            });
        }
        let mut spans = Vec::new();
        if self.before.n > 0 {
            spans.push(format!(
                "{} before it, t {}–{} s, given its first value",
                self.before.n, self.before.min_s, self.before.max_s
            ));
        }
        if self.after.n > 0 {
            spans.push(format!(
                "{} after it, t {}–{} s, given its last value",
                self.after.n, self.after.min_s, self.after.max_s
            ));
        }
        Ok(Some(format!(
            "the base station covers t {}–{} s only: {outside} of {} survey samples ({:.0} %) lie outside it ({}): their diurnal correction is held, not measured",
            self.from_s,
            self.to_s,
            self.samples,
            100.0 * outside as f64 / self.samples as f64,
            spans.join("; ")
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A quiet base at 1 Hz: 45,000 nT and a slow sway of 3 nT.
    fn quiet(n: usize) -> Vec<BaseRow> {
        (0..n)
            .map(|k| BaseRow {
                line: k + 2,
                t: k as f64,
                total_nt: 45_000.0 + 3.0 * (k as f64 / 60.0).sin(),
            })
            .collect()
    }

    #[test]
    fn a_sentinel_a_glitch_and_a_run_of_sentinels_are_left_out_by_line() {
        let mut rows = quiet(300);
        rows[50].total_nt = 99_999.0;
        rows[120].total_nt += 400.0;
        for r in &mut rows[200..210] {
            r.total_nt = 99_999.0;
        }
        let s = screen_base(&rows).unwrap();
        let lines: Vec<usize> = s.left_out.iter().map(|l| l.line).collect();
        let mut want = vec![52, 122];
        want.extend(202..212);
        assert_eq!(lines, want);
        assert_eq!(s.station.t.len(), 300 - 12);
        // The storm-time sway of a real record is kept: 20 nT a minute.
        let storm: Vec<BaseRow> = (0..600)
            .map(|k| BaseRow {
                line: k + 2,
                t: k as f64,
                total_nt: 45_000.0 + 20.0 * k as f64 / 60.0,
            })
            .collect();
        assert!(screen_base(&storm).unwrap().left_out.is_empty());
    }

    #[test]
    fn a_base_in_microtesla_or_with_times_back_is_refused() {
        let ut: Vec<BaseRow> = quiet(10)
            .into_iter()
            .map(|r| BaseRow {
                total_nt: r.total_nt / 1000.0,
                ..r
            })
            .collect();
        let e = screen_base(&ut).unwrap_err();
        assert!(matches!(
            e,
            BaseRefused::Units {
                likely: Some(Units::MicroTesla),
                ..
            }
        ));
        assert!(e.to_string().contains("--base"), "{e}");
        let mut back = quiet(10);
        back[5].t = 2.0;
        let e = screen_base(&back).unwrap_err();
        assert!(
            matches!(e, BaseRefused::NotIncreasing { line: 7, .. }),
            "{e}"
        );
    }

    #[test]
    fn coverage_counts_the_samples_outside_and_refuses_none_inside() {
        let base = BaseStation::new((0..=100).map(|k| (k as f64, 45_000.0)).collect());
        let mut inside = BaseCoverage::new(&base);
        // Within one base step of its end: interpolated as well as held.
        (0..=1005).for_each(|k| inside.push(k as f64 * 0.1));
        assert_eq!(inside.verdict(), Ok(None));
        let mut partial = BaseCoverage::new(&base);
        (0..2000).for_each(|k| partial.push(k as f64 * 0.1));
        let w = partial.verdict().unwrap().expect("a warning");
        assert!(w.contains("989 of 2000"), "{w}");
        let mut none = BaseCoverage::new(&base);
        (0..100).for_each(|k| none.push(500.0 + k as f64));
        assert!(matches!(none.verdict(), Err(BaseRefused::NoOverlap { .. })));
    }
}
