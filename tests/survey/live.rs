//! The live strip tracker agrees with the offline segmentation and builds the same map.

use crate::support::survey::{Walk, assert_spans_agree, nearest_target};
use fluxmap::sample::Marker;
use fluxmap::survey::live::{StripEvent, StripTracker, grid_strips};
use fluxmap::survey::pipeline::{MapOptions, grid_and_targets, map_survey};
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

/// The events of a whole recording fed to `tr` in batches of `chunk`, then finished.
fn feed(
    tr: &mut StripTracker,
    samples: &[fluxmap::sample::Sample],
    chunk: usize,
) -> Vec<StripEvent> {
    let mut events = Vec::new();
    for batch in samples.chunks(chunk) {
        events.extend(tr.push(batch));
    }
    events.extend(tr.finish());
    events
}

/// A real sensor lies still when the walk is started (set down in the scan orientation, or at
/// some other heading), and only then is picked up, turned to idle and walked. The orientation
/// held at the start is no strip: strip 1 starts at the turn into scan, the count is the plan's,
/// and the live map's targets are the offline map's of the walk (the field test: 5 strips for a
/// 4-strip plan, strip 1 from Enter, a target 1.5 m off).
#[test]
fn a_sensor_lying_still_at_the_start_begins_no_strip() {
    for rest_turn in [0.0, 0.3, 0.7, 1.0] {
        let w = Walk {
            rest_s: 28.0,
            rest_turn,
            spacing_m: 1.5,
            ..Walk::seeded(11).with_strips(4)
        };
        let out = w.run();
        // The TUI's rule: a strip is a walk of some seconds.
        let mut o = options(&w, SegmentMethod::Heading);
        o.heading.min_strip_s = 3.0;
        // Offline, on the walk after the rest (a recording may begin mid-strip, so the rest
        // in scan would be a strip there).
        let skip = (w.rest_s * w.rate_hz) as usize;
        let offline = map_survey(&out.samples[skip..], &[], &out.correction, None, &o).unwrap();
        assert_eq!(
            offline.strips.len(),
            4,
            "offline: {:?}",
            offline.segmentation.notes
        );
        let mut tr = StripTracker::new(o.clone(), out.correction);
        let events = feed(&mut tr, &out.samples, 97);
        let first_start = out.markers[0].t;
        let starts: Vec<f64> = events
            .iter()
            .filter_map(|e| match e {
                StripEvent::Started { t, .. } => Some(*t),
                _ => None,
            })
            .collect();
        assert_eq!(starts.len(), 4, "rest at {rest_turn}: {events:?}");
        assert!(
            (starts[0] - first_start).abs() < 1.5,
            "rest at {rest_turn}: strip 1 started at {} s, the turn into scan is at {first_start} s",
            starts[0]
        );
        assert_eq!(tr.strips().len(), 4);
        let (_, live) = grid_and_targets(&tr.kept_points(), &o).unwrap();
        assert_eq!(live.targets.len(), offline.targets.targets.len());
        for t in &offline.targets.targets {
            let (_, near) = nearest_target(&live.targets, t.x_m, t.y_m).unwrap();
            let d = (near.x_m - t.x_m).hypot(near.y_m - t.y_m);
            assert!(
                d <= 0.25,
                "rest at {rest_turn}: a live target is {d:.2} m from the offline one"
            );
        }
    }
}

/// Guided: the operator holds the scan orientation and presses Space (the tracker takes the
/// reference), then turns to idle and back: strip 1 is announced as the turn into scan is made,
/// not when a later strip has told the orientations apart; the heading prompt reads 0° on the
/// strip and about 180° in idle.
#[test]
fn a_scan_reference_lets_strip_1_start_at_the_turn() {
    let w = Walk {
        rest_s: 20.0,
        rest_turn: 0.0,
        ..Walk::seeded(12).with_strips(3)
    };
    let out = w.run();
    let mut o = options(&w, SegmentMethod::Heading);
    o.heading.min_strip_s = 3.0;
    let mut tr = StripTracker::new(o, out.correction);
    assert!(tr.heading_offset_deg().is_none());
    let hold = (15.0 * w.rate_hz) as usize;
    tr.push(&out.samples[..hold]);
    assert!(tr.take_scan_reference());
    let on = tr.heading_offset_deg().unwrap();
    assert!(on.total_deg < 3.0 && on.turn_left_deg.abs() < 3.0, "{on:?}");
    let mut announced = None;
    let mut idle_offset = None;
    for batch in out.samples[hold..].chunks(25) {
        for e in tr.push(batch) {
            if let (StripEvent::Started { index: 0, t }, None) = (e, announced) {
                announced = Some((t, batch.last().unwrap().t));
            }
        }
        let now = batch.last().unwrap().t;
        if idle_offset.is_none() && (now - (out.markers[0].t - 1.0)).abs() < 0.05 {
            idle_offset = tr.heading_offset_deg();
        }
    }
    let turn = out.markers[0].t;
    let (t_start, at) = announced.expect("strip 1 announced");
    assert!(
        (t_start - turn).abs() < 1.0,
        "strip 1 from {t_start} s, turn at {turn} s"
    );
    assert!(
        at - turn < 1.5,
        "strip 1 announced at {at} s, the turn was at {turn} s"
    );
    let idle = idle_offset.expect("an offset in the lead-in");
    assert!(idle.turn_left_deg.abs() > 150.0, "in idle: {idle:?}");
}
