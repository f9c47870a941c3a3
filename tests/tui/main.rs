//! The guided field day in the terminal: snapshot tests of every screen, the workflow's promises
//! that are not about pixels, driven by injected keys, samples and time (no sleeps).
//!
//! One test binary (fewer to link); each module was once a binary of its own.

#[path = "../support/mod.rs"]
mod support;

mod flow;
mod screens;
mod walk;
