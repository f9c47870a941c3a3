//! Pure survey processing: plan, segmentation, positions, levelling, gridding, targets.
//!
//! The offline commands (`fluxmap map`, `fluxmap grid`) and the live walk screen call the same
//! functions: [`pipeline::map_survey`] runs the whole chain on a recording, and
//! [`live::StripTracker`] follows a survey a batch at a time.

pub mod base_check;
pub mod bounded;
pub mod coarse_times;
pub mod dipole;
pub mod extent;
pub mod geo;
pub mod gnss_map;
pub mod gnss_screen;
pub mod gnss_track;
pub mod gnss_walk;
pub mod grid;
pub mod hull;
pub mod legend;
pub mod lines;
pub mod live;
pub mod live_map;
pub mod map_warnings;
pub mod pipeline;
pub mod plan;
pub mod position;
pub mod positioned;
pub mod process;
pub mod segment;
pub mod targets;
pub mod thin;
pub mod times;
