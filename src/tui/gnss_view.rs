//! The walk with a GNSS receiver: what its fixes say about the operator against the plan.
//!
//! Pure: fixes and the loop time come in ([`GnssState::on_fix`], [`GnssState::on_lost`]),
//! figures and words go out. The plan's frame (x across the strips, y along them, metres from
//! the start corner) is laid on the receiver's local metric frame ([`PlanFrame`]) from the
//! first few metres of the first strip walked: its start is where the strip began, its
//! direction the walked one. From then on a fix is a cross-track distance to the strip being
//! walked (right/left of its walking direction) and a distance along it.

use crate::survey::geo::Placement;
use crate::survey::gnss_track::{Fix, FixQuality};
use crate::survey::plan::Plan;
use std::collections::VecDeque;

mod frame;
mod walk;
pub use frame::*;
pub use walk::*;

/// Recent fixes drawn as the trail behind the position marker.
pub const TRAIL_FIXES: usize = 20;
/// Fixes with a position kept, s of sensor time (the strip tracker names a strip's start a few
/// seconds after it began: its first fix must still be here).
pub const HISTORY_S: f64 = 30.0;
/// Most fixes kept, whatever their rate.
pub const HISTORY_MAX: usize = 600;
/// Within this of the strip's line, the operator is "on strip N", m.
pub const ON_STRIP_M: f64 = 0.15;
/// HDOP above this is a warning.
pub const MAX_HDOP: f64 = 2.0;
/// No fix with a position for longer than this is a warning, s of the loop's clock.
pub const NO_FIX_S: f64 = 2.0;
/// A fix steers (cross-track, along-track progress) when it is RTK or its σ is at most this, m;
/// coarser ones leave the progress to the pace.
pub const STEER_SIGMA_M: f64 = 0.5;
/// The plan is laid on the fixes once this much of a strip is walked, m (its direction from a
/// single step of 2 cm noise would point anywhere).
pub const FRAME_BASELINE_M: f64 = 3.0;

/// What the receiver said lately.
#[derive(Clone, Debug, Default)]
pub struct GnssState {
    /// Fixes with a position, in arrival order, the last [`HISTORY_S`].
    pub recent: VecDeque<Fix>,
    /// The latest fix of any quality and the loop time it came.
    pub latest: Option<(Fix, f64)>,
    /// Loop time of the latest fix with a position.
    pub last_position_at: Option<f64>,
    /// Why and since when (loop time) the receiver is gone.
    pub lost: Option<(String, f64)>,
    /// The best quality seen with a position (a drop below it is a degradation).
    pub best: Option<FixQuality>,
    /// The degradation logged and shown, if any.
    pub warning: Option<Degraded>,
}

/// How the fix is worse than it was.
#[derive(Clone, Debug, PartialEq)]
pub enum Degraded {
    /// The receiver went quiet or was disconnected; its reason.
    Lost(String),
    /// No fix with a position for this long, s.
    NoFix { for_s: f64 },
    /// A worse fix type than the best seen.
    Quality { now: FixQuality, was: FixQuality },
    /// HDOP above [`MAX_HDOP`].
    Hdop { hdop: f64 },
}

/// A change of the warning, for the session's event log.
#[derive(Clone, Debug, PartialEq)]
pub enum WarningChange {
    Degraded(Degraded),
    /// Back to a good fix (what it is now).
    Recovered(String),
}

impl Degraded {
    /// Same kind of degradation (an HDOP of 2.3 after 2.1 is no new event).
    fn same_kind(&self, other: &Degraded) -> bool {
        std::mem::discriminant(self) == std::mem::discriminant(other)
    }

    /// The banner over the walk screen.
    pub fn banner(&self) -> String {
        let pace = "positions and progress come from the pace until it is back.";
        match self {
            Degraded::Lost(why) => format!("GNSS LOST: {why}. The walk goes on; {pace}"),
            Degraded::NoFix { for_s } => format!(
                "GNSS: NO FIX for {for_s:.0} s (sky view, antenna cable?). The walk goes on; {pace}"
            ),
            Degraded::Quality { now, was } => format!(
                "GNSS FIX DEGRADED: {} (was {}). Keep walking; the map takes the positions it can.",
                quality_label(*now),
                quality_label(*was)
            ),
            Degraded::Hdop { hdop } => format!(
                "GNSS: HDOP {hdop:.1} (above {MAX_HDOP:.1}), poor satellite geometry: positions are coarse."
            ),
        }
    }

