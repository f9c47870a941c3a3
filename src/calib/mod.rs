//! Pure calibration engine: moments, algebraic ellipsoid fit, geometric refinement, dynamics,
//! quality metrics and sphere coverage.
//!
//! The corrected field is `h_c = M (h_r − b)`. Offline commands call [`calibrate`] on a whole
//! recording; the live spin screen feeds a [`LiveCalibrator`] a batch at a time and re-fits from
//! its moments without re-reading old samples.

pub mod calibration;
pub mod coverage;
pub mod dynamics;
pub mod engine;
pub mod error;
pub mod field;
pub mod fit;
pub mod moments;
pub mod parallel;
pub mod profile_check;
pub mod quality;
pub mod refine;
pub mod strategies;
pub mod thin;

pub use calibration::{Calibration, Correction};

pub use coverage::SphereCoverage;
pub use engine::{
    CalibOptions, CalibReport, LeftOut, LeftOutReason, LiveCalibrator, LiveFit, Normalize,
    calibrate,
};
pub use error::CalibError;
pub use quality::Quality;
