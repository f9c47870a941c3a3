//! Map: the anomaly map with its scale, the target list, a cursor that reads values, and the
//! export of grid, targets and PNG.

use super::{grouped, lines, wrap_words};
use crate::survey::map_warnings::outside_hull_line;
use crate::tui::app::App;
use crate::tui::widgets::map::LiveMapView;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::Widget;

pub fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let t = app.cfg.theme;
    let Some(survey) = &app.walk.survey else {
        lines(area, buf, vec![Line::from(" No survey to map.")]);
        return;
    };
    let list_w = 30.min(area.width / 3);
    // The frame the map is in when it is not the plan's (placed by the session's positions, as
    // `fluxmap map SESSION` places it), then what the map cannot show (a hole filled in from
    // the strips beside it), under it.
    let heed: Vec<String> = survey
        .frame_note()
        .map(|n| format!(" {n}"))
        .into_iter()
        .chain(survey.heed().iter().map(|h| format!(" Heed: {h}")))
        .chain(outside_hull_line(survey.targets_left_out()).map(|h| format!(" Heed: {h}")))
        .collect();
    // Wrapped here, short of the last column (a word ending there reads as cut), so the rows
    // it takes are known.
    let width = usize::from(area.width.max(2)) - 1;
    let heed: Vec<String> = heed.iter().flat_map(|h| wrap_words(h, width)).collect();
    let heed_rows = (heed.len().min(4) as u16).min(area.height.saturating_sub(8) / 2);
    let map_area = Rect::new(
        area.x,
        area.y,
        area.width - list_w - 1,
        area.height - 2 - heed_rows,
    );
    if heed_rows > 0 {
        let said = heed
            .into_iter()
            .map(|h| Line::styled(h, t.warn()))
            .collect();
        lines(
            Rect::new(area.x, area.bottom() - 2 - heed_rows, area.width, heed_rows),
            buf,
            said,
        );
    }
    LiveMapView {
        map: survey.map(),
        cursor: Some(app.map.cursor),
        theme: t,
        position: None,
        may_turn: false,
    }
    .render(map_area, buf);

    let targets = survey.targets();
    let mut l = vec![
        Line::styled(format!("Targets ({})", targets.len()), t.title()),
        Line::styled("    x m   y m    nT depth", t.dim()),
    ];
    for (i, tg) in targets.iter().enumerate() {
        let style = if app.map.target_index == Some(i) {
            t.selected()
        } else {
            t.text()
        };
        l.push(Line::styled(
            format!(
                "{:>2}{:>6.1}{:>6.1}{:>6} {}",
                i + 1,
                tg.x_m,
                tg.y_m,
                grouped(tg.amplitude_nt, 0),
                tg.depth_m.map_or("  --".into(), |d| format!("{d:.1}m"))
            ),
            style,
        ));
    }
    // Seen: "none above the noise" where `map SESSION` warned of a target fitted outside the
    // area; the list says what was left out, as `map` does.
    match (targets.is_empty(), survey.targets_left_out()) {
        (true, 0) => l.push(Line::styled("none above the noise", t.dim())),
        (true, n) => l.push(Line::styled(
            format!("none inside the walked area; {n} fitted outside it (Heed, below)"),
            t.warn(),
        )),
        (false, 0) => {}
        (false, n) => l.push(Line::styled(
            format!("{n} more fitted outside the walked area (Heed, below)"),
            t.warn(),
        )),
    }
    lines(
        Rect::new(area.right() - list_w, area.y, list_w, area.height - 2),
        buf,
        l,
    );

    let (c, r) = app.map.cursor;
    let reading = match survey.reading(c, r) {
        Some(rd) => match rd.value_nt {
            Some(v) => Span::raw(format!(
                "x {:.2} m, y {:.2} m: {} nT",
                rd.x_m,
                rd.y_m,
                grouped(v, 1)
            )),
            None => Span::styled(
                format!("x {:.2} m, y {:.2} m: no data here", rd.x_m, rd.y_m),
                t.dim(),
            ),
        },
        None => Span::styled("no grid yet", t.dim()),
    };
    let export = match &app.map.exported {
        None => Span::styled("Enter exports grid, targets and PNG", t.dim()),
        Some(Ok(files)) => Span::styled(
            format!(
                "exported: {}",
                files
                    .iter()
                    .filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned()))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            t.good(),
        ),
        Some(Err(e)) => Span::styled(format!("export failed: {e}"), t.bad()),
    };
    lines(
        Rect::new(area.x, area.bottom() - 2, area.width, 2),
        buf,
        vec![
            Line::from(vec![Span::styled(" Cursor ", t.dim()), reading]),
            Line::from(vec![Span::raw(" "), export]),
        ],
    );
}
