//! A small walked-survey generator for the survey tests and benches (until `sim` lands): raw
//! 3-axis samples of a sensor with a known error (M, b) carried along strips in the scan
//! orientation and turned 180° to idle between them, with pace jitter, hand wobble, drift, noise
//! and induced point dipoles. Truth comes with it: per-sample scan flag and position.
#![allow(dead_code)]

use fluxmap::calib::Correction;
use fluxmap::sample::{Marker, Sample};
use fluxmap::survey::dipole::{Dipole, FieldDirection, dipole_field_nt};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

#[derive(Clone, Debug)]
pub struct Walk {
    pub strips: usize,
    pub spacing_m: f64,
    pub length_m: f64,
    pub speed_mps: f64,
    pub rate_hz: f64,
    /// Per-strip pace error, uniform in ±this fraction.
    pub pace_jitter: f64,
    /// Slow pace wander within a strip, fraction.
    pub pace_wander: f64,
    pub wobble_deg: f64,
    pub drift_nt_per_h: f64,
    pub noise_nt: f64,
    pub turn_s: f64,
    pub lead_s: f64,
    pub field_nt: f64,
    pub field: FieldDirection,
    pub dipoles: Vec<Dipole>,
    /// Residual calibration error left in the correction handed to the mapper (relative).
    pub calib_residual: f64,
    pub zigzag: bool,
    pub seed: u64,
    /// Stop after this many strips (a walk cut short); `None` walks all.
    pub walk_only: Option<usize>,
    /// The last strip walked stops at this fraction of its length.
    pub last_strip_fraction: f64,
    /// One strip (0-based) walked at this fraction of the pace (a stroll, a pause inside it):
    /// it takes longer than the plan gives it.
    pub slow_strip: Option<(usize, f64)>,
    /// The sensor is carried this far ahead of the walker's (recorded) position, m: the
    /// stagger between up and down strips.
    pub sensor_ahead_m: f64,
    /// A diurnal variation of the total field: (amplitude nT, period s).
    pub diurnal: Option<(f64, f64)>,
    /// Before the walk the sensor lies still this long, s (set down, as a real sensor is before
    /// the walk begins), turned `rest_turn` of the way from scan (0) to idle (1), then is
    /// turned to idle.
    pub rest_s: f64,
    pub rest_turn: f64,
}

impl Default for Walk {
    fn default() -> Self {
        let f = FieldDirection::default();
        Walk {
            strips: 21,
            spacing_m: 0.5,
            length_m: 12.0,
            speed_mps: 1.0,
            rate_hz: 250.0,
            pace_jitter: 0.05,
            pace_wander: 0.02,
            wobble_deg: 1.5,
            drift_nt_per_h: 20.0,
            noise_nt: 0.3,
            turn_s: 0.6,
            lead_s: 2.0,
            field_nt: 50_000.0,
            field: f,
            dipoles: vec![
                Dipole::induced(2.1, 3.2, 0.9, 0.3, f),
                Dipole::induced(7.3, 4.1, 0.7, 1.0, f),
                Dipole::induced(4.6, 8.9, 0.5, 3.0, f),
            ],
            calib_residual: 1e-4,
            zigzag: true,
            seed: 7,
            walk_only: None,
            last_strip_fraction: 1.0,
            slow_strip: None,
            sensor_ahead_m: 0.0,
            diurnal: None,
            rest_s: 0.0,
            rest_turn: 0.0,
        }
    }
}

pub struct WalkOut {
    pub samples: Vec<Sample>,
    /// Truth: sample was taken walking a strip.
    pub scan: Vec<bool>,
    /// Truth: (x, y) of every sample (NaN while turning).
    pub xy: Vec<(f64, f64)>,
    /// The correction for the mapper (the exact inverse of the sensor error, plus residual).
    pub correction: Correction,
    /// Operator markers at the true strip ends.
    pub markers: Vec<Marker>,
    pub strips_walked: usize,
}

type M3 = [[f64; 3]; 3];

