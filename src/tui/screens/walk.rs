//! Walk: large prompts for each strip and turn, the pace, the detected orientation and strip
//! count, corrected |B| live, and the anomaly map filling in strip by strip.

use super::{lines, mmss, wrap_words};
use crate::survey::plan::{Pattern, Plan};
use crate::tui::app::{App, TURN_S};
use crate::tui::gnss_view;
use crate::tui::ports::{Orientation, SegmentMethod};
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
    if app.setup.segmentation == SegmentMethod::Markers {
        return marker_prompts(app);
    }
    let to_go = (app.setup.length_m() - along_m(app).unwrap_or(0.0)).max(0.0);
    match p.orientation {
        Orientation::Scan => (
            format!(
                "Strip {next}/{total}: scan orientation, walk {}",
                direction(plan, next)
            ),
            format!(
                "Steady pace, {:.1} m/s, {to_go:.0} m to go to the strip's end",
                plan.speed_m_s
            ),
        ),
        _ if p.strips_done == 0 && !p.scan_reference => (
            format!(
                "Strip 1/{total}: at the corner, hold the sensor in scan orientation, press Space"
            ),
            format!(
                "Then turn to idle and back to scan: strip 1 begins at that turn (walk {})",
                direction(plan, 1)
            ),
        ),
        _ if p.strips_done == 0 => (
            format!("Strip 1/{total}: scan orientation noted; now turn the sensor to idle"),
            format!(
                "Then turn back to scan and walk {}: the strip begins at the turn",
                direction(plan, 1)
            ),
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

/// The pace puts the operator at the strip's end within this, m.
const AT_END_M: f64 = 0.05;

/// The prompts when strips are marked by hand: Space starts and ends each one.
fn marker_prompts(app: &App) -> (String, String) {
    let plan = &app.setup.plan;
    let total = plan.strips;
    let p = &app.walk.progress;
    let next = p.strips_done + 1;
    let to_go = (app.setup.length_m() - along_m(app).unwrap_or(0.0)).max(0.0);
    match p.orientation {
        // At the end by the pace counted from the Space that started it (within a sample's
        // step; not half a metre before: a Space then cut the strip short of its end).
        Orientation::Scan if to_go < AT_END_M => (
            format!("Strip {next}/{total}: at the strip's end, press Space to end the strip"),
            "Then step across to the next strip's start".into(),
        ),
        Orientation::Scan => (
            format!(
                "Strip {next}/{total}: walk {}, press Space at the strip's end",
                direction(plan, next)
            ),
            format!(
                "Steady pace, {:.1} m/s, about {to_go:.0} m to go",
                plan.speed_m_s
            ),
        ),
        // The simulated operator walks where Space says, once at the start: asked for then.
        _ if app.walk.operator_ready == Some(false) => (
            format!("Strip {next}/{total}: the simulated operator goes to its start"),
            format!(
                "Space once they stand there in scan orientation (they walk {})",
                direction(plan, next)
            ),
        ),
        _ if p.strips_done == 0 => (
            format!("Strip 1/{total}: at the start corner, press Space to start the strip"),
            format!(
                "Hold the sensor in scan orientation, walk {}; Space again ends the strip",
                direction(plan, 1)
            ),
        ),
        _ => (
            format!(
                "End of strip {}: step {:.2} m right to the next start",
                p.strips_done, plan.spacing_m
            ),
            format!(
                "Then press Space to start strip {next}/{total}, walking {}",
                direction(plan, next)
            ),
        ),
    }
}

/// Where the plan's schedule puts the operator now: (strip, 1-based, and metres along it).
fn schedule_position(app: &App) -> Option<(usize, f64)> {
    let (start, done_then) = app.walk.plan_clock?;
    let now = app.last_t?;
    let plan = &app.setup.plan;
    let strip_s = app.setup.length_m() / plan.speed_m_s;
    let period_s = strip_s + gap_s(app);
    if !(period_s.is_finite() && period_s > 0.0) {
        return None;
    }
    let elapsed = (now - start).max(0.0);
    let k = (elapsed / period_s).floor();
    let within = elapsed - k * period_s;
    let k = k as usize + done_then;
    if k >= plan.strips {
        return Some((plan.strips, app.setup.length_m()));
    }
    Some((k + 1, (within * plan.speed_m_s).min(app.setup.length_m())))
}

/// Time between strips in the plan's schedule, s: a turn to idle, the step across, a turn back
/// to scan (and for a parallel pattern the walk back), as `Plan::expected_duration_s` counts it.
fn gap_s(app: &App) -> f64 {
    let plan = &app.setup.plan;
    let back_s = match plan.pattern {
        Pattern::ZigZag => 0.0,
        Pattern::Parallel => app.setup.length_m() / plan.speed_m_s,
    };
    2.0 * TURN_S + plan.spacing_m / plan.speed_m_s + back_s
}

/// Where along the current strip the operator is: by a good GNSS fix, else by the pace, m.
fn along_m(app: &App) -> Option<f64> {
    gnss_view::gnss_along_m(app).or_else(|| position_m(app))
}

/// Where along the current strip the operator should be by now, m (time × pace).
fn position_m(app: &App) -> Option<f64> {
    let start = app.walk.progress.strip_started_t?;
    let now = app.last_t?;
    // A span held still (the source lost) is not walked.
    let walked_s = now - start - app.walk.progress.still_s;
    Some((walked_s * app.setup.plan.speed_m_s).clamp(0.0, app.setup.length_m()))
}

/// Seconds behind (+) or ahead (−) of the plan's schedule, counted from the first strip begun
/// in this run of the walk (None before it: see `WalkState::plan_clock`).
fn behind_schedule_s(app: &App) -> Option<f64> {
    let (start, done_then) = app.walk.plan_clock?;
    let now = app.last_t?;
    let plan = &app.setup.plan;
    if app.walk.progress.strips_done >= plan.strips {
        return None;
    }
    let strip_s = app.setup.length_m() / plan.speed_m_s;
    let gap_s = gap_s(app);
    // An undo below the strips kept when the clock started walks one again: behind.
    let done = app.walk.progress.strips_done as f64 - done_then as f64;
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
    if let Some(r) = &app.walk.resuming {
        return resuming(app, r, area, buf);
    }
    let (p1, p2) = prompts(app);
    let box_h = prompt_box(&p1, &p2, t, area, buf);

    let mut rows = status_lines(app, area.width);
    if app.link.lost.is_none() {
        rows.push(pace_line(app, area.width));
        if let Some(h) = heading_line(app, area.width) {
            rows.push(h);
        }
    }
    rows.extend(gnss_line(app));
    let top = area.y + box_h;
    let n_rows = rows.len() as u16;
    lines(Rect::new(area.x, top, area.width, n_rows), buf, rows);

    let spark_y = top + n_rows;
    let label = Rect::new(area.x, spark_y, 16, 1);
    Line::styled(" Corrected |B|", t.dim()).render(label, buf);
    let sw = area.width.saturating_sub(18);
    let values = app.walk.corrected.tail(sw as usize);
    crate::tui::widgets::spark::Spark {
        values: &values,
        theme: t,
    }
    .render(Rect::new(area.x + 17, spark_y, sw, 2), buf);

    let map_y = spark_y + 2;
    let map_area = Rect::new(
        area.x,
        map_y,
        area.width,
        area.bottom().saturating_sub(map_y),
    );
    if let Some(s) = &app.walk.survey {
        crate::tui::widgets::map::LiveMapView {
            map: s.map(),
            cursor: None,
            theme: t,
            position: gnss_view::map_position(app),
            may_turn: true,
        }
        .render(map_area, buf);
    }
}

/// The walk screen's boxed prompts at the top of `area`: what to do (`p1`, styled as a
/// prompt) and the detail (`p2`), each wrapped to the width. Returns the box's height.
fn prompt_box(
    p1: &str,
    p2: &str,
    t: crate::tui::theme::Theme,
    area: Rect,
    buf: &mut Buffer,
) -> u16 {
    let inner = area.width.saturating_sub(3) as usize;
    let mut prompt_lines: Vec<Line> = wrap_words(p1, inner)
        .into_iter()
        .map(|l| Line::styled(format!(" {l}"), t.prompt()))
        .collect();
    prompt_lines.extend(
        wrap_words(p2, inner)
            .into_iter()
            .map(|l| Line::from(format!(" {l}"))),
    );
    let box_h = (prompt_lines.len() as u16 + 2).min(area.height);
    Paragraph::new(prompt_lines)
        .block(Block::default().borders(Borders::ALL))
        .render(Rect::new(area.x, area.y, area.width, box_h), buf);
    box_h
}

/// While a resume rebuilds the walk: that it does, how far, and where the walk goes on (the
/// prompts of strip 1 would send the operator back to the corner).
fn resuming(app: &App, r: &crate::tui::resume::Resuming, area: Rect, buf: &mut Buffer) {
    let t = app.cfg.theme;
    let total = app.setup.plan.strips;
    let kept = r.strips_kept;
    let p1 = format!(
        "Resuming the walk: rebuilding the map of the {kept} strip(s) kept … {:.0} %",
        r.percent().floor()
    );
    let p2 = if kept >= total {
        format!("All {total} strips are walked: Enter shows the map once it is rebuilt")
    } else {
        format!(
            "Stay where you stopped; the walk goes on at strip {}/{total} when it is rebuilt",
            kept + 1
        )
    };
    let box_h = prompt_box(&p1, &p2, t, area, buf);
    let status = Line::from(vec![
        Span::styled(" Strips ", t.dim()),
        Span::raw(format!("{kept}/{total} kept  ")),
        Span::styled("the sensor keeps recording", t.dim()),
    ]);
    lines(
        Rect::new(area.x, area.y + box_h, area.width, 1),
        buf,
        vec![status],
    );
}

/// Strips walked, the sensor's orientation and the schedule (or the lost source, instead,
/// wrapped to `width`: at 80 columns its sentence ran off the edge).
fn status_lines(app: &App, width: u16) -> Vec<Line<'static>> {
    let t = app.cfg.theme;
    if let Some((why, _)) = &app.link.lost {
        let text = format!("SOURCE LOST ({why}): keep still; recording resumes when it is back");
        return wrap_words(&text, usize::from(width.saturating_sub(2)))
            .into_iter()
            .map(|l| Line::styled(format!(" {l}"), t.bad()))
            .collect();
    }
    let progress = &app.walk.progress;
    let orient = match progress.orientation {
        Orientation::Scan => Span::styled("scan", t.good()),
        Orientation::Idle => Span::styled("idle", t.warn()),
        Orientation::Unknown => Span::styled("not yet known", t.dim()),
    };
    let schedule = match behind_schedule_s(app) {
        Some(s) if s > 3.0 => Span::styled(format!("behind plan by {}", mmss(s)), t.warn()),
        Some(s) if s < -3.0 => Span::styled(format!("ahead of plan by {}", mmss(-s)), t.warn()),
        Some(_) => Span::styled("on plan", t.good()),
        None if app.walk.plan_clock.is_none() && !app.walk_complete() => Span::styled(
            format!("plan starts with strip {}", progress.strips_done + 1),
            t.dim(),
        ),
        None => Span::styled("", t.dim()),
    };
    vec![Line::from(vec![
        Span::styled(" Strips ", t.dim()),
        Span::raw(format!(
            "{}/{}  ",
            progress.strips_done, app.setup.plan.strips
        )),
        Span::styled("Sensor ", t.dim()),
        orient,
        Span::raw("  "),
        schedule,
    ])]
}

/// The pace bar over the whole survey: `●` where you are (strips done and this strip at the
/// plan's pace since it began), `▲` where the plan's schedule puts you by now.
fn pace_line(app: &App, width: u16) -> Line<'static> {
    let t = app.cfg.theme;
    let plan = &app.setup.plan;
    let length_m = app.setup.length_m();
    let total_m = (plan.strips as f64 * length_m).max(1e-9);
    let done = app.walk.progress.strips_done.min(plan.strips);
    // A good GNSS fix says where along the strip the operator is; else the pace does.
    let by_gnss = gnss_view::gnss_along_m(app);
    let here_m = along_m(app).filter(|_| app.walk.progress.orientation == Orientation::Scan);
    let you = (
        done + usize::from(here_m.is_some()).min(plan.strips - done),
        here_m,
    );
    let you_frac = (done as f64 * length_m + here_m.unwrap_or(0.0)) / total_m;
    let planned = schedule_position(app);
    // Before its clock starts the plan stands where this run's walk begins: at the strips
    // walked.
    let plan_frac = match planned {
        Some((k, m)) => Some(((k - 1) as f64 * length_m + m) / total_m),
        None => (done > 0).then(|| done as f64 * length_m / total_m),
    };
    let bw = if width < 100 { 16 } else { 30 };
    let mut you_text = match you {
        (k, Some(m)) => format!("you: strip {k}, {m:.0} m"),
        (k, None) => format!("you: {k} strips walked"),
    };
    if app.gnss.active() && you.1.is_some() {
        // With a receiver, the screen says which one places you along the strip (between
        // strips, and once all are walked, nothing does: "4 strips walked by pace" was said
        // of strips every one of which GNSS had placed).
        you_text.push_str(if by_gnss.is_some() {
            " by GNSS"
        } else {
            " by pace"
        });
    }
    // No clock yet (it starts with the first strip of this run): the plan's word agrees
    // with the strips walked (seen after a resume: "8 strips walked ▲ plan: not started").
    let plan_text = match planned {
        Some((k, m)) => format!("plan: strip {k}, {m:.0} m"),
        None if done >= plan.strips => format!("plan: all {} strips", plan.strips),
        None if done > 0 => format!("plan: from strip {}", done + 1),
        None => "plan: not started".into(),
    };
    Line::from(vec![
        Span::styled(" Pace ", t.dim()),
        Span::raw(two_mark_bar(you_frac, plan_frac, bw)),
        Span::styled(" ● ", t.good()),
        Span::raw(you_text),
        Span::styled("  ▲ ", t.warn()),
        Span::raw(plan_text),
    ])
}

