//! `map`'s judgement of a survey's time stamps ([`crate::survey::coarse_times`]): coarse stamps
//! of a steady sampler are re-stamped evenly and said; stamps all equal, or coarse at an uneven
//! rate, are refused naming the time column, before anything is written.

use crate::io::readers::Recording;
use crate::survey::coarse_times::{Stamps, judge_stamps};
use anyhow::bail;

/// What to do instead, said with each refusal.
const INSTEAD: &str = "fix the time column, or drop it and give the sampler's rate with --rate HZ";

/// Re-stamps `rec` evenly when its stamps are coarse stamps of a steady sampler (the warning
/// for the report), refuses stamps the samples cannot be placed by.
pub(super) fn settle_coarse_stamps(rec: &mut Recording) -> anyhow::Result<Option<String>> {
    if !rec.has_time {
        return Ok(None);
    }
    let file = rec.path.display();
    match judge_stamps(&rec.samples) {
        Stamps::Fine => Ok(None),
        Stamps::AllEqual { t_s } => bail!(
            "{file}: every row's time (the time column) is {t_s} s: the samples cannot be placed along the strips by it; {INSTEAD}"
        ),
        Stamps::Uneven { steps, zero_steps } => bail!(
            "{file}: the time column is coarser than the sampler ({zero_steps} of {steps} steps repeat a stamp) and the rows per stamp are not steady: the samples cannot be placed along the strips by it; {INSTEAD}"
        ),
        Stamps::Steady(c) => {
            rec.samples = c.restamp(&rec.samples);
            for m in &mut rec.markers {
                m.t = c.time_of(m.index);
            }
            Ok(Some(format!("{file}: {}", c.note())))
        }
    }
}
