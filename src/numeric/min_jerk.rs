//! The minimum-jerk progress profile: how a hand turns a sensor (and how the simulator does).

/// Minimum-jerk progress 10τ³ − 15τ⁴ + 6τ⁵ at time share τ, clamped to [0, 1]: zero velocity
/// and acceleration at both ends.
#[inline]
pub fn min_jerk(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ends_midpoint_and_clamp() {
        assert_eq!(min_jerk(0.0), 0.0);
        assert_eq!(min_jerk(1.0), 1.0);
        assert!((min_jerk(0.5) - 0.5).abs() < 1e-15);
        assert_eq!(min_jerk(-1.0), 0.0);
        assert_eq!(min_jerk(2.0), 1.0);
    }

    #[test]
    fn flat_at_both_ends() {
        let h = 1e-4;
        assert!(min_jerk(h) / h < 1e-6);
        assert!((1.0 - min_jerk(1.0 - h)) / h < 1e-6);
    }
}
