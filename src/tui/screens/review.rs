//! Review: the before/after table (p-p, variance, std; with and without the moving average),
//! coverage, what was left out and why, warnings, and the optional validation spin.

use super::{grouped, lines, precise};
use crate::calib::Quality;
use crate::tui::app::App;
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Cell, Row, Table, Widget};

pub fn render(app: &App, area: Rect, buf: &mut Buffer) {
    let t = app.cfg.theme;
    let Some(review) = &app.review else {
        lines(area, buf, vec![Line::from(" No spin to review yet.")]);
        return;
    };
    let report = match &review.result {
        Ok(r) => r,
        Err(e) => {
            let w = area.width.saturating_sub(4) as usize;
            let mut l = vec![
                Line::from(""),
                Line::styled(" The spin was refused:", t.bad()),
                Line::from(""),
            ];
            for chunk in super::wrap_words(&e.to_string(), w) {
                l.push(Line::from(format!("  {chunk}")));
            }
            l.push(Line::from(""));
            l.push(Line::styled(
                "  Press r to spin again, or Esc to go back and add to this spin.",
                t.prompt(),
            ));
            lines(area, buf, l);
            return;
        }
    };
    let (b, a) = (&report.quality_before, &report.quality_after);
    let win = if a.window_s > 0.0 {
        format!("{} s avg", a.window_s)
    } else {
        "no avg".into()
    };
    lines(
        Rect::new(area.x, area.y, area.width, 2),
        buf,
        vec![Line::styled(
            format!(
                " Calibration fitted: |B| spread {} → {} nT p-p. Enter accepts and saves it.",
                grouped(b.ptp_nt, 0),
                grouped(a.ptp_nt, 1)
            ),
            t.prompt(),
        )],
    );
    let heads = [
        "raw".to_string(),
        "corrected".to_string(),
        format!("raw {win}"),
        format!("corr. {win}"),
    ];
    type Figure = fn(&Quality) -> f64;
    let figures: [(&str, Figure, Figure, usize); 3] = [
        ("p-p, nT", |q| q.ptp_nt, |q| q.ptp_avg_nt, 1),
        (
            "variance, nT²",
            |q| q.variance_nt2,
            |q| q.variance_avg_nt2,
            1,
        ),
        ("std, nT", |q| q.std_nt, |q| q.std_avg_nt, 2),
    ];
    let cells: Vec<(&str, [String; 4])> = figures
        .iter()
        .map(|&(name, f, avg, d)| {
            (
                name,
                [
                    precise(f(b), d),
                    precise(f(a), d),
                    precise(avg(b), d),
                    precise(avg(a), d),
                ],
            )
        })
        .collect();
    // Each column as wide as its widest figure or heading, the figures right-aligned: a
    // thousands group is set off by one space, so columns stand two or more apart (seen at
    // 80×24: a raw variance of millions was cut and ran into the next column).
    let mut widths = heads.each_ref().map(|h| h.chars().count());
    for (_, row) in &cells {
        for (w, c) in widths.iter_mut().zip(row) {
            *w = (*w).max(c.chars().count());
        }
    }
    let label_w = 14;
    let room = usize::from(area.width.saturating_sub(2));
    let figures_w: usize = label_w + widths.iter().sum::<usize>();
    let gap = (1..=3u16)
        .rev()
        .find(|g| figures_w + 4 * usize::from(*g) <= room)
        .unwrap_or(1);
    let right = |text: String, style: ratatui::style::Style| {
        Cell::from(Line::styled(text, style).alignment(ratatui::layout::Alignment::Right))
    };
    let header = Row::new(
        std::iter::once(Cell::from(""))
            .chain(heads.into_iter().map(|h| right(h, t.title())))
            .collect::<Vec<_>>(),
    )
    .style(t.title());
    let rows: Vec<Row> = cells
        .into_iter()
        .map(|(name, [rb, ra, rab, raa])| {
            Row::new(vec![
                Cell::from(name.to_string()),
                right(rb, ratatui::style::Style::default()),
                right(ra, t.good()),
                right(rab, ratatui::style::Style::default()),
                right(raa, t.good()),
            ])
        })
        .collect();
    let constraint = |w: usize| Constraint::Length(w as u16);
    let table = Table::new(
        rows,
        std::iter::once(constraint(label_w))
            .chain(widths.into_iter().map(constraint))
            .collect::<Vec<_>>(),
    )
    .column_spacing(gap)
    .header(header);
    let table_area = Rect::new(area.x + 1, area.y + 2, area.width.saturating_sub(2), 4);
    Widget::render(table, table_area, buf);

    let mut l = vec![
        Line::from(vec![
            Span::styled(" Coverage  ", t.dim()),
            Span::raw(format!("{:.0} %   ", 100.0 * report.coverage.fraction())),
            Span::styled("Samples  ", t.dim()),
            Span::raw(format!(
                "{} used of {}   ",
                grouped(report.samples_used as f64, 0),
                grouped(report.samples_total as f64, 0)
            )),
            Span::styled("|B|  ", t.dim()),
            Span::raw(format!("{} nT", grouped(report.field_nt, 1))),
        ]),
        Line::from(vec![
            Span::styled(" Method    ", t.dim()),
            Span::raw(format!(
                "{}  ({}, condition {:.1})",
                report.method,
                report.turn_rate_text(),
                report.condition_number
            )),
        ]),
    ];
    l.push(Line::from(vec![
        Span::styled(" Fit       ", t.dim()),
        Span::raw(format!(
            "{}; {:.0} % observable",
            report.fit_quality.label(),
            100.0 * report.observability.ratio.min(1.0)
        )),
    ]));
    for s in &report.per_spin {
        l.push(Line::from(vec![
            Span::styled("           ", t.dim()),
            Span::raw(format!(
                "{}: std {} nT alone, {} nT united",
                s.name,
                s.alone_std_nt
                    .map_or_else(|| "refused".to_string(), |v| grouped(v, 2)),
                grouped(s.united_std_nt, 2)
            )),
        ]));
    }
    if report.left_out.iter().all(|x| x.count == 0) {
        l.push(Line::from(vec![
            Span::styled(" Left out  ", t.dim()),
            Span::raw("nothing"),
        ]));
    } else {
        for (i, lo) in report.left_out.iter().filter(|x| x.count > 0).enumerate() {
            l.push(Line::from(vec![
                Span::styled(if i == 0 { " Left out  " } else { "           " }, t.dim()),
                Span::raw(format!(
                    "{}: {}",
                    grouped(lo.count as f64, 0),
                    lo.reason.describe()
                )),
            ]));
        }
    }
    for w in &report.warnings {
        l.push(Line::styled(format!(" Warning   {w}"), t.warn()));
    }
    match &review.validation {
        None => l.push(Line::styled(
            " Validation: none yet (v spins again to check the fit on held-out data)",
            t.dim(),
        )),
        Some(Ok(q)) => {
            let fit_std = report.quality_after.std_nt;
            let agrees = validation_agrees(q.std_nt, fit_std);
            let verdict = if agrees {
                format!("agrees with the fit ({} nT std in it)", grouped(fit_std, 2))
            } else {
                format!(
                    "worse than the fit ({} nT std in it): spin again away from iron, or redo",
                    grouped(fit_std, 2)
                )
            };
            let text = format!(
                "held-out spin, corrected: {} nT p-p, {} nT² variance, {} nT std; {verdict}",
                grouped(q.ptp_nt, 1),
                precise(q.variance_nt2, 1),
                grouped(q.std_nt, 2)
            );
            let style = if agrees { t.good() } else { t.warn() };
            let inner = area.width.saturating_sub(13) as usize;
            for (i, row) in super::wrap_words(&text, inner).into_iter().enumerate() {
                let label = if i == 0 {
                    " Validation "
                } else {
                    "            "
                };
                l.push(Line::from(vec![
                    Span::styled(label, t.dim()),
                    Span::styled(row, style),
                ]));
            }
        }
        Some(Err(e)) => l.push(Line::styled(format!(" Validation: {e}"), t.warn())),
    }
    if let Some(Err(e)) = &review.saved {
        l.push(Line::styled(format!(" Not saved: {e}"), t.bad()));
    }
    lines(
        Rect::new(
            area.x,
            area.y + 7,
            area.width,
            area.height.saturating_sub(7),
        ),
        buf,
        l,
    );
}

/// Whether a held-out spin's corrected |B| std agrees with the fit's own (on its training
/// spin), nT. The rule: at most 1.5 × the fit's std plus 0.05 nT. A fit that generalises leaves
/// the same sensor noise on any spin (the two stds differ by their sampling spread, a few %,
/// and by what the orientations covered differ); the 0.05 nT keeps a near-noiseless fit from
/// failing on a hundredth of a nT. Seen: 0.40 nT held out against 0.20 in the fit is worse.
fn validation_agrees(held_out_std_nt: f64, fit_std_nt: f64) -> bool {
    held_out_std_nt.is_finite() && held_out_std_nt <= 1.5 * fit_std_nt + 0.05
}
