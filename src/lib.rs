//! fluxmap: a low-cost 3-axis fluxgate magnetometer made into a survey instrument.
//!
//! The pure core (`calib`, `sim`, `survey`) takes slices and returns values; everything that
//! touches files, clocks, ports or the terminal lives in `io`, `tui` and `cli`.

pub mod calib;
pub mod cli;
pub mod echo;
pub mod event_kind;
pub mod io;
pub mod numeric;
pub mod profile;
pub mod sample;
pub mod sim;
pub mod survey;
pub mod tui;

pub use calib::Calibration;
pub use profile::SensorProfile;
pub use sample::Sample;

/// The version written into every calibration profile and session.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
