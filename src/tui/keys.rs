//! The one key table. The key-hint bar and the `?` help overlay are both drawn from it, so help
//! cannot drift from the bindings.

use super::step::Step;
use crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};

/// What a key asks for. Meaning depends on the screen, the binding says which.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    /// The screen's main action (`Enter`).
    Main,
    /// Back to the previous screen (`Esc`).
    Back,
    /// Ask to quit (`q`, confirmed with `y`).
    Quit,
    /// Toggle the help overlay (`?`).
    Help,
    /// Warm-up: skip the rest of it.
    SkipWarmup,
    /// Spin: add another spin to the same (united) data.
    AnotherSpin,
    /// Spin or review: throw the spin away and start again.
    Redo,
    /// Review: spin again to check the calibration on held-out data.
    Validate,
    /// Setup: previous / next field; Map: cursor up / down.
    Up,
    Down,
    /// Setup: decrease / increase the field; Map: cursor left / right.
    Left,
    Right,
    /// Walk: mark this moment.
    Mark,
    /// Walk: undo the last strip.
    UndoStrip,
    /// Map: next target under the cursor.
    NextTarget,
}

/// One row of the key table.
#[derive(Clone, Copy, Debug)]
pub struct Binding {
    pub code: KeyCode,
    /// How the key is written in hints and help.
    pub key: &'static str,
    /// Short label for the hint bar.
    pub label: &'static str,
    /// One line for the help overlay.
    pub help: &'static str,
    pub action: Action,
    /// Screens where it applies; empty = every screen.
    pub steps: &'static [Step],
}

use Step::*;

/// Every binding of the program.
pub const BINDINGS: &[Binding] = &[
    Binding {
        code: KeyCode::Enter,
        key: "Enter",
        label: "continue",
        help: "Warm-up: go on to the spin once the sensor is stable",
        action: Action::Main,
        steps: &[Warmup],
    },
    Binding {
        code: KeyCode::Char('s'),
        key: "s",
        label: "skip warm-up",
        help: "Skip the rest of the warm-up (recorded in the session)",
        action: Action::SkipWarmup,
        steps: &[Warmup],
    },
    Binding {
        code: KeyCode::Enter,
        key: "Enter",
        label: "finish spin",
        help: "Spin: stop and fit the calibration",
        action: Action::Main,
        steps: &[Spin],
    },
    Binding {
        code: KeyCode::Char('a'),
        key: "a",
        label: "another spin",
        help: "Spin: add another spin; the data of all spins are united",
        action: Action::AnotherSpin,
        steps: &[Spin],
    },
    Binding {
        code: KeyCode::Char('r'),
        key: "r",
        label: "redo",
        help: "Spin, review: throw this spin away and start again",
        action: Action::Redo,
        steps: &[Spin, Review],
    },
    Binding {
        code: KeyCode::Enter,
        key: "Enter",
        label: "accept",
        help: "Review: accept and save the calibration profile",
        action: Action::Main,
        steps: &[Review],
    },
    Binding {
        code: KeyCode::Char('v'),
        key: "v",
        label: "validation spin",
        help: "Review: spin again to check the calibration on held-out data",
        action: Action::Validate,
        steps: &[Review],
    },
    Binding {
        code: KeyCode::Up,
        key: "↑↓",
        label: "field",
        help: "Survey setup: choose a field",
        action: Action::Up,
        steps: &[SurveySetup],
    },
    silent(KeyCode::Down, "↓", Action::Down, &[SurveySetup]),
    Binding {
        code: KeyCode::Left,
        key: "←→",
        label: "change",
        help: "Survey setup: decrease / increase the field",
        action: Action::Left,
        steps: &[SurveySetup],
    },
    silent(KeyCode::Right, "→", Action::Right, &[SurveySetup]),
    Binding {
        code: KeyCode::Enter,
        key: "Enter",
        label: "start walking",
        help: "Survey setup: take this plan and start the walk",
        action: Action::Main,
        steps: &[SurveySetup],
    },
    Binding {
        code: KeyCode::Char(' '),
        key: "Space",
        label: "mark",
        help: "Walk: mark this moment in the session",
        action: Action::Mark,
        steps: &[Walk],
    },
    Binding {
        code: KeyCode::Char('u'),
        key: "u",
        label: "undo strip",
        help: "Walk: undo the last strip (walk it again)",
        action: Action::UndoStrip,
        steps: &[Walk],
    },
    Binding {
        code: KeyCode::Enter,
        key: "Enter",
        label: "map",
        help: "Walk: finish the survey and show the map",
        action: Action::Main,
        steps: &[Walk],
    },
    Binding {
        code: KeyCode::Up,
        key: "←↑↓→",
        label: "cursor",
        help: "Map: move the cursor; its value is read below the map",
        action: Action::Up,
        steps: &[Map],
    },
    silent(KeyCode::Down, "↓", Action::Down, &[Map]),
    silent(KeyCode::Left, "←", Action::Left, &[Map]),
    silent(KeyCode::Right, "→", Action::Right, &[Map]),
    Binding {
        code: KeyCode::Char('t'),
        key: "t",
        label: "next target",
        help: "Map: put the cursor on the next target",
        action: Action::NextTarget,
        steps: &[Map],
    },
    Binding {
        code: KeyCode::Enter,
        key: "Enter",
        label: "export",
        help: "Map: export the grid, the target list and a PNG into the session",
        action: Action::Main,
        steps: &[Map],
    },
    Binding {
        code: KeyCode::Esc,
        key: "Esc",
        label: "back",
        help: "Back to the previous screen",
        action: Action::Back,
        steps: &[],
    },
    Binding {
        code: KeyCode::Char('?'),
        key: "?",
        label: "help",
        help: "Show or hide this help",
        action: Action::Help,
        steps: &[],
    },
    Binding {
        code: KeyCode::Char('q'),
        key: "q",
        label: "quit",
        help: "Quit (asks for y to confirm); the session is flushed and closed",
        action: Action::Quit,
        steps: &[],
    },
];

