//! The simulator as a live source, with a simulated operator who does what the screens ask.
//!
//! Pure: the caller brings the time (`advance_to`), and the io layer wraps this into an async
//! stream with a clock and a speed-up. The operator rests on a table, spins when asked, walks
//! the survey plan strip by strip (turning to idle between strips) and rests again when done.
//!
//! ```
//! use fluxmap::io::profiles::shipped;
//! use fluxmap::sim::{Activity, LiveConfig, LiveSim};
//!
//! let profile = shipped("mag649").unwrap();
//! let mut live = LiveSim::new(&profile, LiveConfig::default());
//! let mut samples = Vec::new();
//! live.set_activity(Activity::Spin);
//! live.advance_to(1.0, &mut samples); // the caller's clock (times a speed-up) says how far
//! assert_eq!(samples.len(), 3001); // 3 kHz, t = 0 … 1 s
//! let plan = live.default_plan().clone();
//! live.set_activity(Activity::Walk(plan));
//! live.advance_to(20.0, &mut samples); // mid-way up the first strip
//! assert!(live.operator().scanning && live.operator().strip == 1);
//! ```

use super::engine::Simulator;
use super::error::SimError;
use super::field::{Dipole, EarthField, FieldModel};
use super::motion::{Motion, OrientationState, Walker};
use super::run::DEFAULT_SPIN_RATE_DEG_S;
use super::sensor::{
    ChainConfig, STREAM_MOTION, SensorModel, economical_analog_rate_hz, stream_rng,
};
use crate::profile::SensorProfile;
use crate::sample::Sample;

/// How the live source is set up.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveConfig {
    pub seed: u64,
    /// Output rate, Hz (None: the profile's usual rate).
    pub rate_hz: Option<f64>,
    pub field: EarthField,
    pub targets: Vec<Dipole>,
    pub drift_nt_per_h: f64,
    /// The survey the operator walks when asked to walk without a plan of the caller's.
    pub plan: Walker,
    pub spin_rate_deg_s: f64,
    /// The sensor was just switched on: its offset still drifts over the warm-up time.
    pub cold_start: bool,
    /// Added to every sample's time, s: a resumed session's clock goes on from where it stopped
    /// (the caller's `advance_to` times stay the simulator's own, from 0).
    pub time_offset_s: f64,
}

impl Default for LiveConfig {
    /// A 10 × 20 m survey with three buried objects, 5 nT/h of drift and a cold sensor.
    fn default() -> Self {
        LiveConfig {
            seed: 1,
            rate_hz: None,
            field: EarthField::default(),
            targets: vec![
                Dipole {
                    x_m: 3.3,
                    y_m: 6.0,
                    depth_m: 0.6,
                    moment_am2: 1.0,
                },
                Dipole {
                    x_m: 6.6,
                    y_m: 13.5,
                    depth_m: 0.8,
                    moment_am2: 2.5,
                },
                Dipole {
                    x_m: 1.6,
                    y_m: 16.0,
                    depth_m: 0.5,
                    moment_am2: 0.4,
                },
            ],
            drift_nt_per_h: 5.0,
            plan: Walker::default(),
            spin_rate_deg_s: DEFAULT_SPIN_RATE_DEG_S,
            cold_start: true,
            time_offset_s: 0.0,
        }
    }
}

/// What the operator is asked to do.
#[derive(Clone, Debug, PartialEq)]
pub enum Activity {
    /// Sensor held still, idle on a table.
    Rest,
    /// The calibration hand spin.
    Spin,
    /// Walk this survey plan.
    Walk(Walker),
    /// A walk by markers: stand ready at the start of strip `strip` (0-based) of the plan, in
    /// scan orientation, until told to walk it (Space on the walk screen).
    ReadyAt { walk: Walker, strip: usize },
    /// A walk by markers: walk strip `strip` now at the plan's pace, then stand at its end
    /// until told otherwise (Space again).
    WalkStrip { walk: Walker, strip: usize },
}

/// What the simulated person is doing, for the screens to show (and to debug by).
#[derive(Clone, Debug, PartialEq)]
pub struct OperatorState {
    pub activity: Activity,
    /// Time of the world's newest tick, s.
    pub t_s: f64,
    pub state: OrientationState,
    /// 1-based strip being walked, 0 when not on a strip.
    pub strip: u32,
    pub x_m: f64,
    pub y_m: f64,
    /// Holding the scan orientation on a strip (false: idle, turning, spinning, resting).
    pub scanning: bool,
    /// The last walk asked for has been completed.
    pub walk_finished: bool,
}

/// The live source.
#[derive(Clone, Debug)]
pub struct LiveSim {
    sim: Simulator,
    sensor: SensorModel,
    activity: Activity,
    spin_rate_deg_s: f64,
    default_plan: Walker,
    walk_end_s: Option<f64>,
    walk_finished: bool,
    time_offset_s: f64,
    /// On a walk by markers, standing ready at a strip's start: from when (None otherwise).
    ready_from_s: Option<f64>,
}

impl LiveSim {
    /// A live sensor of this profile (its errors drawn from the seed), resting at the plan's
    /// start. The profile is trusted to be validated (it came through `SensorProfile`).
    pub fn new(profile: &SensorProfile, config: LiveConfig) -> LiveSim {
        Self::try_new(profile, config.clone()).unwrap_or_else(|_| {
            // Only an invalid rate or plan in `config` can fail: fall back to the profile's
            // own rate and the default plan, keeping the field and targets.
            let safe = LiveConfig {
                rate_hz: None,
                plan: Walker::default(),
                ..config
            };
            Self::try_new(profile, safe).expect("a validated profile at its own rate simulates")
        })
    }

