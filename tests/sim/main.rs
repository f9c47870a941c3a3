//! The simulator: the converter chain, noise, determinism, properties, the study, and calibration and survey runs on it.
//!
//! One test binary (fewer to link); each module was once a binary of its own.

#[path = "../support/mod.rs"]
mod support;

mod calib;
mod chain;
mod determinism;
mod noise;
mod props;
mod study;
mod survey;
