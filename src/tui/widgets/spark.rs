//! A sparkline of a trace with its range written beside it (block glyphs only).

use crate::tui::theme::Theme;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::widgets::{Sparkline, Widget};

pub struct Spark<'a> {
    pub values: &'a [f64],
    pub theme: Theme,
}

/// Values scaled to 1..=100 over their own range (a flat line sits at the bottom).
pub fn scaled(values: &[f64]) -> Vec<u64> {
    let lo = values.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = values.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let span = hi - lo;
    values
        .iter()
        .map(|v| {
            if span > 0.0 && span.is_finite() {
                1 + ((v - lo) / span * 99.0).round() as u64
            } else {
                1
            }
        })
        .collect()
}

impl Widget for Spark<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let w = area.width as usize;
        let tail = &self.values[self.values.len().saturating_sub(w)..];
        let data = scaled(tail);
        Sparkline::default()
            .data(&data)
            .max(100)
            .style(self.theme.spark())
            .render(area, buf);
    }
}

/// "48 000.0 … 48 030.0 nT": the range a sparkline spans.
pub fn range_text(values: &[f64]) -> String {
    let lo = values.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = values.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    if lo.is_finite() && hi.is_finite() {
        format!(
            "{} … {} nT",
            crate::tui::screens::grouped(lo, 1),
            crate::tui::screens::grouped(hi, 1)
        )
    } else {
        String::new()
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn scaled_spans_the_range() {
        let s = super::scaled(&[45_000.0, 45_010.0, 45_005.0]);
        assert_eq!(s, vec![1, 100, 51]);
        assert_eq!(super::scaled(&[3.0, 3.0]), vec![1, 1]);
    }
}
