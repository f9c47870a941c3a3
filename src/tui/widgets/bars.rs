//! The frame around every screen: step bar, key hints, status bar, and the overlays (help, quit
//! confirmation, terminal too small).

use crate::tui::app::{App, Step};
use crate::tui::keys::{BINDINGS, bindings_for};
use crate::tui::stats::silence_s;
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

/// Recording time left below which the free space is shown, s (a day).
pub const DISK_SHOW_S: f64 = 86_400.0;
/// Recording time left below which the free space is a warning, s (an hour).
pub const DISK_WARN_S: f64 = 3_600.0;
/// The source's name keeps at least this many characters before other parts give way.
const SOURCE_MIN: usize = 14;
/// ... and at least this many whatever gives way.
const SOURCE_FLOOR: usize = 4;

/// One part of the status bar between the source and the recording flag.
struct Part {
    text: String,
    style: ratatui::style::Style,
    /// Parts of a higher rank give way first when the bar is too narrow (0: never).
    gives_way: u8,
    /// A shorter form it takes when nothing more can give way.
    short: Option<String>,
}

/// The sample rate as the bar shows it: the samples' own clock, "no data N s" after a silence,
/// and the profile's rate beside it when the sensor's is more than 5 % off it.
fn rate_part(app: &App) -> Part {
    let t = app.cfg.theme;
    if let Some(quiet) = silence_s(&app.link) {
        return Part {
            text: format!("no data {quiet:.0} s"),
            style: t.bad(),
            gives_way: 0,
            short: None,
        };
    }
    let rate = app.link.status.rate_hz.or(app.link.measured.rate_hz);
    let text = rate.map_or("-- Hz".to_string(), |r| format!("{r:.0} Hz"));
    match app.link.rate_differs_from {
        Some(p) => Part {
            // One cell has no plain stand-in for "≠": spelt out where only ASCII shows.
            text: format!("{text} {} profile {p:.0}", if t.ascii { "!=" } else { "≠" }),
            style: t.warn(),
            gives_way: 0,
            short: None,
        },
        None => Part {
            text,
            style: t.bar(),
            gives_way: 0,
            short: None,
        },
    }
}

/// Free space, once under a day of recording at the current rate; a warning under an hour.
fn disk_part(app: &App) -> Option<Part> {
    let t = app.cfg.theme;
    let room = app.recorder.disk()?;
    let left_s = room.seconds_left(app.rate_hz()?)?;
    if left_s >= DISK_SHOW_S {
        return None;
    }
    let text = format!(
        "disk {} {}",
        bytes_text(room.free_bytes),
        duration_text(left_s)
    );
    Some(if left_s < DISK_WARN_S {
        Part {
            text: format!("! {text}"),
            style: t.bad(),
            gives_way: 0,
            short: None,
        }
    } else {
        Part {
            text,
            style: t.warn(),
            gives_way: 1,
            short: None,
        }
    })
}

/// 3.2 GB, 410 MB, 12 kB.
pub fn bytes_text(b: u64) -> String {
    let b = b as f64;
    if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else if b >= 1e6 {
        format!("{:.0} MB", b / 1e6)
    } else {
        format!("{:.0} kB", b / 1e3)
    }
}

/// 5 h 20 min, 12 min, 40 s.
pub fn duration_text(s: f64) -> String {
    let s = s.max(0.0);
    if s >= 3600.0 {
        let m = (s / 60.0).floor() as u64;
        format!("{} h {:02} min", m / 60, m % 60)
    } else if s >= 60.0 {
        format!("{:.0} min", (s / 60.0).floor())
    } else {
        format!("{s:.0} s")
    }
}

