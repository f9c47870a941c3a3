//! Seen: the map screen said "none above the noise" where `fluxmap map SESSION` warned of a
//! target fitted outside the area (a source beyond the last strip). The map screen says what
//! `map SESSION` says of the targets it left out, in its words.

use super::*;

#[test]
fn a_target_fitted_outside_the_walked_area_is_said_as_map_session_says_it() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path();
    let profile = shipped("mag649").unwrap();
    let opened =
        fluxmap::tui::plug::open_session(data, "mag649", &profile, "sim-1", "sim", None, None)
            .unwrap();
    let session = fluxmap::tui::ports::Recorder::path(&opened.recorder)
        .unwrap()
        .to_path_buf();
    // The site's three objects, and a strong one a metre beyond the strips' north end
    // (y = 20 m): seen only on its flank, its fit lands off the walked area.
    let mut config = sim_config();
    config.targets.push(fluxmap::sim::field::Dipole {
        x_m: 4.5,
        y_m: 21.0,
        depth_m: 0.5,
        moment_am2: 3.0,
    });
    let mut d = Day::on(data, Box::new(opened.recorder), config, None);
    calibrate_and_walk(&mut d, None);
    d.run_until(600.0, |a| a.walk.progress.strips_done >= 10);
    d.read(2.0);
    d.key(KeyCode::Enter);
    assert_eq!(d.app.step, Step::Map);
    d.read(2.0);
    d.app.recorder.close().unwrap();
    let (report, found) = remapped("map", &session);
    let said: Vec<String> = report["warnings"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|w| w.as_str())
        .filter(|w| w.contains("fitted outside"))
        .map(String::from)
        .collect();
    let tui: Vec<(f64, f64)> = {
        let survey = d.app.walk.survey.as_ref().unwrap();
        survey.targets().iter().map(|t| (t.x_m, t.y_m)).collect()
    };
    eprintln!("map SESSION: {found:.2?} {said:?}; TUI {tui:.2?}");
    assert!(
        !said.is_empty(),
        "map SESSION warns of no target outside the area: {report}"
    );
    for (w, h) in SIZES {
        let words = screen_words(&draw(&d.app, w, h));
        for s in &said {
            assert!(
                words.contains(s.as_str()),
                "{w}x{h}: {s:?} not said: {words}"
            );
        }
        assert!(!words.contains("none above the noise"), "{w}x{h}: {words}");
    }
    assert_no_cut_words(&d.app, "map with a target fitted outside");
}
