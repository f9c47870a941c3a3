//! Seen with a pty sensor unplugged 4 s mid-strip: the strip had no samples for 4.2 m, and the
//! TUI's map screen (as `fluxmap map` did) showed the map filled in from the strips beside it
//! and said nothing. The map screen now says where a strip has a hole.

use super::*;

#[test]
fn a_strip_with_a_hole_is_said_on_the_map_screen() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = walking_identity(dir.path(), 4);
    use fluxmap::tui::ports::Orientation;
    d.run_until(300.0, |a| a.walk.progress.strips_done >= 1);
    d.run_until(30.0, |a| a.walk.progress.orientation != Orientation::Scan);
    d.run_until(30.0, |a| a.walk.progress.orientation == Orientation::Scan);
    d.run_until(30.0, |a| {
        a.walk
            .progress
            .strip_started_t
            .zip(a.last_t)
            .is_some_and(|(s, t)| t - s > 6.0)
    });
    // The strip being walked (1-based): the finished ones and this one.
    let strip = d.app.walk.progress.strips_done + 1;
    // The sensor lost for 4 s while the walker goes on: what it would have sent never comes.
    for _ in 0..(4.0 / FRAME_S).round() as usize {
        d.frame_dropping_samples();
    }
    d.run_until(400.0, |a| a.walk.progress.strips_done >= 4);
    for _ in 0..25 {
        d.frame(); // the map is re-gridded once a second
    }
    d.key(KeyCode::Enter);
    assert_eq!(d.app.step, Step::Map);
    for (w, h) in [(120, 40), (80, 24)] {
        let screen = draw(&d.app, w, h);
        let flat = screen.split_whitespace().collect::<Vec<_>>().join(" ");
        let said = format!("Heed: strip {strip} has no samples for 4.");
        assert!(flat.contains(&said), "{said}: {screen}");
    }
    assert_no_cut_words(&d.app, "map with a hole");
}