fn mul(a: &M3, b: &M3) -> M3 {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

fn mv(a: &M3, v: [f64; 3]) -> [f64; 3] {
    [
        a[0][0] * v[0] + a[0][1] * v[1] + a[0][2] * v[2],
        a[1][0] * v[0] + a[1][1] * v[1] + a[1][2] * v[2],
        a[2][0] * v[0] + a[2][1] * v[1] + a[2][2] * v[2],
    ]
}

fn transpose(a: &M3) -> M3 {
    let mut t = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            t[i][j] = a[j][i];
        }
    }
    t
}

fn rz(a: f64) -> M3 {
    let (s, c) = a.sin_cos();
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}
fn rx(a: f64) -> M3 {
    let (s, c) = a.sin_cos();
    [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
}
fn ry(a: f64) -> M3 {
    let (s, c) = a.sin_cos();
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}

fn inverse(m: &M3) -> M3 {
    let a = nalgebra::Matrix3::from_fn(|i, j| m[i][j]);
    let inv = a.try_inverse().expect("sensor error matrix is invertible");
    let mut o = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            o[i][j] = inv[(i, j)];
        }
    }
    o
}

/// Phase of the walk at a moment.
#[derive(Clone, Copy)]
enum Phase {
    /// Walking strip k at y, in direction `dir` (±1).
    Scan { x: f64, y: f64, dir: f64 },
    /// Turning or stepping; `turn` in 0..1 from scan (0) to idle (1).
    Idle { turn: f64 },
}

