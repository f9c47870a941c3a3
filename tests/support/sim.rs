//! Short names for the simulator's motions, so a scenario reads in one line.

use fluxmap::sim::MotionPlan;

/// A hand spin through random orientations for `duration_s` at `spin_rate_deg_s`.
pub fn spin_for(duration_s: f64, spin_rate_deg_s: f64) -> MotionPlan {
    MotionPlan::Spin {
        duration_s,
        spin_rate_deg_s,
    }
}

/// `holds` random orientations, each held for `duration_s / holds`.
pub fn hold_for(duration_s: f64, holds: u32) -> MotionPlan {
    MotionPlan::Static { duration_s, holds }
}
