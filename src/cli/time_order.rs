//! What a recording's time order ([`TimeOrder`]: steps back, repeated stamps, rows written
//! twice) means for each command's result: refused where the time base cannot support it,
//! said in the result where the answer still holds. Read whole or streamed, a file is counted
//! the same (the scan is fed in row order), so each path decides the same.
//!
//! - `calibrate`: a smear undone by turn rates taken along the rows' times needs rows in time
//!   order at a known spacing. With the stamps used (each derivative window checked), a step
//!   back or a repeat is a window left out like a gap: sound, said. With the stamps too
//!   irregular to use, the rows' order is taken at the median spacing, which is the rows'
//!   spacing only when no stamp repeats or goes back (pairs sharing a stamp made it twice the
//!   real one: the turn rate halved, the smear four times what it is): refused. Coarse stamps
//!   of a steady sampler (`calib::coarse_stamps`) were re-stamped at the rate's spacing: said.
//!   Rows written
//!   twice give a staircase for the derivatives whichever way: refused. Without dynamics the
//!   time base only gives the median turn rate and the averaging window: said.
//! - `apply` corrects row by row, so its rows are sound whatever their order: said, and that
//!   the output keeps it. Its `--window` is counted in rows by the typical step (the median
//!   of the positive steps, which leaves repeats out): with many repeats it would average a
//!   fraction of the seconds asked, so it is refused.
//! - `evaluate`'s figures take the rows as they come: said, with what the window spans.

use crate::calib::{CalibReport, TurnRatesFrom};
use crate::io::readers::TimeOrder;
use crate::io::readers::order::REPEATED_SHARE_FOR_SECONDS;
use anyhow::bail;
use std::path::Path;

/// With the spacing taken from the rate, the share of rows repeating the row before exactly
/// from which the file is taken for one written twice: a third (every row twice is a half;
/// quantised readings of a slow turn under shared stamps repeat far less often).
const DUPLICATED_SHARE_WITH_RATE: f64 = 1.0 / 3.0;

/// The judgement of a calibration on the time order of its files (each named): refused
/// (nothing is to be written) or the warnings for its report.
pub(super) fn judge_calibration(
    files: &[(&Path, &TimeOrder)],
    report: &CalibReport,
) -> anyhow::Result<Vec<String>> {
    let mut notes = Vec::new();
    for (path, order) in files {
        let Some(said) = order.sentence(&path.display().to_string()) else {
            continue;
        };
        let dynamics = report.turn_rates != TurnRatesFrom::NotUsed;
        // Coarse stamps (the rate's spacing taken) repeat a row exactly now and then where the
        // readings are quantised and the stamp is shared: only a share like a log written
        // twice (half its rows) is the staircase.
        let written_twice = match report.turn_rates {
            TurnRatesFrom::Rate => {
                order.duplicated.count as f64 >= DUPLICATED_SHARE_WITH_RATE * order.steps as f64
            }
            _ => order.duplicated.count > 0,
        };
        if dynamics && written_twice {
            bail!(
                "calibration refused: {said}: rows written twice (a log joined onto itself?) make a staircase of the turn rates the sensor's smear is undone by: remove the repeated rows"
            );
        }
        if report.turn_rates == TurnRatesFrom::RowOrder {
            bail!(
                "calibration refused: {said}: the stamps are too irregular to take the turn rates the sensor's smear is undone by, and the rows' order is not their time at one spacing where stamps repeat or go back: drop the t column and give the sampler's --rate HZ, or fix the stamps"
            );
        }
        let consequence = match report.turn_rates {
            TurnRatesFrom::Stamps => {
                "the derivative windows over them were left out, as over a gap in the time stamps"
            }
            TurnRatesFrom::Rate => {
                "the turn rates were taken at the spacing the rate gives, not from these stamps"
            }
            _ => "the turn rate and the averaged figures take the rows as they come",
        };
        notes.push(format!("{said}: {consequence}"));
    }
    Ok(notes)
}

/// `apply`'s judgement: the warning to print (None for rows in order), or a refusal of a
/// `--window` the stamps cannot count.
pub(super) fn judge_apply(
    order: &TimeOrder,
    file: &Path,
    window_s: Option<f64>,
) -> anyhow::Result<Option<String>> {
    let Some(said) = order.sentence(&file.display().to_string()) else {
        return Ok(None);
    };
    if let Some(w) = window_s
        && order.repeated_share() > REPEATED_SHARE_FOR_SECONDS
    {
        bail!(
            "{said}: a --window of {} s would average about {} s of these rows (its rows are counted by the typical step, which leaves repeated stamps out): drop --window, or fix the stamps; nothing was written",
            crate::echo::Num(w),
            seconds_spanned(order, w)
        );
    }
    Ok(Some(format!(
        "{said}: the output keeps the input's order and stamps (each row is corrected as it comes)"
    )))
}

/// `evaluate`'s note on a file's time order (None for rows in order).
pub(super) fn note_for_evaluate(order: &TimeOrder, file: &Path, window_s: f64) -> Option<String> {
    let said = order.sentence(&file.display().to_string())?;
    let mut note = format!("{said}: the figures take the rows as they come");
    if window_s > 0.0 && order.repeated_share() > REPEATED_SHARE_FOR_SECONDS {
        note.push_str(&format!(
            "; the averaged ones span about {} s of these rows, not {} s",
            seconds_spanned(order, window_s),
            crate::echo::Num(window_s)
        ));
    }
    Some(note)
}

/// About how many seconds a window of `window_s` counted by the typical step spans of rows
/// whose stamps repeat at `order`'s share: the rows come 1/(1 − share) times as fast.
fn seconds_spanned(order: &TimeOrder, window_s: f64) -> String {
    let s = window_s * (1.0 - order.repeated_share());
    let text = format!("{:.3}", crate::echo::Num(s));
    if text.contains('e') {
        return text;
    }
    text.trim_end_matches('0').trim_end_matches('.').to_string()
}