/// The GNSS row (with a receiver only): the cross-track distance to the strip to walk and the
/// progress along it, or why the fix does not steer.
fn gnss_line(app: &App) -> Option<Line<'static>> {
    use gnss_view::WalkFix;
    let t = app.cfg.theme;
    let scanning = app.walk.progress.orientation == Orientation::Scan;
    // One cell has no plain stand-in for "σ": spelt out where only ASCII shows.
    let sigma = if t.ascii { "sigma" } else { "σ" };
    let (text, style) = match gnss_view::walk_fix(app)? {
        WalkFix::Steering(g) => {
            let style = if g.right_m.abs() <= gnss_view::ON_STRIP_M {
                t.good()
            } else {
                t.warn()
            };
            if scanning {
                (
                    format!("{} · {}", g.cross_track_text(), g.progress_text()),
                    style,
                )
            } else {
                let plan = &app.walk.form.as_ref().unwrap_or(&app.setup).plan;
                (format!("next: {}", g.step_text(plan)), style)
            }
        }
        WalkFix::Coarse {
            guidance: Some(g),
            sigma_m,
        } => (
            format!(
                "about {}, {sigma} {sigma_m:.1} m: too coarse to steer by",
                g.cross_track_text()
            ),
            t.warn(),
        ),
        WalkFix::Coarse {
            guidance: None,
            sigma_m,
        } => (
            format!("{sigma} {sigma_m:.1} m: too coarse to steer by or to lay out the plan"),
            t.warn(),
        ),
        WalkFix::Placing(from) => (placing_text(from), t.dim()),
        WalkFix::AllWalked => ("every strip of the plan is walked".into(), t.dim()),
        WalkFix::NoFix => ("no fix: progress by pace".into(), t.bad()),
    };
    Some(Line::from(vec![
        Span::styled(" GNSS  ", t.dim()),
        Span::styled(text, style),
    ]))
}