    /// The detail of its `gnss-degraded` event.
    pub fn detail(&self) -> String {
        match self {
            Degraded::Lost(why) => format!("lost: {why}"),
            Degraded::NoFix { .. } => format!("no fix for more than {NO_FIX_S:.0} s"),
            Degraded::Quality { now, was } => format!("{} (was {})", now.as_str(), was.as_str()),
            Degraded::Hdop { hdop } => format!("hdop {hdop:.1} above {MAX_HDOP:.1}"),
        }
    }
}

/// The fix type as the status bar says it.
pub fn quality_label(q: FixQuality) -> &'static str {
    match q {
        FixQuality::Invalid => "no fix",
        FixQuality::Autonomous => "autonomous",
        FixQuality::Dgps => "DGPS",
        FixQuality::Pps => "PPS",
        FixQuality::RtkFixed => "RTK fixed",
        FixQuality::RtkFloat => "RTK float",
        FixQuality::DeadReckoning => "dead reckoning",
        FixQuality::Manual => "manual",
        FixQuality::Simulated => "simulated",
    }
}

/// Better fix types rank higher; those without a position rank 0.
fn rank(q: FixQuality) -> u8 {
    match q {
        FixQuality::RtkFixed => 4,
        FixQuality::RtkFloat => 3,
        FixQuality::Dgps | FixQuality::Pps => 2,
        FixQuality::Autonomous | FixQuality::Simulated => 1,
        FixQuality::Invalid | FixQuality::DeadReckoning | FixQuality::Manual => 0,
    }
}

/// True when `fix` is good enough to steer and count progress by.
pub fn steerable(fix: &Fix) -> bool {
    fix.quality.has_position()
        && fix.x_m.is_finite()
        && fix.y_m.is_finite()
        && (fix.quality.is_rtk() || fix.horizontal_sigma_m() <= STEER_SIGMA_M)
}

impl GnssState {
    /// True once the receiver has said anything (without GNSS, nothing changes on screen).
    pub fn active(&self) -> bool {
        self.latest.is_some() || self.lost.is_some()
    }

    /// A fix arrived at loop time `now`.
    pub fn on_fix(&mut self, fix: Fix, now: f64) {
        self.lost = None;
        self.latest = Some((fix, now));
        if !(fix.quality.has_position() && fix.x_m.is_finite() && fix.y_m.is_finite()) {
            return;
        }
        self.last_position_at = Some(now);
        if self.best.is_none_or(|b| rank(fix.quality) > rank(b)) {
            self.best = Some(fix.quality);
        }
        if !fix.t.is_finite() {
            // A position without a usable time: shown, but not laid on the strips' times.
            return;
        }
        self.recent.push_back(fix);
        while self.recent.len() > HISTORY_MAX
            || self.recent.front().is_some_and(|f| fix.t - f.t > HISTORY_S)
        {
            self.recent.pop_front();
        }
    }

    /// The receiver went quiet or was disconnected at loop time `now`.
    pub fn on_lost(&mut self, why: String, now: f64) {
        self.lost = Some((why, now));
    }

    /// The latest fix with a position, when it is at most [`NO_FIX_S`] old at `now`.
    pub fn fresh_position(&self, now: f64) -> Option<&Fix> {
        if self.lost.is_some() || now - self.last_position_at? > NO_FIX_S {
            return None;
        }
        let (latest, _) = self.latest.as_ref()?;
        (latest.quality.has_position() && latest.x_m.is_finite() && latest.y_m.is_finite())
            .then_some(latest)
    }

    /// The latest fix, fresh and good enough to steer by.
    pub fn steering_fix(&self, now: f64) -> Option<&Fix> {
        self.fresh_position(now).filter(|f| steerable(f))
    }

