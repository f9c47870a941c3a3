//! Drawing the app: `impl Widget for &App`. Rendering only reads state.

use super::app::{App, Step};
use super::screens;
use super::widgets::bars;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::text::Line;
use ratatui::widgets::Widget;

impl Widget for &App {
    fn render(self, area: Rect, buf: &mut Buffer) {
        if area.width < bars::MIN_COLS || area.height < bars::MIN_ROWS {
            bars::too_small(self, area, buf);
            if let Some(d) = self.dialog {
                screens::dialog::render(self, d, area, buf);
            }
            if self.cfg.theme.ascii {
                super::widgets::ascii::asciify(area, buf);
            }
            return;
        }
        let top = Rect::new(area.x, area.y, area.width, 1);
        let hints = Rect::new(area.x, area.bottom() - 2, area.width, 1);
        let status = Rect::new(area.x, area.bottom() - 1, area.width, 1);
        let mut body = Rect::new(area.x, area.y + 1, area.width, area.height - 3);
        bars::step_bar(self, top, buf);
        // Loss is never missed: it goes over every screen, above its content.
        if let Some((text, style)) = bars::loss_banner(self) {
            let h = bars::draw_banner(&text, style, body, buf);
            body.y += h;
            body.height -= h;
        }
        // A degraded GNSS fix matters while walking: its banner is the walk's.
        if self.step == Step::Walk
            && let Some(d) = &self.gnss.warning
        {
            let style = match d {
                super::gnss_view::Degraded::Lost(_) | super::gnss_view::Degraded::NoFix { .. } => {
                    self.cfg.theme.bad()
                }
                _ => self.cfg.theme.warn(),
            };
            let h = bars::draw_banner(&d.banner(), style, body, buf);
            body.y += h;
            body.height -= h;
        }
        if let Some(n) = &self.notice {
            let r = Rect::new(body.x, body.bottom() - 1, body.width, 1);
            Line::styled(format!(" {n}"), self.cfg.theme.warn()).render(r, buf);
            body.height -= 1;
        }
        match self.step {
            Step::Warmup => screens::warmup::render(self, body, buf),
            Step::Spin => screens::spin::render(self, body, buf),
            Step::Review => screens::review::render(self, body, buf),
            Step::SurveySetup => screens::setup::render(self, body, buf),
            Step::Walk => screens::walk::render(self, body, buf),
            Step::Map => screens::map::render(self, body, buf),
        }
        bars::hint_bar(self, hints, buf);
        bars::status_bar(self, status, buf);
        if self.help_open {
            bars::help_overlay(self, area, buf);
        }
        if let Some(d) = self.dialog {
            screens::dialog::render(self, d, area, buf);
        }
        if self.cfg.theme.ascii {
            super::widgets::ascii::asciify(area, buf);
        }
    }
}
