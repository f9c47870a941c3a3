//! Pure calibration engine: moments, algebraic ellipsoid fit, geometric refinement, dynamics,
//! quality metrics and sphere coverage.
//!
//! The corrected field is `h_c = M (h_r − b)`. Offline commands call [`calibrate`] on a whole
//! recording (`pipeline`, which screens the readings with `screen` and cuts outliers with
//! `outliers`); the live spin screen feeds a [`LiveCalibrator`] (`live`) a batch at a time and
//! re-fits from its moments without re-reading old samples. Both answer in the types of
//! `report`.

pub mod axis_units;
pub mod calibration;
pub mod coarse_stamps;
pub mod compensated;
mod compensated_passes;
pub mod coverage;
pub mod dynamics;
pub mod error;
pub mod field;
pub mod filter_model;
pub mod fit;
pub mod gate;
pub mod live;
pub mod moments;
pub mod observability;
mod outliers;
pub mod parallel;
pub mod passes;
mod passes_quality;
pub mod pipeline;
pub mod pipeline_passes;
pub mod plausible;
pub mod profile_check;
pub mod quality;
pub mod refine;
pub mod report;
mod screen;
pub mod spin_look;
pub mod strategies;
pub mod thin;
pub mod union;
pub mod units;

pub use calibration::{Calibration, Correction};

pub use coverage::SphereCoverage;
pub use error::CalibError;
pub use field::EarthField;
pub use live::{LiveCalibrator, LiveFit};
pub use passes::{SamplePasses, SlicePasses};
pub use pipeline::calibrate;
pub use pipeline_passes::calibrate_in_passes;
pub use quality::Quality;
pub use report::{
    CalibOptions, CalibReport, LeftOut, LeftOutReason, Normalize, PerSpin, TurnRatesFrom,
};