/// Before the plan is laid on the ground: where the operator is from the start of the strip
/// to walk, and when the plan will be laid.
fn placing_text(from: Option<gnss_view::FromStart>) -> String {
    let when = format!(
        "plan not laid yet (after {:.0} m of a strip)",
        gnss_view::FRAME_BASELINE_M
    );
    match from {
        Some(f) => format!(
            "{:.1} m from strip {}'s start; {when}",
            f.distance_m, f.strip
        ),
        None => when,
    }
}

/// A bar of `width` columns filled to `you`, with `▲` at `plan` (both fractions 0..1).
fn two_mark_bar(you: f64, plan: Option<f64>, width: usize) -> String {
    let w = width.saturating_sub(2).max(1);
    let col = |f: f64| ((f.clamp(0.0, 1.0)) * (w - 1) as f64).round() as usize;
    let y = col(if you.is_finite() { you } else { 0.0 });
    let p = plan.filter(|f| f.is_finite()).map(col);
    let mut s = String::from("▕");
    for i in 0..w {
        s.push(if i == y {
            '●'
        } else if Some(i) == p {
            '▲'
        } else if i < y {
            '█'
        } else {
            '░'
        });
    }
    s.push('▏');
    s
}

/// Full scale of the heading gauge each side of on-heading, degrees.
const HEADING_SCALE_DEG: f64 = 45.0;
/// Within this, the sensor is on heading, degrees.
const ON_HEADING_DEG: f64 = 3.0;

