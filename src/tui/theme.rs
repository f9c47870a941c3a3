//! Colours: 16 ANSI colours by default, none at all when `NO_COLOR` is set.
//!
//! Every screen takes its styles from here, so the monochrome variant cannot drift. Without
//! colour, meaning is carried by modifiers (bold, reversed) and by glyphs.

use ratatui::style::{Color, Modifier, Style};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Theme {
    pub color: bool,
}

impl Theme {
    /// Colour unless the environment's `NO_COLOR` is set to anything non-empty (no-color.org).
    pub fn from_env() -> Theme {
        Theme::from_no_color(std::env::var_os("NO_COLOR"))
    }

    /// The theme for a given value of `NO_COLOR`.
    pub fn from_no_color(no_color: Option<std::ffi::OsString>) -> Theme {
        Theme {
            color: no_color.is_none_or(|v| v.is_empty()),
        }
    }

    pub const COLOR: Theme = Theme { color: true };
    pub const MONO: Theme = Theme { color: false };

    /// The colour style, or the monochrome one when colour is off.
    fn pick(&self, colour: Style, mono: Style) -> Style {
        if self.color { colour } else { mono }
    }

    /// A colour, or the terminal's default when colour is off.
    fn pick_color(&self, c: Color) -> Color {
        if self.color { c } else { Color::Reset }
    }

    fn fg(&self, c: Color) -> Style {
        self.pick(Style::new().fg(c), Style::new())
    }

    pub fn text(&self) -> Style {
        Style::new()
    }
    pub fn dim(&self) -> Style {
        self.fg(Color::DarkGray)
    }
    pub fn title(&self) -> Style {
        self.fg(Color::Cyan).add_modifier(Modifier::BOLD)
    }
    /// The big instruction of a screen.
    pub fn prompt(&self) -> Style {
        self.fg(Color::Yellow).add_modifier(Modifier::BOLD)
    }
    pub fn good(&self) -> Style {
        self.fg(Color::Green).add_modifier(Modifier::BOLD)
    }
    pub fn warn(&self) -> Style {
        self.fg(Color::Yellow).add_modifier(Modifier::BOLD)
    }
    pub fn bad(&self) -> Style {
        self.pick(
            Style::new()
                .fg(Color::LightRed)
                .add_modifier(Modifier::BOLD),
            Style::new().add_modifier(Modifier::BOLD | Modifier::REVERSED),
        )
    }
    /// Bold black on `bg`; without colour, the modifiers `mono`.
    fn black_on(&self, bg: Color, mono: Modifier) -> Style {
        self.pick(
            Style::new()
                .fg(Color::Black)
                .bg(bg)
                .add_modifier(Modifier::BOLD),
            Style::new().add_modifier(mono),
        )
    }
    pub fn key(&self) -> Style {
        self.black_on(Color::Cyan, Modifier::REVERSED)
    }
    pub fn bar(&self) -> Style {
        self.pick(
            Style::new().fg(Color::White).bg(Color::Blue),
            Style::new().add_modifier(Modifier::REVERSED),
        )
    }
    pub fn selected(&self) -> Style {
        self.black_on(Color::Yellow, Modifier::REVERSED | Modifier::BOLD)
    }
    /// A filled cell of the coverage sphere, or a filled gauge.
    pub fn filled(&self) -> Color {
        self.pick_color(Color::Green)
    }
    /// An empty cell inside the sphere's disc.
    pub fn empty(&self) -> Color {
        self.pick_color(Color::DarkGray)
    }
    pub fn spark(&self) -> Style {
        self.fg(Color::Cyan)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_color_set_and_non_empty_turns_colour_off() {
        assert!(Theme::from_no_color(None).color);
        assert!(Theme::from_no_color(Some("".into())).color);
        assert!(!Theme::from_no_color(Some("1".into())).color);
    }
}
