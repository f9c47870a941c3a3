//! How the sensor moves: the hand spin, static holds, and the survey walk of the study's
//! procedure, as a queue of smooth segments stepped one analog tick at a time.
//!
//! Every rotation follows a minimum-jerk timing, so the angular velocity is continuous and
//! zero at each way-point, as a hand that turns the sensor from one orientation to the next.
//! While walking, the hand wobbles by a few degrees (a sum of slow sinusoids, switched on and
//! off smoothly). The operator of the live source swaps the queue's future for a new activity.

use super::error::{SimError, check_non_negative, check_positive};
use nalgebra::{Quaternion, Unit, UnitQuaternion, Vector3};
use rand::Rng;
use rand::rngs::SmallRng;
use rand_distr::StandardNormal;
use std::collections::VecDeque;
use std::f64::consts::{PI, TAU};

/// Seconds of idle before the first strip and after the last.
const LEAD_IN_S: f64 = 3.0;
/// A pause in idle before turning to scan, s.
const IDLE_PAUSE_S: f64 = 0.5;
/// A hand turns the sensor at most this fast when getting ready or between holds, rad/s.
const READY_TURN_RATE_RAD_S: f64 = PI / 2.0;
/// Shortest spin segment, s (a hand does not flick the sensor).
const MIN_SPIN_SEGMENT_S: f64 = 0.3;
/// Candidate orientations a spinning hand chooses its next way-point from.
const SPIN_CANDIDATES: usize = 6;
/// Way-points the hand remembers when it looks for directions not yet visited.
const SPIN_MEMORY: usize = 24;
/// Time constant with which the hand's wobble fades in and out, s.
const WOBBLE_FADE_S: f64 = 0.5;
/// Ticks between re-normalisations of the wobble's phasors (they drift by ~1e-16 a step).
const PHASOR_RENORM_TICKS: u64 = 1 << 16;

/// What the sensor is doing at a sample, as the truth file reports it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum OrientationState {
    /// Held in the scan orientation, walking a strip.
    Scan,
    /// Held in the idle orientation (between strips, before and after the survey).
    Idle,
    /// Turning between scan and idle, or between static holds.
    Turning,
    /// The hand spin of a calibration.
    Spin,
    /// Held still (a static hold, or resting on a table).
    Static,
}

impl OrientationState {
    pub fn as_str(&self) -> &'static str {
        match self {
            OrientationState::Scan => "scan",
            OrientationState::Idle => "idle",
            OrientationState::Turning => "turning",
            OrientationState::Spin => "spin",
            OrientationState::Static => "static",
        }
    }
}

/// The order in which strips are walked.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Pattern {
    /// Up the odd strips, down the even ones (the study's procedure).
    #[default]
    ZigZag,
    /// Every strip in the same direction; the operator walks back in idle.
    Parallel,
}

/// A survey as the operator walks it. Strips run along y (north) at x = origin + spacing·(m−1).
#[derive(Clone, Debug, PartialEq)]
pub struct WalkPlan {
    pub strips: u32,
    pub spacing_m: f64,
    pub length_m: f64,
    pub speed_m_s: f64,
    pub pattern: Pattern,
    /// Pace variation, fraction: each strip's mean pace within ±jitter of `speed_m_s`, and the
    /// pace along a strip varies by about as much again.
    pub pace_jitter: f64,
    /// Hand wobble, rms degrees about each axis.
    pub wobble_deg: f64,
    /// Time of a 180° turn between scan and idle, s (each turn varies by ±20 %).
    pub turn_s: f64,
    /// Azimuth of the sensor's x axis in the scan orientation, degrees clockwise from north.
    /// 270° is the study's "edge heading left" when walking the first strip north.
    pub scan_azimuth_deg: f64,
    /// Start of the first strip (x, y), m.
    pub origin_m: [f64; 2],
    /// Height of the sensor above the plane the target depths are measured from, m.
    pub sensor_height_m: f64,
}

impl Default for WalkPlan {
    fn default() -> Self {
        WalkPlan {
            strips: 10,
            spacing_m: 1.0,
            length_m: 20.0,
            speed_m_s: 1.0,
            pattern: Pattern::ZigZag,
            pace_jitter: 0.05,
            wobble_deg: 1.5,
            turn_s: 1.5,
            scan_azimuth_deg: 270.0,
            origin_m: [0.0, 0.0],
            sensor_height_m: 0.0,
        }
    }
}

