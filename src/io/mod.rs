//! Edges of the system: readers and writers, sources, sessions, profiles, exports.

pub mod chart_png;
pub mod clock;
pub mod decimal;
pub mod export;
pub mod export_geo;
pub mod font;
pub mod gnss;
pub mod line;
pub mod map_png;
pub mod output;
pub mod positioned;
pub mod profiles;
pub mod readers;
pub mod row;
pub mod sample_lines;
pub mod serial_names;
pub mod session;
pub mod source;
pub mod store;
pub mod time_rows;
