//! Pure survey processing: plan, segmentation, positions, levelling, gridding, targets.
//!
//! The offline commands (`fluxmap map`, `fluxmap grid`) and the live walk screen call the same
//! functions: [`pipeline::map_survey`] runs the whole chain on a recording, and
//! [`live::StripTracker`] follows a survey a batch at a time.

pub mod dipole;
pub mod extent;
pub mod gnss_map;
pub mod gnss_track;
pub mod grid;
pub mod legend;
pub mod live;
pub mod pipeline;
pub mod plan;
pub mod position;
pub mod process;
pub mod segment;
pub mod targets;
pub mod times;
