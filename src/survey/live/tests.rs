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
