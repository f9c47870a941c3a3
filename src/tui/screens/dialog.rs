//! The questions asked before anything leaves what is being built (a spin, a strip, a walk) or
//! the program ends, and the offer made on start (resume the last session, reuse the newest
//! calibration). Each says what happens to the data; `y` does it, any other key keeps things.

use crate::tui::app::{App, Dialog, SpinMode, Step};
use crate::tui::theme::Theme;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Clear, Widget};

/// Widest a question box gets, columns (narrower terminals get the terminal less a margin).
const MAX_WIDTH: u16 = 68;

/// A question: its title, what happens to the data, and the keys that answer it.
pub struct Question {
    pub title: String,
    pub body: Vec<String>,
    /// (key, what it does); the last one may be "any other key".
    pub answers: Vec<(&'static str, String)>,
}

/// Draws the app's open dialog over the screen.
pub fn render(app: &App, dialog: Dialog, area: Rect, buf: &mut Buffer) {
    draw_question(&question(app, dialog), app.cfg.theme, area, buf);
}

/// What the dialog asks, in the app's words.
pub fn question(app: &App, dialog: Dialog) -> Question {
    let session = app
        .recorder
        .path()
        .map(|p| p.display().to_string())
        .unwrap_or_else(|| "(not recording)".into());
    let stay = |label: &str| ("any other key", label.to_string());
    match dialog {
        Dialog::Quit => Question {
            title: "Quit fluxmap?".into(),
            body: vec![
                format!("Everything recorded is kept in {session}."),
                quit_consequence(app),
            ],
            answers: vec![("y", "quit".into()), stay("stay")],
        },
        Dialog::RedoSpin if app.step == Step::Review => Question {
            title: "Throw this fit away?".into(),
            body: vec![
                "The fit shown is not saved. The spin's samples stay in samples.csv; a new \
                 spin starts."
                    .into(),
            ],
            answers: vec![("y", "spin again".into()), stay("keep the fit")],
        },
        Dialog::RedoSpin => {
            let n = app.spin.calibrator.samples().len();
            let secs = match (app.spin.started_t, app.last_t) {
                (Some(a), Some(b)) => (b - a).max(0.0),
                _ => 0.0,
            };
            let what = match app.spin.mode {
                SpinMode::Calibrate => "the fit",
                SpinMode::Validate => "the validation",
            };
            Question {
                title: "Throw this spin away?".into(),
                body: vec![format!(
                    "Its {secs:.0} s ({n} samples) stay in samples.csv but leave {what}; the \
                     spin starts again from nothing."
                )],
                answers: vec![("y", "throw away".into()), stay("keep spinning")],
            }
        }
        Dialog::UndoStrip => {
            // The last strip kept now: strips go on being walked behind the question.
            let strip = app.walk.progress.last_strip();
            Question {
                title: format!("Undo strip {strip}?"),
                body: vec![format!(
                    "Its samples stay in samples.csv; it leaves the map and you walk strip \
                     {strip} again."
                )],
                answers: vec![("y", "undo".into()), stay("keep the strip")],
            }
        }
        Dialog::NewWalk { strips_done } => Question {
            title: "Start a new walk with this plan?".into(),
            body: vec![format!(
                "The {strips_done} strip(s) walked with the earlier plan stay in samples.csv \
                 but leave the map; the new walk starts at strip 1."
            )],
            answers: vec![("y", "new walk".into()), stay("keep the walk")],
        },
    }
}

/// What quitting now leaves to come back to.
fn quit_consequence(app: &App) -> String {
    let planned = app.walk.form.as_ref().unwrap_or(&app.setup).plan.strips;
    let done = app.walk.progress.strips_done;
    match app.step {
        Step::Map if app.walk_complete() => {
            "The map was shown; what was exported stays in the session.".into()
        }
        // Every strip walked: what comes back is the map, there is no next strip.
        _ if app.walk.survey.is_some() && done >= planned => format!(
            "All {planned} strips are walked; the map comes back when you start fluxmap again \
             on this data directory (or fluxmap tui --resume)."
        ),
        _ if app.walk.survey.is_some() => format!(
            "The walk ({done} of {planned} strips) goes on at strip {} when you start fluxmap \
             again on this data directory (or fluxmap tui --resume).",
            done + 1
        ),
        Step::Spin => "The spin in progress is not fitted; its samples stay in the session.".into(),
        _ if app.calibration.is_some() => {
            "The calibration is saved; starting again offers this session to resume.".into()
        }
        _ => "Nothing is fitted yet; the samples stay in the session.".into(),
    }
}

/// A question box centred on `area`: the title, the body wrapped to the box, a blank line and
/// the answers.
pub fn draw_question(q: &Question, theme: Theme, area: Rect, buf: &mut Buffer) {
    let width = MAX_WIDTH.min(area.width.saturating_sub(4)).max(10);
    let inner = (width - 4) as usize;
    let mut lines = vec![Line::styled(q.title.clone(), theme.prompt())];
    for para in &q.body {
        lines.extend(super::wrap_words(para, inner).into_iter().map(Line::from));
    }
    lines.push(Line::from(""));
    let mut spans = Vec::new();
    for (key, what) in &q.answers {
        spans.push(Span::styled(format!(" {key} "), theme.key()));
        spans.push(Span::raw(format!(" {what}   ")));
    }
    lines.push(Line::from(spans));
    let height = (lines.len() as u16 + 2).min(area.height);
    let r = Rect::new(
        area.x + (area.width.saturating_sub(width)) / 2,
        area.y + (area.height.saturating_sub(height)) / 2,
        width.min(area.width),
        height,
    );
    Clear.render(r, buf);
    let block = Block::default().borders(Borders::ALL);
    let inside = block.inner(r);
    block.render(r, buf);
    let text = Rect::new(
        inside.x + 1,
        inside.y,
        inside.width.saturating_sub(2),
        inside.height,
    );
    super::lines(text, buf, lines);
}