impl WalkPlan {
    /// Checks every field once, naming the one at fault.
    pub fn validate(&self) -> Result<(), SimError> {
        if self.strips == 0 || self.strips > 10_000 {
            return Err(SimError::invalid(
                "strips",
                format!("must be 1 to 10000, got {}", self.strips),
            ));
        }
        check_positive("spacing_m", self.spacing_m)?;
        check_positive("length_m", self.length_m)?;
        check_positive("speed_m_s", self.speed_m_s)?;
        if !(self.pace_jitter.is_finite() && (0.0..0.5).contains(&self.pace_jitter)) {
            return Err(SimError::invalid(
                "pace_jitter",
                format!("must be from 0 to below 0.5, got {}", self.pace_jitter),
            ));
        }
        check_non_negative("wobble_deg", self.wobble_deg)?;
        check_positive("turn_s", self.turn_s)?;
        for (name, v) in [
            ("scan_azimuth_deg", self.scan_azimuth_deg),
            ("origin_m", self.origin_m[0]),
            ("origin_m", self.origin_m[1]),
            ("sensor_height_m", self.sensor_height_m),
        ] {
            if !v.is_finite() {
                return Err(SimError::invalid(name, format!("must be finite, got {v}")));
            }
        }
        Ok(())
    }

    /// The sensor held level with its x axis at the scan azimuth.
    pub fn scan_orientation(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_axis_angle(
            &Vector3::z_axis(),
            (90.0 - self.scan_azimuth_deg).to_radians(),
        )
    }

    /// The scan orientation turned 180° about the vertical.
    pub fn idle_orientation(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), PI) * self.scan_orientation()
    }

    /// x of strip `m` (1-based), m.
    pub fn strip_x_m(&self, m: u32) -> f64 {
        self.origin_m[0] + self.spacing_m * (m as f64 - 1.0)
    }

    /// Start and end y of strip `m`, m.
    pub fn strip_y_m(&self, m: u32) -> (f64, f64) {
        let (y0, y1) = (self.origin_m[1], self.origin_m[1] + self.length_m);
        if self.pattern == Pattern::ZigZag && m.is_multiple_of(2) {
            (y1, y0)
        } else {
            (y0, y1)
        }
    }

    fn point(&self, x_m: f64, y_m: f64) -> [f64; 3] {
        [x_m, y_m, self.sensor_height_m]
    }
}

/// Where the sensor is and how it is turned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Sensor frame → world frame.
    pub orientation: UnitQuaternion<f64>,
    /// x east, y north, z up, m.
    pub position_m: [f64; 3],
    pub state: OrientationState,
    /// 1-based strip number, 0 when not on a strip.
    pub strip: u32,
}

/// How a segment's position moves from start to end.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Timing {
    /// Smooth start and stop (a side-step while turning).
    MinJerk,
    /// A walk whose pace varies: d(τ) = τ + c·τ(1−τ)(1−2τ), monotone for −1 < c < 2.
    Paced { c: f64 },
}

/// One smooth piece of motion.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Segment {
    t0_s: f64,
    /// Length of the segment's timing, s.
    duration_s: f64,
    /// When the segment stops being active: its end, or earlier when a new activity cut it.
    until_s: f64,
    q0: UnitQuaternion<f64>,
    /// Rotation during the segment, about a sensor-frame axis.
    axis: Unit<Vector3<f64>>,
    angle_rad: f64,
    p0: [f64; 3],
    p1: [f64; 3],
    timing: Timing,
    state: OrientationState,
    strip: u32,
    /// Held in a hand (wobbles) rather than spun or resting on a table.
    handheld: bool,
}

/// Minimum-jerk progress 10τ³ − 15τ⁴ + 6τ⁵: zero velocity and acceleration at both ends.
#[inline]
fn min_jerk(tau: f64) -> f64 {
    tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))
}

impl Segment {
    fn hold(t0_s: f64, q: UnitQuaternion<f64>, p: [f64; 3], state: OrientationState) -> Segment {
        Segment {
            t0_s,
            duration_s: f64::INFINITY,
            until_s: f64::INFINITY,
            q0: q,
            axis: Vector3::z_axis(),
            angle_rad: 0.0,
            p0: p,
            p1: p,
            timing: Timing::MinJerk,
            state,
            strip: 0,
            handheld: false,
        }
    }

