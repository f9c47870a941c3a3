//! Acceptance of the map's GNSS branch on generated walks: with an RTK-like receiver (2 cm, 1 s
//! dropouts) every dipole is found within 0.1 m and its depth within 15 %, and every strip is
//! positioned by GNSS; with an autonomous receiver (1.5 m, wandering) the strips fall back to
//! pace, the report says the positions limit the map and the targets carry that σ.

use crate::support::gnss::{sim_frame, walk_fixes};
use crate::support::survey::{Walk, nearest_target, placement_errors};
use fluxmap::io::gnss::{fix_sentences, read_nmea_log};
use fluxmap::sim::gnss::GnssGrade;
use fluxmap::survey::gnss_map::reposition_by_gnss;
use fluxmap::survey::gnss_track::TrackOptions;
use fluxmap::survey::pipeline::map_survey;

/// A walk paced badly enough that pace alone misplaces targets by decimetres.
fn sloppy_walk(seed: u64) -> Walk {
    Walk {
        pace_jitter: 0.08,
        pace_wander: 0.05,
        ..Walk::seeded(seed)
    }
}

#[test]
fn rtk_positions_place_three_dipoles_within_a_decimetre() {
    for seed in [11, 12, 13] {
        let w = sloppy_walk(seed);
        let out = w.run();
        // Through NMEA text and back, as a log from the field would come.
        let fixes = walk_fixes(&out, GnssGrade::Rtk, seed);
        let text: String = fixes
            .iter()
            .flat_map(|f| fix_sentences(f, (16, 12, 26)))
            .map(|s| s + "\r\n")
            .collect();
        let (fixes, counts, _, _) = read_nmea_log(&text, Some(sim_frame()));
        assert_eq!(counts.bad_checksum + counts.other_rejects, 0);
        let o = w.map_options();
        let mut map = map_survey(&out.samples, &out.markers, &out.correction, None, &o).unwrap();
        let g = reposition_by_gnss(&mut map, &fixes, &TrackOptions::default(), &o).unwrap();
        assert!(g.strips.iter().all(|s| s.by_gnss), "{:?}", g.strips);
        assert!(!g.positions_limit, "{:?}", g.notes);
        for d in &w.dipoles {
            let (_, t) = nearest_target(&map.targets.targets, d.x_m, d.y_m).expect("a target");
            let (err, _, depth_err) = placement_errors(t, d.x_m, d.y_m, d.depth_m);
            eprintln!(
                "seed {seed}: rtk: dipole at ({:.1}, {:.1}): error {err:.3} m, depth {:.2} m ({:.1} %)",
                d.x_m,
                d.y_m,
                t.depth_m,
                100.0 * depth_err
            );
            assert!(err <= 0.1, "seed {seed}: {t:?}");
            assert!(depth_err <= 0.15, "seed {seed}: {t:?}");
        }
    }
}

#[test]
fn autonomous_positions_are_said_to_limit_the_map() {
    let w = sloppy_walk(11);
    let out = w.run();
    let fixes = walk_fixes(&out, GnssGrade::Autonomous, 11);
    let o = w.map_options();
    let mut map = map_survey(&out.samples, &out.markers, &out.correction, None, &o).unwrap();
    let g = reposition_by_gnss(&mut map, &fixes, &TrackOptions::default(), &o).unwrap();
    eprintln!(
        "autonomous: {:?}, σ {:.2} m, pace fit rms {:?}",
        g.notes, g.sigma_m, g.pace_fit_rms_m
    );
    assert!(g.strips.iter().all(|s| !s.by_gnss));
    assert!(g.positions_limit);
    assert!(map.warnings.iter().any(|n| n.contains("positions limit")));
    assert_eq!(g.target_sigma_m.len(), map.targets.targets.len());
    assert!(
        g.target_sigma_m.iter().all(|s| (s - 1.5).abs() < 1e-9),
        "{:?}",
        g.target_sigma_m
    );
    // No strip was placed by GNSS: no fixes' σ is the map's (the targets carry theirs).
    assert!(
        g.sigma_m.is_nan(),
        "σ {} of fixes no strip was placed by",
        g.sigma_m
    );
    // Placed by pace and laid onto the wandering track: still within a few σ of the truth.
    for d in &w.dipoles {
        let (_, t) = nearest_target(&map.targets.targets, d.x_m, d.y_m).expect("a target");
        let (err, _, _) = placement_errors(t, d.x_m, d.y_m, d.depth_m);
        assert!(err <= 3.0 * 1.5, "{t:?}");
    }
}