    /// As [`LiveSim::new`], with the configuration's errors reported.
    pub fn try_new(profile: &SensorProfile, config: LiveConfig) -> Result<LiveSim, SimError> {
        config.plan.validate()?;
        let sensor = SensorModel::from_profile(profile, config.seed);
        let mut chain = ChainConfig::for_profile(profile);
        if let Some(r) = config.rate_hz {
            chain.rate_hz = r;
        }
        chain.analog_rate_hz = economical_analog_rate_hz(chain.rate_hz, chain.bandwidth_hz);
        if config.cold_start {
            chain.powered_on_s = 0.0;
        }
        chain.validate()?;
        let field = FieldModel::new(config.field, config.drift_nt_per_h, config.targets.clone());
        let plan = &config.plan;
        let start = plan.strip_ends_m(0).0;
        let motion = Motion::resting(
            chain.analog_rate_hz,
            plan.idle_orientation(),
            start,
            plan.wobble_deg,
            stream_rng(config.seed, STREAM_MOTION),
        )
        .with_spin_reference(config.field.direction());
        let sim = Simulator::new(&sensor, &chain, field, motion, config.seed, false);
        Ok(LiveSim {
            sim,
            sensor,
            activity: Activity::Rest,
            spin_rate_deg_s: config.spin_rate_deg_s,
            default_plan: config.plan,
            walk_end_s: None,
            walk_finished: false,
            ready_from_s: None,
            time_offset_s: if config.time_offset_s.is_finite() {
                config.time_offset_s
            } else {
                0.0
            },
        })
    }

    /// The simulated unit (its true errors, for tests and the debug view).
    pub fn sensor(&self) -> &SensorModel {
        &self.sensor
    }

    pub fn rate_hz(&self) -> f64 {
        self.sim.rate_hz()
    }

    /// The plan walked by `Activity::Walk` when the caller has none of its own.
    pub fn default_plan(&self) -> &Walker {
        &self.default_plan
    }

    /// Asks the operator to do something else from now on (the world's newest tick). A turn
    /// in progress is finished first; a walk in progress is abandoned where it stands. A walk
    /// plan that fails its checks (the caller should have checked it) is replaced by the
    /// default plan rather than leaving the operator idle.
    pub fn set_activity(&mut self, activity: Activity) {
        let now = self.sim.horizon_s();
        self.ready_from_s = None;
        match &activity {
            Activity::Rest => self.sim.motion_mut().rest_from(now),
            Activity::Spin => {
                let rate = self.spin_rate_deg_s;
                self.sim.motion_mut().spin_from(now, rate);
            }
            Activity::Walk(plan) => {
                let plan = if plan.validate().is_ok() {
                    plan.clone()
                } else {
                    self.default_plan.clone()
                };
                let end = self.sim.motion_mut().walk_from(now, &plan);
                self.walk_end_s = Some(end);
                self.walk_finished = false;
            }
            Activity::ReadyAt { walk, strip } => {
                let walk = self.valid_or_default(walk);
                let k = (*strip).min(walk.plan.strips.saturating_sub(1));
                let ready = self.sim.motion_mut().ready_at_strip_from(now, &walk, k);
                self.ready_from_s = Some(ready);
            }
            Activity::WalkStrip { walk, strip } => {
                let walk = self.valid_or_default(walk);
                let k = (*strip).min(walk.plan.strips.saturating_sub(1));
                self.sim.motion_mut().walk_strip_from(now, &walk, k);
            }
        }
        if !matches!(activity, Activity::Walk(_)) {
            self.walk_end_s = None;
        }
        self.activity = activity;
    }

    /// `walk` when it passes its checks, else the default plan (as [`LiveSim::set_activity`]).
    fn valid_or_default(&self, walk: &Walker) -> Walker {
        if walk.validate().is_ok() {
            walk.clone()
        } else {
            self.default_plan.clone()
        }
    }

    /// Appends every sample with a time up to `t_s`. A time that is not finite is ignored
    /// (the stream cannot run to infinity).
    pub fn advance_to(&mut self, t_s: f64, out: &mut Vec<Sample>) {
        if !t_s.is_finite() {
            return;
        }
        let from = out.len();
        self.sim.advance_to(t_s, out, None);
        if self.time_offset_s != 0.0 {
            for s in &mut out[from..] {
                s.t += self.time_offset_s;
            }
        }
        if let Some(end) = self.walk_end_s
            && self.sim.horizon_s() >= end
        {
            self.walk_end_s = None;
            self.walk_finished = true;
            self.activity = Activity::Rest;
        }
    }

    /// On a walk by markers, told to stand ready at a strip's start: whether the operator
    /// stands there now, in scan orientation (false: still getting there). None otherwise.
    pub fn ready_at_start(&self) -> Option<bool> {
        self.ready_from_s.map(|t| self.sim.horizon_s() >= t)
    }

    /// What the operator is doing now.
    pub fn operator(&self) -> OperatorState {
        let pose = self.sim.pose();
        OperatorState {
            activity: self.activity.clone(),
            t_s: self.sim.horizon_s(),
            state: pose.state,
            strip: pose.strip,
            x_m: pose.position_m[0],
            y_m: pose.position_m[1],
            scanning: pose.state == OrientationState::Scan,
            walk_finished: self.walk_finished,
        }
    }

    /// The field the operator walks through (targets, drift), for the debug view and tests.
    pub fn field(&self) -> &FieldModel {
        self.sim.field()
    }
}