    fn with_duration(mut self, duration_s: f64) -> Segment {
        self.duration_s = duration_s;
        self.until_s = self.t0_s + duration_s;
        self
    }

    fn handheld(mut self, yes: bool) -> Segment {
        self.handheld = yes;
        self
    }

    /// A rotation from `q0` to `q1` (the shorter way) over `duration_s`.
    fn turn(
        t0_s: f64,
        duration_s: f64,
        q0: UnitQuaternion<f64>,
        q1: UnitQuaternion<f64>,
        p: [f64; 3],
        state: OrientationState,
    ) -> Segment {
        let (axis, angle_rad) = (q0.inverse() * q1)
            .axis_angle()
            .unwrap_or((Vector3::z_axis(), 0.0));
        Segment {
            axis,
            angle_rad,
            ..Segment::hold(t0_s, q0, p, state).with_duration(duration_s)
        }
    }

    fn end_s(&self) -> f64 {
        self.until_s
    }

    fn progress(&self, t_s: f64) -> f64 {
        if self.duration_s.is_finite() && self.duration_s > 0.0 {
            ((t_s - self.t0_s) / self.duration_s).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }

    /// Orientation and position at `t_s` (clamped to the segment).
    #[inline]
    fn at(&self, t_s: f64) -> (UnitQuaternion<f64>, [f64; 3]) {
        let tau = self.progress(t_s);
        let q = if self.angle_rad == 0.0 {
            self.q0
        } else {
            self.q0 * UnitQuaternion::from_axis_angle(&self.axis, self.angle_rad * min_jerk(tau))
        };
        let d = match self.timing {
            Timing::MinJerk => min_jerk(tau),
            Timing::Paced { c } => tau + c * tau * (1.0 - tau) * (1.0 - 2.0 * tau),
        };
        let p = std::array::from_fn(|i| self.p0[i] + (self.p1[i] - self.p0[i]) * d);
        (q, p)
    }

    /// Pose at the segment's end.
    fn end(&self) -> (UnitQuaternion<f64>, [f64; 3]) {
        self.at(self.end_s())
    }

    fn is_turning_at(&self, t_s: f64) -> bool {
        self.angle_rad != 0.0 && t_s < self.end_s()
    }
}

/// A uniformly random orientation (a normalised 4-D Gaussian).
pub fn random_orientation(rng: &mut SmallRng) -> UnitQuaternion<f64> {
    let mut n = || -> f64 { rng.sample(StandardNormal) };
    UnitQuaternion::from_quaternion(Quaternion::new(n(), n(), n(), n()))
}

/// The hand's wobble: three small rotation angles, each a sum of two slow sinusoids, advanced
/// by rotating phasors (one multiply-add per tick, no `sin` in the loop).
#[derive(Clone, Debug)]
struct Wobble {
    /// (cos, sin) of each oscillator, 2 per axis.
    phasor: [[f64; 2]; 6],
    /// (cos, sin) of each oscillator's phase step per tick.
    step: [[f64; 2]; 6],
    amplitude_rad: f64,
    /// 0 = still, 1 = full wobble; follows `target` with [`WOBBLE_FADE_S`].
    gain: f64,
    fade_per_tick: f64,
}

impl Wobble {
    fn new(rms_deg: f64, dt_s: f64, rng: &mut SmallRng) -> Wobble {
        let mut phasor = [[1.0, 0.0]; 6];
        let mut step = [[1.0, 0.0]; 6];
        for i in 0..6 {
            let freq_hz: f64 = rng.random_range(0.15..0.9);
            let phase: f64 = rng.random_range(0.0..TAU);
            phasor[i] = [phase.cos(), phase.sin()];
            let d = TAU * freq_hz * dt_s;
            step[i] = [d.cos(), d.sin()];
        }
        Wobble {
            phasor,
            step,
            // Two sinusoids of amplitude a have an rms of a.
            amplitude_rad: rms_deg.to_radians(),
            gain: 0.0,
            // Exact for any tick: the gain follows 1 − e^(−t/τ) whatever the analog rate.
            fade_per_tick: 1.0 - (-dt_s / WOBBLE_FADE_S).exp(),
        }
    }

