//! One file per screen. Each `render` reads the app and draws into the body area.

pub mod dialog;
pub mod map;
pub mod review;
pub mod setup;
pub mod spin;
pub mod walk;
pub mod warmup;

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Widget, Wrap};

/// A number with thin grouping of thousands: 45 123.4
pub fn grouped(v: f64, decimals: usize) -> String {
    if !v.is_finite() {
        return "--".into();
    }
    let s = format!("{:.*}", decimals, v.abs());
    let (int, frac) = match s.split_once('.') {
        Some((i, f)) => (i.to_string(), format!(".{f}")),
        None => (s.clone(), String::new()),
    };
    let mut out = String::new();
    for (i, ch) in int.chars().enumerate() {
        if i > 0 && (int.len() - i) % 3 == 0 {
            out.push(' ');
        }
        out.push(ch);
    }
    let sign = if v < 0.0 { "-" } else { "" };
    format!("{sign}{out}{frac}")
}

/// Like [`grouped`], but a small value is not shown as a bare 0: below one unit of the last
/// decimal it is written in scientific notation (`4.4e-2`), so a variance of 0.04 nT² does not
/// read "0.0" beside a std of 0.21.
pub fn precise(v: f64, decimals: usize) -> String {
    let shown_to = 10f64.powi(-(decimals as i32));
    if v.is_finite() && v != 0.0 && v.abs() < shown_to {
        format!("{v:.1e}")
    } else {
        grouped(v, decimals)
    }
}

/// "label   value" on one line, the label dimmed and padded.
pub fn kv<'a>(label: &str, value: impl Into<Span<'a>>, label_style: Style) -> Line<'a> {
    Line::from(vec![
        Span::styled(format!("{label:<16}"), label_style),
        value.into(),
    ])
}

/// Draws lines from the top of `area`, a line too long for the width wrapped at a space onto
/// the next row (no sentence cut at the edge), clipped at the bottom.
pub fn lines(area: Rect, buf: &mut Buffer, lines: Vec<Line>) {
    Paragraph::new(lines)
        .wrap(Wrap { trim: false })
        .render(area, buf);
}

/// A horizontal bar `▕████░░░░▏` of `frac` (0..1) in `width` columns.
pub fn bar(frac: f64, width: usize) -> String {
    let w = width.saturating_sub(2);
    let f = if frac.is_finite() {
        frac.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let n = (f * w as f64).round() as usize;
    format!("▕{}{}▏", "█".repeat(n), "░".repeat(w - n))
}

/// `text` broken at spaces into lines of at most `width` characters (a word longer than a line
/// is cut): no sentence is cut off at the screen's edge.
pub fn wrap_words(text: &str, width: usize) -> Vec<String> {
    let width = width.max(1);
    let mut out = Vec::new();
    let mut line = String::new();
    for word in text.split(' ').filter(|w| !w.is_empty()) {
        let (lw, ww) = (line.chars().count(), word.chars().count());
        if lw > 0 && lw + 1 + ww > width {
            out.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
        while line.chars().count() > width {
            let head: String = line.chars().take(width).collect();
            line = line.chars().skip(width).collect();
            out.push(head);
        }
    }
    if !line.is_empty() || out.is_empty() {
        out.push(line);
    }
    out
}

/// m:ss of a duration in seconds.
pub fn mmss(s: f64) -> String {
    let s = if s.is_finite() { s.max(0.0) } else { 0.0 };
    let total = s.round() as u64;
    if total >= 3600 {
        format!(
            "{}:{:02}:{:02}",
            total / 3600,
            total % 3600 / 60,
            total % 60
        )
    } else {
        format!("{}:{:02}", total / 60, total % 60)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grouping() {
        assert_eq!(grouped(45123.44, 1), "45 123.4");
        assert_eq!(grouped(-1234567.0, 0), "-1 234 567");
        assert_eq!(grouped(12.0, 0), "12");
        assert_eq!(grouped(f64::NAN, 1), "--");
        assert_eq!(precise(0.0441, 1), "4.4e-2");
        assert_eq!(precise(0.0, 1), "0.0");
        assert_eq!(precise(1.2, 1), "1.2");
        assert_eq!(precise(0.5, 1), "0.5");
        assert_eq!(precise(62_619.5, 1), "62 619.5");
        assert_eq!(mmss(900.0), "15:00");
        assert_eq!(mmss(3725.0), "1:02:05");
        assert_eq!(bar(0.5, 12), "▕█████░░░░░▏");
        assert_eq!(
            wrap_words("press Space to start the strip", 12),
            ["press Space", "to start the", "strip"]
        );
        assert_eq!(wrap_words("", 5), [""]);
        assert_eq!(wrap_words("abcdefgh", 3), ["abc", "def", "gh"]);
    }
}
