//! The offers made on start, before the session is opened: resume the last, unfinished session
//! of this data directory, or (starting fresh) reuse the newest calibration of this sensor.
//! Drawn with the dialog's question box; answered with `y` / `n` (`q`, Esc or Ctrl-C: leave).

use super::screens::dialog::{Question, draw_question};
use super::theme::Theme;
use crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::widgets::Widget;
use std::path::PathBuf;

/// An unfinished session to go on with.
#[derive(Clone, Debug, PartialEq)]
pub struct SessionOffer {
    pub dir: PathBuf,
    pub created_utc: String,
    /// The screen it reached (`walk`, `survey-setup`).
    pub screen: String,
    /// Strips kept and planned, when a walk was begun.
    pub strips: Option<(usize, usize)>,
    /// Samples in `samples.csv`.
    pub samples: u64,
    /// The counts `session.toml` had otherwise than the files (`samples 100 → 150
    /// (samples.csv)`): the files' are taken, and the offer says so.
    pub recounted: Vec<String>,
    /// Why the files could not be counted (the counts shown are then `session.toml`'s).
    pub uncounted: Option<String>,
}

/// A calibration of this sensor's serial from the profiles store.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibrationOffer {
    pub path: PathBuf,
    pub serial: String,
    /// "3 h" (from `io::store::age_words`).
    pub age: String,
    /// Peak-to-peak of corrected |B| on its spin, nT, and the spin's coverage, %.
    pub ptp_after_nt: f64,
    pub coverage_pct: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Offer {
    Resume(SessionOffer),
    Calibration(CalibrationOffer),
}

/// The operator's answer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Answer {
    Yes,
    No,
    /// Leave the program without starting.
    Leave,
}

impl Offer {
    /// What the offer says, with the keys that answer it.
    pub fn question(&self) -> Question {
        match self {
            Offer::Resume(s) => {
                let walk = match s.strips {
                    // Every strip walked: there is no next strip, the map is what comes back.
                    Some((done, planned)) if done >= planned => format!(
                        "Its walk has all {planned} strips: resuming rebuilds their map \
                         to look at and export."
                    ),
                    Some((done, planned)) => format!(
                        "Its walk has {done} of {planned} strips: resuming rebuilds their map \
                         and goes on at strip {}.",
                        done + 1
                    ),
                    // No calibration was accepted yet: the spin is done again.
                    None if matches!(s.screen.as_str(), "spin" | "review") => {
                        let what = if s.screen == "spin" {
                            "The spin was not finished"
                        } else {
                            "The spin's fit was not accepted"
                        };
                        format!(
                            "{what}: resuming keeps this session and its samples, and \
                             resumes at the spin (spin again)."
                        )
                    }
                    None => format!(
                        "It reached {}; its calibration and plan come back.",
                        s.screen
                    ),
                };
                let mut body = vec![format!(
                    "{} (started {}, {} samples).",
                    s.dir.display(),
                    s.created_utc,
                    s.samples
                )];
                if !s.recounted.is_empty() {
                    // Never silently: session.toml was behind (a kill) or had lost its counts.
                    body.push(format!(
                        "Its {}: {}.",
                        crate::io::session::COUNTS_NOTE,
                        s.recounted.join(", ")
                    ));
                }
                if let Some(why) = &s.uncounted {
                    body.push(format!(
                        "Its files could not be counted ({why}): the counts shown are \
                         session.toml's."
                    ));
                }
                body.push(walk);
                body.push(
                    "A new session leaves it as it is (fluxmap tui --resume DIR later).".into(),
                );
                Question {
                    title: "Resume the unfinished session?".into(),
                    body,
                    answers: vec![
                        ("y", "resume".into()),
                        ("n", "new session".into()),
                        ("q", "quit".into()),
                    ],
                }
            }
            Offer::Calibration(c) => Question {
                title: format!("Use the calibration of {} saved {} ago?", c.serial, c.age),
                body: vec![
                    format!(
                        "{}: corrected |B| within {:.2} nT peak to peak, {:.0} % of directions \
                         covered.",
                        c.path.display(),
                        c.ptp_after_nt,
                        c.coverage_pct
                    ),
                    "With it the spin is skipped; without it you spin to calibrate.".into(),
                ],
                answers: vec![
                    ("y", "use it".into()),
                    ("n", "spin anew".into()),
                    ("q", "quit".into()),
                ],
            },
        }
    }
}

/// The answer a key gives, if it is one (a release, or a key that answers nothing, is not).
pub fn answer(key: &KeyEvent) -> Option<Answer> {
    if key.kind == KeyEventKind::Release {
        return None;
    }
    let ctrl = key.modifiers.contains(KeyModifiers::CONTROL);
    match key.code {
        KeyCode::Char('c' | 'C') if ctrl => Some(Answer::Leave),
        _ if ctrl => None,
        KeyCode::Char('y' | 'Y') | KeyCode::Enter => Some(Answer::Yes),
        KeyCode::Char('n' | 'N') => Some(Answer::No),
        KeyCode::Char('q' | 'Q') | KeyCode::Esc => Some(Answer::Leave),
        _ => None,
    }
}

/// Draws an offer on its own (nothing else is on the screen before the session opens).
pub struct OfferView<'a> {
    pub offer: &'a Offer,
    pub theme: Theme,
}

impl Widget for &OfferView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        draw_question(&self.offer.question(), self.theme, area, buf);
        // Drawn before the app exists, so the app's own ASCII pass never sees it.
        if self.theme.ascii {
            super::widgets::ascii::asciify(area, buf);
        }
    }
}

/// Asks on the terminal and waits for the answer.
pub fn ask(offer: &Offer, theme: Theme) -> anyhow::Result<Answer> {
    let mut terminal = super::run::open_terminal()?;
    let view = OfferView { offer, theme };
    let result = (|| loop {
        terminal.draw(|f| f.render_widget(&view, f.area()))?;
        if let crossterm::event::Event::Key(k) = crossterm::event::read()?
            && let Some(a) = answer(&k)
        {
            return anyhow::Ok(a);
        }
    })();
    ratatui::restore();
    result
}