    /// The wobble rotation (sensor frame) at this tick, or None when still; then moves one
    /// tick on. The value is read before the state advances, so tick n is time n·dt at any
    /// analog rate.
    #[inline]
    fn step(&mut self, handheld: bool, tick: u64) -> Option<UnitQuaternion<f64>> {
        let rotation = self.rotation();
        let target = if handheld { 1.0 } else { 0.0 };
        self.gain += (target - self.gain) * self.fade_per_tick;
        for (p, s) in self.phasor.iter_mut().zip(self.step.iter()) {
            *p = [p[0] * s[0] - p[1] * s[1], p[0] * s[1] + p[1] * s[0]];
        }
        if tick.is_multiple_of(PHASOR_RENORM_TICKS) {
            for p in &mut self.phasor {
                let n = (p[0] * p[0] + p[1] * p[1]).sqrt();
                *p = [p[0] / n, p[1] / n];
            }
        }
        rotation
    }

    /// The wobble rotation of the current state.
    #[inline]
    fn rotation(&self) -> Option<UnitQuaternion<f64>> {
        if self.gain < 1.0e-9 || self.amplitude_rad == 0.0 {
            return None;
        }
        let a = self.amplitude_rad * self.gain;
        let w: [f64; 3] =
            std::array::from_fn(|i| a * (self.phasor[2 * i][1] + self.phasor[2 * i + 1][1]));
        // (1, w/2) normalised is a rotation by 2·atan(|w|/2) ≈ |w| about w: exact enough for
        // a few degrees of random wobble, and free of trigonometry.
        Some(UnitQuaternion::from_quaternion(Quaternion::new(
            1.0,
            0.5 * w[0],
            0.5 * w[1],
            0.5 * w[2],
        )))
    }
}

/// What the motion does when its queue of segments runs out.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Tail {
    /// Stay put (resting on a table or held still).
    Hold(OrientationState),
    /// Keep spinning to new random orientations at this mean rate, rad/s.
    Spin(f64),
}

/// The sensor's motion, stepped at a fixed tick.
#[derive(Clone, Debug)]
pub struct Motion {
    dt_s: f64,
    tick: u64,
    queue: VecDeque<Segment>,
    tail: Tail,
    rng: SmallRng,
    wobble: Wobble,
    /// World direction whose image in the sensor frame a spin spreads over the sphere (the
    /// Earth field's: what a calibration needs covered).
    spin_reference: Vector3<f64>,
    /// That direction in the sensor frame at the latest spin way-points.
    visited: VecDeque<Vector3<f64>>,
}

impl Motion {
    /// A motion that starts held still in `orientation` at `position_m`.
    pub fn resting(
        analog_rate_hz: f64,
        orientation: UnitQuaternion<f64>,
        position_m: [f64; 3],
        wobble_deg: f64,
        mut rng: SmallRng,
    ) -> Motion {
        let dt_s = 1.0 / analog_rate_hz;
        let wobble = Wobble::new(wobble_deg, dt_s, &mut rng);
        let mut queue = VecDeque::new();
        queue.push_back(Segment::hold(
            0.0,
            orientation,
            position_m,
            OrientationState::Static,
        ));
        Motion {
            dt_s,
            tick: 0,
            queue,
            tail: Tail::Hold(OrientationState::Static),
            rng,
            wobble,
            spin_reference: -Vector3::z(),
            visited: VecDeque::new(),
        }
    }

    /// Sets the world direction a spin spreads over the sphere (the Earth field's direction).
    pub fn with_spin_reference(mut self, direction_world: [f64; 3]) -> Motion {
        self.set_spin_reference(direction_world);
        self
    }

    pub fn set_spin_reference(&mut self, direction_world: [f64; 3]) {
        let v = Vector3::from(direction_world);
        if v.norm() > 0.0 {
            self.spin_reference = v.normalize();
        }
    }

    /// A hand spin from a random orientation at a mean angular rate, spreading the image of
    /// `reference_world` (the Earth field's direction) over the sensor's sphere.
    pub fn spin(
        analog_rate_hz: f64,
        spin_rate_deg_s: f64,
        reference_world: [f64; 3],
        mut rng: SmallRng,
    ) -> Motion {
        let start = random_orientation(&mut rng);
        let mut m = Motion::resting(analog_rate_hz, start, [0.0; 3], 0.0, rng)
            .with_spin_reference(reference_world);
        m.queue.clear();
        m.tail = Tail::Spin(spin_rate_deg_s.to_radians());
        m.extend_spin(0.0, start, [0.0; 3]);
        m
    }

