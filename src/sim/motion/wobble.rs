//! The hand's wobble while the sensor is held: a few degrees of slow, smooth rotation.

use nalgebra::{Quaternion, UnitQuaternion};
use rand::Rng;
use rand::rngs::SmallRng;
use std::f64::consts::TAU;

/// Time constant with which the hand's wobble fades in and out, s.
const WOBBLE_FADE_S: f64 = 0.5;
/// Ticks between re-normalisations of the wobble's phasors (they drift by ~1e-16 a step).
const PHASOR_RENORM_TICKS: u64 = 1 << 16;

/// The hand's wobble: three small rotation angles, each a sum of two slow sinusoids, advanced
/// by rotating phasors (one multiply-add per tick, no `sin` in the loop).
#[derive(Clone, Debug)]
pub(super) struct Wobble {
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
    pub(super) fn new(rms_deg: f64, dt_s: f64, rng: &mut SmallRng) -> Wobble {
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
    pub(super) fn step(&mut self, handheld: bool, tick: u64) -> Option<UnitQuaternion<f64>> {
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
    pub(super) fn rotation(&self) -> Option<UnitQuaternion<f64>> {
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