impl Walk {
    pub fn run(&self) -> WalkOut {
        let mut rng = SmallRng::seed_from_u64(self.seed);
        let noise = Normal::new(0.0, self.noise_nt.max(1e-12)).unwrap();
        // Sensor error: non-orthogonality and scale (≈1°, 2 %) and an offset of hundreds of nT.
        let sensor: M3 = [[1.02, 0.017, -0.008], [0.0, 0.985, 0.012], [0.0, 0.0, 1.01]];
        let offset = [350.0, -220.0, 140.0];
        let mut m_corr = inverse(&sensor);
        for row in &mut m_corr {
            for v in row.iter_mut() {
                *v *= 1.0 + self.calib_residual * rng.random_range(-1.0..1.0);
            }
        }
        let correction = Correction {
            matrix: m_corr,
            offset_nt: offset,
        };
        // Wobble: three slow sinusoids per rotation axis.
        let wob: Vec<(f64, f64, f64)> = (0..9)
            .map(|_| {
                (
                    rng.random_range(0.3..1.2),
                    rng.random_range(0.0..std::f64::consts::TAU),
                    rng.random_range(0.5..1.0),
                )
            })
            .collect();
        let fhat = self.field.unit();
        let dt = 1.0 / self.rate_hz;
        let walked = self.walk_only.unwrap_or(self.strips).min(self.strips);
        // Build the timeline.
        let mut phases: Vec<(f64, Phase)> = Vec::new();
        let mut markers = Vec::new();
        let mut t = 0.0;
        let push_idle =
            |phases: &mut Vec<(f64, Phase)>, t: &mut f64, dur: f64, from: f64, to: f64| {
                let n = (dur / dt).round() as usize;
                for i in 0..n {
                    let u = (i as f64 + 0.5) / n as f64;
                    // A minimum-jerk turn, as a hand makes it (and the simulator).
                    let s = u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
                    phases.push((
                        *t,
                        Phase::Idle {
                            turn: from + (to - from) * s,
                        },
                    ));
                    *t += dt;
                }
            };
        let steady = |phases: &mut Vec<(f64, Phase)>, t: &mut f64, dur: f64| {
            let n = (dur / dt).round() as usize;
            for _ in 0..n {
                phases.push((*t, Phase::Idle { turn: 1.0 }));
                *t += dt;
            }
        };
        if self.rest_s > 0.0 {
            let n = (self.rest_s / dt).round() as usize;
            for _ in 0..n {
                phases.push((
                    t,
                    Phase::Idle {
                        turn: self.rest_turn,
                    },
                ));
                t += dt;
            }
            push_idle(&mut phases, &mut t, self.turn_s, self.rest_turn, 1.0);
        }
        steady(&mut phases, &mut t, self.lead_s);
        push_idle(&mut phases, &mut t, self.turn_s, 1.0, 0.0);
        for k in 0..walked {
            let up = !self.zigzag || k % 2 == 0;
            let x = self.spacing_m * k as f64;
            let pace = self.speed_mps * (1.0 + self.pace_jitter * rng.random_range(-1.0..1.0));
            let pace = match self.slow_strip {
                Some((slow, fraction)) if slow == k => pace * fraction,
                _ => pace,
            };
            let wander_phase = rng.random_range(0.0..std::f64::consts::TAU);
            let len = if k + 1 == walked {
                self.length_m * self.last_strip_fraction
            } else {
                self.length_m
            };
            let mut s = 0.0;
            let t_start = t;
            markers.push(Marker {
                t,
                index: phases.len(),
                label: "strip_start".into(),
            });
            while s <= len {
                let y = if up { s } else { self.length_m - s };
                phases.push((
                    t,
                    Phase::Scan {
                        x,
                        y,
                        dir: if up { 1.0 } else { -1.0 },
                    },
                ));
                let p =
                    pace * (1.0 + self.pace_wander * (0.6 * (t - t_start) + wander_phase).sin());
                s += p * dt;
                t += dt;
            }
            markers.push(Marker {
                t,
                index: phases.len(),
                label: "strip_end".into(),
            });
            push_idle(&mut phases, &mut t, self.turn_s, 0.0, 1.0);
            if k + 1 < walked {
                if !self.zigzag {
                    steady(&mut phases, &mut t, self.length_m / self.speed_mps);
                }
                steady(&mut phases, &mut t, self.spacing_m / self.speed_mps);
                push_idle(&mut phases, &mut t, self.turn_s, 1.0, 0.0);
            }
        }
        steady(&mut phases, &mut t, self.lead_s);

        let mut samples = Vec::with_capacity(phases.len());
        let mut scan = Vec::with_capacity(phases.len());
        let mut xy = Vec::with_capacity(phases.len());
        // Scan orientation: sensor x along world +y (north); idle: turned 180° about vertical.
        let base = rz(std::f64::consts::FRAC_PI_2);
        for &(t, ph) in &phases {
            let (turn, pos, dir) = match ph {
                Phase::Scan { x, y, dir } => (0.0, Some((x, y)), dir),
                Phase::Idle { turn } => (turn, None, 0.0),
            };
            let w = |a: usize| -> f64 {
                (0..3)
                    .map(|q| {
                        let (f, p, amp) = wob[a * 3 + q];
                        amp * (std::f64::consts::TAU * f * t + p).sin()
                    })
                    .sum::<f64>()
                    / 2.0
                    * self.wobble_deg.to_radians()
            };
            let r = mul(
                &mul(&rz(std::f64::consts::PI * turn + w(2)), &base),
                &mul(&rx(w(0)), &ry(w(1))),
            );
            let f_total = self.field_nt + self.drift_nt_per_h * t / 3600.0 + self.diurnal_at(t);
            let mut b = [fhat[0] * f_total, fhat[1] * f_total, fhat[2] * f_total];
            if let Some((x, y)) = pos {
                let y = y + dir * self.sensor_ahead_m;
                for d in &self.dipoles {
                    let bd = dipole_field_nt(d.moment_am2, [x - d.x_m, y - d.y_m, d.depth_m]);
                    for i in 0..3 {
                        b[i] += bd[i];
                    }
                }
            }
            let h = mv(&transpose(&r), b);
            let raw0 = mv(&sensor, h);
            let raw = [
                raw0[0] + offset[0] + noise.sample(&mut rng),
                raw0[1] + offset[1] + noise.sample(&mut rng),
                raw0[2] + offset[2] + noise.sample(&mut rng),
            ];
            samples.push(Sample { t, raw });
            scan.push(pos.is_some());
            xy.push(pos.unwrap_or((f64::NAN, f64::NAN)));
        }
        WalkOut {
            samples,
            scan,
            xy,
            correction,
            markers,
            strips_walked: walked,
        }
    }

    /// The diurnal variation at `t`, nT.
    pub fn diurnal_at(&self, t: f64) -> f64 {
        self.diurnal
            .map_or(0.0, |(a, p)| a * (std::f64::consts::TAU * t / p).sin())
    }