    /// `holds` random orientations, each held for `hold_s` (the first `move_s` of every hold
    /// after the first is the turn into it).
    pub fn static_holds(analog_rate_hz: f64, holds: u32, hold_s: f64, mut rng: SmallRng) -> Motion {
        let first = random_orientation(&mut rng);
        let mut m = Motion::resting(analog_rate_hz, first, [0.0; 3], 0.0, rng);
        m.queue.clear();
        let move_s = (0.25 * hold_s).min(2.0);
        let mut q = first;
        let mut t = 0.0;
        for i in 0..holds.max(1) {
            let still_s = if i == 0 {
                hold_s
            } else {
                let next = random_orientation(&mut m.rng);
                m.queue.push_back(Segment::turn(
                    t,
                    move_s,
                    q,
                    next,
                    [0.0; 3],
                    OrientationState::Turning,
                ));
                q = next;
                t += move_s;
                hold_s - move_s
            };
            m.queue.push_back(
                Segment::hold(t, q, [0.0; 3], OrientationState::Static).with_duration(still_s),
            );
            t += still_s;
        }
        m
    }

    /// The survey walk of `plan`, starting idle at the first strip's start.
    pub fn survey(analog_rate_hz: f64, plan: &WalkPlan, rng: SmallRng) -> Motion {
        let start = plan.point(plan.strip_x_m(1), plan.strip_y_m(1).0);
        let mut m = Motion::resting(
            analog_rate_hz,
            plan.idle_orientation(),
            start,
            plan.wobble_deg,
            rng,
        );
        m.queue.clear();
        m.tail = Tail::Hold(OrientationState::Idle);
        m.plan_walk(0.0, plan.idle_orientation(), start, plan);
        m
    }

    /// Time of the next tick, s.
    pub fn now_s(&self) -> f64 {
        self.tick as f64 * self.dt_s
    }

    /// When the planned segments end (infinite while holding or spinning on).
    pub fn planned_end_s(&self) -> f64 {
        match self.queue.back() {
            Some(s) if matches!(self.tail, Tail::Hold(_)) => s.end_s(),
            _ => f64::INFINITY,
        }
    }

    /// Pose at the next tick, then moves one tick on.
    #[inline]
    pub fn next_pose(&mut self) -> Pose {
        let t = self.now_s();
        let seg = self.segment_at(t);
        let (q, p) = seg.at(t);
        let (state, strip, handheld) = (seg.state, seg.strip, seg.handheld);
        let wobble = self.wobble.step(handheld, self.tick);
        self.tick += 1;
        Pose {
            orientation: match wobble {
                Some(w) => q * w,
                None => q,
            },
            position_m: p,
            state,
            strip,
        }
    }

    /// The segment that holds `t_s`, extending the queue from the tail when it runs out.
    #[inline]
    fn segment_at(&mut self, t_s: f64) -> &Segment {
        while self.queue.front().is_some_and(|f| t_s >= f.end_s()) {
            if self.queue.len() == 1 {
                self.extend_from_tail();
            }
            self.queue.pop_front();
        }
        if self.queue.is_empty() {
            // Unreachable by construction (the tail always appends); stay safe regardless.
            self.queue.push_back(Segment::hold(
                t_s,
                UnitQuaternion::identity(),
                [0.0; 3],
                OrientationState::Static,
            ));
        }
        &self.queue[0]
    }

    /// Appends what the tail does after the last planned segment.
    fn extend_from_tail(&mut self) {
        let Some(last) = self.queue.back().copied() else {
            return;
        };
        let (q, p) = last.end();
        match self.tail {
            Tail::Hold(state) => self
                .queue
                .push_back(Segment::hold(last.end_s(), q, p, state)),
            Tail::Spin(_) => self.extend_spin(last.end_s(), q, p),
        }
    }