/// A key that works but is not listed on its own: it shares its hint and help line with the
/// binding before it (↑ and ↓ are written once as "↑↓").
const fn silent(
    code: KeyCode,
    key: &'static str,
    action: Action,
    steps: &'static [Step],
) -> Binding {
    Binding {
        code,
        key,
        label: "",
        help: "",
        action,
        steps,
    }
}

impl Binding {
    pub fn applies_to(&self, step: Step) -> bool {
        self.steps.is_empty() || self.steps.contains(&step)
    }
}

/// The bindings of one screen, in table order.
pub fn bindings_for(step: Step) -> impl Iterator<Item = &'static Binding> {
    BINDINGS.iter().filter(move |b| b.applies_to(step))
}

/// The action a key press asks for on this screen, if any. Key releases and repeats of
/// terminals that report them are ignored.
pub fn action_for(step: Step, key: &KeyEvent) -> Option<Action> {
    if key.kind == KeyEventKind::Release {
        return None;
    }
    if key.modifiers.contains(KeyModifiers::CONTROL) {
        return None;
    }
    let code = match key.code {
        KeyCode::Char(c) => KeyCode::Char(c.to_ascii_lowercase()),
        c => c,
    };
    // '?' arrives with SHIFT on most terminals; lower-casing keeps it '?'.
    bindings_for(step)
        .find(|b| b.code == code)
        .map(|b| b.action)
}

/// True for Ctrl-C, which quits at once (after flushing) without the confirmation.
pub fn is_interrupt(key: &KeyEvent) -> bool {
    key.modifiers.contains(KeyModifiers::CONTROL)
        && matches!(key.code, KeyCode::Char('c') | KeyCode::Char('C'))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_screen_has_enter_esc_help_and_quit() {
        for step in Step::ALL {
            for code in [
                KeyCode::Enter,
                KeyCode::Esc,
                KeyCode::Char('?'),
                KeyCode::Char('q'),
            ] {
                assert!(
                    bindings_for(step).any(|b| b.code == code),
                    "{step:?} lacks {code:?}"
                );
            }
        }
    }

    #[test]
    fn no_key_is_bound_twice_on_one_screen() {
        for step in Step::ALL {
            let codes: Vec<KeyCode> = bindings_for(step).map(|b| b.code).collect();
            for (i, c) in codes.iter().enumerate() {
                assert!(!codes[i + 1..].contains(c), "{step:?}: {c:?} twice");
            }
        }
    }

    #[test]
    fn upper_case_and_release_are_handled() {
        let k = KeyEvent::new(KeyCode::Char('S'), KeyModifiers::SHIFT);
        assert_eq!(action_for(Step::Warmup, &k), Some(Action::SkipWarmup));
        let mut r = KeyEvent::new(KeyCode::Char('s'), KeyModifiers::NONE);
        r.kind = KeyEventKind::Release;
        assert_eq!(action_for(Step::Warmup, &r), None);
        let c = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
        assert!(is_interrupt(&c));
        assert_eq!(action_for(Step::Warmup, &c), None);
    }
}
