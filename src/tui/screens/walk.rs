//! Walk: large prompts for each strip and turn, the pace, the detected orientation and strip
//! count, corrected |B| live, and the anomaly map filling in strip by strip.

use super::{bar, lines, mmss};
use crate::survey::plan::{Pattern, Plan};
use crate::tui::app::{App, TURN_S};
use crate::tui::ports::Orientation;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Paragraph, Widget};

/// Which way strip `n` (1-based, as the prompts count) is walked.
fn direction(plan: &Plan, n: usize) -> &'static str {
    if plan.strip_goes_up(n.saturating_sub(1)) {
        "north"
    } else {
        "south"
    }
}

/// The two prompt lines for where the walk stands.
pub fn prompts(app: &App) -> (String, String) {
    let plan = &app.setup.plan;
    let total = plan.strips;
    let p = &app.walk.progress;
    let next = p.strips_done + 1;
    if p.strips_done >= total {
        return (
            format!("All {total} strips walked"),
            "Press Enter for the map (u undoes the last strip)".into(),
        );
    }
    match p.orientation {
        Orientation::Scan => (
            format!(
                "Strip {next}/{total}: scan orientation, walk {}",
                direction(plan, next)
            ),
            format!(
                "Steady pace, {:.1} m/s, {:.0} m to go to the strip's end",
                plan.speed_m_s,
                (app.setup.length_m() - position_m(app).unwrap_or(0.0)).max(0.0)
            ),
        ),
        _ if p.strips_done == 0 => (
            format!(
                "Strip 1/{total}: hold the sensor in scan orientation, walk {}",
                direction(plan, 1)
            ),
            "Stand at the start corner; the strip begins when the sensor is turned to scan".into(),
        ),
        _ => (
            format!(
                "End of strip {}: turn to idle, step {:.2} m right",
                p.strips_done, plan.spacing_m
            ),
            format!(
                "Then turn to scan and walk {} for strip {next}/{total}",
                direction(plan, next)
            ),
        ),
    }
}

/// Where along the current strip the operator should be by now, m (time × pace).
fn position_m(app: &App) -> Option<f64> {
    let start = app.walk.progress.strip_started_t?;
    let now = app.last_t?;
    Some(((now - start) * app.setup.plan.speed_m_s).clamp(0.0, app.setup.length_m()))
}

/// Seconds behind (+) or ahead (−) of the plan's schedule.
fn behind_schedule_s(app: &App) -> Option<f64> {
    let start = app.walk.started_t?;
    let now = app.last_t?;
    let plan = &app.setup.plan;
    if app.walk.progress.strips_done >= plan.strips {
        return None;
    }
    let strip_s = app.setup.length_m() / plan.speed_m_s;
    // Between strips: a turn to idle, the step across, a turn back to scan (and for a parallel
    // pattern the walk back), as `survey::plan::Plan::expected_duration_s` counts it.
    let back_s = match plan.pattern {
        Pattern::ZigZag => 0.0,
        Pattern::Parallel => strip_s,
    };
    let gap_s = 2.0 * TURN_S + plan.spacing_m / plan.speed_m_s + back_s;
    let done = app.walk.progress.strips_done as f64;
    let in_strip = match (
        app.walk.progress.orientation,
        app.walk.progress.strip_started_t,
    ) {
        (Orientation::Scan, Some(s)) => (now - s).min(strip_s),
        _ => 0.0,
    };
    let expected_now = done * (strip_s + gap_s) + in_strip;
    Some((now - start) - expected_now)
}

pub fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let t = app.cfg.theme;
    if let Some(e) = &app.walk.error {
        lines(
            area,
            buf,
            vec![
                Line::from(""),
                Line::styled(" The walk cannot be tracked:", t.bad()),
                Line::from(format!("  {e}")),
                Line::from(""),
                Line::styled(
                    "  The samples are still recorded. Esc goes back to the setup.",
                    t.dim(),
                ),
            ],
        );
        return;
    }
    let (p1, p2) = prompts(app);
    let boxed = Rect::new(area.x, area.y, area.width, 4);
    Paragraph::new(vec![
        Line::styled(format!(" {p1}"), t.prompt()),
        Line::from(format!(" {p2}")),
    ])
    .block(Block::default().borders(Borders::ALL))
    .render(boxed, buf);

    let progress = &app.walk.progress;
    let orient = match progress.orientation {
        Orientation::Scan => Span::styled("scan", t.good()),
        Orientation::Idle => Span::styled("idle", t.warn()),
        Orientation::Unknown => Span::styled("not yet known", t.dim()),
    };
    let pos = position_m(app);
    let bw = if area.width < 100 { 10 } else { 18 };
    let pace_bar = match (progress.orientation, pos) {
        (Orientation::Scan, Some(m)) => format!(
            "{} {:>4.1}/{:.0} m",
            bar(m / app.setup.length_m(), bw),
            m,
            app.setup.length_m()
        ),
        _ => format!("{} turning", bar(0.0, bw)),
    };
    let schedule = match behind_schedule_s(app) {
        Some(s) if s > 3.0 => Span::styled(format!("behind plan by {}", mmss(s)), t.warn()),
        Some(s) if s < -3.0 => Span::styled(format!("ahead of plan by {}", mmss(-s)), t.warn()),
        Some(_) => Span::styled("on plan", t.good()),
        None => Span::styled("", t.dim()),
    };
    let status = if let Some((why, _)) = &app.link.lost {
        Line::from(vec![Span::styled(
            format!(" SOURCE LOST ({why}): keep still; recording resumes when it is back "),
            t.bad(),
        )])
    } else {
        Line::from(vec![
            Span::styled(" Strips ", t.dim()),
            Span::raw(format!(
                "{}/{}  ",
                progress.strips_done, app.setup.plan.strips
            )),
            Span::styled("Sensor ", t.dim()),
            orient,
            Span::styled("  Pace ", t.dim()),
            Span::raw(pace_bar),
            Span::raw("  "),
            schedule,
        ])
    };
    lines(
        Rect::new(area.x, area.y + 4, area.width, 1),
        buf,
        vec![status],
    );

    let label = Rect::new(area.x, area.y + 5, 16, 1);
    Line::styled(" Corrected |B|", t.dim()).render(label, buf);
    let sw = area.width.saturating_sub(18);
    let values = app.walk.corrected.tail(sw as usize);
    crate::tui::widgets::spark::Spark {
        values: &values,
        theme: t,
    }
    .render(Rect::new(area.x + 17, area.y + 5, sw, 2), buf);

    let map_area = Rect::new(
        area.x,
        area.y + 7,
        area.width,
        area.height.saturating_sub(7),
    );
    if let Some(s) = &app.walk.survey {
        crate::tui::widgets::map::LiveMapView {
            map: s.map(),
            cursor: None,
            theme: t,
        }
        .render(map_area, buf);
    }
}
