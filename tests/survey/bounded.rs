//! The bounded map (two passes over blocks, segmentation on a 100 Hz sketch, strips held one at
//! a time, points folded into sub-cells) against the in-memory map of the same walk.

use crate::support::survey::{Walk, assert_same_targets};
use fluxmap::survey::bounded::{
    SegmentSketch, StripPass, map_survey_bounded, sketch_factor, strip_value,
};
use fluxmap::survey::pipeline::{Levelling, MapOptions, map_survey};

/// A walk at 1 kHz: the sketch averages 10 samples to one.
fn walk(seed: u64) -> Walk {
    Walk {
        rate_hz: 1000.0,
        seed,
        ..Walk::default()
    }
}

#[test]
fn the_bounded_map_finds_the_same_targets_as_the_in_memory_one() {
    for seed in [7, 8] {
        let w = walk(seed);
        let out = w.run();
        let o = w.map_options();
        let exact = map_survey(&out.samples, &out.markers, &out.correction, None, &o).unwrap();
        let bounded =
            map_survey_bounded(&out.samples, &out.markers, &out.correction, None, &o, 4096)
                .unwrap();
        assert_eq!(bounded.strips.len(), exact.strips.len());
        let worst = assert_same_targets(&bounded.targets.targets, &exact.targets.targets, 0.05);
        eprintln!(
            "seed {seed}: {} targets, worst move {worst:.4} m; points {} → {}",
            exact.targets.targets.len(),
            exact.points.len(),
            bounded.points.len()
        );
        assert!(!exact.targets.targets.is_empty());
    }
}

#[test]
fn the_bounded_map_levels_by_the_global_mean_as_the_in_memory_one() {
    let w = walk(9);
    let out = w.run();
    let o = MapOptions {
        levelling: Levelling::GlobalMean,
        ..w.map_options()
    };
    let exact = map_survey(&out.samples, &[], &out.correction, None, &o).unwrap();
    let bounded = map_survey_bounded(&out.samples, &[], &out.correction, None, &o, 1000).unwrap();
    assert_same_targets(&bounded.targets.targets, &exact.targets.targets, 0.05);
}

#[test]
fn pass_two_over_kept_values_maps_as_pass_two_over_the_samples() {
    // What `map`'s bounded path does when pass 1 kept `(t, |B|)` of every sample: the same
    // strips, bins and targets, bit for bit, a sample that is not finite skipped alike.
    let w = walk(7);
    let mut out = w.run();
    out.samples[5000].raw[1] = f64::NAN;
    let o = w.map_options();
    let mut sketch = SegmentSketch::new(out.correction, 1000.0);
    sketch.push(&out.samples, &out.markers);
    let seg = sketch.segment(&o);
    let mut from_samples = StripPass::new(&o, out.correction, None, &seg);
    let mut from_values = StripPass::new(&o, out.correction, None, &seg);
    for b in out.samples.chunks(3001) {
        from_samples.push(b);
        let values: Vec<(f64, f64)> = b.iter().map(|s| strip_value(&out.correction, s)).collect();
        from_values.push_values(&values);
    }
    let a = from_samples.finish(seg.clone(), Vec::new()).unwrap();
    let b = from_values.finish(seg, Vec::new()).unwrap();
    assert_eq!(a.points.len(), b.points.len());
    assert!(a.points.iter().zip(&b.points).all(|(p, q)| p == q));
    assert_eq!(a.targets.targets.len(), b.targets.targets.len());
    assert!(!a.targets.targets.is_empty());
}

#[test]
fn the_sketch_stays_at_a_hundred_hertz_whatever_the_rate() {
    assert_eq!(sketch_factor(50.0), 1);
    assert_eq!(sketch_factor(3000.0), 30);
    let w = walk(7);
    let out = w.run();
    let mut s = SegmentSketch::new(out.correction, 1000.0);
    for b in out.samples.chunks(777) {
        s.push(b, &[]);
    }
    assert_eq!(s.samples(), out.samples.len());
    // Whole groups of ten so far (the last, partial one is flushed when segmenting).
    assert_eq!(s.held(), out.samples.len() / 10);
}

#[test]
fn strips_by_markers_alone_are_the_markers_own_spans_not_the_sketchs() {
    // A session's kept strips come as markers: the bounded map takes their full-rate indices
    // as the in-memory map does, not rounded to the sketch's 10 samples at 1 kHz.
    use fluxmap::survey::segment::SegmentMethod;
    let w = walk(7);
    let mut out = w.run();
    for m in &mut out.markers {
        // Off the sketch's grid of 10 samples.
        if m.index % 10 == 0 {
            m.index += 3;
        }
    }
    let o = MapOptions {
        segment: SegmentMethod::Markers,
        ..w.map_options()
    };
    let exact = map_survey(&out.samples, &out.markers, &out.correction, None, &o).unwrap();
    let bounded =
        map_survey_bounded(&out.samples, &out.markers, &out.correction, None, &o, 4096).unwrap();
    assert!(!exact.segmentation.strips.is_empty());
    assert_eq!(bounded.segmentation.strips, exact.segmentation.strips);
    let spans = |m: &fluxmap::survey::pipeline::SurveyMap| -> Vec<_> {
        m.strips
            .iter()
            .map(|s| (s.span, s.t_start, s.t_end))
            .collect()
    };
    assert_eq!(spans(&bounded), spans(&exact));
}

#[test]
fn the_bounded_map_is_the_in_memory_one_at_any_rate() {
    // Seen: above 100 Hz the bounded map found the strip ends on its sketch, the in-memory
    // one on every sample, and their grids were up to 2.6 nT apart beside a 260 nT anomaly.
    // A rate read from the times' median spacing carries their rounding: the same factor.
    assert_eq!(sketch_factor(999.999_999_998_777_9), 10);
    assert_eq!(sketch_factor(1_000.000_000_001), 10);
    for rate_hz in [1000.0, 3000.0] {
        let w = Walk {
            rate_hz,
            seed: 7,
            ..Walk::default()
        };
        let out = w.run();
        let o = w.map_options();
        let exact = map_survey(&out.samples, &out.markers, &out.correction, None, &o).unwrap();
        let bounded =
            map_survey_bounded(&out.samples, &out.markers, &out.correction, None, &o, 4096)
                .unwrap();
        assert_eq!(
            bounded.segmentation.strips, exact.segmentation.strips,
            "{rate_hz} Hz"
        );
        assert_eq!(bounded.grid.nx, exact.grid.nx, "{rate_hz} Hz");
        assert_eq!(bounded.grid.ny, exact.grid.ny, "{rate_hz} Hz");
        let same = |a: f64, b: f64| a == b || (a.is_nan() && b.is_nan());
        assert!(
            exact
                .grid
                .values
                .iter()
                .zip(&bounded.grid.values)
                .all(|(a, b)| same(*a, *b)),
            "{rate_hz} Hz: the grids differ"
        );
        assert_eq!(
            bounded.targets.targets, exact.targets.targets,
            "{rate_hz} Hz"
        );
    }
}
