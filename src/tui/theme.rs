//! Colours: 16 ANSI colours by default, the 8 basic ones on the Linux console (`TERM=linux`),
//! none at all when `NO_COLOR` is set or the terminal has none (`TERM=vt100`, `vt220`, `dumb`);
//! and ASCII-only glyphs when the locale has no UTF-8 (or `--ascii`).
//!
//! Every screen takes its styles from here, so the monochrome variant cannot drift. Without
//! colour, meaning is carried by modifiers (bold, reversed) and by glyphs.

use ratatui::style::{Color, Modifier, Style};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Theme {
    pub color: bool,
    /// Only the 8 basic colours (no bright ones, no dark grey): the Linux console.
    pub basic: bool,
    /// Plain ASCII glyphs only (`tui::widgets::ascii` rewrites each frame).
    pub ascii: bool,
}

/// What the environment says about the terminal, as [`Theme::from_vars`] reads it.
#[derive(Clone, Debug, Default)]
pub struct TermVars {
    pub no_color: Option<String>,
    pub term: Option<String>,
    pub lc_all: Option<String>,
    pub lc_ctype: Option<String>,
    pub lang: Option<String>,
}

impl Theme {
    /// The theme the environment asks for (`NO_COLOR`, `TERM`, `LC_ALL`/`LC_CTYPE`/`LANG`).
    pub fn from_env() -> Theme {
        let var = |k: &str| std::env::var_os(k).map(|v| v.to_string_lossy().into_owned());
        Theme::from_vars(&TermVars {
            no_color: var("NO_COLOR"),
            term: var("TERM"),
            lc_all: var("LC_ALL"),
            lc_ctype: var("LC_CTYPE"),
            lang: var("LANG"),
        })
    }

    /// The theme for a given value of `NO_COLOR`.
    pub fn from_no_color(no_color: Option<std::ffi::OsString>) -> Theme {
        Theme::from_vars(&TermVars {
            no_color: no_color.map(|v| v.to_string_lossy().into_owned()),
            term: Some("xterm".into()),
            lang: Some("C.UTF-8".into()),
            ..TermVars::default()
        })
    }

    /// The theme for these variables: colour unless `NO_COLOR` is non-empty (no-color.org) or
    /// the terminal has none; basic colours on the Linux console; ASCII unless the locale in
    /// force (the first set of `LC_ALL`, `LC_CTYPE`, `LANG`) is UTF-8.
    pub fn from_vars(v: &TermVars) -> Theme {
        let term = v.term.as_deref().unwrap_or("").to_ascii_lowercase();
        let colourless_term = matches!(term.as_str(), "vt100" | "vt102" | "vt220" | "dumb");
        let locale = [&v.lc_all, &v.lc_ctype, &v.lang]
            .into_iter()
            .flatten()
            .find(|s| !s.is_empty())
            .map(|s| s.to_ascii_lowercase())
            .unwrap_or_default();
        Theme {
            color: v.no_color.as_deref().is_none_or(str::is_empty) && !colourless_term,
            basic: term == "linux" || term.starts_with("linux-"),
            ascii: !(locale.contains("utf-8") || locale.contains("utf8")),
        }
    }

    pub const COLOR: Theme = Theme {
        color: true,
        basic: false,
        ascii: false,
    };
    pub const MONO: Theme = Theme {
        color: false,
        basic: false,
        ascii: false,
    };
    /// The Linux console: 8 colours, and (as its font has few glyphs) ASCII.
    pub const CONSOLE: Theme = Theme {
        color: true,
        basic: true,
        ascii: true,
    };

    /// `c` as this terminal can show it: on an 8-colour console the bright colours become their
    /// basic ones and dark grey the default; without colour, the default.
    pub fn color_of(&self, c: Color) -> Color {
        if !self.color {
            return Color::Reset;
        }
        if !self.basic {
            return c;
        }
        match c {
            Color::LightRed => Color::Red,
            Color::LightGreen => Color::Green,
            Color::LightYellow => Color::Yellow,
            Color::LightBlue => Color::Blue,
            Color::LightMagenta => Color::Magenta,
            Color::LightCyan => Color::Cyan,
            Color::DarkGray | Color::Gray => Color::Reset,
            other => other,
        }
    }

    /// The colour style, or the monochrome one when colour is off.
    fn pick(&self, colour: Style, mono: Style) -> Style {
        if self.color { colour } else { mono }
    }

    /// A colour, or the terminal's default when colour is off.
    fn pick_color(&self, c: Color) -> Color {
        self.color_of(c)
    }

    fn fg(&self, c: Color) -> Style {
        self.pick(Style::new().fg(self.color_of(c)), Style::new())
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
                .fg(self.color_of(Color::LightRed))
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
    /// The operator's position on the map (the walk with GNSS): white on magenta, a colour
    /// the map's scale does not use; without colour, reversed.
    pub fn you(&self) -> Style {
        self.pick(
            Style::new()
                .fg(Color::White)
                .bg(self.color_of(Color::Magenta))
                .add_modifier(Modifier::BOLD),
            Style::new().add_modifier(Modifier::REVERSED | Modifier::BOLD),
        )
    }
    /// The operator's recent positions behind the marker.
    pub fn trail(&self) -> Style {
        self.fg(Color::Magenta).add_modifier(Modifier::BOLD)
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

    #[test]
    fn consoles_get_fewer_colours_and_a_non_utf8_locale_gets_ascii() {
        let vars = |term: &str, lang: Option<&str>| TermVars {
            term: Some(term.into()),
            lang: lang.map(str::to_string),
            ..TermVars::default()
        };
        let xterm = Theme::from_vars(&vars("xterm-256color", Some("en_GB.UTF-8")));
        assert_eq!(xterm, Theme::COLOR);
        let linux = Theme::from_vars(&vars("linux", Some("en_GB.UTF-8")));
        assert!(linux.color && linux.basic && !linux.ascii);
        assert_eq!(linux.color_of(Color::LightRed), Color::Red);
        assert_eq!(linux.color_of(Color::DarkGray), Color::Reset);
        let vt100 = Theme::from_vars(&vars("vt100", Some("en_US.utf8")));
        assert!(!vt100.color);
        assert!(Theme::from_vars(&vars("xterm", Some("C"))).ascii);
        assert!(Theme::from_vars(&vars("xterm", None)).ascii);
        // LC_ALL wins over LANG.
        let mut v = vars("xterm", Some("en_GB.UTF-8"));
        v.lc_all = Some("POSIX".into());
        assert!(Theme::from_vars(&v).ascii);
    }
}
