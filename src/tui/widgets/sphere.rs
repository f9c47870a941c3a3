//! Coverage of the sphere of orientations: both hemispheres as equal-area discs.
//!
//! Each disc is a Lambert azimuthal equal-area view (upper hemisphere seen from above, lower
//! from below), so a lit patch's size on screen is its share of the sphere. Pixels are half a
//! character cell tall (`▀` with foreground = upper pixel, background = lower), which makes them
//! about square. Without colour, lit pixels are drawn as `▀`, `▄` or `█` and empty disc as `░`.

use crate::calib::SphereCoverage;
use crate::tui::theme::Theme;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Style;
use ratatui::widgets::Widget;

pub struct SphereWidget<'a> {
    pub coverage: &'a SphereCoverage,
    pub theme: Theme,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Px {
    Outside,
    Empty,
    Lit,
}

impl SphereWidget<'_> {
    /// Columns and rows the two discs need for a given disc height in rows.
    pub fn size_for_rows(rows: u16) -> (u16, u16) {
        (4 * rows + 3, rows + 1)
    }

    /// The direction seen at disc pixel (u, v) in [-1, 1]², None outside the disc.
    fn direction(u: f64, v: f64, upper: bool) -> Option<[f64; 3]> {
        let r2 = u * u + v * v;
        if r2 > 1.0 {
            return None;
        }
        let z = 1.0 - r2;
        let rho = (1.0 - z * z).max(0.0).sqrt();
        let r = r2.sqrt();
        let (cx, cy) = if r > 0.0 { (u / r, v / r) } else { (1.0, 0.0) };
        // Seen from below, the lower disc is mirrored left-right so neighbours stay neighbours.
        let (x, y, z) = if upper {
            (rho * cx, rho * cy, z)
        } else {
            (-rho * cx, rho * cy, -z)
        };
        Some([x, y, z])
    }

    fn pixel(&self, u: f64, v: f64, upper: bool) -> Px {
        match Self::direction(u, v, upper).and_then(|d| self.coverage.cell_of(d)) {
            None => Px::Outside,
            Some(i) if self.coverage.is_covered(i) => Px::Lit,
            Some(_) => Px::Empty,
        }
    }

    fn draw_disc(&self, area: Rect, buf: &mut Buffer, upper: bool) {
        let rows = area.height as usize;
        let cols = area.width as usize;
        if rows == 0 || cols == 0 {
            return;
        }
        let px_h = rows * 2;
        for row in 0..rows {
            for col in 0..cols {
                let u = (col as f64 + 0.5) / cols as f64 * 2.0 - 1.0;
                let v_top = 1.0 - (2 * row) as f64 / px_h as f64 * 2.0 - 1.0 / px_h as f64;
                let v_bot = v_top - 2.0 / px_h as f64;
                let top = self.pixel(u, v_top, upper);
                let bot = self.pixel(u, v_bot, upper);
                let (x, y) = (area.x + col as u16, area.y + row as u16);
                if let Some(cell) = buf.cell_mut((x, y)) {
                    // The same glyphs with or without colour, so a text capture shows the
                    // picture; colour only adds the grey of the empty disc.
                    let lit = (top == Px::Lit, bot == Px::Lit);
                    let in_disc = top != Px::Outside || bot != Px::Outside;
                    let ch = match lit {
                        (true, true) => '█',
                        (true, false) => '▀',
                        (false, true) => '▄',
                        (false, false) if in_disc => '░',
                        _ => ' ',
                    };
                    cell.set_char(ch);
                    if self.theme.color && in_disc {
                        let other_empty = match lit {
                            (true, false) => bot == Px::Empty,
                            (false, true) => top == Px::Empty,
                            _ => false,
                        };
                        let style = if lit.0 || lit.1 {
                            let s = Style::new().fg(self.theme.filled());
                            if other_empty {
                                s.bg(self.theme.empty())
                            } else {
                                s
                            }
                        } else {
                            Style::new().fg(self.theme.empty())
                        };
                        cell.set_style(style);
                    }
                }
            }
        }
    }
}

impl Widget for SphereWidget<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        if area.height < 3 || area.width < 10 {
            return;
        }
        // Discs about as wide (in columns) as twice their height (in rows): round on screen.
        let rows = (area.height - 1)
            .min((area.width.saturating_sub(3)) / 4)
            .max(1);
        let w = rows * 2;
        let left = Rect::new(area.x, area.y, w, rows);
        let right = Rect::new(area.x + w + 3, area.y, w, rows);
        self.draw_disc(left, buf, true);
        self.draw_disc(right, buf, false);
        let label_y = area.y + rows;
        let (up, down) = self.coverage.hemisphere_fractions();
        let style = self.theme.dim();
        buf.set_stringn(
            left.x,
            label_y,
            format!("up {:>3.0}%", 100.0 * up),
            w as usize,
            style,
        );
        buf.set_stringn(
            right.x,
            label_y,
            format!("down {:>3.0}%", 100.0 * down),
            w as usize,
            style,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_disc_pixel_maps_to_a_unit_direction_on_its_side() {
        for i in 0..41 {
            for j in 0..41 {
                let (u, v) = (i as f64 / 20.0 - 1.0, j as f64 / 20.0 - 1.0);
                for upper in [true, false] {
                    if let Some(d) = SphereWidget::direction(u, v, upper) {
                        let n = crate::sample::norm3(d);
                        assert!((n - 1.0).abs() < 1e-9);
                        assert!(if upper { d[2] >= 0.0 } else { d[2] <= 0.0 });
                    }
                }
            }
        }
    }

    #[test]
    fn full_coverage_lights_every_disc_pixel() {
        let mut c = SphereCoverage::default();
        for i in 0..200_000 {
            let z = -1.0 + 2.0 * (i as f64 + 0.5) / 200_000.0;
            let phi = i as f64 * 2.399_963;
            let r = (1.0 - z * z).sqrt();
            c.add([r * phi.cos(), r * phi.sin(), z]);
        }
        assert!(c.fraction() > 0.999);
        let area = Rect::new(0, 0, 40, 10);
        let mut buf = Buffer::empty(area);
        SphereWidget {
            coverage: &c,
            theme: Theme::MONO,
        }
        .render(area, &mut buf);
        let text: String = buf.content().iter().map(|c| c.symbol()).collect();
        assert!(!text.contains('░'), "an empty pixel under full coverage");
        assert!(text.contains('█'));
    }
}
