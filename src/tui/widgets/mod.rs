//! Widgets of the field workflow.

pub mod map;
