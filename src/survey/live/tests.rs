use super::*;
use crate::survey::pipeline::StripReport;
use crate::survey::plan::Plan;
use crate::survey::position::StripGeometry;
use crate::survey::process::Bin;

/// Four 10 m strips 1 m apart, zig-zag from the bottom-left corner.
fn tracker() -> StripTracker {
    let options = MapOptions {
        plan: Plan {
            strips: 4,
            spacing_m: 1.0,
            length_m: Some(10.0),
            speed_m_s: 1.0,
            rate_hz: 10.0,
            ..Plan::default()
        },
        ..MapOptions::default()
    };
    StripTracker::new(options, Correction::IDENTITY)
}

/// A finished strip as the tracker positions it: the `index`-th, at x = index m, running up
/// or down its 10 m, with one bin at each of `ys` (value = y, so a point shows where it came
/// from).
fn strip(index: usize, goes_up: bool, ys: &[f64]) -> ProcessedStrip {
    let (y_start_m, y_end_m) = if goes_up { (0.0, 10.0) } else { (10.0, 0.0) };
    let geometry = StripGeometry {
        index,
        x_m: index as f64,
        goes_up,
        y_start_m,
        y_end_m,
        cut_short: false,
    };
    ProcessedStrip {
        report: StripReport {
            span: StripSpan { start: 0, end: 1 },
            t_start: 0.0,
            t_end: 10.0,
            geometry,
            walked_m: 10.0,
            level_nt: 0.0,
            spikes: 0,
            bins: ys.len(),
        },
        bins: ys
            .iter()
            .map(|&y_m| Bin {
                y_m,
                t: 0.0,
                value_nt: y_m,
                count: 1,
            })
            .collect(),
    }
}

/// The runs classified batch by batch are those of the whole buffer classified at once
/// (with hysteresis and with the study's threshold), whatever the batches' sizes.
#[test]
fn high_runs_fed_in_batches_are_the_whole_buffer_s() {
    use crate::survey::segment::HeadingRule;
    let v: Vec<[f64; 3]> = (0..5_000)
        .map(|i| {
            let x = 20_000.0 * (i as f64 / 300.0).sin() + 3_000.0 * ((i * 7919) % 13) as f64;
            [x, 1.0, 40_000.0]
        })
        .collect();
    for rule in [
        HeadingRule::default(),
        HeadingRule {
            study_threshold_frac: Some(0.3),
            ..HeadingRule::default()
        },
    ] {
        let flags = crate::survey::segment::classify_high(&v, 0, -20_000.0, 20_000.0, &rule);
        let whole = crate::survey::segment::runs(&flags);
        let mut h = HighRuns::new(HighRule::new(0, -20_000.0, 20_000.0, &rule));
        let mut end = 0;
        for step in [1, 97, 150, 3, 1_000].iter().cycle() {
            end = (end + step).min(v.len());
            h.extend(&v[..end]);
            if end == v.len() {
                break;
            }
        }
        assert_eq!(h.runs, whole);
        assert!(whole.len() > 10, "{}", whole.len());
    }
}

/// The sensor turned left by 12° about its (vertical) z axis reads the field turned 12°
/// right: the prompt says turn 12° right to get back.
#[test]
fn heading_offset_says_which_way_to_turn_back() {
    let reference = [20_000.0, 0.0, 40_000.0];
    let a = 12f64.to_radians();
    // Field turned by −12° (clockwise) in the sensor frame.
    let now = [20_000.0 * a.cos(), -20_000.0 * a.sin(), 40_000.0];
    let off = heading_offset(reference, now);
    assert!((off.turn_left_deg + 12.0).abs() < 1e-9, "{off:?}");
    assert!(off.total_deg > 0.0 && off.total_deg < 12.0);
    let back = heading_offset(reference, reference);
    assert!(back.turn_left_deg.abs() < 1e-9 && back.total_deg < 1e-6);
}

#[test]
fn undo_takes_the_last_kept_strip_and_stops_when_none_is_left() {
    let mut t = tracker();
    assert!(!t.undo_last_strip());
    t.strips.push(strip(0, true, &[1.0]));
    t.strips.push(strip(1, false, &[9.0]));
    assert!(t.undo_last_strip());
    assert_eq!(t.strips_kept(), 1);
    assert!(t.undo_last_strip());
    assert!(!t.undo_last_strip());
    assert_eq!(t.strip_counts(), (2, 2));
    assert_eq!(t.strips_kept(), 0);
    assert!(t.kept_points().is_empty());
}

#[test]
fn a_strip_walked_again_after_an_undo_takes_the_undone_strip_s_place() {
    let mut t = tracker();
    t.strips.push(strip(0, true, &[1.0, 2.0]));
    t.strips.push(strip(1, false, &[9.0]));
    assert!(t.undo_last_strip());
    // Walked again: the tracker positioned it as its third strip (x = 2 m, going up).
    t.strips.push(strip(2, true, &[3.0]));
    assert_eq!(t.walk_index(0), 0);
    assert_eq!(t.walk_index(2), 1);
    assert_eq!(t.strip_counts(), (3, 1));
    let pts: Vec<(f64, f64, f64, usize)> = t
        .kept_points()
        .iter()
        .map(|p| (p.x_m, p.y_m, p.value_nt, p.strip))
        .collect();
    // Moved to the second strip's x (1 m) and mirrored: that strip is walked down.
    assert_eq!(
        pts,
        [(0.0, 1.0, 1.0, 0), (0.0, 2.0, 2.0, 0), (1.0, 7.0, 3.0, 1)]
    );
}

