//! The walk by markers on the simulator: Space where the screen asks for it.

use super::*;
use fluxmap::tui::ports::SegmentMethod;
use fluxmap::tui::screens::walk::prompts;

/// The app with the identity calibration walking `strips` of the setup's plan by markers.
fn walking_by_markers(dir: &std::path::Path, strips: usize) -> Day {
    let mut d = Day::new(dir);
    d.app.calibration =
        Some(fluxmap::calib::Calibration::from_toml_str(IDENTITY, "identity").unwrap());
    d.frame();
    d.key(KeyCode::Char('s'));
    d.app.setup.plan.strips = strips;
    d.app.setup.segmentation = SegmentMethod::Markers;
    d.key(KeyCode::Enter);
    assert_eq!(d.app.step, Step::Walk);
    d
}

/// Seen: on the simulator by markers, Space pressed as the screen asked cut every strip short
/// (strip 1 ended 4 m before its end, the next began while the walker was still on it): the
/// simulated walker went its own way on its own clock and never heard the key. It now waits
/// for Space at each strip's start, walks the strip at the plan's pace the screen counts, and
/// stands at its end until Space ends it; the screen says "at the strip's end" when the pace
/// says so, not half a metre before. Each Space is pressed half a second after it is asked.
#[test]
fn space_pressed_as_the_screen_asks_marks_the_simulated_strips_ends() {
    let dir = tempfile::tempdir().unwrap();
    let strips = 3;
    let mut d = walking_by_markers(dir.path(), strips);
    let plan = d.app.setup.plan.clone();
    let length_m = plan.length_m.unwrap();
    let mut asked_since: Option<f64> = None;
    let mut ends = Vec::new();
    while d.app.walk.progress.strips_done < strips {
        assert!(d.now < 300.0, "not walked: {:?}", d.app.walk.progress);
        d.frame();
        let (p1, p2) = prompts(&d.app);
        let to_end = p1.contains("press Space to end");
        if !(to_end || p1.contains("press Space to start") || p2.contains("press Space to start")) {
            asked_since = None;
            continue;
        }
        if d.now - *asked_since.get_or_insert(d.now) < 0.5 {
            continue;
        }
        asked_since = None;
        if to_end {
            let k = d.app.walk.progress.strips_done;
            let op = d.sim.operator();
            let end_y = if plan.strip_goes_up(k) { length_m } else { 0.0 };
            ends.push((k + 1, op.strip, op.y_m));
            assert_eq!(op.strip as usize, k + 1, "on strip {}: {op:?}", k + 1);
            assert!(
                (op.y_m - end_y).abs() < 0.3,
                "strip {} ended at y {:.2} m, its end is at {end_y} m",
                k + 1,
                op.y_m
            );
        }
        d.key(KeyCode::Char(' '));
        let notice = d.app.notice.clone().unwrap_or_default();
        assert!(!notice.contains("cut short"), "{notice}");
    }
    assert_eq!(ends.len(), strips, "{ends:?}");
    d.read(2.0);
    let heed = d.app.walk.survey.as_ref().unwrap().heed().to_vec();
    assert!(heed.is_empty(), "{heed:?}");
}
