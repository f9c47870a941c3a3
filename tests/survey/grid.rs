//! Gridding known fields: an analytic field sampled along strips is reproduced within 1 % of
//! its range inside the mask; a plane is returned exactly (property test); gaps stay blank.

use fluxmap::survey::grid::{GridOptions, grid_points};
use proptest::prelude::*;

/// A smooth field whose shortest wavelength across the strips is 20 spacings (linear
/// interpolation's error grows as (spacing / wavelength)²: at 16 spacings it is 1.1 %).
fn field(x: f64, y: f64) -> f64 {
    100.0 * (std::f64::consts::TAU * x / 10.0).sin() * (std::f64::consts::TAU * y / 6.0).cos()
        + 80.0 * (-((x - 4.0).powi(2) + (y - 5.0).powi(2)) / 4.0).exp()
}

/// Samples along strips at `spacing` across and `step` along, with a little wobble in x.
fn strips(n: usize, spacing: f64, length: f64, step: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let (mut xs, mut ys, mut vs) = (vec![], vec![], vec![]);
    for s in 0..n {
        let k_max = (length / step) as usize;
        for k in 0..=k_max {
            let y = k as f64 * step;
            let x = s as f64 * spacing + 0.03 * (y * 1.7 + s as f64).sin();
            xs.push(x);
            ys.push(y);
            vs.push(field(x, y));
        }
    }
    (xs, ys, vs)
}

/// The walked grids' options: 12.5 cm cells, no triangle edge over 1.25 m.
const EIGHTH_M_CELLS: GridOptions = GridOptions {
    cell_m: 0.125,
    max_edge_m: Some(1.25),
};

#[test]
fn analytic_field_within_one_percent_of_range_inside_the_mask() {
    let (xs, ys, vs) = strips(21, 0.5, 12.0, 0.1);
    let g = grid_points(&xs, &ys, &vs, &EIGHTH_M_CELLS).unwrap();
    let (lo, hi) = vs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    let range = hi - lo;
    let (mut worst, mut n) = (0.0f64, 0usize);
    for j in 0..g.ny {
        for i in 0..g.nx {
            let v = g.get(i, j);
            if v.is_finite() {
                worst = worst.max((v - field(g.x_of(i), g.y_of(j))).abs());
                n += 1;
            }
        }
    }
    eprintln!(
        "worst gridding error {worst:.3} nT = {:.3} % of the {range:.1} nT range over {n} cells",
        100.0 * worst / range
    );
    assert!(
        n as f64 > 0.9 * (g.nx * g.ny) as f64,
        "mask too eager: {n} of {}",
        g.nx * g.ny
    );
    assert!(worst <= 0.01 * range);
}

#[test]
fn a_missing_strip_is_a_gap_not_made_up() {
    let (mut xs, mut ys, mut vs) = strips(11, 0.5, 6.0, 0.1);
    // take out strips 5, 6 and 7 (x = 2.5 … 3.5 m): a 2 m gap
    let keep: Vec<usize> = (0..xs.len())
        .filter(|&i| !(2.3..3.7).contains(&xs[i]))
        .collect();
    xs = keep.iter().map(|&i| xs[i]).collect();
    ys = keep.iter().map(|&i| ys[i]).collect();
    vs = keep.iter().map(|&i| vs[i]).collect();
    let g = grid_points(&xs, &ys, &vs, &EIGHTH_M_CELLS).unwrap();
    assert!(g.sample(3.0, 3.0).is_nan());
    assert!(g.sample(1.0, 3.0).is_finite());
}

proptest! {
    #![proptest_config(crate::support::props::cases(48))]
    #[test]
    fn gridding_a_plane_returns_the_plane(
        a in -50.0..50.0f64, b in -50.0..50.0f64, c in -1000.0..1000.0f64,
        n in 2usize..8, spacing in 0.25..1.5f64, step in 0.05..0.5f64, cell in 0.05..0.5f64,
    ) {
        let (mut xs, mut ys, mut vs) = (vec![], vec![], vec![]);
        for s in 0..n {
            for k in 0..20 {
                let (x, y) = (s as f64 * spacing, k as f64 * step);
                xs.push(x);
                ys.push(y);
                vs.push(a * x + b * y + c);
            }
        }
        let g = grid_points(&xs, &ys, &vs, &GridOptions { cell_m: cell, max_edge_m: None }).unwrap();
        prop_assert!(g.filled() > 0);
        for j in 0..g.ny {
            for i in 0..g.nx {
                let v = g.get(i, j);
                if v.is_finite() {
                    let want = a * g.x_of(i) + b * g.y_of(j) + c;
                    prop_assert!((v - want).abs() < 1e-6 * (1.0 + want.abs()), "{v} vs {want}");
                }
            }
        }
    }
}
