//! How the sensor moves: the hand spin, static holds, and the survey walk of the study's
//! procedure, as a queue of smooth segments stepped one analog tick at a time.
//!
//! Every rotation follows a minimum-jerk timing, so the angular velocity is continuous and
//! zero at each way-point, as a hand that turns the sensor from one orientation to the next.
//! While walking, the hand wobbles by a few degrees (a sum of slow sinusoids, switched on and
//! off smoothly). The operator of the live source swaps the queue's future for a new activity.

mod segment;
mod state;
mod walker;
mod wobble;

pub use state::OrientationState;
pub use walker::Walker;

use crate::survey::plan::Pattern;
use nalgebra::{Quaternion, Unit, UnitQuaternion, Vector3};
use rand::Rng;
use rand::rngs::SmallRng;
use rand_distr::StandardNormal;
use segment::{Segment, Timing};
use std::collections::VecDeque;
use std::f64::consts::PI;
use wobble::Wobble;

/// Seconds of idle before the first strip and after the last.
const LEAD_IN_S: f64 = 3.0;
/// A pause in idle before turning to scan, s.
const IDLE_PAUSE_S: f64 = 0.5;
/// A hand turns the sensor at most this fast when getting ready, rad/s.
const READY_TURN_RATE_RAD_S: f64 = PI / 2.0;
/// An orientation this close to another is taken for it (a hand's wobble is smaller), rad.
const NEAR_RAD: f64 = 0.2;

/// Shortest spin segment, s (a hand does not flick the sensor).
const MIN_SPIN_SEGMENT_S: f64 = 0.3;
/// Candidate orientations a spinning hand chooses its next way-point from.
const SPIN_CANDIDATES: usize = 6;
/// Way-points the hand remembers when it looks for directions not yet visited.
const SPIN_MEMORY: usize = 24;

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

