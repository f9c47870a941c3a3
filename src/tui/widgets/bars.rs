//! The frame around every screen: step bar, key hints, status bar, and the overlays (help, quit
//! confirmation, terminal too small).

use crate::tui::app::{App, Step};
use crate::tui::keys::{BINDINGS, bindings_for};
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Clear, Paragraph, Widget, Wrap};

/// Smallest usable terminal.
pub const MIN_COLS: u16 = 80;
pub const MIN_ROWS: u16 = 24;

/// "fluxmap  Warm-up › Spin › ..." with the current step highlighted.
pub fn step_bar(app: &App, area: Rect, buf: &mut Buffer) {
    let t = app.cfg.theme;
    let mut spans = vec![Span::styled(" fluxmap ", t.title()), Span::raw(" ")];
    for (i, s) in Step::ALL.iter().enumerate() {
        if i > 0 {
            spans.push(Span::styled(" > ", t.dim()));
        }
        let style = if *s == app.step {
            t.selected()
        } else {
            t.dim()
        };
        spans.push(Span::styled(format!(" {} ", s.title()), style));
    }
    Line::from(spans).render(area, buf);
}

/// Key hints of the current screen, from the key table.
pub fn hint_bar(app: &App, area: Rect, buf: &mut Buffer) {
    let t = app.cfg.theme;
    let mut spans = Vec::new();
    for b in bindings_for(app.step).filter(|b| !b.label.is_empty()) {
        spans.push(Span::styled(format!(" {} ", b.key), t.key()));
        spans.push(Span::raw(format!(" {}  ", b.label)));
    }
    Line::from(spans).render(area, buf);
}

/// Source, rate, parse errors, drops, session path and the recording indicator.
pub fn status_bar(app: &App, area: Rect, buf: &mut Buffer) {
    let t = app.cfg.theme;
    buf.set_style(area, t.bar());
    let rate = app
        .link
        .status
        .rate_hz
        .or(app.link.measured.rate_hz)
        .map_or("-- Hz".to_string(), |r| format!("{r:.0} Hz"));
    let (rec, rec_style) = if app.link.lost.is_some() {
        ("! SOURCE LOST", t.bad())
    } else if app.record_error.is_some() {
        ("! NOT SAVING", t.bad())
    } else if app.recorder.path().is_some() {
        ("● REC", t.bad())
    } else {
        ("○ not recording", t.bar())
    };
    let path = app
        .recorder
        .path()
        .map_or_else(|| "no session".to_string(), |p| p.display().to_string());
    let rest = format!(
        " │ {} │ errors {} │ drops {} │ ",
        rate, app.link.status.parse_errors, app.link.status.drops
    );
    // The recording indicator must always show: a long source name gives way to it.
    let room = (area.width as usize)
        .saturating_sub(1 + rest.chars().count() + rec.chars().count() + 1)
        .max(4);
    let left = format!(" {}{rest}", shortened(&app.cfg.source_name, room));
    let line = Line::from(vec![
        Span::styled(left, t.bar()),
        Span::styled(rec, rec_style),
        Span::styled(format!(" │ {path}"), t.bar()),
    ]);
    line.render(area, buf);
}

/// `name` in at most `room` characters: without its options (`?baud=…`) first, then its end
/// after an ellipsis (the device's own name is at the end of its path).
fn shortened(name: &str, room: usize) -> String {
    if name.chars().count() <= room {
        return name.to_string();
    }
    let bare = name.split('?').next().unwrap_or(name);
    let n = bare.chars().count();
    if n <= room {
        return bare.to_string();
    }
    let tail: String = bare.chars().skip(n + 1 - room).collect();
    format!("…{tail}")
}

fn centered(area: Rect, w: u16, h: u16) -> Rect {
    let w = w.min(area.width);
    let h = h.min(area.height);
    Rect::new(
        area.x + (area.width - w) / 2,
        area.y + (area.height - h) / 2,
        w,
        h,
    )
}

/// Every binding of this screen and the global ones, with one line of help each.
pub fn help_overlay(app: &App, area: Rect, buf: &mut Buffer) {
    let t = app.cfg.theme;
    let rows: Vec<Line> = BINDINGS
        .iter()
        .filter(|b| b.applies_to(app.step) && !b.help.is_empty())
        .map(|b| {
            Line::from(vec![
                Span::styled(format!(" {:>6} ", b.key), t.key()),
                Span::raw(format!("  {}", b.help)),
            ])
        })
        .collect();
    let h = rows.len() as u16 + 4;
    let r = centered(area, 76, h);
    Clear.render(r, buf);
    let mut lines = rows;
    lines.push(Line::from(""));
    lines.push(Line::styled(" any key closes this help", t.dim()));
    Paragraph::new(lines)
        .block(
            Block::default()
                .borders(Borders::ALL)
                .title(format!(" Keys: {} ", app.step.title())),
        )
        .render(r, buf);
}

pub fn quit_overlay(app: &App, area: Rect, buf: &mut Buffer) {
    let t = app.cfg.theme;
    let r = centered(area, 44, 5);
    Clear.render(r, buf);
    Paragraph::new(vec![
        Line::styled("Quit fluxmap?", t.prompt()),
        Line::from("The session is flushed and closed."),
        Line::from(vec![
            Span::styled(" y ", t.key()),
            Span::raw(" quit    any other key: stay"),
        ]),
    ])
    .block(Block::default().borders(Borders::ALL))
    .render(r, buf);
}

/// Below 80×24 the screens do not fit: say so instead of drawing them cramped.
pub fn too_small(app: &App, area: Rect, buf: &mut Buffer) {
    let t = app.cfg.theme;
    let text = vec![
        Line::styled("Terminal too small", t.warn()),
        Line::from(format!(
            "fluxmap needs at least {MIN_COLS}×{MIN_ROWS}; this one is {}×{}.",
            area.width, area.height
        )),
        Line::from("Enlarge the window or reduce the font size."),
        Line::from("Recording goes on meanwhile; q then y quits."),
    ];
    Paragraph::new(text)
        .wrap(Wrap { trim: true })
        .render(area, buf);
}

#[cfg(test)]
mod tests {
    use super::shortened;

    #[test]
    fn a_long_source_name_gives_way_from_its_options_then_its_start() {
        assert_eq!(shortened("sim", 10), "sim");
        assert_eq!(
            shortened("serial:/dev/ttyUSB0?baud=115200", 20),
            "serial:/dev/ttyUSB0"
        );
        assert_eq!(
            shortened("serial:/tmp/user/work/p2/mag?baud=115200", 12),
            "…work/p2/mag"
        );
        assert_eq!(
            shortened("serial:/tmp/user/work/p2/mag", 12)
                .chars()
                .count(),
            12
        );
    }
}
