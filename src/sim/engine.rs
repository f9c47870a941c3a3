//! The streaming simulator: motion → field → sensor → converter, one analog tick at a time.
//!
//! The converter's sample k is taken at t = k / fs from the analog signal, linearly
//! interpolated between the two analog ticks around it (the error is of order
//! (1/analog rate)² · d²h/dt², far below a picotesla). Each sample needs only the ticks up to
//! the one after it, and every random draw happens at a fixed tick or sample, so the output
//! does not depend on how a caller chunks time.

use super::field::FieldModel;
use super::motion::{Motion, OrientationState, Pose};
use super::sensor::{AnalogFront, ChainConfig, Converter, SensorModel};
use crate::sample::Sample;
use nalgebra::Vector3;

/// The ground truth of one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TruthRow {
    pub t: f64,
    pub x_m: f64,
    pub y_m: f64,
    pub state: OrientationState,
    /// 1-based strip number, 0 when not on a strip.
    pub strip: u32,
    /// |B_earth + B_dipoles| − |B_earth| at the sensor, nT.
    pub anomaly_nt: f64,
    /// |B| at the sensor, drift included, nT.
    pub total_nt: f64,
}

/// What the simulator knows at one analog tick.
#[derive(Clone, Copy, Debug, PartialEq)]
struct TickValue {
    /// The sensor's analog output (after its low-pass), nT.
    out_nt: [f64; 3],
    position_m: [f64; 3],
    anomaly_nt: f64,
    total_nt: f64,
    state: OrientationState,
    strip: u32,
}

/// The whole chain as a stream.
#[derive(Clone, Debug)]
pub struct Simulator {
    motion: Motion,
    field: FieldModel,
    front: AnalogFront,
    converter: Converter,
    analog_rate_hz: f64,
    rate_hz: f64,
    /// Index of the newest tick computed (`cur`); `prev` is the one before.
    tick: u64,
    prev: TickValue,
    cur: TickValue,
    next_sample: u64,
    truth: bool,
    last_pose: Pose,
}

impl Simulator {
    /// A simulator of `sensor` moved by `motion` through `field`. `chain` must be validated.
    /// With `truth`, each tick also computes the true anomaly and total field.
    pub fn new(
        sensor: &SensorModel,
        chain: &ChainConfig,
        field: FieldModel,
        mut motion: Motion,
        seed: u64,
        truth: bool,
    ) -> Simulator {
        let mut front = AnalogFront::new(sensor, chain, seed);
        let pose = motion.next_pose();
        let first = tick_value(&field, &mut front, &pose, 0.0, truth);
        Simulator {
            motion,
            field,
            front,
            converter: Converter::new(chain, seed),
            analog_rate_hz: chain.analog_rate_hz,
            rate_hz: chain.rate_hz,
            tick: 0,
            prev: first,
            cur: first,
            next_sample: 0,
            truth,
            last_pose: pose,
        }
    }

    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// Time of the next sample to be produced, s.
    pub fn next_sample_s(&self) -> f64 {
        self.next_sample as f64 / self.rate_hz
    }

    /// Time up to which the world has been stepped, s (new activities start from here).
    pub fn horizon_s(&self) -> f64 {
        self.tick as f64 / self.analog_rate_hz
    }

    /// The pose at the newest tick.
    pub fn pose(&self) -> &Pose {
        &self.last_pose
    }

    /// The motion, for a live operator to re-plan.
    pub fn motion_mut(&mut self) -> &mut Motion {
        &mut self.motion
    }

    pub fn field(&self) -> &FieldModel {
        &self.field
    }

    /// Appends every sample with t ≤ `t_s` (and, when truth is on and asked for, its truth).
    /// A NaN time asks for nothing; an infinite one would never return, so callers bound it
    /// (the batch runner by the duration, the live source by its clock).
    pub fn advance_to(
        &mut self,
        t_s: f64,
        samples: &mut Vec<Sample>,
        mut truth: Option<&mut Vec<TruthRow>>,
    ) {
        if t_s.is_nan() {
            return;
        }
        let ticks_per_sample = self.analog_rate_hz / self.rate_hz;
        loop {
            let k = self.next_sample;
            let t = k as f64 / self.rate_hz;
            if t > t_s {
                break;
            }
            let at_tick = k as f64 * ticks_per_sample;
            // The tick at or after the sample instant (a hair of slack for rounding).
            let needed = (at_tick - 1e-9).ceil().max(0.0) as u64;
            while self.tick < needed {
                self.step_tick();
            }
            let frac = if self.tick == 0 {
                1.0
            } else {
                (at_tick - (self.tick - 1) as f64).clamp(0.0, 1.0)
            };
            let (a, b) = (&self.prev, &self.cur);
            let lerp = |x: f64, y: f64| x + (y - x) * frac;
            let analog: [f64; 3] = std::array::from_fn(|i| lerp(a.out_nt[i], b.out_nt[i]));
            samples.push(Sample::new(t, self.converter.convert(analog)));
            if self.truth
                && let Some(rows) = truth.as_deref_mut()
            {
                rows.push(TruthRow {
                    t,
                    x_m: lerp(a.position_m[0], b.position_m[0]),
                    y_m: lerp(a.position_m[1], b.position_m[1]),
                    state: b.state,
                    strip: b.strip,
                    anomaly_nt: lerp(a.anomaly_nt, b.anomaly_nt),
                    total_nt: lerp(a.total_nt, b.total_nt),
                });
            }
            self.next_sample += 1;
        }
    }

    #[inline]
    fn step_tick(&mut self) {
        self.tick += 1;
        let t = self.tick as f64 / self.analog_rate_hz;
        let pose = self.motion.next_pose();
        let v = tick_value(&self.field, &mut self.front, &pose, t, self.truth);
        self.prev = self.cur;
        self.cur = v;
        self.last_pose = pose;
    }
}

/// The field at the pose, seen in the sensor's frame and passed through its analog front.
#[inline]
fn tick_value(
    field: &FieldModel,
    front: &mut AnalogFront,
    pose: &Pose,
    t_s: f64,
    truth: bool,
) -> TickValue {
    let b_world = field.field_at(pose.position_m, t_s);
    let h = pose
        .orientation
        .inverse_transform_vector(&Vector3::new(b_world[0], b_world[1], b_world[2]));
    let out_nt = front.tick([h.x, h.y, h.z]);
    let (anomaly_nt, total_nt) = if truth {
        let total = crate::sample::norm3(b_world);
        (total - field.earth_total_at(t_s), total)
    } else {
        (0.0, 0.0)
    };
    TickValue {
        out_nt,
        position_m: pose.position_m,
        anomaly_nt,
        total_nt,
        state: pose.state,
        strip: pose.strip,
    }
}
