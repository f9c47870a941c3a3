//! Shared numerics of the pure core: one Levenberg–Marquardt solver, robust statistics and the
//! minimum-jerk profile. `calib`, `sim` and `survey` use these instead of their own copies.

pub mod even_sketch;
pub mod lm;
pub mod min_jerk;
pub mod robust;

pub use even_sketch::EvenSketch;
pub use lm::{LeastSquares, LmOptions, LmOutcome, NormalEquations, Stop, covariance, minimize};
pub use min_jerk::min_jerk;
pub use robust::{MAD_TO_SIGMA, mad_sigma, median, median_in_place};