    /// A base station's record of the total field, one reading a second.
    pub fn base_station(&self, until_s: f64) -> Vec<(f64, f64)> {
        (0..=until_s.ceil() as usize)
            .map(|k| {
                let t = k as f64;
                (
                    t,
                    self.field_nt + self.drift_nt_per_h * t / 3600.0 + self.diurnal_at(t),
                )
            })
            .collect()
    }

    /// The default walk, its randomness drawn from `seed`.
    pub fn seeded(seed: u64) -> Walk {
        Walk {
            seed,
            ..Walk::default()
        }
    }

    /// This walk with `strips` strips planned (and walked).
    pub fn with_strips(self, strips: usize) -> Walk {
        Walk { strips, ..self }
    }

    /// The mapper's default options for this walk's plan.
    pub fn map_options(&self) -> fluxmap::survey::pipeline::MapOptions {
        fluxmap::survey::pipeline::MapOptions {
            plan: self.plan(),
            ..Default::default()
        }
    }

    pub fn plan(&self) -> fluxmap::survey::plan::Plan {
        fluxmap::survey::plan::Plan {
            strips: self.strips,
            spacing_m: self.spacing_m,
            length_m: Some(self.length_m),
            speed_m_s: self.speed_mps,
            rate_hz: self.rate_hz,
            pattern: if self.zigzag {
                fluxmap::survey::plan::Pattern::ZigZag
            } else {
                fluxmap::survey::plan::Pattern::Parallel
            },
            start: fluxmap::survey::plan::StartCorner::BottomLeft,
        }
    }
}

/// The target nearest to (x, y) and its index among `targets`; `None` when there is none.
pub fn nearest_target(
    targets: &[fluxmap::survey::targets::Target],
    x_m: f64,
    y_m: f64,
) -> Option<(usize, &fluxmap::survey::targets::Target)> {
    targets.iter().enumerate().min_by(|a, b| {
        let da = (a.1.x_m - x_m).hypot(a.1.y_m - y_m);
        let db = (b.1.x_m - x_m).hypot(b.1.y_m - y_m);
        da.total_cmp(&db)
    })
}

/// How well `t` places a buried dipole at (x, y) and `depth_m`: the fitted position's error (m),
/// the anomaly peak's error (m) and the depth's error relative to the depth.
pub fn placement_errors(
    t: &fluxmap::survey::targets::Target,
    x_m: f64,
    y_m: f64,
    depth_m: f64,
) -> (f64, f64, f64) {
    (
        (t.x_m - x_m).hypot(t.y_m - y_m),
        (t.peak_x_m - x_m).hypot(t.peak_y_m - y_m),
        (t.depth_m - depth_m).abs() / depth_m,
    )
}

/// Asserts that the live tracker found the offline strips, each end within `tol_samples`.
pub fn assert_spans_agree(
    live: &[fluxmap::survey::pipeline::ProcessedStrip],
    offline: &[fluxmap::survey::pipeline::StripReport],
    tol_samples: usize,
) {
    assert_eq!(live.len(), offline.len());
    for (a, b) in live.iter().zip(offline) {
        let (sa, sb) = (a.report.span, b.span);
        assert!(
            sa.start.abs_diff(sb.start) <= tol_samples && sa.end.abs_diff(sb.end) <= tol_samples,
            "{sa:?} vs {sb:?}"
        );
    }
}

/// The largest distance from a target of `a` to its nearest in `b` (m), after asserting the two
/// lists have as many targets (the bounded map against the in-memory one).
pub fn assert_same_targets(
    a: &[fluxmap::survey::targets::Target],
    b: &[fluxmap::survey::targets::Target],
    tol_m: f64,
) -> f64 {
    assert_eq!(a.len(), b.len(), "target counts differ");
    let worst = a
        .iter()
        .map(|t| {
            nearest_target(b, t.x_m, t.y_m)
                .map_or(f64::INFINITY, |(_, u)| (u.x_m - t.x_m).hypot(u.y_m - t.y_m))
        })
        .fold(0.0, f64::max);
    assert!(
        worst <= tol_m,
        "targets moved by {worst:.3} m (> {tol_m} m)"
    );
    worst
}
