//! Gridding 160,000 positioned points (one hectare walked at 0.5 m strip spacing, a point every
//! 0.125 m along) to 0.125 m cells: fluxmap's triangle rasteriser against scipy's
//! `griddata(..., method='linear')` on the same points, timed side by side (I/O excluded on both
//! sides). Run: `cargo bench --bench survey_grid`. Needs python3; installs numpy + scipy with pip
//! if they are missing.

use fluxmap::survey::grid::{GridOptions, grid_points};
use std::fmt::Write as _;
use std::process::Command;
use std::time::Instant;

fn field(x: f64, y: f64) -> f64 {
    let b = |cx: f64, cy: f64, a: f64| a * (-((x - cx).powi(2) + (y - cy).powi(2)) / 2.0).exp();
    b(20.0, 30.0, 300.0) - b(70.0, 55.0, 120.0) + 5.0 * (x * 0.3).sin() * (y * 0.2).cos()
}

fn main() {
    // 200 strips × 800 points = 160,000; a little cross-track wobble so rows are not exactly
    // collinear (as walked data never are).
    let (mut xs, mut ys, mut vs) = (Vec::new(), Vec::new(), Vec::new());
    for s in 0..200 {
        for k in 0..800 {
            let y = k as f64 * 0.125;
            let x = s as f64 * 0.5 + 0.02 * ((k as f64) * 0.37 + s as f64).sin();
            xs.push(x);
            ys.push(y);
            vs.push(field(x, y));
        }
    }
    let opts = GridOptions {
        cell_m: 0.125,
        max_edge_m: Some(1.25),
    };
    let mut best = f64::INFINITY;
    let mut cells = (0, 0);
    for _ in 0..5 {
        let t0 = Instant::now();
        let g = grid_points(&xs, &ys, &vs, &opts).expect("grid");
        best = best.min(t0.elapsed().as_secs_f64());
        cells = (g.nx * g.ny, g.filled());
    }
    println!(
        "fluxmap grid_points: {} points -> {} cells ({} filled): {:.4} s (best of 5)",
        xs.len(),
        cells.0,
        cells.1,
        best
    );

    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("points.csv");
    let mut text = String::from("x,y,value_nt\n");
    for i in 0..xs.len() {
        let _ = writeln!(text, "{:.5},{:.5},{:.5}", xs[i], ys[i], vs[i]);
    }
    std::fs::write(&path, text).expect("write points");
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/grid_vs_scipy.py");
    let out = Command::new("python3")
        .arg(script)
        .arg(&path)
        .arg("0.125")
        .arg("3")
        .output();
    match out {
        Ok(o) if o.status.success() => {
            let s = String::from_utf8_lossy(&o.stdout);
            print!("scipy: {s}");
            let t = s
                .split_whitespace()
                .find_map(|w| w.strip_prefix("scipy_griddata_s="))
                .and_then(|v| v.parse::<f64>().ok());
            if let Some(t) = t {
                println!(
                    "ratio: scipy {:.4} s / fluxmap {:.4} s = {:.1}x faster (goal >= 5x)",
                    t,
                    best,
                    t / best
                );
            }
        }
        Ok(o) => eprintln!("scipy bench failed: {}", String::from_utf8_lossy(&o.stderr)),
        Err(e) => eprintln!("cannot run python3: {e}"),
    }
}
