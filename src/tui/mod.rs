//! The ratatui field workflow: app state machine, screens, widgets, keys, theme.
//!
//! One [`event::Event`] enum carries sensor batches, source status, keys, ticks and resizes; one
//! [`app::App`] owns all state and is changed only by [`app::update`]; `impl Widget for &App`
//! (in `view`) draws it. Time comes in; nothing here reads a clock except the loop in `run`.

pub mod app;
pub mod event;
pub mod gnss_view;
pub mod keys;
pub mod offer;
pub mod plug;
pub mod plug_gnss;
pub mod plug_survey;
pub mod ports;
pub mod resume;
pub mod run;
pub mod screens;
pub mod state;
pub mod stats;
pub mod step;
pub mod theme;
pub mod view;
pub mod widgets;

pub use app::{App, Config, Msg, Step, update};
pub use event::Event;