    /// Appends one spin segment to a new way-point. Like a person who tries to cover every
    /// orientation, the hand picks, of a few random orientations, the one that takes the
    /// field's direction (in the sensor frame) farthest from where it has recently been.
    fn extend_spin(&mut self, t0_s: f64, q0: UnitQuaternion<f64>, p: [f64; 3]) {
        let Tail::Spin(rate_rad_s) = self.tail else {
            return;
        };
        let image = |q: &UnitQuaternion<f64>, r: &Vector3<f64>| q.inverse_transform_vector(r);
        if self.visited.is_empty() {
            self.visited.push_back(image(&q0, &self.spin_reference));
        }
        let mut best = (f64::NEG_INFINITY, q0);
        for _ in 0..SPIN_CANDIDATES {
            let q = random_orientation(&mut self.rng);
            let d = image(&q, &self.spin_reference);
            let nearest = self
                .visited
                .iter()
                .map(|v| v.dot(&d))
                .fold(f64::NEG_INFINITY, f64::max);
            // Smaller cosine to the nearest visited direction = farther from all of them.
            if -nearest > best.0 {
                best = (-nearest, q);
            }
        }
        let q1 = best.1;
        self.visited.push_back(image(&q1, &self.spin_reference));
        if self.visited.len() > SPIN_MEMORY {
            self.visited.pop_front();
        }
        let angle = q0.angle_to(&q1);
        let duration = (angle / rate_rad_s).max(MIN_SPIN_SEGMENT_S);
        self.queue.push_back(Segment::turn(
            t0_s,
            duration,
            q0,
            q1,
            p,
            OrientationState::Spin,
        ));
    }

    /// Where the motion stands at `t_s` (no wobble), and the time from which a new activity
    /// can start: a turn in progress is finished first, a hold or a walk is cut at `t_s`.
    fn cut_point(&mut self, t_s: f64) -> (f64, UnitQuaternion<f64>, [f64; 3]) {
        let seg = *self.segment_at(t_s);
        let cut_s = if seg.is_turning_at(t_s) {
            seg.end_s()
        } else {
            t_s
        };
        let (q, p) = seg.at(cut_s);
        (cut_s, q, p)
    }

    /// Drops every planned segment after `cut_s` and ends the current one there.
    fn truncate_at(&mut self, cut_s: f64) {
        while self.queue.len() > 1 && self.queue.back().is_some_and(|s| s.t0_s >= cut_s) {
            self.queue.pop_back();
        }
        if let Some(last) = self.queue.back_mut() {
            // The segment keeps its timing (so the pose stays continuous at the cut); it is
            // only no longer active after the cut.
            last.until_s = last.until_s.min(cut_s);
        }
    }

    /// From `t_s` on (after any turn in progress), hold still as on a table.
    pub fn rest_from(&mut self, t_s: f64) {
        let (cut, q, p) = self.cut_point(t_s);
        self.truncate_at(cut);
        self.tail = Tail::Hold(OrientationState::Static);
        self.queue
            .push_back(Segment::hold(cut, q, p, OrientationState::Static));
    }

    /// From `t_s` on, spin at the mean rate given.
    pub fn spin_from(&mut self, t_s: f64, spin_rate_deg_s: f64) {
        let (cut, q, p) = self.cut_point(t_s);
        self.truncate_at(cut);
        self.tail = Tail::Spin(spin_rate_deg_s.to_radians());
        self.extend_spin(cut, q, p);
    }

    /// From `t_s` on, walk `plan`; returns when the walk will end.
    pub fn walk_from(&mut self, t_s: f64, plan: &WalkPlan) -> f64 {
        let (cut, q, p) = self.cut_point(t_s);
        self.truncate_at(cut);
        self.tail = Tail::Hold(OrientationState::Static);
        self.plan_walk(cut, q, p, plan)
    }