    /// How the fix is worse than it should be at `now` (None: all is well). A loss comes first,
    /// then a silence, then a worse fix type than the best seen, then a poor HDOP.
    pub fn assess(&self, now: f64) -> Option<Degraded> {
        if let Some((why, _)) = &self.lost {
            return Some(Degraded::Lost(why.clone()));
        }
        let since = self.last_position_at?;
        if now - since > NO_FIX_S {
            return Some(Degraded::NoFix { for_s: now - since });
        }
        let (fix, _) = self.latest.as_ref()?;
        if !fix.quality.has_position() {
            // A "no fix" sentence, not yet two seconds of them: the silence rule decides.
            return None;
        }
        if let Some(best) = self.best
            && rank(fix.quality) < rank(best)
        {
            return Some(Degraded::Quality {
                now: fix.quality,
                was: best,
            });
        }
        match fix.hdop {
            Some(h) if h.is_finite() && h > MAX_HDOP => Some(Degraded::Hdop { hdop: h }),
            _ => None,
        }
    }

    /// Brings the warning up to date at `now`; what changed, for the event log.
    pub fn update_warning(&mut self, now: f64) -> Option<WarningChange> {
        let now_is = self.assess(now);
        let change = match (&self.warning, &now_is) {
            (None, None) => None,
            (Some(_), None) => Some(WarningChange::Recovered(self.status_text(now))),
            (Some(a), Some(b)) if a.same_kind(b) => None,
            (_, Some(b)) => Some(WarningChange::Degraded(b.clone())),
        };
        self.warning = now_is;
        change
    }

    /// The status bar's words: "RTK fixed · HDOP 0.7", "autonomous · HDOP 1.9", "no fix".
    pub fn status_text(&self, now: f64) -> String {
        if self.lost.is_some() {
            return "GNSS lost".into();
        }
        let Some(fix) = self.fresh_position(now) else {
            return "no fix".into();
        };
        let label = quality_label(fix.quality);
        match (fix.hdop, fix.sigma_m) {
            (Some(h), _) if h.is_finite() => format!("{label} · HDOP {h:.1}"),
            (_, Some(s)) if s.is_finite() => format!("{label} · σ {s:.2} m"),
            _ => label.to_string(),
        }
    }

    /// [`status_text`](Self::status_text) without the HDOP: the fix type alone.
    pub fn status_short(&self, now: f64) -> String {
        if self.lost.is_some() {
            return "GNSS lost".into();
        }
        self.fresh_position(now)
            .map_or("no fix", |f| quality_label(f.quality))
            .to_string()
    }

    /// The last [`TRAIL_FIXES`] positions, oldest first, in the receiver's frame.
    pub fn trail(&self) -> impl Iterator<Item = &Fix> {
        self.recent
            .iter()
            .skip(self.recent.len().saturating_sub(TRAIL_FIXES))
    }
}

/// Receiver (east, north) → the plan's (x, y): the inverse of [`Placement::place`].
pub fn to_plan(p: &Placement, e_m: f64, n_m: f64) -> (f64, f64) {
    let (s, c) = p.azimuth_deg.to_radians().sin_cos();
    let (de, dn) = (e_m - p.origin_e_m, n_m - p.origin_n_m);
    (de * c - dn * s, de * s + dn * c)
}

/// Where a fix puts the operator against one strip of the plan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Guidance {
    /// 1-based, as the prompts number strips.
    pub strip: usize,
    /// Right (+) or left (−) of the strip's line, facing its walking direction, m.
    pub right_m: f64,
    /// Along the strip from its start, m (below 0 before it, above its length past its end).
    pub along_m: f64,
    pub length_m: f64,
    /// The fix's σ, m.
    pub sigma_m: f64,
}

/// The fix against strip `index` (0-based) of `plan` laid out by `placement`.
pub fn guidance(placement: &Placement, plan: &Plan, index: usize, fix: &Fix) -> Option<Guidance> {
    if index >= plan.strips {
        return None;
    }
    let length_m = plan.length_m?;
    let (x, y) = to_plan(placement, fix.x_m, fix.y_m);
    let xk = plan.strip_x_m(index);
    // Walking +y, right is +x; walking −y, right is −x.
    let (right_m, along_m) = if plan.strip_goes_up(index) {
        (x - xk, y)
    } else {
        (xk - x, length_m - y)
    };
    Some(Guidance {
        strip: index + 1,
        right_m,
        along_m,
        length_m,
        sigma_m: fix.horizontal_sigma_m(),
    })
}

impl Guidance {
    /// "0.4 m right of strip 7", "on strip 7".
    pub fn cross_track_text(&self) -> String {
        let d = self.right_m;
        // What is shown rounds to a decimetre: 0.14 is "on", 0.16 is "0.2 m right".
        if d.abs() <= ON_STRIP_M {
            format!("on strip {}", self.strip)
        } else {
            let side = if d > 0.0 { "right" } else { "left" };
            format!("{:.1} m {side} of strip {}", d.abs(), self.strip)
        }
    }

