//! The survey pipeline: gridding, segmentation and targets, processing options, the live tracker, and simulated walks.
//!
//! One test binary (fewer to link); each module was once a binary of its own.

#[path = "../support/mod.rs"]
mod support;

mod acceptance;
mod bounded;
mod gnss;
mod grid;
mod live;
mod positioned;
mod processing;
mod sim;