/// The live heading prompt (heading mode, once the scan orientation is known): the angle
/// between the field now and the scan reference, as a gauge and as "turn 12° left".
fn heading_line(app: &App, width: u16) -> Option<Line<'static>> {
    if app.setup.segmentation == SegmentMethod::Markers {
        return None;
    }
    let t = app.cfg.theme;
    let left = app.walk.progress.turn_left_deg?;
    let bw = if width < 100 { 17 } else { 31 };
    let (text, style) = if left.abs() <= ON_HEADING_DEG {
        ("on heading".to_string(), t.good())
    } else if left.abs() > 90.0 {
        (
            format!("turned {:.0}° from scan (idle)", left.abs()),
            t.dim(),
        )
    } else if left > 0.0 {
        (format!("turn {:.0}° left", left), t.warn())
    } else {
        (format!("turn {:.0}° right", -left), t.warn())
    };
    Some(Line::from(vec![
        Span::styled(" Heading ", t.dim()),
        Span::raw(heading_gauge(left, bw)),
        Span::raw(" "),
        Span::styled(text, style),
    ]))
}

/// `▕───●──┼─────▏`: the centre is on heading, `●` is where the sensor points, ±45° at the
/// ends. The operator turns towards the centre: a sensor turned right shows right of it.
fn heading_gauge(turn_left_deg: f64, width: usize) -> String {
    let w = width.saturating_sub(2).max(3) | 1;
    let mid = w / 2;
    // Turned right (the prompt says turn left) shows right of the centre.
    let pointing = (-turn_left_deg / HEADING_SCALE_DEG).clamp(-1.0, 1.0);
    let at = (mid as f64 + pointing * mid as f64).round() as usize;
    let mut s = String::from("▕");
    for i in 0..w {
        s.push(if i == at {
            '●'
        } else if i == mid {
            '┼'
        } else {
            '─'
        });
    }
    s.push('▏');
    s
}
