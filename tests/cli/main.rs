//! The command line run as a surveyor would: calibrate, map and grid, simulate and study, profiles, record, the TUI's arguments.
//!
//! One test binary (fewer to link); each module was once a binary of its own.

#[path = "../support/mod.rs"]
mod support;

mod apply_screen;
mod apply_stream;
mod broken_pipe;
mod calib_stream;
mod calibrate;
mod calibrate_coarse;
mod calibrate_gate;
mod evaluate_noise;
mod evaluate_screen;
mod files_hardening;
mod files_promise;
mod gnss;
mod gnss_days;
mod gnss_lines;
mod gnss_screening;
mod map;
mod map_gnss_session;
mod map_inputs;
mod map_planned_gnss_session;
mod map_spin;
mod map_stamps;
mod map_unplanned;
mod map_warn;
mod number_echo;
mod positioned;
mod positioned_counts;
mod profiles;
mod record;
mod record_gnss;
mod record_serial;
mod repeated_inputs;
mod resume_counts;
mod session_bom;
mod session_files;
mod session_odd_files;
mod simulate;
mod stdin_input;
mod study;
mod support_selftest;
mod time_order;
mod torn_rows;
mod tui_cli;
mod tui_kill;
mod units;
