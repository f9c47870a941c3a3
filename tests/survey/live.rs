//! The live strip tracker agrees with the offline segmentation and builds the same map.

use crate::support::survey::{Walk, assert_spans_agree};
use fluxmap::sample::Marker;
use fluxmap::survey::live::{StripEvent, StripTracker, grid_strips};
use fluxmap::survey::pipeline::{MapOptions, map_survey};
use fluxmap::survey::segment::SegmentMethod;

fn options(w: &Walk, segment: SegmentMethod) -> MapOptions {
    MapOptions {
        plan: w.plan(),
        segment,
        ..MapOptions::default()
    }
}

#[test]
fn tracker_follows_the_walk_strip_by_strip() {
    let w = Walk::seeded(5).with_strips(8);
    let out = w.run();
    let o = options(&w, SegmentMethod::Heading);
    let offline = map_survey(&out.samples, &[], &out.correction, None, &o).unwrap();
    let mut tr = StripTracker::new(o.clone(), out.correction);
    let mut started = 0;
    let mut finished = Vec::new();
    for batch in out.samples.chunks(97) {
        for e in tr.push(batch) {
            match e {
                StripEvent::Started { .. } => started += 1,
                StripEvent::Finished { index, .. } => finished.push(index),
            }
        }
    }
    for e in tr.finish() {
        if let StripEvent::Finished { index, .. } = e {
            finished.push(index);
        }
    }
    assert_eq!(finished, (0..8).collect::<Vec<_>>());
    assert_eq!(started, 8);
    assert_spans_agree(tr.strips(), &offline.strips, 3);
    let g = grid_strips(tr.strips(), &o.grid_options()).unwrap();
    let mut worst: f64 = 0.0;
    for j in 0..g.ny {
        for i in 0..g.nx {
            let (a, b) = (g.get(i, j), offline.grid.sample(g.x_of(i), g.y_of(j)));
            if a.is_finite() && b.is_finite() {
                worst = worst.max((a - b).abs());
            }
        }
    }
    assert!(worst < 1.0, "live and offline grids differ by {worst} nT");
}

#[test]
fn tracker_takes_markers() {
    let w = Walk::seeded(6).with_strips(4);
    let out = w.run();
    let mut tr = StripTracker::new(options(&w, SegmentMethod::Markers), out.correction);
    let mut pending: Vec<&Marker> = out.markers.iter().collect();
    pending.reverse();
    let mut n = 0;
    for batch in out.samples.chunks(500) {
        tr.push(batch);
        n += batch.len();
        while pending.last().is_some_and(|m| m.index <= n) {
            let m = pending.pop().unwrap();
            tr.push_marker(m);
        }
    }
    tr.finish();
    assert_eq!(tr.strips().len(), 4);
    assert_eq!(tr.strips()[0].report.span.start, out.markers[0].index);
    assert!(!tr.points().is_empty());
}
