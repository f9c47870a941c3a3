//! Batch simulation: a scenario in, samples and their ground truth out.

use super::engine::{Simulator, TruthRow};
use super::error::{SimError, check_positive};
use super::field::FieldModel;
use super::motion::{Motion, Walker};
use super::sensor::{
    ChainConfig, STREAM_MOTION, SensorModel, economical_analog_rate_hz, stream_rng,
};
use crate::sample::Sample;

/// The spin rate the study calls slow (about one turn in ten seconds), °/s.
pub const DEFAULT_SPIN_RATE_DEG_S: f64 = 36.0;

/// What the sensor does during a batch run.
#[derive(Clone, Debug, PartialEq)]
pub enum MotionPlan {
    /// A hand spin through random orientations.
    Spin {
        duration_s: f64,
        spin_rate_deg_s: f64,
    },
    /// `holds` random orientations, each held for `duration_s / holds`.
    Static { duration_s: f64, holds: u32 },
    /// The study's spin: `points` random orientations joined by turns of equal duration, each
    /// at a constant rate (see [`Motion::random_points`]).
    RandomPoints { duration_s: f64, points: u32 },
    /// The walked survey; its duration follows from the plan.
    Survey(Walker),
}

/// Everything a batch run needs.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    pub sensor: SensorModel,
    pub chain: ChainConfig,
    pub field: FieldModel,
    pub motion: MotionPlan,
    /// Seeds the motion and the noise (the sensor's errors come with `sensor`).
    pub seed: u64,
    /// Compute the truth rows (position, state, true anomaly) too.
    pub record_truth: bool,
}

/// The samples of a run and (when asked for) their truth, row for row.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct SimOutput {
    pub samples: Vec<Sample>,
    pub truth: Vec<TruthRow>,
}

impl MotionPlan {
    fn validate(&self) -> Result<(), SimError> {
        match self {
            MotionPlan::Spin {
                duration_s,
                spin_rate_deg_s,
            } => {
                check_positive("duration_s", *duration_s)?;
                check_positive("spin_rate_deg_s", *spin_rate_deg_s)
            }
            MotionPlan::Static { duration_s, holds } => {
                check_positive("duration_s", *duration_s)?;
                if *holds == 0 {
                    return Err(SimError::invalid("holds", "must be at least 1"));
                }
                Ok(())
            }
            MotionPlan::RandomPoints { duration_s, points } => {
                check_positive("duration_s", *duration_s)?;
                if *points < 2 {
                    return Err(SimError::invalid("points", "must be at least 2"));
                }
                Ok(())
            }
            MotionPlan::Survey(plan) => plan.validate(),
        }
    }

    /// The motion and the run's duration.
    fn build(&self, analog_rate_hz: f64, field: &FieldModel, seed: u64) -> (Motion, f64) {
        let rng = stream_rng(seed, STREAM_MOTION);
        match self {
            MotionPlan::Spin {
                duration_s,
                spin_rate_deg_s,
            } => (
                Motion::spin(
                    analog_rate_hz,
                    *spin_rate_deg_s,
                    field.earth().direction(),
                    rng,
                ),
                *duration_s,
            ),
            MotionPlan::Static { duration_s, holds } => (
                Motion::static_holds(analog_rate_hz, *holds, duration_s / *holds as f64, rng),
                *duration_s,
            ),
            MotionPlan::RandomPoints { duration_s, points } => (
                Motion::random_points(analog_rate_hz, *points, *duration_s, rng),
                *duration_s,
            ),
            MotionPlan::Survey(plan) => {
                let m = Motion::survey(analog_rate_hz, plan, rng);
                let end = m.planned_end_s();
                (m, end)
            }
        }
    }
}

impl Scenario {
    /// A scenario with the sensor's own chain and the default field. A survey runs its chain
    /// at the economical analog rate (a walk has no fast turns for 50 kHz to resolve).
    pub fn new(sensor: SensorModel, motion: MotionPlan, seed: u64) -> Scenario {
        let mut chain = ChainConfig::for_profile(&sensor.profile);
        if matches!(motion, MotionPlan::Survey(_)) {
            chain.analog_rate_hz = economical_analog_rate_hz(chain.rate_hz, chain.bandwidth_hz);
        }
        Scenario {
            chain,
            sensor,
            field: FieldModel::default(),
            motion,
            seed,
            record_truth: false,
        }
    }

    pub fn validate(&self) -> Result<(), SimError> {
        self.chain.validate()?;
        self.motion.validate()
    }

    /// The simulator of this scenario and the time its run ends.
    pub fn simulator(&self) -> Result<(Simulator, f64), SimError> {
        self.validate()?;
        let (motion, duration_s) =
            self.motion
                .build(self.chain.analog_rate_hz, &self.field, self.seed);
        let sim = Simulator::new(
            &self.sensor,
            &self.chain,
            self.field.clone(),
            motion,
            self.seed,
            self.record_truth,
        );
        Ok((sim, duration_s))
    }
}

/// Runs a scenario to its end: samples at t = 0, 1/fs, … while t < duration.
pub fn simulate(scenario: &Scenario) -> Result<SimOutput, SimError> {
    let (mut sim, duration_s) = scenario.simulator()?;
    let n = (duration_s * scenario.chain.rate_hz).ceil() as usize;
    let mut out = SimOutput {
        samples: Vec::with_capacity(n),
        truth: Vec::with_capacity(if scenario.record_truth { n } else { 0 }),
    };
    // The last sample strictly before the end.
    let last_s = (n.max(1) - 1) as f64 / scenario.chain.rate_hz;
    sim.advance_to(last_s, &mut out.samples, Some(&mut out.truth));
    Ok(out)
}
