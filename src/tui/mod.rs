//! The ratatui field workflow: app state machine, screens, widgets, keys, theme.

pub mod widgets;
