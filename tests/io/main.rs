//! The io layer: sources (serial, TCP, files, stdin, the simulator), line parsing, sessions and the store on a full disk.
//!
//! One test binary (fewer to link); each module was once a binary of its own.

#[path = "../support/mod.rs"]
mod support;

mod clock;
mod diskfull;
mod fuzz;
mod nmea;
mod readers;
mod serial;
mod session_text;
mod sources;
mod torn;
