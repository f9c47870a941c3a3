//! Seen: one day walked with a receiver gave two maps. The TUI's map screen showed the walk by
//! pace in the plan's frame (x across the strips from strip 1's start, y along them), and
//! `fluxmap map SESSION` the same session placed by its positions in the receiver's UTM frame
//! (x = E − the frame's origin): another grid, other coordinates for the targets, and neither
//! said so. A target seen in the field could not be found in the office map by its place
//! (strips run north-east: 4–10 m off, the grids 38×82 against 78×85). The map screen now
//! places the walk through `map SESSION`'s own GNSS branch.

use super::*;

/// Ten strips walked with a receiver whose fixes reach the app (not yet the session), the
/// strips running north-east on the ground (the plan's frame is not the ground's); the day and
/// its session directory.
fn walked_with_a_receiver(data: &std::path::Path) -> (Day, std::path::PathBuf) {
    use crate::support::gnss::sim_frame;
    use fluxmap::sim::gnss::{GnssSim, GnssSimOptions};
    let (d, session) = recorded_day(data);
    let mut d = identity_walk(d, 10);
    let options = GnssSimOptions {
        dropout_every_s: 0.0,
        ..GnssSimOptions::default()
    };
    d.gnss = Some(GnssSim::new(sim_frame(), options));
    d.ground_azimuth_deg = 40.0;
    d.run_until(600.0, |a| a.walk.progress.strips_done >= 10);
    d.read(2.0);
    (d, session)
}

#[test]
fn the_map_screen_of_a_walk_with_a_receiver_is_the_offline_map_s() {
    use crate::support::gnss::write_positions;
    let dir = tempfile::tempdir().unwrap();
    let (mut d, session) = walked_with_a_receiver(dir.path());
    // The session's positions as the receiver's recorder (`tui::plug_gnss`) writes them, a row
    // as each fix comes: here the test's receiver hands its fixes to the app itself.
    write_positions(&session, &d.fixes);
    d.key(KeyCode::Enter);
    assert_eq!(d.app.step, Step::Map);
    d.read(1.0);
    let survey = d.app.walk.survey.as_ref().unwrap();
    let (nx, ny) = survey.grid_size().expect("a map on the map screen");
    let corner = survey.reading(0, 0).expect("the grid's first cell");
    let tui: Vec<(f64, f64)> = survey.targets().iter().map(|t| (t.x_m, t.y_m)).collect();
    let screen = draw(&d.app, 120, 40);
    assert_no_cut_words(&d.app, "the map placed by GNSS");
    // Exported from the map screen: what the surveyor takes home beside the session.
    d.key(KeyCode::Enter);
    d.read(0.5);
    let exported = exported_targets(&session);
    d.app.recorder.close().unwrap();

    let (report, found) = remapped_with("map", &session, &["--uncalibrated"]);
    let g = &report["grid"];
    let f = &report["gnss"]["frame"];
    let (e0, n0) = (
        f["origin_e_m"]
            .as_f64()
            .expect("map SESSION placed by GNSS"),
        f["origin_n_m"].as_f64().unwrap(),
    );
    assert!(!found.is_empty(), "{report}");
    // One grid: its size, cell and corner.
    assert_eq!(
        (nx, ny, corner.x_m, corner.y_m),
        (
            g["nx"].as_u64().unwrap() as usize,
            g["ny"].as_u64().unwrap() as usize,
            g["x0_m"].as_f64().unwrap(),
            g["y0_m"].as_f64().unwrap()
        ),
        "the TUI's grid (nx, ny, x0, y0) against map SESSION's"
    );
    // The frame said on the map screen, as map SESSION says it.
    let said = format!(
        "UTM {} (EPSG:{}), x = E − {e0:.0} m, y = N − {n0:.0} m",
        f["zone"].as_str().unwrap(),
        f["epsg"]
    );
    let flat = screen_words(&screen);
    assert!(
        flat.contains(&said),
        "{said} not on the map screen:\n{screen}"
    );
    // The same targets at the same place on the ground (E, N).
    let on_ground = |xy: &[(f64, f64)]| -> Vec<(f64, f64)> {
        xy.iter().map(|(x, y)| (e0 + x, n0 + y)).collect()
    };
    let office: Vec<(f64, f64)> = report["gnss"]["targets"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| {
            (
                t["easting_m"].as_f64().unwrap(),
                t["northing_m"].as_f64().unwrap(),
            )
        })
        .collect();
    let off = target_disagreements(&on_ground(&tui), &office);
    assert!(off.is_empty(), "map screen against map SESSION: {off:?}");
    let off = target_disagreements(&exported, &found);
    assert!(
        off.is_empty(),
        "exported targets.csv against map SESSION: {off:?}"
    );
}

/// Positions `map SESSION` refuses to place the walk by (none along any strip): the map screen
/// says why, as `map` does, and keeps the map by pace in the plan's frame.
#[test]
fn positions_the_offline_map_refuses_are_said_and_the_map_stays_the_plan_s() {
    use crate::support::gnss::write_positions;
    let dir = tempfile::tempdir().unwrap();
    let (mut d, session) = walked_with_a_receiver(dir.path());
    // The receiver's clock an hour off the walk's.
    let late: Vec<_> = d
        .fixes
        .iter()
        .map(|f| fluxmap::survey::gnss_track::Fix {
            t: f.t + 3600.0,
            ..*f
        })
        .collect();
    write_positions(&session, &late);
    d.key(KeyCode::Enter);
    assert_eq!(d.app.step, Step::Map);
    d.read(1.0);
    let survey = d.app.walk.survey.as_ref().unwrap();
    let corner = survey.reading(0, 0).expect("a map on the map screen");
    assert_eq!((corner.x_m, corner.y_m), (0.0, 0.0), "the plan's frame");
    assert!(!survey.targets().is_empty());
    let screen = draw(&d.app, 120, 40);
    let flat = screen_words(&screen);
    for said in [
        "Map by pace in the plan's frame: the session's positions could not place it",
        "no strip has a fix along it",
    ] {
        assert!(
            flat.contains(said),
            "{said:?} not on the map screen:\n{screen}"
        );
    }
    d.app.recorder.close().unwrap();
    let o = crate::support::cmd::run(&[
        std::ffi::OsStr::new("map"),
        session.as_os_str(),
        std::ffi::OsStr::new("--uncalibrated"),
    ]);
    assert!(!o.status.success(), "{}", crate::support::cmd::text(&o));
    assert!(
        crate::support::cmd::text(&o).contains("no strip has a fix along it"),
        "{}",
        crate::support::cmd::text(&o)
    );
}