/// A uniformly random orientation (a normalised 4-D Gaussian).
pub fn random_orientation(rng: &mut SmallRng) -> UnitQuaternion<f64> {
    let mut n = || -> f64 { rng.sample(StandardNormal) };
    UnitQuaternion::from_quaternion(Quaternion::new(n(), n(), n(), n()))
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

    /// The study's spin: `points` random orientations, joined in order by turns of equal
    /// duration at a constant rate each ("r random points … an interpolated path … by
    /// linearly spaced new points between each 2 random points"), over `duration_s`; then held.
    /// The rate differs from turn to turn (each turn's angle over the same time) and jumps at
    /// every point, as the study's paths did.
    pub fn random_points(
        analog_rate_hz: f64,
        points: u32,
        duration_s: f64,
        mut rng: SmallRng,
    ) -> Motion {
        let first = random_orientation(&mut rng);
        let mut m = Motion::resting(analog_rate_hz, first, [0.0; 3], 0.0, rng);
        m.queue.clear();
        m.tail = Tail::Hold(OrientationState::Spin);
        let turns = points.max(2) - 1;
        let turn_s = duration_s / turns as f64;
        let mut q = first;
        for i in 0..turns {
            let next = random_orientation(&mut m.rng);
            let mut s = Segment::turn(
                i as f64 * turn_s,
                turn_s,
                q,
                next,
                [0.0; 3],
                OrientationState::Spin,
            );
            s.timing = Timing::Linear;
            m.queue.push_back(s);
            q = next;
        }
        // After the last point the tail holds the sensor there.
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

    /// The survey walk of `walk`, starting idle at the first strip's start.
    pub fn survey(analog_rate_hz: f64, walk: &Walker, rng: SmallRng) -> Motion {
        let start = walk.strip_ends_m(0).0;
        let mut m = Motion::resting(
            analog_rate_hz,
            walk.idle_orientation(),
            start,
            walk.wobble_deg,
            rng,
        );
        m.queue.clear();
        m.tail = Tail::Hold(OrientationState::Idle);
        m.plan_walk(0.0, walk.idle_orientation(), start, walk);
        m
    }

    /// From `t_s` on, walk `walk`; returns when the walk will end.
    pub fn walk_from(&mut self, t_s: f64, walk: &Walker) -> f64 {
        let (cut, q, p) = self.cut_point(t_s);
        self.truncate_at(cut);
        self.tail = Tail::Hold(OrientationState::Static);
        self.plan_walk(cut, q, p, walk)
    }

    /// Appends the segments of a walk starting at `t0_s` from orientation `q` at `p`; returns
    /// the time the walk ends (after the final idle hold).
    fn plan_walk(&mut self, t0_s: f64, q: UnitQuaternion<f64>, p: [f64; 3], walk: &Walker) -> f64 {
        let scan = walk.scan_orientation();
        let idle = walk.idle_orientation();
        let mut t = t0_s;
        let strips = walk.plan.strips;
        let first = walk.first_strip.min(strips.saturating_sub(1));
        let start = walk.strip_ends_m(first).0;
        // Get ready: turn to idle and go to the first strip's start.
        let distance = dist(p, start);
        let angle = q.angle_to(&idle);
        if angle > 1e-6 || distance > 1e-6 {
            let d = (angle / READY_TURN_RATE_RAD_S)
                .max(distance / walk.plan.speed_m_s)
                .max(1.0);
            let mut s = Segment::turn(t, d, q, idle, p, OrientationState::Turning).handheld(true);
            s.p1 = start;
            self.queue.push_back(s);
            t += d;
        }
        self.push_hold(&mut t, LEAD_IN_S, idle, start, OrientationState::Idle);
        let speed_m_s = walk.plan.speed_m_s;
        for i in first..strips {
            let (a, b) = walk.strip_ends_m(i);
            self.push_turn(&mut t, walk, idle, scan, a);
            let pace = speed_m_s * (1.0 + walk.pace_jitter * self.rng.random_range(-1.0..=1.0));
            let c = walk.pace_jitter * self.rng.random_range(-1.0..=1.0);
            let walk_s = walk.strip_length_m() / pace;
            let mut s = Segment::hold(t, scan, a, OrientationState::Scan)
                .with_duration(walk_s)
                .handheld(true);
            s.p1 = b;
            s.timing = Timing::Paced { c };
            // The truth file numbers strips from 1 (0: not on a strip); the plan caps the count
            // far below u32::MAX.
            s.strip = (i + 1) as u32;
            self.queue.push_back(s);
            t += walk_s;
            self.push_turn(&mut t, walk, scan, idle, b);
            if i + 1 < strips {
                let next = walk.strip_ends_m(i + 1).0;
                let step_s = match walk.plan.pattern {
                    Pattern::ZigZag => (1.5 * walk.plan.spacing_m / speed_m_s).max(1.0),
                    Pattern::Parallel => dist(b, next) / speed_m_s,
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
        let end = walk.strip_ends_m(strips.saturating_sub(1)).1;
        self.push_hold(&mut t, LEAD_IN_S, idle, end, OrientationState::Idle);
        t
    }

    /// A walk by markers (Space at each strip's start and end): from `t_s` on (after any turn in
    /// progress), go to strip `k`'s start, turned to idle and stepping over from where the
    /// sensor is (the end of the strip before), then turn to scan and stand there, ready, until
    /// told to walk it ([`Motion::walk_strip_from`]). Returns when it stands there ready.
    pub fn ready_at_strip_from(&mut self, t_s: f64, walk: &Walker, k: usize) -> f64 {
        let (cut, q, p) = self.cut_point(t_s);
        self.truncate_at(cut);
        let (scan, idle) = (walk.scan_orientation(), walk.idle_orientation());
        let start = walk.strip_ends_m(k).0;
        let mut t = cut;
        let distance = dist(p, start);
        if distance > 1e-6 || q.angle_to(&scan) > NEAR_RAD {
            let mut q = q;
            if q.angle_to(&scan) <= NEAR_RAD {
                // Off the end of the strip just walked: turned to idle where it ended.
                self.push_turn(&mut t, walk, q, idle, p);
                q = self.queue.back().map_or(idle, |s| s.end().0);
            }
            let d = (q.angle_to(&idle) / READY_TURN_RATE_RAD_S)
                .max(distance / walk.plan.speed_m_s)
                .max(1.0);
            let mut s = Segment::turn(t, d, q, idle, p, OrientationState::Idle).handheld(true);
            s.p1 = start;
            self.queue.push_back(s);
            t += d;
            self.push_hold(&mut t, IDLE_PAUSE_S, idle, start, OrientationState::Idle);
            self.push_turn(&mut t, walk, idle, scan, start);
        }
        self.tail = Tail::Hold(OrientationState::Scan);
        self.queue
            .push_back(Segment::hold(t, scan, start, OrientationState::Scan).handheld(true));
        t
    }

    /// A walk by markers: Space started strip `k` at `t_s`, so walk it from where the sensor is
    /// to its end at the plan's pace — the pace the walk screen counts from that Space, so the
    /// sensor is at the end when the screen says so — and stand there, in scan, until Space
    /// ends it. A turn still in progress (Space pressed early) is finished first and the walk
    /// hurries to be at the end on time all the same.
    pub fn walk_strip_from(&mut self, t_s: f64, walk: &Walker, k: usize) {
        let (cut, q, p) = self.cut_point(t_s);
        self.truncate_at(cut);
        let scan = walk.scan_orientation();
        let end = walk.strip_ends_m(k).1;
        let mut t = cut;
        if q.angle_to(&scan) > 1e-9 {
            // Space before the operator stood ready: turned to scan first, ending on it.
            let d = walk.turn_s.max(q.angle_to(&scan) / READY_TURN_RATE_RAD_S);
            let s = Segment::turn(t, d, q, scan, p, OrientationState::Turning).handheld(true);
            self.queue.push_back(s);
            t += d;
        }
        let due_s = t_s + dist(p, end) / walk.plan.speed_m_s;
        let walk_s = (due_s - t).max(1.0);
        let c = walk.pace_jitter * self.rng.random_range(-1.0..=1.0);
        let strip = u32::try_from(k + 1).unwrap_or(u32::MAX);
        let mut s = Segment::hold(t, scan, p, OrientationState::Scan)
            .with_duration(walk_s)
            .handheld(true);
        s.p1 = end;
        s.timing = Timing::Paced { c };
        s.strip = strip;
        self.queue.push_back(s);
        t += walk_s;
        let mut at_end = Segment::hold(t, scan, end, OrientationState::Scan).handheld(true);
        at_end.strip = strip;
        self.tail = Tail::Hold(OrientationState::Scan);
        self.queue.push_back(at_end);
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
        walk: &Walker,
        from: UnitQuaternion<f64>,
        to: UnitQuaternion<f64>,
        p: [f64; 3],
    ) {
        let d = walk.turn_s * self.rng.random_range(0.8..=1.2);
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
    use crate::survey::plan::Plan;
    use rand::SeedableRng;

    fn rng() -> SmallRng {
        SmallRng::seed_from_u64(11)
    }

    /// The default operator walking `strips` strips of `length_m` in `pattern`.
    fn walker(strips: usize, length_m: f64, pattern: Pattern) -> Walker {
        Walker::new(Plan {
            strips,
            length_m: Some(length_m),
            pattern,
            ..Plan::example_site()
        })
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
    fn random_points_turn_at_a_constant_rate_between_the_points() {
        let rate_hz = 1000.0;
        let mut m = Motion::random_points(rate_hz, 7, 6.0, rng());
        let mut prev = m.next_pose().orientation;
        let mut rates = Vec::new();
        for _ in 1..6000 {
            let q = m.next_pose().orientation;
            rates.push(prev.angle_to(&q) * rate_hz);
            prev = q;
        }
        // Six turns of 1 s each: within a turn the rate is constant, from turn to turn it is
        // that turn's angle over 1 s.
        for turn in 0..6 {
            let inner = &rates[turn * 1000 + 5..turn * 1000 + 995];
            let (lo, hi) = inner
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(l, h), &r| (l.min(r), h.max(r)));
            assert!(
                hi - lo < 1e-6 * hi.max(1.0),
                "turn {turn}: {lo}..{hi} rad/s"
            );
            assert!(hi <= PI + 1e-9);
        }
        assert!(m.planned_end_s() >= 6.0 - 1e-9 && m.planned_end_s().is_finite());
    }

    #[test]
    fn survey_walks_every_strip_in_scan_and_ends_idle() {
        let plan = walker(3, 5.0, Pattern::ZigZag);
        let rate_hz = 200.0;
        let mut m = Motion::survey(rate_hz, &plan, rng());
        let end = m.planned_end_s();
        assert!(end.is_finite());
        let mut strips_seen = Vec::new();
        let mut last = m.next_pose();
        while m.now_s() < end {
            let p = m.next_pose();
            if p.state == OrientationState::Scan {
                let x_m = plan.plan.strip_x_m(p.strip as usize - 1);
                assert!((p.position_m[0] - x_m).abs() < 1e-9);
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
        let plan = walker(2, 10.0, Pattern::ZigZag);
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
        let plan = walker(3, 4.0, Pattern::Parallel);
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
