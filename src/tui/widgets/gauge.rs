//! The angular-rate gauge: how fast the sensor turns against the fastest its bandwidth allows.

use crate::tui::theme::Theme;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Style};
use ratatui::widgets::Widget;

pub struct RateGauge {
    pub rate_deg_s: f64,
    pub limit_deg_s: f64,
    pub theme: Theme,
}

impl RateGauge {
    /// True when the operator must slow down.
    pub fn too_fast(&self) -> bool {
        self.limit_deg_s.is_finite() && self.rate_deg_s > self.limit_deg_s
    }
}

impl Widget for RateGauge {
    fn render(self, area: Rect, buf: &mut Buffer) {
        if area.width < 8 || area.height == 0 {
            return;
        }
        let w = area.width as usize - 2;
        // Full scale: 1.5 × the limit, so "too fast" is visibly past the mark.
        let full = if self.limit_deg_s.is_finite() && self.limit_deg_s > 0.0 {
            1.5 * self.limit_deg_s
        } else {
            180.0
        };
        let rate = if self.rate_deg_s.is_finite() {
            self.rate_deg_s.max(0.0)
        } else {
            0.0
        };
        let filled = ((rate / full).min(1.0) * w as f64).round() as usize;
        let mark = (self.limit_deg_s.is_finite() && self.limit_deg_s > 0.0)
            .then(|| ((self.limit_deg_s / full) * w as f64).round() as usize);
        let colour = if self.too_fast() {
            Color::LightRed
        } else if mark.is_some_and(|m| filled as f64 > 0.8 * m as f64) {
            Color::Yellow
        } else {
            Color::Green
        };
        let fill_style = if self.theme.color {
            Style::new().fg(self.theme.color_of(colour))
        } else {
            Style::new()
        };
        buf.set_string(area.x, area.y, "▕", self.theme.dim());
        for i in 0..w {
            let (ch, style) = if Some(i) == mark {
                ('│', self.theme.text())
            } else if i < filled {
                ('█', fill_style)
            } else {
                ('░', self.theme.dim())
            };
            if let Some(cell) = buf.cell_mut((area.x + 1 + i as u16, area.y)) {
                cell.set_char(ch).set_style(style);
            }
        }
        buf.set_string(area.x + 1 + w as u16, area.y, "▏", self.theme.dim());
    }
}