    /// Between strips: the way to strip `self.strip`'s line, "step 1.0 m right to strip 8",
    /// right and left as the operator faces at the end of the strip before it (the prompt's
    /// "step 1.00 m right to the next start"), or along the strip itself before the first.
    pub fn step_text(&self, plan: &Plan) -> String {
        let k = self.strip - 1;
        let own_up = plan.strip_goes_up(k);
        let facing_up = if k > 0 {
            plan.strip_goes_up(k - 1)
        } else {
            own_up
        };
        // The operator is right_m right of the line facing its direction: the line is that far
        // to the left; facing the other way, to the right.
        let step_right = if facing_up == own_up {
            -self.right_m
        } else {
            self.right_m
        };
        if step_right.abs() <= ON_STRIP_M {
            format!("on the line of strip {}", self.strip)
        } else {
            let side = if step_right > 0.0 { "right" } else { "left" };
            format!(
                "step {:.1} m {side} to strip {}",
                step_right.abs(),
                self.strip
            )
        }
    }

    /// "32.5 of 50 m" (the along distance held to the strip).
    pub fn progress_text(&self) -> String {
        let along = self.along_m.clamp(0.0, self.length_m);
        format!("{along:.1} of {} m", metres(self.length_m))
    }

    /// The along-track distance held to the strip, m.
    pub fn along_on_strip_m(&self) -> f64 {
        self.along_m.clamp(0.0, self.length_m)
    }
}