    /// Appends the segments of a walk starting at `t0_s` from orientation `q` at `p`; returns
    /// the time the walk ends (after the final idle hold).
    fn plan_walk(
        &mut self,
        t0_s: f64,
        q: UnitQuaternion<f64>,
        p: [f64; 3],
        plan: &WalkPlan,
    ) -> f64 {
        let scan = plan.scan_orientation();
        let idle = plan.idle_orientation();
        let mut t = t0_s;
        let start = plan.point(plan.strip_x_m(1), plan.strip_y_m(1).0);
        // Get ready: turn to idle and go to the first strip's start.
        let distance = dist(p, start);
        let angle = q.angle_to(&idle);
        if angle > 1e-6 || distance > 1e-6 {
            let d = (angle / READY_TURN_RATE_RAD_S)
                .max(distance / plan.speed_m_s)
                .max(1.0);
            let mut s = Segment::turn(t, d, q, idle, p, OrientationState::Turning).handheld(true);
            s.p1 = start;
            self.queue.push_back(s);
            t += d;
        }
        self.push_hold(&mut t, LEAD_IN_S, idle, start, OrientationState::Idle);
        for m in 1..=plan.strips {
            let (y0, y1) = plan.strip_y_m(m);
            let x = plan.strip_x_m(m);
            let (a, b) = (plan.point(x, y0), plan.point(x, y1));
            self.push_turn(&mut t, plan, idle, scan, a);
            let pace =
                plan.speed_m_s * (1.0 + plan.pace_jitter * self.rng.random_range(-1.0..=1.0));
            let c = plan.pace_jitter * self.rng.random_range(-1.0..=1.0);
            let walk_s = plan.length_m / pace;
            let mut s = Segment::hold(t, scan, a, OrientationState::Scan)
                .with_duration(walk_s)
                .handheld(true);
            s.p1 = b;
            s.timing = Timing::Paced { c };
            s.strip = m;
            self.queue.push_back(s);
            t += walk_s;
            self.push_turn(&mut t, plan, scan, idle, b);
            if m < plan.strips {
                let next = plan.point(plan.strip_x_m(m + 1), plan.strip_y_m(m + 1).0);
                let step_s = match plan.pattern {
                    Pattern::ZigZag => (1.5 * plan.spacing_m / plan.speed_m_s).max(1.0),
                    Pattern::Parallel => dist(b, next) / plan.speed_m_s,
                };
                let mut s = Segment::hold(t, idle, b, OrientationState::Idle)
                    .with_duration(step_s)
                    .handheld(true);
                s.p1 = next;
                self.queue.push_back(s);
                t += step_s;
                self.push_hold(&mut t, IDLE_PAUSE_S, idle, next, OrientationState::Idle);
            }
        }
        let end = plan.point(plan.strip_x_m(plan.strips), plan.strip_y_m(plan.strips).1);
        self.push_hold(&mut t, LEAD_IN_S, idle, end, OrientationState::Idle);
        t
    }

    fn push_hold(
        &mut self,
        t: &mut f64,
        duration_s: f64,
        q: UnitQuaternion<f64>,
        p: [f64; 3],
        state: OrientationState,
    ) {
        self.queue.push_back(
            Segment::hold(*t, q, p, state)
                .with_duration(duration_s)
                .handheld(true),
        );
        *t += duration_s;
    }

    /// A 180° turn about the vertical from `from` to `to` (the hand turns the same way each
    /// time, as people do), lasting the plan's turn time ±20 %.
    fn push_turn(
        &mut self,
        t: &mut f64,
        plan: &WalkPlan,
        from: UnitQuaternion<f64>,
        to: UnitQuaternion<f64>,
        p: [f64; 3],
    ) {
        let d = plan.turn_s * self.rng.random_range(0.8..=1.2);
        let axis = Unit::new_normalize(from.inverse_transform_vector(&Vector3::z()));
        let mut s = Segment::turn(*t, d, from, to, p, OrientationState::Turning).handheld(true);
        s.axis = axis;
        s.angle_rad = PI;
        self.queue.push_back(s);
        *t += d;
    }
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn rng() -> SmallRng {
        SmallRng::seed_from_u64(11)
    }

    #[test]
    fn spin_has_the_mean_rate_and_a_continuous_angular_velocity() {
        let rate_hz = 1000.0;
        let mut m = Motion::spin(rate_hz, 36.0, [0.0, 0.5, -0.866], rng());
        let mut prev = m.next_pose().orientation;
        let mut total = 0.0;
        let mut prev_rate = 0.0;
        let mut max_jump = 0.0f64;
        let n = 120_000;
        for _ in 1..n {
            let q = m.next_pose().orientation;
            let step = prev.angle_to(&q);
            total += step;
            let rate = step * rate_hz;
            max_jump = max_jump.max((rate - prev_rate).abs());
            prev_rate = rate;
            prev = q;
        }
        let mean_deg_s = total.to_degrees() / (n as f64 / rate_hz);
        assert!((mean_deg_s - 36.0).abs() < 3.0, "{mean_deg_s}");
        // Rate changes per 1 ms tick stay tiny: no steps in angular velocity.
        assert!(max_jump < 0.05, "{max_jump} rad/s in one tick");
    }

