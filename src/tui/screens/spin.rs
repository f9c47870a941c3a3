//! Spin: what to do, the coverage of the sphere (both hemispheres), the angular-rate gauge
//! against the sensor's limit, raw |B|, and the live fit residual re-fitted every second.

use super::{bar, grouped, kv, lines};
use crate::tui::app::{App, SUGGEST_COVERAGE, SpinMode};
use crate::tui::widgets::gauge::RateGauge;
use crate::tui::widgets::spark::Spark;
use crate::tui::widgets::sphere::SphereWidget;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::Widget;

pub fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let t = app.cfg.theme;
    let cal = &app.spin.calibrator;
    let coverage = cal.coverage();
    let frac = coverage.fraction();
    let n = cal.samples().len();
    let duration = match (app.spin.started_t, app.last_t) {
        (Some(a), Some(b)) => (b - a).max(0.0),
        _ => 0.0,
    };
    let title = match app.spin.mode {
        SpinMode::Calibrate if app.spin.spins > 1 => format!(
            "Spin {} (united with the earlier ones): turn the sensor slowly through every orientation, upside down too",
            app.spin.spins
        ),
        SpinMode::Calibrate => {
            "Turn the sensor slowly through every orientation, upside down too".to_string()
        }
        SpinMode::Validate => {
            "Validation spin: every orientation again, held out of the fit".to_string()
        }
    };
    // The title wrapped under itself (a long one once went on at column 0).
    let title_lines: Vec<Line> = super::wrap_words(&title, area.width.saturating_sub(2) as usize)
        .into_iter()
        .map(|l| Line::styled(format!(" {l}"), t.prompt()))
        .collect();
    let head = title_lines.len() as u16 + 1;
    let second = if app.spin_ready() {
        Line::styled(
            "  Coverage ≥ 90 % and the residual is stable: press Enter to finish",
            t.good(),
        )
    } else {
        Line::styled(
            "  About one turn in ten seconds; away from iron, cars and fences.",
            t.dim(),
        )
    };
    let mut header = title_lines;
    header.push(second);
    lines(Rect::new(area.x, area.y, area.width, head), buf, header);
    let body = Rect::new(
        area.x + 1,
        area.y + head + 1,
        area.width - 1,
        area.height.saturating_sub(head + 1),
    );
    // The sphere takes the left part: discs of up to 12 rows.
    let disc_rows = body
        .height
        .saturating_sub(2)
        .min(12)
        .min((body.width / 2) / 4);
    let (sw, sh) = SphereWidget::size_for_rows(disc_rows);
    SphereWidget { coverage, theme: t }.render(Rect::new(body.x, body.y, sw, sh), buf);
    let right = Rect::new(
        body.x + sw + 2,
        body.y,
        body.width.saturating_sub(sw + 2),
        body.height,
    );
    let gw = (right.width as usize).saturating_sub(17).min(40);

    let rate = cal.angular_rate_deg_s();
    let limit = cal.rate_limit_deg_s();
    let gauge = RateGauge {
        rate_deg_s: rate,
        limit_deg_s: limit,
        theme: t,
    };
    let too_fast = gauge.too_fast();
    let limit_text = if limit.is_finite() {
        format!("{rate:.0} °/s  (limit {limit:.0})")
    } else {
        format!("{rate:.0} °/s  (no limit)")
    };
    let cov_style = if frac >= SUGGEST_COVERAGE {
        t.good()
    } else {
        t.text()
    };
    let residual = match (&app.spin.mode, &app.spin.last_fit) {
        // Short enough for one row at 80 columns (it once wrapped and pushed the rows below
        // onto the sparkline and the status bar).
        (SpinMode::Validate, _) => Span::styled("held out of the fit", t.dim()),
        (_, None) => Span::styled("fitting once a second…", t.dim()),
        (_, Some(Ok(f))) => Span::raw(format!("{:.2} nT rms", f.residual_rms_nt)),
        (_, Some(Err(e))) => Span::styled(short(&e.to_string(), 60), t.warn()),
    };
    let stable = if app.spin.mode == SpinMode::Validate {
        Span::styled("judged at Enter", t.dim())
    } else if app.spin.residual_stable() {
        Span::styled("stable", t.good())
    } else {
        Span::styled("settling", t.dim())
    };
    // The fitted field beside the residual's state: the two make one short line at 80 columns.
    let field = match &app.spin.last_fit {
        Some(Ok(f)) if app.spin.mode != SpinMode::Validate => {
            format!(", {} nT", grouped(f.field_nt, 0))
        }
        _ => String::new(),
    };
    let l = vec![
        kv(
            "Coverage",
            Span::styled(format!("{:>3.0} %", 100.0 * frac), cov_style),
            t.dim(),
        ),
        kv("", bar(frac / SUGGEST_COVERAGE, gw), t.dim()),
        kv("Turn rate", limit_text, t.dim()),
        Line::from(""), // the gauge goes here
        if too_fast {
            kv(
                "",
                Span::styled("SLOWER — too fast for the sensor", t.bad()),
                t.dim(),
            )
        } else {
            Line::from("")
        },
        kv("Live residual", residual, t.dim()),
        Line::from(vec![
            Span::styled(format!("{:<16}", ""), t.dim()),
            stable,
            Span::raw(field),
        ]),
        kv(
            "Samples",
            format!("{}  in {:.0} s", grouped(n as f64, 0), duration),
            t.dim(),
        ),
        kv("Raw |B|", "", t.dim()),
    ];
    lines(right, buf, l);
    if let Some(hint) = observability_hint(app) {
        let below = Rect::new(
            right.x,
            right.y + 11,
            // A blank last column: a word ending at the edge would read as cut.
            right.width.saturating_sub(1),
            right.height.saturating_sub(11),
        );
        lines(below, buf, vec![Line::styled(hint, t.warn())]);
    }
    if right.height > 4 {
        gauge.render(Rect::new(right.x + 16, right.y + 3, gw as u16, 1), buf);
    }
    if right.height > 12 {
        let values = app.raw.tail(gw);
        Spark {
            values: &values,
            theme: t,
        }
        .render(Rect::new(right.x + 16, right.y + 8, gw as u16, 2), buf);
    }
}

/// While the directions so far do not determine the fit (or it would extrapolate), the live
/// fit's turn that is missing: "turn it about its y axis too".
fn observability_hint(app: &App) -> Option<String> {
    if app.spin.mode == SpinMode::Validate {
        return None;
    }
    let Some(Ok(f)) = &app.spin.last_fit else {
        return None;
    };
    let o = &f.observability;
    if o.refused() {
        Some(format!(
            "These directions do not fix the fit yet: turn it {}.",
            o.missing_turn
        ))
    } else if o.needs_note() {
        Some(format!(
            "The fit still extrapolates: turn it {} for the best result.",
            o.missing_turn
        ))
    } else {
        None
    }
}

fn short(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else {
        let mut t: String = s.chars().take(n.saturating_sub(1)).collect();
        t.push('…');
        t
    }
}