/// A length without a needless ".0" (50, 12.5).
fn metres(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{v:.0}")
    } else {
        format!("{v:.1}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::survey::plan::{Pattern, StartCorner};

    fn fix(t: f64, x: f64, y: f64, q: FixQuality, hdop: f64) -> Fix {
        Fix::test_at(t, x, y, q, Some(hdop), None)
    }

    fn plan() -> Plan {
        Plan {
            strips: 10,
            spacing_m: 1.0,
            length_m: Some(50.0),
            ..Plan::default()
        }
    }

    /// A plan laid with its origin at (100, 200) and its strips running east (azimuth 90°):
    /// across the strips (+x) is south.
    fn east() -> Placement {
        Placement {
            origin_e_m: 100.0,
            origin_n_m: 200.0,
            azimuth_deg: 90.0,
        }
    }

    #[test]
    fn to_plan_inverts_place() {
        let p = Placement {
            origin_e_m: 3.0,
            origin_n_m: -7.0,
            azimuth_deg: 33.0,
        };
        for (x, y) in [(0.0, 0.0), (4.5, 12.0), (-2.0, 30.0)] {
            let (e, n) = p.place(x, y);
            let (x2, y2) = to_plan(&p, e, n);
            assert!((x - x2).abs() < 1e-9 && (y - y2).abs() < 1e-9);
        }
    }

    #[test]
    fn cross_track_is_right_or_left_of_the_walking_direction() {
        let p = east();
        let plan = plan();
        // Strip 7 (index 6) of a zig-zag from the bottom-left: x = 6, walked towards +y (east).
        assert!(plan.strip_goes_up(6));
        let (e, n) = p.place(6.4, 32.5);
        let g = guidance(&p, &plan, 6, &fix(0.0, e, n, FixQuality::RtkFixed, 0.7)).unwrap();
        assert!((g.right_m - 0.4).abs() < 1e-9 && (g.along_m - 32.5).abs() < 1e-9);
        assert_eq!(g.cross_track_text(), "0.4 m right of strip 7");
        assert_eq!(g.progress_text(), "32.5 of 50 m");
        // Strip 8 is walked back (−y): the same x + 0.4 m is now left of it.
        let (e, n) = p.place(7.4, 40.0);
        let g = guidance(&p, &plan, 7, &fix(0.0, e, n, FixQuality::RtkFixed, 0.7)).unwrap();
        assert_eq!(g.cross_track_text(), "0.4 m left of strip 8");
        assert!((g.along_m - 10.0).abs() < 1e-9);
        let (e, n) = p.place(7.1, 40.0);
        let g = guidance(&p, &plan, 7, &fix(0.0, e, n, FixQuality::RtkFixed, 0.7)).unwrap();
        assert_eq!(g.cross_track_text(), "on strip 8");
        assert!(guidance(&p, &plan, 10, &fix(0.0, e, n, FixQuality::RtkFixed, 0.7)).is_none());
        // At the end of strip 7 (x = 6, facing +y), strip 8 is a step right, whichever way it
        // is walked.
        let (e, n) = p.place(6.0, 50.0);
        let end = fix(0.0, e, n, FixQuality::RtkFixed, 0.7);
        let g = guidance(&p, &plan, 7, &end).unwrap();
        assert_eq!(g.step_text(&plan), "step 1.0 m right to strip 8");
        let parallel = Plan {
            pattern: Pattern::Parallel,
            ..plan.clone()
        };
        let g = guidance(&p, &parallel, 7, &end).unwrap();
        assert_eq!(g.step_text(&parallel), "step 1.0 m right to strip 8");
    }

    /// Fixes walking strip `index` of `plan` laid out by `p`, `right_m` off its line, 5 Hz.
    fn walk(p: &Placement, plan: &Plan, index: usize, right_m: f64, t0: f64, s: f64) -> Vec<Fix> {
        let l = plan.length_m.unwrap();
        let up = plan.strip_goes_up(index);
        let xk = plan.strip_x_m(index) + if up { right_m } else { -right_m };
        (0..=(s * 5.0) as usize)
            .map(|i| {
                let along = i as f64 * 0.2;
                let y = if up { along } else { l - along };
                let (e, n) = p.place(xk, y);
                fix(t0 + along, e, n, FixQuality::RtkFixed, 0.7)
            })
            .collect()
    }

    #[test]
    fn the_frame_is_learned_from_the_first_metres_of_a_strip() {
        for start in [StartCorner::BottomLeft, StartCorner::TopRight] {
            for pattern in [Pattern::ZigZag, Pattern::Parallel] {
                let plan = Plan {
                    start,
                    pattern,
                    ..plan()
                };
                let truth = Placement {
                    origin_e_m: -12.0,
                    origin_n_m: 40.0,
                    azimuth_deg: 20.0,
                };
                // A resumed walk: its first strip walked is the third.
                let fixes: VecDeque<Fix> = walk(&truth, &plan, 2, 0.0, 100.0, 5.0).into();
                let mut frame = PlanFrame::default();
                let mut seen = VecDeque::new();
                for f in &fixes {
                    seen.push_back(*f);
                    let strip = StripUnderway {
                        index: 2,
                        started_t: 100.0,
                    };
                    frame.learn(&plan, 2, Some(strip), &seen);
                    let walked = f.t - 100.0;
                    if (walked - FRAME_BASELINE_M).abs() < 1e-6 {
                        continue; // rounding decides either way
                    }
                    assert_eq!(
                        frame.placement.is_some(),
                        walked > FRAME_BASELINE_M,
                        "{walked}"
                    );
                }
                let got = frame.placement.unwrap();
                for (x, y) in [(0.0, 0.0), (9.0, 50.0), (4.0, 25.0)] {
                    let (e1, n1) = truth.place(x, y);
                    let (e2, n2) = got.place(x, y);
                    assert!(
                        (e1 - e2).abs() < 1e-6 && (n1 - n2).abs() < 1e-6,
                        "{start:?} {pattern:?}: {got:?} vs {truth:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn coarse_fixes_neither_steer_nor_lay_out_the_plan() {
        let plan = plan();
        let mut seen: VecDeque<Fix> = walk(&east(), &plan, 0, 0.0, 0.0, 5.0).into();
        for f in seen.iter_mut() {
            f.quality = FixQuality::Autonomous;
            f.hdop = Some(1.9);
        }
        assert!(!steerable(&seen[0]));
        let mut frame = PlanFrame::default();
        let strip = StripUnderway {
            index: 0,
            started_t: 0.0,
        };
        frame.learn(&plan, 0, Some(strip), &seen);
        assert_eq!(frame.placement, None);
        let mut dgps = seen[0];
        dgps.quality = FixQuality::Dgps;
        dgps.hdop = Some(0.8);
        assert!(steerable(&dgps), "DGPS at HDOP 0.8 is 0.4 m");
    }

    #[test]
    fn the_status_text_names_the_fix() {
        let mut g = GnssState::default();
        assert!(!g.active());
        g.on_fix(fix(0.0, 1.0, 2.0, FixQuality::RtkFixed, 0.7), 10.0);
        assert_eq!(g.status_text(10.5), "RTK fixed · HDOP 0.7");
        g.on_fix(fix(0.2, 1.0, 2.0, FixQuality::Autonomous, 1.94), 10.2);
        assert_eq!(g.status_text(10.5), "autonomous · HDOP 1.9");
        assert_eq!(
            g.status_text(12.5),
            "no fix",
            "more than 2 s since the last"
        );
        g.on_fix(
            fix(0.4, f64::NAN, f64::NAN, FixQuality::Invalid, 99.0),
            12.6,
        );
        assert_eq!(g.status_text(12.6), "no fix");
        g.on_lost("unplugged".into(), 12.7);
        assert_eq!(g.status_text(12.7), "GNSS lost");
    }

    #[test]
    fn each_degradation_warns_once_and_clears_when_it_recovers() {
        let mut g = GnssState::default();
        let mut changes = Vec::new();
        let mut at = |g: &mut GnssState, now: f64| {
            if let Some(c) = g.update_warning(now) {
                changes.push(c);
            }
        };
        // Start-up: autonomous, then RTK fixed: better each time, no warning.
        g.on_fix(fix(0.0, 0.0, 0.0, FixQuality::Autonomous, 1.2), 0.0);
        at(&mut g, 0.0);
        g.on_fix(fix(0.2, 0.0, 0.0, FixQuality::RtkFixed, 0.7), 0.2);
        at(&mut g, 0.2);
        assert_eq!(g.warning, None);
        // RTK fixed → float.
        g.on_fix(fix(0.4, 0.0, 0.0, FixQuality::RtkFloat, 0.7), 0.4);
        at(&mut g, 0.4);
        g.on_fix(fix(0.6, 0.0, 0.0, FixQuality::RtkFloat, 0.7), 0.6);
        at(&mut g, 0.6);
        assert!(
            g.warning
                .as_ref()
                .unwrap()
                .banner()
                .contains("RTK float (was RTK fixed)")
        );
        g.on_fix(fix(0.8, 0.0, 0.0, FixQuality::RtkFixed, 0.7), 0.8);
        at(&mut g, 0.8);
        // HDOP too high; 2.3 after 2.1 is the same warning.
        g.on_fix(fix(1.0, 0.0, 0.0, FixQuality::RtkFixed, 2.1), 1.0);
        at(&mut g, 1.0);
        g.on_fix(fix(1.2, 0.0, 0.0, FixQuality::RtkFixed, 2.3), 1.2);
        at(&mut g, 1.2);
        g.on_fix(fix(1.4, 0.0, 0.0, FixQuality::RtkFixed, 0.7), 1.4);
        at(&mut g, 1.4);
        // Silence: 2 s is still fine, beyond is a warning.
        at(&mut g, 3.4);
        assert_eq!(g.warning, None);
        at(&mut g, 3.5);
        assert!(matches!(g.warning, Some(Degraded::NoFix { .. })));
        g.on_lost("connection reset".into(), 4.0);
        at(&mut g, 4.0);
        g.on_fix(fix(5.0, 0.0, 0.0, FixQuality::RtkFixed, 0.7), 5.0);
        at(&mut g, 5.0);
        let kinds: Vec<String> = changes
            .iter()
            .map(|c| match c {
                WarningChange::Degraded(d) => d.detail(),
                WarningChange::Recovered(now) => format!("ok {now}"),
            })
            .collect();
        assert_eq!(
            kinds,
            [
                "rtk-float (was rtk-fixed)",
                "ok RTK fixed · HDOP 0.7",
                "hdop 2.1 above 2.0",
                "ok RTK fixed · HDOP 0.7",
                "no fix for more than 2 s",
                "lost: connection reset",
                "ok RTK fixed · HDOP 0.7",
            ]
        );
    }

    #[test]
    fn history_and_trail_stay_bounded() {
        let mut g = GnssState::default();
        for i in 0..5000 {
            let t = i as f64 * 0.01;
            g.on_fix(fix(t, t, 0.0, FixQuality::RtkFixed, 0.7), t);
        }
        assert!(g.recent.len() <= HISTORY_MAX);
        assert_eq!(g.trail().count(), TRAIL_FIXES);
        assert_eq!(g.trail().last().unwrap().t, 49.99);
    }
}