    #[test]
    fn survey_walks_every_strip_in_scan_and_ends_idle() {
        let plan = WalkPlan {
            strips: 3,
            length_m: 5.0,
            ..WalkPlan::default()
        };
        let rate_hz = 200.0;
        let mut m = Motion::survey(rate_hz, &plan, rng());
        let end = m.planned_end_s();
        assert!(end.is_finite());
        let mut strips_seen = Vec::new();
        let mut last = m.next_pose();
        while m.now_s() < end {
            let p = m.next_pose();
            if p.state == OrientationState::Scan {
                assert!((p.position_m[0] - plan.strip_x_m(p.strip)).abs() < 1e-9);
                if strips_seen.last() != Some(&p.strip) {
                    strips_seen.push(p.strip);
                }
            }
            last = p;
        }
        assert_eq!(strips_seen, vec![1, 2, 3]);
        assert_eq!(last.state, OrientationState::Idle);
        assert!(
            (last.position_m[1] - 5.0).abs() < 1e-9,
            "zig-zag ends at the top"
        );
        let angle = last.orientation.angle_to(&plan.idle_orientation());
        assert!(angle.to_degrees() < 10.0, "{}", angle.to_degrees());
    }

    #[test]
    fn a_turn_ends_at_its_target_orientation() {
        let mut r = rng();
        for _ in 0..500 {
            let (a, b) = (random_orientation(&mut r), random_orientation(&mut r));
            let s = Segment::turn(0.0, 2.0, a, b, [0.0; 3], OrientationState::Spin);
            assert!(s.end().0.angle_to(&b) < 1e-9);
            assert!(s.at(0.0).0.angle_to(&a) < 1e-12);
            assert!(s.angle_rad <= PI + 1e-12);
        }
    }

    #[test]
    fn resting_mid_walk_keeps_the_position_continuous() {
        let plan = WalkPlan {
            strips: 2,
            length_m: 10.0,
            ..WalkPlan::default()
        };
        let rate_hz = 100.0;
        let mut m = Motion::survey(rate_hz, &plan, rng());
        let mut last = m.next_pose();
        while last.state != OrientationState::Scan || last.position_m[1] < 4.0 {
            last = m.next_pose();
        }
        m.rest_from(m.now_s() - 1.0 / rate_hz);
        let next = m.next_pose();
        assert!(dist(last.position_m, next.position_m) < 0.05);
        for _ in 0..500 {
            let p = m.next_pose();
            assert_eq!(p.state, OrientationState::Static);
            assert!(dist(p.position_m, last.position_m) < 0.05);
        }
    }

    #[test]
    fn parallel_strips_all_run_north_and_the_walk_back_is_idle() {
        let plan = WalkPlan {
            strips: 3,
            length_m: 4.0,
            pattern: Pattern::Parallel,
            ..WalkPlan::default()
        };
        let mut m = Motion::survey(100.0, &plan, rng());
        let end = m.planned_end_s();
        let mut prev = m.next_pose();
        while m.now_s() < end {
            let p = m.next_pose();
            if p.state == OrientationState::Scan && prev.state == OrientationState::Scan {
                assert!(
                    p.position_m[1] >= prev.position_m[1],
                    "scan always northwards"
                );
            }
            if p.state == OrientationState::Idle && prev.state == OrientationState::Idle {
                assert!(
                    p.position_m[1] <= prev.position_m[1] + 1e-12,
                    "back south in idle"
                );
            }
            prev = p;
        }
    }

    #[test]
    fn paced_walk_is_monotone_and_reaches_the_end() {
        for c in [-0.2, 0.0, 0.2] {
            let mut s = Segment::hold(
                0.0,
                UnitQuaternion::identity(),
                [0.0; 3],
                OrientationState::Scan,
            )
            .with_duration(10.0);
            s.p1 = [0.0, 20.0, 0.0];
            s.timing = Timing::Paced { c };
            let mut prev = -1.0;
            for i in 0..=100 {
                let y = s.at(i as f64 * 0.1).1[1];
                assert!(y > prev);
                prev = y;
            }
            assert!((prev - 20.0).abs() < 1e-9);
        }
    }
}
