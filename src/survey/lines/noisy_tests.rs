//! The turn splitter on tracks as receivers give them: serpentine strips walked at about
//! 1 m/s (slowing at the strip ends), fixed 10, 5 or 1 times a second with RTK noise and an
//! antenna's sway, or with an autonomous receiver's wandering metres. One line per strip, and
//! each line on its strip.

use super::*;
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

/// How the fixes err.
#[derive(Clone, Copy, Debug)]
enum Noise {
    /// White, this σ each axis, m, plus a sway of this amplitude, m, over 2.5 s.
    Rtk { sigma_m: f64, sway_m: f64 },
    /// First-order Gauss–Markov, this σ each axis, m, correlated over 60 s.
    Autonomous { sigma_m: f64 },
}

/// A serpentine walk: `strips` strips `length_m` long, `spacing_m` apart (x across, y along),
/// at 1 m/s slowing to 0.3 m/s over each strip's last and first metre, the side step at
/// 0.5 m/s, fixed `rate_hz` times a second. The fixes' (x, y) and each fix's strip (None on
/// a side step).
fn serpentine(
    strips: usize,
    spacing_m: f64,
    length_m: f64,
    rate_hz: f64,
    noise: Noise,
    seed: u64,
) -> (Vec<f64>, Vec<f64>, Vec<Option<usize>>) {
    let mut rng = SmallRng::seed_from_u64(seed);
    let unit = Normal::new(0.0, 1.0).expect("a unit normal");
    let dt = 1.0 / rate_hz;
    let (mut xs, mut ys, mut strip) = (Vec::new(), Vec::new(), Vec::new());
    let (mut ex, mut ey) = (0.0, 0.0);
    if let Noise::Autonomous { sigma_m } = noise {
        ex = sigma_m * unit.sample(&mut rng);
        ey = sigma_m * unit.sample(&mut rng);
    }
    let mut t = 0.0;
    let mut fix = |x: f64, y: f64, on: Option<usize>, t: f64, rng: &mut SmallRng| {
        let (nx, ny) = match noise {
            Noise::Rtk { sigma_m, sway_m } => {
                let w = std::f64::consts::TAU * t / 2.5;
                (
                    sigma_m * unit.sample(rng) + sway_m * w.sin(),
                    sigma_m * unit.sample(rng) + 0.6 * sway_m * w.cos(),
                )
            }
            Noise::Autonomous { sigma_m } => {
                let phi = (-dt / 60.0f64).exp();
                let s = sigma_m * (1.0 - phi * phi).sqrt();
                ex = phi * ex + s * unit.sample(rng);
                ey = phi * ey + s * unit.sample(rng);
                (ex, ey)
            }
        };
        xs.push(x + nx);
        ys.push(y + ny);
        strip.push(on);
    };
    let pace = 1.0 + 0.1 * rng.random_range(-1.0..1.0);
    for k in 0..strips {
        let x = k as f64 * spacing_m;
        let mut s = 0.0;
        while s < length_m {
            let y = if k % 2 == 0 { s } else { length_m - s };
            fix(x, y, Some(k), t, &mut rng);
            let to_end = s.min(length_m - s);
            let v = pace * (0.3 + 0.7 * to_end.min(1.0));
            s += v * dt;
            t += dt;
        }
        let y_end = if k % 2 == 0 { length_m } else { 0.0 };
        let mut side = 0.0;
        while k + 1 < strips && side < spacing_m {
            fix(x + side, y_end, None, t, &mut rng);
            side += 0.5 * dt;
            t += dt;
        }
    }
    (xs, ys, strip)
}

/// The lines found, and for each the strip most of its fixes are on.
fn lines_and_strips(xs: &[f64], ys: &[f64], strip: &[Option<usize>]) -> Vec<Option<usize>> {
    let lines = lines_from_turns(xs, ys);
    line_spans(&lines)
        .iter()
        .map(|&(a, b)| {
            let mut count = std::collections::BTreeMap::new();
            for s in strip[a..b].iter().flatten() {
                *count.entry(*s).or_insert(0usize) += 1;
            }
            count.into_iter().max_by_key(|(_, n)| *n).map(|(s, _)| s)
        })
        .collect()
}

/// A case: `strips` strips 20 m long walked and fixed as said must give one line per strip,
/// each strip's fixes on its line but for a few at its start (before its turn is found, they
/// are on the line before): no more than `lag_s` of walking, at the strips' slow ends.
fn assert_one_line_per_strip(
    name: &str,
    strips: usize,
    spacing_m: f64,
    rate_hz: f64,
    noise: Noise,
    lag_s: f64,
) {
    for seed in 1..=3 {
        let (xs, ys, strip) = serpentine(strips, spacing_m, 20.0, rate_hz, noise, seed);
        let found = lines_and_strips(&xs, &ys, &strip);
        let want: Vec<Option<usize>> = (0..strips).map(Some).collect();
        assert_eq!(found, want, "{name}, seed {seed}: {} lines", found.len());
        let lines = lines_from_turns(&xs, &ys);
        let mut worst = 0;
        for k in 0..strips {
            let on: Vec<usize> = (0..xs.len()).filter(|&i| strip[i] == Some(k)).collect();
            let off: Vec<usize> = on
                .iter()
                .copied()
                .filter(|&i| lines[i] as usize != k)
                .collect();
            // Only the strip's first fixes, on the line before.
            assert!(
                off.iter()
                    .enumerate()
                    .all(|(j, &i)| i == on[j] && lines[i] as usize + 1 == k),
                "{name}, seed {seed}: strip {k}: fixes {off:?} off it"
            );
            worst = worst.max(off.len());
        }
        eprintln!(
            "{name}, seed {seed}: {} lines, at most {worst} fixes of a strip's start on the line before",
            found.len()
        );
        let allowed = (lag_s * rate_hz).ceil() as usize;
        assert!(
            worst <= allowed,
            "{name}, seed {seed}: {worst} fixes off a strip"
        );
    }
}

