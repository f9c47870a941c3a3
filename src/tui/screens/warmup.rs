//! Warm-up: a countdown from the profile's warm-up time and the drift of |B| over the last
//! minute (over what there is of it, and said so, in the first minute); "stable" when the drift
//! is small. `s` skips (recorded as an event).

use super::{bar, grouped, kv, lines, mmss};
use crate::tui::app::{App, STABLE_DRIFT_NT_PER_MIN};
use crate::tui::widgets::spark::Spark;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::Widget;

/// The span the drift and the trace are taken over, in words: "over the last minute" once the
/// trace holds one (its 60 one-second means), else the whole seconds it holds ("over the last
/// 29 s" after 30 s: the second being filled is not in yet), and "so far" before the first.
fn span_words(covered_s: f64) -> String {
    if covered_s >= 59.5 {
        "over the last minute".into()
    } else if covered_s >= 0.5 {
        format!("over the last {covered_s:.0} s")
    } else {
        "so far".into()
    }
}

pub fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let t = app.cfg.theme;
    let total = app.warmup_total_s();
    let left = app.warmup_remaining_s();
    let done = left <= 0.0;
    let drift = app.drift_nt_per_min();
    let stable = app.drift_stable();
    let prompt = if (done || stable) && app.calibration.is_some() {
        // Enter skips the spin (`leave_warmup`): a calibration is in use.
        "The sensor is ready: press Enter to plan the survey (calibrated, no spin)"
    } else if done || stable {
        "The sensor is ready: press Enter to start the spin"
    } else {
        "Let the sensor warm up: keep it still, away from iron"
    };
    let span = span_words(app.warmup.minute.covered_s());
    let drift_text = match drift {
        None => Span::styled("measuring (needs 10 s of data)", t.dim()),
        Some(d) => Span::raw(format!("{d:+.2} nT/min {span}")),
    };
    let verdict = match drift {
        None => Span::styled("", t.dim()),
        Some(_) if stable => Span::styled("stable", t.good()),
        Some(_) => Span::styled(
            format!("not yet stable (below {STABLE_DRIFT_NT_PER_MIN} nT/min)"),
            t.warn(),
        ),
    };
    let now_b = app
        .raw
        .last()
        .map_or("--".to_string(), |b| format!("{} nT", grouped(b, 1)));
    let minute: Vec<f64> = app.warmup.minute.points().map(|p| p.1).collect();
    let w = (area.width as usize).saturating_sub(20).min(60);
    let frac = if total > 0.0 { 1.0 - left / total } else { 1.0 };
    let mut l = vec![
        Line::from(""),
        Line::styled(format!(" {prompt}"), t.prompt()),
        Line::from(""),
        kv(
            "  Time left",
            format!("{}  of {}", mmss(left), mmss(total)),
            t.dim(),
        ),
        kv("", bar(frac, w), t.dim()),
        kv("  Drift of |B|", drift_text, t.dim()),
        kv("", verdict, t.dim()),
        kv("  |B| now", now_b, t.dim()),
        Line::from(""),
        Line::styled(
            format!(
                "  |B| {span}   {}",
                crate::tui::widgets::spark::range_text(&minute)
            ),
            t.dim(),
        ),
    ];
    if app.warmup.skipped {
        l.push(Line::styled("  warm-up skipped", t.warn()));
    }
    lines(area, buf, l);
    let spark_y = area.y + 10;
    if area.bottom() > spark_y + 3 {
        let h = (area.bottom() - spark_y - 2).min(6);
        let r = Rect::new(area.x + 2, spark_y, area.width.saturating_sub(4).min(62), h);
        Spark {
            values: &minute,
            theme: t,
        }
        .render(r, buf);
        let hint = Rect::new(area.x, area.bottom() - 1, area.width, 1);
        Line::styled(
            "  Enter goes on once the time is up or |B| is stable; s skips (logged)",
            t.dim(),
        )
        .render(hint, buf);
    }
}
