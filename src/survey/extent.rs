//! The size of a survey's grid, found from its positioned strips before anything grid-sized is
//! allocated (the destagger's resampling, the grid itself), and refused past the cell limit
//! with the strip whose rows made it so large.

use super::grid::MAX_CELLS;
use super::pipeline::ProcessedStrip;
use super::segment::StripSpan;
use crate::echo::Num;

/// A grid past the cell limit, and the strip that stretched it most.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "a {} × {} grid of {} m cells is too large (limit {MAX_CELLS} cells): strip {strip} (samples {}–{}) runs from y = {:.1} m to {:.1} m",
    Num(*nx),
    Num(*ny),
    Num(*cell_m),
    span.start + 1,
    span.end,
    Num(*y_from_m),
    Num(*y_to_m)
)]
pub struct ExtentError {
    pub nx: f64,
    pub ny: f64,
    pub cell_m: f64,
    /// 1-based strip number.
    pub strip: usize,
    /// Its samples (indices into the samples mapped), for the caller to name by line.
    pub span: StripSpan,
    pub y_from_m: f64,
    pub y_to_m: f64,
}

/// Cells of a grid over `[lo, hi]` at `cell_m` along one axis (infinite when not finite).
fn cells_along(lo: f64, hi: f64, cell_m: f64) -> f64 {
    let n = ((hi - lo) / cell_m).floor() + 1.0;
    if n.is_finite() {
        n.max(1.0)
    } else {
        f64::INFINITY
    }
}

/// Checks that the strips' points, moved by up to `margin_m` (the destagger), fit a grid of
/// `cell_m` cells within [`MAX_CELLS`].
pub fn check_extent(
    strips: &[ProcessedStrip],
    cell_m: f64,
    margin_m: f64,
) -> Result<(), ExtentError> {
    let (mut xlo, mut xhi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut ylo, mut yhi) = (f64::INFINITY, f64::NEG_INFINITY);
    // The strip with the longest y run names the rows.
    let mut longest: Option<(usize, f64, f64)> = None;
    for (k, s) in strips.iter().enumerate() {
        let ys = s.bins.iter().map(|b| b.y_m).filter(|y| y.is_finite());
        let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| {
            (lo.min(y), hi.max(y))
        });
        if lo > hi {
            continue;
        }
        let x = s.report.geometry.x_m;
        xlo = xlo.min(x);
        xhi = xhi.max(x);
        ylo = ylo.min(lo);
        yhi = yhi.max(hi);
        if longest.is_none_or(|(_, a, b)| hi - lo > b - a) {
            longest = Some((k, lo, hi));
        }
    }
    let Some((k, y_from_m, y_to_m)) = longest else {
        return Ok(());
    };
    let margin = margin_m.max(0.0);
    let nx = cells_along(xlo, xhi, cell_m);
    let ny = cells_along(ylo - margin, yhi + margin, cell_m);
    if nx * ny <= MAX_CELLS as f64 {
        return Ok(());
    }
    Err(ExtentError {
        nx,
        ny,
        cell_m,
        strip: strips[k].report.geometry.index + 1,
        span: strips[k].report.span,
        y_from_m,
        y_to_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::survey::pipeline::process_strip;
    use crate::survey::plan::Plan;
    use crate::survey::position::PositionMode;

    fn strip(index: usize, times: &[f64]) -> ProcessedStrip {
        let plan = Plan {
            strips: 2,
            spacing_m: 1.0,
            speed_m_s: 1.0,
            rate_hz: 10.0,
            ..Plan::default()
        };
        let span = StripSpan {
            start: 100 * index,
            end: 100 * index + times.len(),
        };
        let totals = vec![50_000.0; times.len()];
        process_strip(
            &plan,
            index,
            span,
            times,
            &totals,
            PositionMode::Pace,
            None,
            0.0,
            0.1,
        )
    }

    #[test]
    fn a_walked_survey_fits_and_a_stretched_strip_is_named() {
        let times: Vec<f64> = (0..100).map(|i| i as f64 * 0.1).collect();
        let fine = [strip(0, &times), strip(1, &times)];
        assert_eq!(check_extent(&fine, 0.25, 0.5), Ok(()));
        let mut wild = times.clone();
        wild[99] = 1e8;
        let e = check_extent(&[strip(0, &times), strip(1, &wild)], 0.25, 0.5).unwrap_err();
        assert_eq!((e.strip, e.span.start, e.span.end), (2, 100, 200));
        // 2 columns (x = 0 and 1 m at 0.25 m: 5 cells) × 4e8 rows.
        assert_eq!(e.nx, 5.0);
        assert!(e.ny > 4e8, "{e}");
        assert!(e.to_string().contains("samples 101–200"), "{e}");
    }
}
