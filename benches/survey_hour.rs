//! One hour of survey at 3 kHz (10.8 M raw samples): calibrated |B|, segmentation, positions,
//! binning, levelling, despike, gridding and targets, timed end to end on data in memory.
//! Goal: ≤ 3 s. Run: `cargo bench --bench survey_hour`.

#[path = "../tests/support/survey.rs"]
mod survey_common;

use fluxmap::survey::pipeline::{MapOptions, map_survey};
use std::time::Instant;
use survey_common::Walk;

fn main() {
    // 58 strips of 60 m at 1 m/s with 0.6 s turns: 3,600 s.
    let walk = Walk {
        strips: 58,
        length_m: 60.0,
        rate_hz: 3000.0,
        lead_s: 1.0,
        seed: 99,
        ..Walk::default()
    };
    let t0 = Instant::now();
    let out = walk.run();
    let n = out.samples.len();
    let duration = out.samples.last().map_or(0.0, |s| s.t);
    println!(
        "generated {n} samples ({:.0} s of survey at {} Hz) in {:.1} s",
        duration,
        walk.rate_hz,
        t0.elapsed().as_secs_f64()
    );
    let options = MapOptions {
        plan: walk.plan(),
        ..MapOptions::default()
    };
    let mut best = f64::INFINITY;
    let mut summary = String::new();
    for _ in 0..3 {
        let t = Instant::now();
        let map =
            map_survey(&out.samples, &out.markers, &out.correction, None, &options).expect("map");
        let dt = t.elapsed().as_secs_f64();
        best = best.min(dt);
        summary = format!(
            "{} strips found of {}, {} points, grid {} x {}, {} targets",
            map.segmentation.found(),
            walk.strips,
            map.points.len(),
            map.grid.nx,
            map.grid.ny,
            map.targets.targets.len()
        );
    }
    println!("{summary}");
    // Where the time goes (one pass each).
    let t = Instant::now();
    let v = fluxmap::survey::process::corrected_vectors(&out.samples, &out.correction);
    let times: Vec<f64> = out.samples.iter().map(|s| s.t).collect();
    let totals = fluxmap::survey::process::totals_nt(&v);
    let t_correct = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let seg = fluxmap::survey::segment::segment(
        &v,
        &times,
        &[],
        options.segment,
        &options.heading,
        walk.strips,
    );
    let t_segment = t.elapsed().as_secs_f64();
    drop((v, totals));
    println!(
        "  of which: correction + |B| {t_correct:.3} s, segmentation {t_segment:.3} s ({} strips)",
        seg.found()
    );
    println!(
        "survey_hour: {n} samples -> grid + targets in {best:.3} s (best of 3; goal <= 3 s), {:.1} M samples/s",
        n as f64 / best / 1e6
    );
}
