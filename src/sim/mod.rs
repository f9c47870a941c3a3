//! Pure physical simulator: motion paths, field and dipoles, sensor model, signal chain.
//! Seeded and deterministic; no files, clocks or terminal.
//!
//! The chain follows the study's "method for finding the best hardware configuration": the
//! sensor is moved through the Earth field (plus buried dipoles) at an "analog" rate (50 kHz by
//! default), its DC response (scale, non-orthogonality, offset, warm-up drift) and its own
//! low-pass are applied there, and the converter then samples at `fs`, adds the noise, averages
//! `k` conversions and quantises. [`engine::Simulator`] streams that chain one analog tick at a
//! time, so the batch commands ([`run::simulate`]) and the live source ([`live::LiveSim`]) are
//! the same code and give the same samples for a seed.

pub mod engine;
pub mod error;
pub mod field;
pub mod filter;
pub mod gnss;
pub mod live;
pub mod motion;
pub mod noise;
pub mod positioned;
pub mod run;
pub mod sensor;
pub mod spectrum;
pub mod study;

pub use engine::{Simulator, TruthRow};
pub use error::SimError;
pub use field::{Dipole, EarthField, FieldModel};
pub use live::{Activity, LiveConfig, LiveSim, OperatorState};
pub use motion::{OrientationState, Walker};
pub use run::{MotionPlan, Scenario, SimOutput, simulate};
pub use sensor::{AnalogNoise, ChainConfig, SensorErrors, SensorModel};
