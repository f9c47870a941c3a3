//! The walk screen's map at 80×24 uses the room it has: a 9 m × 20 m site (the default plan)
//! got 8 of the 72 columns beside its axes, the rest of the screen blank.

use super::*;

/// The columns of the screen's map rows (those with a y-axis label or below the first, down to
/// the x-axis ticks) that hold a map cell.
fn map_columns(app: &App, w: u16, h: u16) -> usize {
    let mut t = ratatui::Terminal::new(ratatui::backend::TestBackend::new(w, h)).unwrap();
    t.draw(|f| f.render_widget(app, f.area())).unwrap();
    let buf = t.backend().buffer();
    let mut columns = std::collections::BTreeSet::new();
    for y in 0..h {
        for x in 0..w {
            if matches!(buf[(x, y)].symbol(), "▀" | "X") {
                columns.insert(x);
            }
        }
    }
    columns.len()
}

/// The default plan (10 strips 1 m apart, 20 m long) at 80×24, three strips walked: its map
/// takes most of the width (laid on its side, north to the right: cells stay square on the
/// ground), not a thin column of 8.
#[test]
fn a_small_site_s_map_uses_the_width_at_80x24() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = walking_identity(dir.path(), 10);
    d.run_until(200.0, |a| a.walk.progress.strips_done >= 3);
    d.read(2.0); // the map is re-gridded once a second
    let screen = masked(draw(&d.app, 80, 24));
    let cols = map_columns(&d.app, 80, 24);
    // 20 m along the strips in 72 columns, 9 m across them in 9 rows of two cells: 40.
    assert!(cols >= 36, "the map takes {cols} columns:\n{screen}");
    assert!(screen.contains("N") && screen.contains("→"), "{screen}");
    insta::assert_snapshot!("walk_small_site_80x24", screen);
}