/// Samples at 10 Hz from `t0` for `seconds`, the sensor held still in `field`.
fn held(t0: f64, seconds: f64, field: [f64; 3]) -> Vec<Sample> {
    (0..(seconds * 10.0).round() as usize)
        .map(|i| Sample::new(t0 + i as f64 * 0.1, field))
        .collect()
}

/// A strip by markers walked 4 s, the source lost 6 s (the operator keeping still, as the
/// screen says), then 6 s more to the end: every bin after the outage lies where the walk put
/// it (the walked time, not the clock, along the strip), and no hole is made up at the outage.
#[test]
fn a_span_held_still_does_not_advance_the_strip() {
    use crate::survey::segment::SegmentMethod;
    let mut t = StripTracker::new(
        MapOptions {
            segment: SegmentMethod::Markers,
            ..tracker().options.clone()
        },
        Correction::IDENTITY,
    );
    let field = [20_000.0, 1000.0, 40_000.0];
    let mark = |t: f64, index: usize, label: &str| Marker {
        t,
        index,
        label: label.into(),
    };
    t.push_marker(&mark(0.0, 0, "strip_start"));
    t.push(&held(0.0, 4.0, field));
    assert!(t.hold_still(3.9, 10.0));
    t.push(&held(10.0, 6.0, field));
    let ev = t.push_marker(&mark(15.9, t.samples_seen(), "strip_end"));
    assert!(
        matches!(ev.last(), Some(StripEvent::Finished { .. })),
        "{ev:?}"
    );
    assert!((t.still_s(0) - 6.1).abs() < 1e-9, "{}", t.still_s(0));
    let pts = t.kept_points();
    let outage = [crate::survey::position::StillSpan::between(3.9, 10.0).unwrap()];
    for p in &pts {
        // A bin across the outage has its mean time inside it: walked up to its start.
        let walked_s = crate::survey::position::walked_clock(p.t, &outage);
        let want_y = walked_s * 10.0 / 9.8;
        assert!(
            (p.y_m - want_y).abs() < 0.15,
            "t {} at y {} (want {want_y})",
            p.t,
            p.y_m
        );
    }
    let mut ys: Vec<f64> = pts.iter().map(|p| p.y_m).collect();
    ys.sort_by(f64::total_cmp);
    let widest = ys.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
    assert!(widest < 0.3, "a hole of {widest} m at the outage");
    assert!(!t.hold_still(20.0, 20.2), "a late batch is no outage");
}

/// The heading rule confirms a strip a second after its scan ended; an undo in that second
/// takes the strip just walked, not the one before it (which the strip just walked then
/// replaced on the map).
#[test]
fn an_undo_while_a_strip_is_being_confirmed_takes_that_strip() {
    let mut t = tracker();
    let (scan, idle) = ([20_000.0, -1000.0, 40_000.0], [-20_000.0, 1000.0, 40_000.0]);
    t.set_scan_reference(scan);
    let mut at = 0.0;
    let mut feed = |t: &mut StripTracker, seconds: f64, field: [f64; 3]| {
        let ev = t.push(&held(at, seconds, field));
        at += seconds;
        ev
    };
    feed(&mut t, 3.0, idle);
    for _ in 0..2 {
        feed(&mut t, 10.0, scan);
        feed(&mut t, 5.0, idle);
    }
    assert_eq!(t.strip_counts(), (2, 0));
    feed(&mut t, 10.0, scan);
    feed(&mut t, 0.3, idle);
    assert!(
        t.strip_ending(),
        "strip 3's scan is over, not yet confirmed"
    );
    assert_eq!(t.strips().len(), 2);
    assert!(t.undo_last_strip());
    assert!(!t.strip_ending());
    let ev = feed(&mut t, 3.0, idle);
    assert!(
        !ev.iter().any(|e| matches!(e, StripEvent::Finished { .. })),
        "an undone strip ends no strip: {ev:?}"
    );
    assert_eq!(t.strip_counts(), (3, 1), "strip 3 finished and undone");
    assert_eq!(t.strips_kept(), 2);
    let strips: Vec<usize> = t.kept_points().iter().map(|p| p.strip).collect();
    assert!(strips.contains(&0) && strips.contains(&1) && !strips.contains(&2));
    // Walked again, it is strip 3.
    feed(&mut t, 10.0, scan);
    let ev = feed(&mut t, 5.0, idle);
    let finished: Vec<usize> = ev
        .iter()
        .filter_map(|e| match e {
            StripEvent::Finished { index, .. } => Some(t.walk_index(*index)),
            _ => None,
        })
        .collect();
    assert_eq!(finished, [2]);
}