/// RTK fixes (2 cm, an antenna's 3 cm sway) at 10 Hz (the rate whose strips were cut) and
/// 5 Hz (which worked): rows, not copies.
#[test]
fn rtk_at_10_and_5_hz_is_one_line_per_strip() {
    let noise = Noise::Rtk {
        sigma_m: 0.02,
        sway_m: 0.03,
    };
    for rate_hz in [10.0, 5.0] {
        for (strips, spacing_m) in [(3, 1.0), (20, 0.5)] {
            let name = format!("RTK {rate_hz} Hz, {strips} strips");
            assert_one_line_per_strip(&name, strips, spacing_m, rate_hz, noise, 1.0);
        }
    }
}

#[test]
fn autonomous_fixes_are_one_line_per_strip() {
    let noise = Noise::Autonomous { sigma_m: 1.06 };
    assert_one_line_per_strip("autonomous 5 Hz, 21 strips", 21, 0.5, 5.0, noise, 3.0);
    assert_one_line_per_strip("autonomous 1 Hz, 21 strips", 21, 1.0, 1.0, noise, 3.0);
}

#[test]
fn the_chord_follows_the_tracks_jitter() {
    let (xs, ys, _) = serpentine(
        3,
        1.0,
        20.0,
        10.0,
        Noise::Rtk {
            sigma_m: 0.02,
            sway_m: 0.0,
        },
        4,
    );
    let mut split = TurnSplitter::new(median_step_m(&xs, &ys));
    for (x, y) in xs.iter().zip(&ys) {
        split.line_of(*x, *y);
    }
    // 8 σ of 2 cm; an exact track is judged step by step.
    assert!((split.chord_m() - 0.3).abs() < 0.03, "{}", split.chord_m());
    let (xs, ys) = super::tests::zigzag(3, 101);
    let mut split = TurnSplitter::new(median_step_m(&xs, &ys));
    for (x, y) in xs.iter().zip(&ys) {
        split.line_of(*x, *y);
    }
    assert_eq!(split.chord_m(), 0.0);
}

#[test]
fn a_hole_onward_along_a_line_is_no_new_line_but_a_break_is() {
    // A line at 0.1 m steps with a 1.5 m hole in it (a dropout, a logger's pause).
    let ys: Vec<f64> = (0..60)
        .map(|k| k as f64 * 0.1)
        .chain((0..40).map(|k| 7.5 + k as f64 * 0.1))
        .collect();
    let xs = vec![0.0; ys.len()];
    assert!(lines_from_turns(&xs, &ys).iter().all(|&l| l == 0));
    let mut split = TurnSplitter::new(0.1);
    let lines: Vec<u32> = (0..ys.len())
        .map(|i| {
            if i == 60 {
                split.break_line();
            }
            split.line_of(xs[i], ys[i])
        })
        .collect();
    assert_eq!(line_spans(&lines), vec![(0, 60), (60, 100)]);
}

#[test]
fn a_line_out_and_back_is_said_to_turn_back_a_strip_and_its_side_step_are_not() {
    let (xs, ys) = super::tests::zigzag(3, 101);
    // Strips 0 and 1 as one line: out 10 m, across 1 m, back 10 m.
    assert_eq!(turned_back(&xs, &ys, (0, 202)), Some(101));
    // A strip, its side step and the first half metre of the next (the turn found late).
    let (mut sx, mut sy) = (xs[..101].to_vec(), ys[..101].to_vec());
    for k in 1..=5 {
        sx.push(0.2 * k as f64);
        sy.push(10.0);
    }
    for k in 1..=5 {
        sx.push(1.0);
        sy.push(10.0 - 0.1 * k as f64);
    }
    assert_eq!(turned_back(&sx, &sy, (0, sx.len())), None);
    assert_eq!(turned_back(&xs, &ys, (0, 101)), None);
}

#[test]
fn a_positioned_track_with_two_strips_on_one_line_is_warned_of() {
    use crate::survey::positioned::{PositionedOptions, Track, process_track};
    let (xs, ys) = super::tests::zigzag(4, 101);
    // A logger whose line label was not changed between the first two strips.
    let line: Vec<u32> = (0..xs.len()).map(|i| (i / 101).max(1) as u32 - 1).collect();
    let track = Track {
        value: vec![45_000.0; xs.len()],
        x_m: xs.clone(),
        y_m: ys.clone(),
        line,
        t_s: None,
    };
    let p = process_track(&track, None, &PositionedOptions::default());
    assert!(
        p.warnings
            .iter()
            .any(|w| w.starts_with("line(s) 1 turn back")),
        "{:?}",
        p.warnings
    );
    let fine = Track {
        line: lines_from_turns(&xs, &ys),
        ..track
    };
    let p = process_track(&fine, None, &PositionedOptions::default());
    assert!(
        p.warnings.iter().all(|w| !w.contains("turn back")),
        "{:?}",
        p.warnings
    );
}