/// Source, rate, parse errors, drops, free space, the recording flag and the session path.
/// The flag and the rate always show: at any width from 80 the source's name is shortened
/// first, then the counters give way; the session path takes what is left.
pub fn status_bar(app: &App, area: Rect, buf: &mut Buffer) {
    let t = app.cfg.theme;
    buf.set_style(area, t.bar());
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
    let mut parts = vec![rate_part(app)];
    parts.extend(gnss_part(app));
    let counters = [
        format!("errors {}", app.link.status.parse_errors),
        format!("drops {}", app.link.status.drops),
    ];
    parts.extend(counters.into_iter().map(|text| Part {
        text,
        style: t.bar(),
        gives_way: 2,
        short: None,
    }));
    parts.extend(disk_part(app));
    let sep = " │ ";
    let width = area.width as usize;
    let source_len = app.cfg.source_name.chars().count();
    let room_for_source = |parts: &[Part]| {
        let middle: usize = parts.iter().map(|p| p.text.chars().count() + 3).sum();
        width.saturating_sub(1 + middle + 3 + rec.chars().count() + 1)
    };
    // The counters, then the free space, give way to a name too short to read.
    while room_for_source(&parts) < SOURCE_MIN.min(source_len) {
        let Some(i) = (0..parts.len())
            .filter(|&i| parts[i].gives_way > 0)
            .max_by_key(|&i| (parts[i].gives_way, i))
        else {
            break;
        };
        parts.remove(i);
    }
    // Still too narrow: parts with a short form take it (the fix type without its HDOP).
    for i in 0..parts.len() {
        if room_for_source(&parts) >= SOURCE_FLOOR {
            break;
        }
        if let Some(short) = parts[i].short.take() {
            parts[i].text = short;
        }
    }
    let room = room_for_source(&parts).max(SOURCE_FLOOR);
    let mut spans = vec![Span::styled(
        format!(" {}", shortened(&app.cfg.source_name, room)),
        t.bar(),
    )];
    for p in parts {
        spans.push(Span::styled(sep, t.bar()));
        spans.push(Span::styled(p.text, p.style));
    }
    spans.push(Span::styled(sep, t.bar()));
    spans.push(Span::styled(rec, rec_style));
    // The path takes what is left, shortened from its start: its end names the session.
    let used: usize = spans.iter().map(|s| s.content.chars().count()).sum();
    let room = width.saturating_sub(used + sep.chars().count());
    if room > 0 {
        spans.push(Span::styled(
            format!("{sep}{}", shortened_path(&path, room, t.ascii)),
            t.bar(),
        ));
    }
    Line::from(spans).render(area, buf);
}

/// The GNSS fix as the bar shows it (with a receiver only): "RTK fixed · HDOP 0.7", a warning
/// while it is degraded, "no fix" or "GNSS lost" as a fault; the fix type alone when the bar
/// has no room for more.
fn gnss_part(app: &App) -> Option<Part> {
    let t = app.cfg.theme;
    let g = &app.gnss;
    if !g.active() {
        return None;
    }
    let now = app.link.now;
    // A good fix gives way like the free space; a degraded one, or none, is a fault.
    let (style, gives_way) = match (&g.warning, g.fresh_position(now)) {
        (_, None) => (t.bad(), 0),
        (Some(_), _) => (t.warn(), 0),
        (None, Some(_)) => (t.bar(), 1),
    };
    let (text, short) = (g.status_text(now), g.status_short(now));
    Some(Part {
        short: (short != text).then_some(short),
        text,
        style,
        gives_way,
    })
}

/// `path` in at most `room` characters: its start gives way to an ellipsis (three dots where
/// only ASCII shows: one would read as part of the path).
pub(crate) fn shortened_path(path: &str, room: usize, ascii: bool) -> String {
    let n = path.chars().count();
    if n <= room {
        return path.to_string();
    }
    let dots = if ascii { "..." } else { "…" };
    let keep = room.saturating_sub(dots.chars().count());
    let tail: String = path.chars().skip(n - keep.min(n)).collect();
    format!("{dots}{tail}")
}

/// The banner over the screen when data stop: the source lost (with its reason), no data for a
/// while, the source ended, or the disk nearly full. None while all is well.
pub fn loss_banner(app: &App) -> Option<(String, ratatui::style::Style)> {
    let t = app.cfg.theme;
    if let Some((why, since)) = &app.link.lost {
        let for_s = (app.link.now - since).max(0.0);
        return Some((
            format!(
                "SOURCE LOST for {}: {why}. Reconnecting; the session keeps what came before.",
                duration_text(for_s)
            ),
            t.bad(),
        ));
    }
    if let Some(text) = rejects_text(app) {
        return Some((text, t.warn()));
    }
    if let Some(quiet) = silence_s(&app.link) {
        return Some((
            format!(
                "NO DATA for {}: nothing from {} (cable, power, the sensor's output?). Still recording.",
                duration_text(quiet),
                app.cfg.source_name.split('?').next().unwrap_or_default()
            ),
            t.bad(),
        ));
    }
    if app.link.ended {
        return Some((
            "The source has ended (end of the file or stream): no more data.".to_string(),
            t.warn(),
        ));
    }
    let left_s = app
        .recorder
        .disk()
        .zip(app.rate_hz())
        .and_then(|(d, r)| d.seconds_left(r))?;
    (left_s < DISK_WARN_S).then(|| {
        (
            format!(
                "DISK NEARLY FULL: {} left at this rate. Free space or end the session.",
                duration_text(left_s)
            ),
            t.bad(),
        )
    })
}

