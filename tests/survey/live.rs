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
    // The offline map's strips end on its segmentation sketch (at 250 Hz, a sketch sample of
    // 2 samples: the bounded map's rule, so held and bounded agree), the tracker's on every
    // sample: their ends within 3 samples, their grids 1.68 nT apart at worst beside
    // anomalies of thousands of nT (under 1 nT when the offline map segmented every sample).
    assert!(worst < 2.0, "live and offline grids differ by {worst} nT");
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

/// Strip `s` of a plan of 1 m spacing and 10 m length, a bin every 0.1 m; one bump at (20, 5).
fn live_strip(s: usize) -> Vec<fluxmap::survey::pipeline::SurveyPoint> {
    (0..100)
        .map(|k| {
            // Jittered along the strip (as walked bins are): a square lattice's triangulation
            // is ambiguous, and the whole map and the strip's neighbours could split it
            // differently.
            let jitter = 0.002 * ((k * 31 + s * 17) % 13) as f64;
            let (x, y) = (s as f64, 0.05 + 0.1 * k as f64 + jitter);
            let r2 = (x - 20.0).powi(2) + (y - 5.0).powi(2);
            fluxmap::survey::pipeline::SurveyPoint {
                x_m: x,
                y_m: y,
                value_nt: 200.0 * (-r2 / 2.0).exp() + 0.1 * ((k * 7 + s * 13) % 11) as f64,
                strip: s,
                t: 0.0,
            }
        })
        .collect()
}

#[test]
fn the_live_map_touches_as_much_at_strip_forty_as_at_strip_ten() {
    use fluxmap::survey::live_map::LiveMap;
    use fluxmap::survey::plan::Plan;
    let o = MapOptions {
        plan: Plan {
            strips: 60,
            spacing_m: 1.0,
            length_m: Some(10.0),
            speed_m_s: 1.0,
            rate_hz: 10.0,
            ..Plan::default()
        },
        ..MapOptions::default()
    };
    let mut map = LiveMap::new(o.clone());
    let mut cost = Vec::new();
    let mut held = Vec::new();
    for s in 0..60 {
        cost.push(map.add_strip(s, live_strip(s)));
        held.push(map.strips_held());
    }
    // Its memory is the grid's: it holds the points of the strips the next update reads only.
    assert!(held.iter().all(|&h| h <= 3), "strips held: {held:?}");
    eprintln!(
        "touched at strip 10: {:?}, at strip 40: {:?}",
        cost[10], cost[40]
    );
    assert_eq!(
        cost[10], cost[40],
        "the work of a strip grew with the strips before it"
    );
    // The map it built strip by strip is the map of all the points, and finds the one bump.
    let all: Vec<_> = (0..60).flat_map(live_strip).collect();
    let (whole, report) = grid_and_targets(&all, &o).unwrap();
    let g = map.grid().expect("a grid");
    let (mut worst, mut compared) = (0.0f64, 0);
    for j in 0..whole.ny {
        for i in 0..whole.nx {
            let (x, y) = (whole.x_of(i), whole.y_of(j));
            let (a, b) = (whole.get(i, j), g.sample(x, y));
            if a.is_finite() && b.is_finite() {
                worst = worst.max((a - b).abs());
                compared += 1;
            }
        }
    }
    assert!(
        compared > whole.filled() * 9 / 10,
        "{compared} of {}",
        whole.filled()
    );
    assert!(worst < 1e-6, "live and whole grids differ by {worst} nT");
    assert_eq!(map.targets().len(), report.targets.len());
    let (t, u) = (&map.targets()[0], &report.targets[0]);
    assert!((t.peak_x_m - 20.0).hypot(t.peak_y_m - 5.0) < 0.15, "{t:?}");
    assert!(
        (t.x_m - u.x_m).hypot(t.y_m - u.y_m) < 0.05,
        "{t:?} vs {u:?}"
    );
}

/// Seen: a source beyond the last of three strips (the case of `tests/cli/gnss.rs`), seen only
/// on its flank, is left out of `map` as fitted outside the surveyed area; the live map (the
/// walk screen's) listed it. Both pick by the same rule: the same targets, none outside.
#[test]
fn the_live_map_leaves_out_the_targets_map_leaves_out() {
    use fluxmap::survey::live_map::LiveMap;
    for beyond_m in [0.3, 0.5, 1.0] {
        let mut w = Walk::seeded(3).with_strips(3);
        w.spacing_m = 1.0;
        w.length_m = 20.0;
        let x = w.plan().strip_x_m(2) + beyond_m;
        w.dipoles = vec![fluxmap::survey::dipole::Dipole::induced(
            x, 6.0, 0.6, 3.0, w.field,
        )];
        let out = w.run();
        let o = options(&w, SegmentMethod::Heading);
        let offline = map_survey(&out.samples, &[], &out.correction, None, &o).unwrap();
        let (_, whole) = grid_and_targets(&offline.points, &o).unwrap();
        assert!(
            whole.outside_hull > 0,
            "{beyond_m} m: none outside: {whole:?}"
        );
        let mut live = LiveMap::new(o.clone());
        for s in 0..3 {
            let pts: Vec<_> = offline
                .points
                .iter()
                .filter(|p| p.strip == s)
                .copied()
                .collect();
            live.add_strip(s, pts);
        }
        let right = w.plan().strip_x_m(2) + o.cell();
        let outside: Vec<_> = live.targets().iter().filter(|t| t.x_m > right).collect();
        assert!(
            outside.is_empty(),
            "{beyond_m} m: the live map lists {outside:?}"
        );
        let at = |t: &[fluxmap::survey::targets::Target]| -> Vec<(f64, f64)> {
            t.iter().map(|t| (t.x_m, t.y_m)).collect()
        };
        assert_eq!(
            at(live.targets()),
            at(&whole.targets),
            "{beyond_m} m beyond"
        );
    }
}
