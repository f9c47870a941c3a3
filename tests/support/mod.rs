//! What the integration tests share: the fluxmap binary as a command and its output as text or
//! JSON ([`cmd`]), synthetic spins ([`spin`]) and walked surveys ([`survey`]), the real recorded
//! data ([`data`]), temporary directories ([`tmp`]), PNG images read back ([`png`]) and the TUI driver ([`tui`]).
//!
//! Each test binary takes it with `mod support;` (from `tests/*.rs`) or
//! `#[path = "../support/mod.rs"] mod support;` (from `tests/*/main.rs`); a binary uses only part
//! of it, hence the allowances.
#![allow(dead_code, unused_imports, unused_macros)]

pub mod base;
pub mod cmd;
pub mod data;
pub mod disorder;
pub mod esri;
pub mod fixtures;
pub mod gnss;
pub mod gnss_session;
pub mod gnss_walk;
pub mod indep_spin;
pub mod png;
pub mod positioned;
pub mod props;
pub mod pty;
pub mod session;
pub mod sim;
pub mod site;
pub mod spin;
pub mod survey;
pub mod tmp;
pub mod tui;