/// How long after the last line rejected the banner says why, s (the bar's counter stays).
const REJECTS_SAID_S: f64 = 10.0;

/// While the source's lines are being rejected: how many and why, from the session's
/// `rejects.csv` tally (seen: a logger of 6 columns, every line refused, the screen silent).
fn rejects_text(app: &App) -> Option<String> {
    let grew_at = app.link.rejects_grew_at?;
    if app.link.now - grew_at > REJECTS_SAID_S {
        return None;
    }
    let lines = |n: u64| {
        if n == 1 {
            "1 line".to_string()
        } else {
            format!("{n} lines")
        }
    };
    Some(match app.recorder.rejects_seen() {
        Some(r) if r.of_reason == r.lines => format!(
            "{} rejected: {}. They are kept in rejects.csv in the session.",
            lines(r.lines),
            r.reason
        ),
        Some(r) => format!(
            "{} rejected, {} of them: {}. They are kept in rejects.csv in the session.",
            lines(r.lines),
            r.of_reason,
            r.reason
        ),
        None => format!(
            "{} rejected: not readings of t,x,y,z or x,y,z.",
            lines(app.link.status.parse_errors)
        ),
    })
}

/// Draws the banner across the top of `area` (wrapped to its width); returns the rows it took.
pub fn draw_banner(text: &str, style: ratatui::style::Style, area: Rect, buf: &mut Buffer) -> u16 {
    let lines: Vec<String> = wrap_words(text, area.width.saturating_sub(2) as usize)
        .into_iter()
        .map(|l| format!(" {l}"))
        .collect();
    let h = (lines.len() as u16).min(area.height);
    let r = Rect::new(area.x, area.y, area.width, h);
    buf.set_style(r, style);
    for (i, l) in lines.into_iter().take(h as usize).enumerate() {
        Line::styled(l, style).render(Rect::new(area.x, area.y + i as u16, area.width, 1), buf);
    }
    h
}

/// Words to lines of at most `width` characters; a word longer than a line (a device path)
/// is broken across lines, never cut.
fn wrap_words(text: &str, width: usize) -> Vec<String> {
    let width = width.max(8);
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    for word in text.split_whitespace() {
        let chars: Vec<char> = word.chars().collect();
        for piece in chars.chunks(width) {
            let n = cur.chars().count();
            if n > 0 && n + 1 + piece.len() > width {
                lines.push(std::mem::take(&mut cur));
            }
            if !cur.is_empty() {
                cur.push(' ');
            }
            cur.extend(piece);
        }
    }
    lines.push(cur);
    lines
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
    use super::{shortened, shortened_path, wrap_words};

    #[test]
    fn a_long_session_path_keeps_its_end() {
        let p = "/data/sessions/2026-12-13T07-00-00Z";
        assert_eq!(shortened_path(p, 80, false), p);
        assert_eq!(shortened_path(p, 21, false), "…2026-12-13T07-00-00Z");
        assert_eq!(shortened_path(p, 21, false).chars().count(), 21);
        assert_eq!(shortened_path(p, 24, true), ".../2026-12-13T07-00-00Z");
        assert_eq!(shortened_path(p, 1, false), "…");
    }

    #[test]
    fn banner_text_wraps_at_words_and_breaks_only_overlong_ones() {
        let lines = wrap_words(
            "SOURCE LOST: serial /dev/serial/by-id/usb-0123456789: gone",
            20,
        );
        assert_eq!(
            lines,
            [
                "SOURCE LOST: serial",
                "/dev/serial/by-id/us",
                "b-0123456789: gone"
            ]
        );
        assert!(lines.iter().all(|l| l.chars().count() <= 20));
    }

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
