//! Survey setup: strips, spacing, length, pace, pattern and segmentation, with derived figures.

use super::{grouped, lines};
use crate::survey::plan::Pattern;
use crate::tui::app::{App, Field};
use crate::tui::ports::SegmentMethod;
use crate::tui::widgets::bars::shortened_path;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};

fn value(app: &App, f: Field) -> String {
    let p = &app.setup.plan;
    match f {
        Field::Strips => format!("{}", p.strips),
        Field::Spacing => format!("{:.2} m", p.spacing_m),
        Field::Length => format!("{:.0} m", app.setup.length_m()),
        Field::Pace => format!("{:.1} m/s", p.speed_m_s),
        Field::Pattern => match p.pattern {
            Pattern::ZigZag => "zig-zag (up one strip, down the next)".into(),
            Pattern::Parallel => "parallel (every strip walked north)".into(),
        },
        Field::Segmentation => match app.setup.segmentation {
            SegmentMethod::Heading => "heading (scan vs idle orientation)".into(),
            SegmentMethod::Markers => "markers (Space at each strip's start and end)".into(),
            SegmentMethod::Both => "both (disagreements reported)".into(),
        },
    }
}

fn name(f: Field) -> &'static str {
    match f {
        Field::Strips => "Strips",
        Field::Spacing => "Spacing",
        Field::Length => "Strip length",
        Field::Pace => "Pace",
        Field::Pattern => "Pattern",
        Field::Segmentation => "Segmentation",
    }
}

pub fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let t = app.cfg.theme;
    let p = &app.setup.plan;
    let length_m = app.setup.length_m();
    let mut l = vec![
        Line::from(""),
        Line::styled(
            " Plan the survey: ↑↓ choose, ←→ change, Enter starts walking",
            t.prompt(),
        ),
        Line::from(""),
    ];
    for (i, f) in Field::ALL.iter().enumerate() {
        let style = if i == app.setup_field {
            t.selected()
        } else {
            t.text()
        };
        l.push(Line::from(vec![
            Span::styled(format!("   {:<14}", name(*f)), t.dim()),
            Span::styled(format!(" {} ", value(app, *f)), style),
        ]));
    }
    let (per_m, duration) = app.plan_figures();
    let width_m = p.width_m();
    l.push(Line::from(""));
    l.push(Line::styled("   Derived", t.title()));
    l.push(Line::from(vec![
        Span::styled(format!("   {:<14}", "Area"), t.dim()),
        Span::raw(format!(
            " {:.1} m × {:.0} m = {} m²",
            width_m,
            length_m,
            grouped(width_m * length_m, 0)
        )),
    ]));
    l.push(Line::from(vec![
        Span::styled(format!("   {:<14}", "Samples/metre"), t.dim()),
        Span::raw(match per_m {
            Some(n) => format!(
                " {}  (one every {:.1} mm along a strip)",
                grouped(n, 0),
                1000.0 / n
            ),
            None => " -- (sample rate not known yet)".into(),
        }),
    ]));
    // The walk's time (not the session's: no warm-up, no spin), in words: "4:47" reads as
    // hours and minutes as well as minutes and seconds.
    l.push(Line::from(vec![
        Span::styled(format!("   {:<14}", "Walk time"), t.dim()),
        Span::raw(match duration {
            Some(d) => {
                let strips_s = p.strips as f64 * length_m / p.speed_m_s;
                format!(
                    " about {}: {} on the strips, {} between them",
                    min_s(d),
                    min_s(strips_s),
                    min_s(d - strips_s)
                )
            }
            None => " --".into(),
        }),
    ]));
    if app.calibration.is_none() {
        l.push(Line::from(""));
        l.push(Line::styled(
            "   No calibration yet: Esc goes back to the spin.",
            t.warn(),
        ));
    } else if let Some(path) = &app.calibration_path {
        // Its start gives way to an ellipsis: the file's name, at the end, stays readable.
        let label = format!("   {:<14} ", "Calibration");
        let room = (area.width as usize).saturating_sub(label.chars().count() + 1);
        let shown = shortened_path(&path.display().to_string(), room, t.ascii);
        l.push(Line::from(""));
        l.push(Line::from(vec![
            Span::styled(label, t.dim()),
            Span::raw(shown),
        ]));
    }
    lines(area, buf, l);
}

/// A time in words, rounded to the second: "47 s", "4 min", "4 min 47 s", "1 h 2 min".
fn min_s(s: f64) -> String {
    let total = if s.is_finite() {
        s.max(0.0).round() as u64
    } else {
        0
    };
    let (h, m, sec) = (total / 3600, total % 3600 / 60, total % 60);
    match (h, m, sec) {
        (0, 0, sec) => format!("{sec} s"),
        (0, m, 0) => format!("{m} min"),
        (0, m, sec) => format!("{m} min {sec} s"),
        (h, 0, _) => format!("{h} h"),
        (h, m, _) => format!("{h} h {m} min"),
    }
}
