//! Positioned surveys through the library: lines, background, stagger, targets a surveyor
//! trusts (one per dipole, inside the hull, with σ), on the simulator's logger exports.

use crate::support::positioned::{THREE, TOP_HEIGHT_M, site, text};
use fluxmap::io::positioned::write::PositionedLayout;
use fluxmap::io::positioned::{ColumnArgs, LinesFrom, parse_positioned};
use fluxmap::survey::grid::{GridOptions, grid_points};
use fluxmap::survey::hull::Hull;
use fluxmap::survey::lines::{lines_from_labels, lines_from_turns};
use fluxmap::survey::positioned::{PositionedOptions, ProcessedTrack, Track, process_track};
use fluxmap::survey::targets::{TargetOptions, TargetReport, find_targets, keep_within_hull};

fn track(
    layout: PositionedLayout,
    targets: &[(f64, f64, f64, f64)],
    stagger: f64,
    seed: u64,
    value: Option<&str>,
) -> Track {
    let t = text(&site(targets, stagger, seed), layout);
    let args = ColumnArgs {
        value: value.map(String::from),
        ..ColumnArgs::default()
    };
    let f = parse_positioned(t.as_bytes(), "site", &args).unwrap();
    Track {
        line: lines_from_labels(f.line_label.as_ref().unwrap()),
        x_m: f.x_m,
        y_m: f.y_m,
        value: f.value,
        t_s: f.t_s,
    }
}

fn targets_of(p: &ProcessedTrack) -> TargetReport {
    let g = grid_points(&p.x_m, &p.y_m, &p.value, &GridOptions::default()).unwrap();
    let pts: Vec<(f64, f64, f64)> = (0..p.x_m.len())
        .map(|i| (p.x_m[i], p.y_m[i], p.value[i]))
        .collect();
    let o = TargetOptions {
        sensor_height_m: TOP_HEIGHT_M,
        ..TargetOptions::default()
    };
    let mut r = find_targets(&g, &pts, &o);
    keep_within_hull(&mut r, &Hull::of(&p.x_m, &p.y_m), 0.0);
    r
}

#[test]
fn a_known_stagger_is_measured_within_5_cm() {
    for layout in [PositionedLayout::Geometrics, PositionedLayout::Geosoft] {
        for (seed, stagger) in [(1, 0.3), (2, 0.3), (3, -0.2), (4, 0.0)] {
            let t = track(layout, &THREE, stagger, seed, None);
            let p = process_track(&t, None, &PositionedOptions::default());
            let e = p.stagger_m.expect("a stagger measured");
            println!("{layout:?} seed {seed}: stagger {stagger} measured {e:+.3}");
            assert!(
                (e - stagger).abs() <= 0.05,
                "{layout:?} seed {seed}: {e} for {stagger}"
            );
        }
    }
}

#[test]
fn lines_found_from_the_turns_are_the_logger_lines() {
    let t = text(&site(&THREE, 0.3, 1), PositionedLayout::Geometrics);
    let f = parse_positioned(t.as_bytes(), "site", &ColumnArgs::default()).unwrap();
    assert_eq!(f.columns.lines_from, LinesFrom::Column);
    let from_turns = lines_from_turns(&f.x_m, &f.y_m);
    assert_eq!(
        from_turns,
        lines_from_labels(f.line_label.as_ref().unwrap())
    );
    assert_eq!(*from_turns.last().unwrap(), 20);
}

#[test]
fn the_absolute_field_is_reduced_and_exactly_the_sources_are_found() {
    for seed in 1..=3 {
        let t = track(PositionedLayout::Geometrics, &THREE, 0.3, seed, None);
        let p = process_track(&t, None, &PositionedOptions::default());
        assert!(p.background.absolute, "{:?}", p.background);
        assert!(
            p.background.how.contains("reduced to an anomaly"),
            "{}",
            p.background.how
        );
        let r = targets_of(&p);
        assert_eq!(r.targets.len(), 3, "seed {seed}: {:#?}", r.targets);
        for &(x, y, d, _) in &THREE {
            let near = r
                .targets
                .iter()
                .find(|t| (t.x_m - x).hypot(t.y_m - y) < 0.15)
                .unwrap_or_else(|| {
                    panic!("seed {seed}: no target near ({x}, {y}): {:#?}", r.targets)
                });
            assert!((near.depth_m - d).abs() < 0.15 * d, "{near:?}");
            assert!(
                near.sigma_x_m.is_finite()
                    && near.sigma_depth_m.is_finite()
                    && near.sigma_depth_m < 0.1
            );
            assert!(near.amplitude_nt > 0.0, "{near:?}");
        }
    }
}

#[test]
fn on_the_gradient_negative_lobes_are_not_targets_of_their_own() {
    let t = track(
        PositionedLayout::Geometrics,
        &THREE,
        0.3,
        1,
        Some("VRT_GRAD"),
    );
    let p = process_track(&t, None, &PositionedOptions::default());
    assert!(!p.background.absolute);
    let r = targets_of(&p);
    assert_eq!(r.targets.len(), 3, "{:#?}", r.targets);
    assert!(
        r.targets.iter().all(|t| t.amplitude_nt > 0.0),
        "{:#?}",
        r.targets
    );
}

#[test]
fn quiet_sites_have_no_targets_at_the_default_k_sigma() {
    for seed in 1..=6 {
        for layout in [PositionedLayout::Geometrics, PositionedLayout::Geosoft] {
            let t = track(layout, &[], 0.3, seed, None);
            let p = process_track(&t, None, &PositionedOptions::default());
            let r = targets_of(&p);
            assert!(
                r.targets.is_empty(),
                "{layout:?} seed {seed}: {:#?}",
                r.targets
            );
        }
    }
}

#[test]
fn no_target_lies_outside_the_surveyed_hull() {
    // A source just off the site's edge: its anomaly reaches in, its fit may land outside.
    let t = track(
        PositionedLayout::Geometrics,
        &[(21.0, 15.0, 0.8, 3.0), (10.0, 15.0, 1.0, 2.0)],
        0.0,
        5,
        None,
    );
    let p = process_track(&t, None, &PositionedOptions::default());
    let hull = Hull::of(&p.x_m, &p.y_m);
    let r = targets_of(&p);
    assert!(
        r.targets.iter().all(|t| hull.contains(t.x_m, t.y_m, 0.0)),
        "{:#?}",
        r.targets
    );
    assert!(
        r.targets
            .iter()
            .any(|t| (t.x_m - 10.0).hypot(t.y_m - 15.0) < 0.15)
    );
}

#[test]
fn a_depth_at_the_fit_limit_is_unresolved_not_a_depth() {
    let t = track(
        PositionedLayout::Geometrics,
        &[(10.0, 15.0, 3.0, 40.0)],
        0.0,
        2,
        None,
    );
    let p = process_track(&t, None, &PositionedOptions::default());
    let g = grid_points(&p.x_m, &p.y_m, &p.value, &GridOptions::default()).unwrap();
    let pts: Vec<(f64, f64, f64)> = (0..p.x_m.len())
        .map(|i| (p.x_m[i], p.y_m[i], p.value[i]))
        .collect();
    let o = TargetOptions {
        sensor_height_m: TOP_HEIGHT_M,
        max_depth_m: 1.5,
        ..TargetOptions::default()
    };
    let r = find_targets(&g, &pts, &o);
    assert!(!r.targets.is_empty());
    let t = &r.targets[0];
    assert!(t.depth_unresolved, "{t:?}");
}
